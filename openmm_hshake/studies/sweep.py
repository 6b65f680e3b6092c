"""Parameter sweeps of independent simulations on Dask.

The paper's results are sweeps: initial separations, tilt angles, chain
lengths.  :func:`sweep` runs one simulation per grid point on a Dask cluster
(a local one by default, or an existing scheduler given by address) and
gathers the results into one table.  A member that fails is retried once; if
it fails again it stays in the table with ``status = "failed"`` and the
error message, never silently dropped.

Example
-------
>>> result = sweep("sedimenting-pair", {"separation": [3.0, 3.5]}, steps=50)  # doctest: +SKIP
>>> result.to_csv("pair_sweep.csv")                                           # doctest: +SKIP
"""

from __future__ import annotations

import csv
import inspect
import itertools
import time
import traceback

import numpy as np

from .. import analysis
from . import scenes

__all__ = ["RUN_PARAMETERS", "parse_grid", "run_member", "sweep", "SweepResult"]

#: Parameters of the run itself; every other parameter goes to the scene.
RUN_PARAMETERS = ("steps", "timestep", "scheme", "solver", "tolerance", "max_iterations")


def _number(text):
    for cast in (int, float):
        try:
            return cast(text)
        except ValueError:
            pass
    return text


def parse_grid(specs):
    """``["separation=3,3.5", "solver=hshake,newton"]`` -> ``{"separation": [3, 3.5], ...}``."""
    grid = {}
    for spec in specs:
        name, sep, values = spec.partition("=")
        if not sep or not name or not values:
            raise ValueError(f"a sweep parameter must look like NAME=v1,v2,..., got {spec!r}")
        grid[name.strip()] = [_number(v.strip()) for v in values.split(",")]
    return grid


def _check_parameters(scene, grid):
    fn = scenes.SCENES[scene] if scene in scenes.SCENES else None
    if fn is None:
        raise ValueError(f"unknown scene {scene!r}; choose one of {sorted(scenes.SCENES)}")
    accepted = set(inspect.signature(fn).parameters) | set(RUN_PARAMETERS)
    unknown = sorted(set(grid) - accepted)
    if unknown:
        raise ValueError(f"scene {scene!r} has no parameter(s) {unknown}; it accepts "
                         f"{sorted(accepted)}")


def run_member(scene, parameters, steps=None, platform="cpu"):
    """Run one member of a sweep and return its row of results.

    Parameters
    ----------
    scene : str
        Name in :data:`openmm_hshake.studies.scenes.SCENES`.
    parameters : dict
        Scene keyword arguments plus any of :data:`RUN_PARAMETERS`
        (``timestep`` in seconds).
    steps : int, optional
        Default number of steps (``parameters["steps"]`` wins).
    platform : str
        Kernel platform.

    Returns
    -------
    dict
        The parameters, ``steps``, the final centre of mass (µm) and axis
        angle (degrees) of every particle group, the largest relative
        constraint residual, the mean solver iterations per step and the
        wall time.
    """
    import openmm
    import openmm.unit as u

    from ..openmm.integrator import HSHAKEIntegrator

    params = dict(parameters)
    run = {k: params.pop(k) for k in RUN_PARAMETERS if k in params}
    setup = scenes.make_scene(scene, platform=platform, **params)
    n_steps = int(run.get("steps", steps if steps is not None else setup.n_steps))
    dt = run["timestep"] * u.second if "timestep" in run else setup.timestep
    integrator = HSHAKEIntegrator(dt, setup.mobility, scheme=run.get("scheme", setup.scheme),
                                  solver=run.get("solver", "hshake"),
                                  tolerance=run.get("tolerance", setup.tolerance),
                                  max_iterations=int(run.get("max_iterations", 1000)),
                                  platform=platform)
    context = openmm.Context(setup.scene.system, integrator,
                             openmm.Platform.getPlatformByName("Reference"))
    context.setPositions(setup.scene.positions)
    start = time.perf_counter()
    integrator.step(n_steps)
    wall = time.perf_counter() - start
    x = context.getState(getPositions=True).getPositions(asNumpy=True).value_in_unit(
        u.nanometer)
    row = {**parameters, "steps": n_steps, "time_s": n_steps * dt.value_in_unit(u.second)}
    for name, idx in setup.groups.items():
        com = analysis.center_of_mass(x[None], idx)[0] / 1000.0
        row.update({f"{name}_com_{a}_um": float(v) for a, v in zip("xyz", com)})
        row[f"{name}_Q_deg"] = float(np.degrees(analysis.orientation_angle(x[None], idx)[0]))
    row["max_relative_residual"] = integrator.statistics.max_residual
    row["mean_iterations"] = integrator.statistics.mean_iterations
    row["wall_time_s"] = wall
    return row


def _safe_member(scene, parameters, steps, platform):
    """``run_member`` that returns the error instead of raising (for the cluster)."""
    try:
        return {"status": "ok", **run_member(scene, parameters, steps, platform)}
    except Exception as exc:  # reported, retried once, never dropped
        return {**parameters, "status": "failed",
                "error": f"{type(exc).__name__}: {exc}",
                "traceback": traceback.format_exc(limit=5)}


class SweepResult:
    """The gathered rows of a sweep, one per member, in grid order.

    Attributes
    ----------
    rows : list of dict
        Each with ``status`` ("ok" or "failed"), ``attempts`` and, when
        failed, ``error``.
    """

    def __init__(self, scene, grid, rows):
        self.scene, self.grid, self.rows = scene, grid, rows

    @property
    def failed(self):
        return [r for r in self.rows if r["status"] != "ok"]

    def column(self, name):
        return np.array([r.get(name, np.nan) for r in self.rows], dtype=object)

    def to_csv(self, path):
        keys = []
        for row in self.rows:
            keys += [k for k in row if k not in keys and k != "traceback"]
        with open(path, "w", newline="") as fh:
            writer = csv.DictWriter(fh, fieldnames=keys, extrasaction="ignore")
            writer.writeheader()
            writer.writerows(self.rows)
        return path

    def __repr__(self):
        return (f"<SweepResult {self.scene}: {len(self.rows)} members, "
                f"{len(self.failed)} failed>")


def sweep(scene, grid, steps=None, scheduler=None, n_workers=2, platform="cpu", retries=1,
          client=None):
    """Run one simulation per point of ``grid`` on Dask and gather the results.

    Parameters
    ----------
    scene : str
        Scene name.
    grid : dict
        ``{parameter: [values]}``; the sweep is the Cartesian product.
    steps : int, optional
        Steps per member (default: the scene's).
    scheduler : str, optional
        Address of an existing Dask scheduler (``"tcp://host:8786"``).
        Default: a local cluster of ``n_workers`` single-threaded processes,
        closed afterwards.
    retries : int
        How many times a failed member is run again (default once).
    client : distributed.Client, optional
        Use this client instead (neither created nor closed here).

    Returns
    -------
    SweepResult
    """
    from distributed import Client, LocalCluster

    _check_parameters(scene, grid)
    names = list(grid)
    members = [dict(zip(names, values)) for values in itertools.product(*grid.values())]
    own_cluster = own_client = None
    if client is None:
        if scheduler is None:
            own_cluster = LocalCluster(n_workers=n_workers, threads_per_worker=1,
                                       processes=True, dashboard_address=None)
            client = own_client = Client(own_cluster)
        else:
            client = own_client = Client(scheduler)
    try:
        rows = [None] * len(members)
        pending = list(range(len(members)))
        attempts = [0] * len(members)
        for _ in range(1 + int(retries)):
            if not pending:
                break
            futures = {k: client.submit(_safe_member, scene, members[k], steps, platform,
                                        pure=False) for k in pending}
            for k in pending:
                attempts[k] += 1
                try:
                    row = futures[k].result()
                except Exception as exc:  # the worker itself died (KilledWorker, ...)
                    row = {**members[k], "status": "failed",
                           "error": f"{type(exc).__name__}: {exc}"}
                rows[k] = {**row, "attempts": attempts[k]}
            pending = [k for k in pending if rows[k]["status"] != "ok"]
    finally:
        if own_client is not None:
            own_client.close()
        if own_cluster is not None:
            own_cluster.close()
    return SweepResult(scene, grid, rows)
