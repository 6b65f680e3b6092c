"""Accuracy of scheme + solver combinations, and what it costs in run time.

Two levels:

* :func:`integrate` and :func:`observed_orders` — the bare order-of-accuracy
  measurement on arrays (used by the tests and ``benchmarks/bench_order.py``);
* :func:`error_vs_time` — the study a user asks for ("error against run
  time"): every (scheme, solver, δt, tolerance) of a grid runs a scene from
  the same initial positions to ``t_end``, and the result, an
  :class:`ErrorStudy`, holds the RMS bead-position error against a converged
  reference run, the error in the scene's observable, the wall-clock time,
  mobility products, kernel calls, force evaluations and solver iterations
  per step.  It writes a CSV (:meth:`ErrorStudy.to_csv`), a log–log plot of
  error against wall time with the Pareto front (:meth:`ErrorStudy.plot`),
  and the observed orders (:meth:`ErrorStudy.orders`).

How the runs are timed
----------------------
Each run is a plain loop of :func:`openmm_hshake.dynamics.step` calls.  The
forces come from the scene's OpenMM ``System`` through an ``openmm.Context``
(with a ``VerletIntegrator`` that never steps) on OpenMM's ``Reference``
platform: ``setPositions`` and ``getState(getForces=True, groups=...)`` with
the groups :class:`~openmm_hshake.openmm.integrator.HSHAKEIntegrator` evaluates
(every group except those holding the angle/torsion constraint carriers).
The wall time is ``time.perf_counter`` around the whole loop, so it includes
the OpenMM force evaluations, the mobility products, the constraint solve
and the Python overhead — what a run of the integrator costs, less its
position write-back.  One untimed step of each combination runs first (numba
compilation).  The ``Reference`` platform is used because it computes in
double precision: OpenMM's ``CPU`` platform evaluates forces in single
precision, which would put a floor of ~1e-7 (relative) under every error
measured here.

Adaptive runs
-------------
The study also runs the variable-step integrator: for every embedded pair
of ``adaptive_schemes`` (default ``heun_euler``, ``bogacki_shampine``),
solver and error tolerance of ``error_tolerances`` (default 1e-2 … 1e-5
bead radii), a loop of :func:`openmm_hshake.dynamics.adaptive_step` — the
core of :class:`~openmm_hshake.VariableHSHAKEIntegrator` — from t = 0 that
trims the step before each sample time to land on it, with the same force
function, mobility, constraints and (main) constraint tolerance.  Its rows
(``mode = "adaptive"``) join the table, the CSV, the JSON, the Pareto front
and the plot; the observed orders are of the fixed-step rows only, and
:meth:`ErrorStudy.tolerance_slopes` gives the adaptive runs' slope of error
against error tolerance.  The default fixed-step grid is
:data:`FIXED_SCHEMES`, not every registered scheme.

Reference run
-------------
By default ``rk4_projected`` + ``hshake`` at δt_ref = min(δt)/8 and
tolerance min(min(tolerances), 1e-12).  Its own error is estimated by
Richardson extrapolation from a second run at 2 δt_ref:
‖r(δt_ref) − r(2δt_ref)‖ / (2^p − 1) with p = 4 for ``rk4_projected`` (1
otherwise).  Errors below twice the spread ‖r(δt_ref) − r(2δt_ref)‖ (which
also catches accumulated round-off, which the Richardson estimate does not),
and below 10 ε max|x0|/D, are flagged as not resolved and left out of the
fitted orders.
"""

from __future__ import annotations

import csv
import json
import math
import os
import platform as _pyplatform
import statistics
import time
from dataclasses import dataclass, field

import numpy as np

from .. import analysis, dynamics, units
from ..errors import HSHAKEError

__all__ = ["integrate", "observed_orders", "Problem", "ReferenceRun", "ErrorStudy",
           "PROBLEMS", "make_problem", "problem_from_setup", "openmm_force_function",
           "compute_reference", "error_vs_time", "pareto_mask", "rpy_chain5",
           "FIXED_SCHEMES", "ADAPTIVE_SCHEMES", "ERROR_TOLERANCES", "DEFAULT_GRIDS",
           "default_grid"]

#: The fixed-step schemes of the default grid: release 0.1.0's three.  Fixed
#: because ``dynamics.SCHEMES`` grows with every registered scheme (the
#: embedded pairs among them), and the default grid should not.
FIXED_SCHEMES = ("euler", "rk4", "rk4_projected")
#: The embedded pairs the default study runs with adaptive steps.
ADAPTIVE_SCHEMES = ("heun_euler", "bogacki_shampine")
#: Default error tolerances of the adaptive runs, in bead radii (the largest
#: local error estimate of one step, as :class:`~openmm_hshake.VariableHSHAKEIntegrator`).
ERROR_TOLERANCES = (1e-2, 1e-3, 1e-4, 1e-5)

#: The default study of every scene :func:`error_vs_time` accepts: time steps
#: (in the problem's time unit: seconds, dimensionless for ``rpy-chain5``)
#: and end time, t_end = 10 × the largest step.  Chosen so that the error of
#: every scheme of :data:`FIXED_SCHEMES` is well above the round-off and
#: constraint-tolerance floors at every step, and the observed orders are
#: finite and positive.  The paper's own steps are far too short for that on
#: the rigid particles and the friction chain, whose motion changes over
#: seconds to minutes (with the paper's δt × (4, 2, 1, ½) and t_end = 10 δt,
#: RK4-projected's error stays at round-off there and RK4 + HSHAKE's at the
#: constraint tolerance).  Orders measured with these grids, at the tolerance
#: ``openmm-hshake error-vs-time`` uses (the scene's χ; 1e-10 for rpy-chain5),
#: euler / rk4 / rk4_projected: chain32 1.01 / 1.02 / 3.95; sedimenting-pair
#: 1.06 / 0.99 / 3.89; dimer-wall 0.98 / 0.97 / 4.09; friction-chain
#: 0.93 / 1.98 / 3.93; aggregation 1.00 / 3.99 / 3.99 (no constraints: RK4 is
#: RK4); rpy-chain5 1.00 / 1.00 / 4.01.  The grids are for the scenes'
#: default parameters (``n_beads``, mobility).
DEFAULT_GRIDS = {
    # the paper's δt × (4, 2, 1, 1/2): the chain changes shape within 0.4 s
    "chain32": {"timesteps": (0.04, 0.02, 0.01, 0.005), "t_end": 0.4},
    # two rigid dimers: the axes turn by ~2°/s, R/a goes from 3 to 6.2 in 40 s
    "sedimenting-pair": {"timesteps": (4.0, 2.0, 1.0, 0.5), "t_end": 40.0},
    # far from the wall the dimer drifts at a nearly constant 0.8 µm/s; Q turns by
    # ~2° in 400 s (the paper's tilted-wall runs use δt = 2 s up to 4000 s)
    "dimer-wall": {"timesteps": (40.0, 20.0, 10.0, 5.0), "t_end": 400.0},
    # a chain translating almost rigidly at H = 10 L: only the slow wall-induced tilt
    "friction-chain": {"timesteps": (0.8, 0.4, 0.2, 0.1), "t_end": 8.0},
    # the paper's δt × (4, 2, 1, 1/2): free spheres, WCA contacts (no bonding here)
    "aggregation": {"timesteps": (0.04, 0.02, 0.01, 0.005), "t_end": 0.4},
    # dimensionless (a = η = 1)
    "rpy-chain5": {"timesteps": (0.4, 0.2, 0.1, 0.05), "t_end": 4.0},
}


def integrate(x0, force_fn, mobility, constraints, t_end, n_steps, scheme, solver,
              tolerance=1e-14, max_iterations=10000):
    """Positions after ``n_steps`` equal steps from 0 to ``t_end``."""
    x = np.array(x0, dtype=float)
    dt = t_end / n_steps
    for _ in range(n_steps):
        x, _ = dynamics.step(x, force_fn, mobility, constraints, dt, scheme=scheme,
                             solver=solver, tolerance=tolerance,
                             max_iterations=max_iterations)
    return x


def observed_orders(x0, force_fn, mobility, constraints, t_end, step_counts, combos,
                    reference_steps=None, tolerance=1e-14):
    """RMS end-point errors and observed orders for each (scheme, solver).

    Parameters
    ----------
    step_counts : sequence of int
        Numbers of steps, increasing (δt = t_end / k).
    combos : sequence of (scheme, solver)
    reference_steps : int, optional
        Steps of the reference run (RK4 with projected stages plus the final
        correction, the most accurate combination); default 16× the largest
        of ``step_counts``.

    Returns
    -------
    dict
        ``{(scheme, solver): (errors, orders)}`` with ``errors`` of shape
        ``(len(step_counts),)`` and ``orders`` the successive slopes.
    """
    ref_steps = reference_steps or 16 * max(step_counts)
    ref = integrate(x0, force_fn, mobility, constraints, t_end, ref_steps, "rk4",
                    "direct_correction", tolerance)
    out = {}
    ks = np.asarray(step_counts, dtype=float)
    for scheme, solver in combos:
        errs = np.array([
            np.sqrt(np.mean((integrate(x0, force_fn, mobility, constraints, t_end, k, scheme,
                                       solver, tolerance) - ref) ** 2))
            for k in step_counts])
        orders = np.log(errs[:-1] / errs[1:]) / np.log(ks[1:] / ks[:-1])
        out[(scheme, solver)] = (errs, orders)
    return out


# --------------------------------------------------------------------------
# problems: what error_vs_time integrates


@dataclass
class Problem:
    """Everything :func:`error_vs_time` needs to integrate one scene.

    Attributes
    ----------
    name : str
    description : str
    x0 : (n_particles, 3) ndarray
        Initial positions in the force function's length unit (nm for the
        OpenMM scenes).
    force_fn : callable
        ``force_fn(x) -> (n_particles, 3)`` forces.
    mobility : MobilityModel
    constraints : ConstraintSet
    time_factor : float
        Internal time units per user time unit: 1e12 for the OpenMM scenes
        (timesteps are given in seconds, integrated in ps), 1 when
        dimensionless.
    time_unit : str
        Name of the user time unit (``"s"``, or ``"1"`` when dimensionless).
    length_scale : float
        The bead diameter D in position units: errors are reported in D.
    observable : callable or None
        ``observable(frames, times) -> (n_frames,)`` with ``frames`` of shape
        ``(n_frames, n_particles, 3)`` at ``times`` (user units, > 0); the
        scene's physical observable.
    observable_name : str
    observable_relative : bool
        Report the observable's error relative to the reference value (True)
        or absolute (False, e.g. for an angle).
    force_backend : str
        How the forces are computed (for the record).
    paper_timestep : float or None
        The paper's δt in user units.
    """

    name: str
    description: str
    x0: np.ndarray
    force_fn: object
    mobility: object
    constraints: object
    time_factor: float = 1.0
    time_unit: str = "1"
    length_scale: float = 1.0
    observable: object = None
    observable_name: str = ""
    observable_relative: bool = True
    force_backend: str = "python"
    paper_timestep: float | None = None


def openmm_force_function(system, platform="Reference", properties=None):
    """``force_fn(x) -> F`` from an OpenMM System, as the integrator evaluates it.

    A Context with a ``VerletIntegrator`` (never stepped) evaluates the
    forces of every force group except those of the constraint carriers
    (:func:`openmm_hshake.constraints.carrier_force_groups`), exactly the
    groups :class:`~openmm_hshake.openmm.integrator.HSHAKEIntegrator` uses.

    Parameters
    ----------
    system : openmm.System
    platform : str
        OpenMM platform name; ``"Reference"`` (double precision) by default.
    properties : dict, optional
        Platform properties.

    Returns
    -------
    callable
        Positions (n, 3) in nm to forces (n, 3) in kJ/mol/nm, float64.  Its
        ``context`` attribute is the Context (kept alive with it).
    """
    import openmm
    import openmm.unit as u

    from ..openmm.carriers import carrier_force_groups

    groups = set(range(32)) - set(carrier_force_groups(system))
    context = openmm.Context(system, openmm.VerletIntegrator(1.0 * u.femtosecond),
                             openmm.Platform.getPlatformByName(platform), properties or {})

    def force_fn(x):
        context.setPositions(x)
        state = context.getState(getForces=True, groups=groups)
        return np.array(state.getForces(asNumpy=True).value_in_unit(units.FORCE),
                        dtype=np.float64)

    force_fn.context = context
    return force_fn


def _scene_observable(setup, x0, force_fn):
    """(observable, name, relative) for a :class:`~openmm_hshake.studies.scenes.SceneSetup`."""
    import openmm.unit as u

    dia = 2.0 * setup.mobility.radius.value_in_unit(u.nanometer)
    if setup.name == "sedimenting-pair":
        (_, ia), (_, ib) = list(setup.groups.items())[:2]
        template = setup.scene.template(list(setup.groups)[0])
        a = template.analytical_properties["major_semi_axis"].value_in_unit(u.nanometer)
        return (lambda frames, times: analysis.pair_separation(frames, ia, ib, scale=a),
                "R/a", True)
    if setup.name == "friction-chain":
        idx = setup.groups["chain"]
        f_total = float(force_fn(x0)[idx, 0].sum())  # constant forces: N F_s
        eta = setup.mobility.viscosity.value_in_unit(units.VISCOSITY)
        com0 = x0[idx, 0].mean()

        def friction(frames, times):
            ux = (frames[:, idx, 0].mean(axis=1) - com0) / (np.asarray(times) * 1e12)
            return np.atleast_1d(analysis.friction_eq63(f_total, ux, eta, dia))
        return friction, "C (Eq. 63, mean U_x)", True
    if setup.name == "dimer-wall":
        idx = setup.groups["dimer"]
        return (lambda frames, times: np.degrees(analysis.orientation_angle(frames, idx)),
                "Q (deg)", False)
    idx = next(iter(setup.groups.values())) if setup.groups else None
    return (lambda frames, times: np.linalg.norm(analysis.end_to_end(frames, idx), axis=1) / dia,
            "end-to-end distance / D", True)


def problem_from_setup(setup, openmm_platform="Reference"):
    """A :class:`Problem` from a :class:`~openmm_hshake.studies.scenes.SceneSetup`.

    Mass-0 particles are not supported here (the scenes have none).
    """
    import openmm.unit as u

    system = setup.scene.system
    for i in range(system.getNumParticles()):
        if system.getParticleMass(i).value_in_unit(u.dalton) == 0:
            raise ValueError("error_vs_time does not support mass-0 particles")
    x0 = np.array(setup.scene.positions.value_in_unit(u.nanometer), dtype=np.float64)
    force_fn = openmm_force_function(system, openmm_platform)
    obs, name, relative = _scene_observable(setup, x0, force_fn)
    return Problem(setup.name, setup.description, x0, force_fn, setup.mobility,
                   setup.scene.constraints, time_factor=1e12, time_unit="s",
                   length_scale=2.0 * setup.mobility.radius.value_in_unit(u.nanometer),
                   observable=obs, observable_name=name, observable_relative=relative,
                   force_backend=f"OpenMM {openmm_platform} Context",
                   paper_timestep=setup.timestep.value_in_unit(u.second))


def rpy_chain5(**_ignored):
    """Dimensionless 5-bead flexible chain in unbounded RPY (a = η = 1).

    The scene of ``benchmarks/bench_order.py``: a random chain of bond 2.4,
    constant O(1) forces (1 along x on every bead, 2 along y on the first,
    −1.5 along z on the last), four distance constraints.  Time and length
    are dimensionless; D = 2a = 2.
    """
    from ..constraints import ConstraintSet, DistanceConstraint
    from ..hydro import RPY

    rng = np.random.default_rng(3)
    n, d = 5, 2.4
    x = np.zeros((n, 3))
    for i in range(1, n):
        s = rng.normal(size=3)
        x[i] = x[i - 1] + d * s / np.linalg.norm(s)
    cs = ConstraintSet([DistanceConstraint(i, i + 1, d) for i in range(n - 1)])
    f = np.zeros((n, 3))
    f[:, 0] = 1.0
    f[0, 1] = 2.0
    f[-1, 2] = -1.5
    return Problem("rpy-chain5", rpy_chain5.__doc__.strip().splitlines()[0], x,
                   lambda y: f, RPY(1.0, 1.0), cs, length_scale=2.0,
                   observable=lambda frames, times: np.linalg.norm(
                       frames[:, -1] - frames[:, 0], axis=1) / 2.0,
                   observable_name="end-to-end distance / D", force_backend="constant array")


#: Problems that are not OpenMM scenes (dimensionless test cases).
PROBLEMS = {"rpy-chain5": rpy_chain5}


def make_problem(scene, openmm_platform="Reference", **scene_kwargs):
    """A :class:`Problem` from a scene name, a SceneSetup or a Problem."""
    from . import scenes

    if isinstance(scene, Problem):
        return scene
    if isinstance(scene, scenes.SceneSetup):
        return problem_from_setup(scene, openmm_platform)
    if scene in PROBLEMS:
        return PROBLEMS[scene](**scene_kwargs)
    if scene in scenes.SCENES:
        return problem_from_setup(scenes.make_scene(scene, **scene_kwargs), openmm_platform)
    raise ValueError(f"unknown scene {scene!r}; choose one of {scenes.all_scene_names()}")


def default_grid(scene):
    """Time steps and end time of the default study of ``scene``.

    Parameters
    ----------
    scene : str, SceneSetup or Problem
        A name of :func:`openmm_hshake.studies.scenes.all_scene_names`, or a
        SceneSetup / Problem (looked up by its ``name``).

    Returns
    -------
    dict
        ``{"timesteps": [...] (largest first), "t_end": float}``, in the
        problem's time unit: :data:`DEFAULT_GRIDS` for the named scenes;
        otherwise the paper's δt × (4, 2, 1, ½) and 10 × the largest, or
        ``None`` when the problem has no paper time step.
    """
    name = scene if isinstance(scene, str) else getattr(scene, "name", None)
    if name in DEFAULT_GRIDS:
        grid = DEFAULT_GRIDS[name]
        return {"timesteps": sorted((float(t) for t in grid["timesteps"]), reverse=True),
                "t_end": float(grid["t_end"])}
    if isinstance(scene, str):
        from . import scenes

        raise ValueError(f"unknown scene {scene!r}; choose one of {scenes.all_scene_names()}")
    paper = getattr(scene, "paper_timestep", None)
    if paper is None and getattr(scene, "timestep", None) is not None:  # a SceneSetup
        import openmm.unit as u

        paper = scene.timestep.value_in_unit(u.second)
    if paper is None:
        return None
    steps = [paper * f for f in (4.0, 2.0, 1.0, 0.5)]
    return {"timesteps": steps, "t_end": 10.0 * steps[0]}


# --------------------------------------------------------------------------
# one run


def _steps(t_end, dt, what="t_end"):
    k = t_end / dt
    n = int(round(k))
    if n < 1 or abs(k - n) > 1e-6 * max(1.0, k):
        raise ValueError(f"{what} = {t_end!r} is not an integer multiple of the time step "
                         f"{dt!r}")
    return n


class _RunAborted(Exception):
    pass


def _run(problem, scheme, solver, dt, tolerance, t_end, sample_times, max_iterations,
         time_limit=None):
    """One run; returns (frames at the sample times, statistics dict)."""
    n_steps = _steps(t_end, dt)
    sample_steps = [_steps(t, dt, "sample time") for t in sample_times]
    dt_int = dt * problem.time_factor
    x = np.array(problem.x0, dtype=np.float64)
    kw = dict(scheme=scheme, solver=solver, tolerance=tolerance,
              max_iterations=max_iterations)
    dynamics.step(x, problem.force_fn, problem.mobility, problem.constraints, dt_int, **kw)
    frames = np.empty((len(sample_steps), *x.shape))
    want = {k: j for j, k in enumerate(sample_steps)}
    nit = nit_max = products = forces = 0
    calls = {"apply": 0, "pair_blocks": 0, "matrix": 0, "stage_one_sweep": 0}
    residual = 0.0
    start = time.perf_counter()
    for k in range(1, n_steps + 1):
        x, rep = dynamics.step(x, problem.force_fn, problem.mobility, problem.constraints,
                               dt_int, **kw)
        nit += rep.solve.nit
        nit_max = max(nit_max, rep.solve.nit)
        products += rep.n_mobility_products
        forces += rep.n_force_evaluations
        for key in calls:
            calls[key] += rep.kernel_calls.get(key, 0)
        residual = max(residual, rep.solve.residual)
        if k in want:
            frames[want[k]] = x
        if time_limit is not None and k % 16 == 0 and time.perf_counter() - start > time_limit:
            raise _RunAborted(f"aborted after {k} of {n_steps} steps: over the time limit "
                              f"of {time_limit:g} s")
    wall = time.perf_counter() - start
    if not np.isfinite(x).all():
        raise FloatingPointError("non-finite positions")
    stats = {"n_steps": n_steps, "wall_time_s": wall,
             "iterations_per_step": nit / n_steps, "max_iterations_step": nit_max,
             "mobility_products_per_step": products / n_steps,
             "force_evaluations_per_step": forces / n_steps,
             "max_residual": residual}
    for key, value in calls.items():
        stats[f"{key}_per_step"] = value / n_steps
    return frames, stats


def _run_adaptive(problem, scheme, solver, error_tolerance, tolerance, sample_times,
                  max_iterations, time_limit=None, max_timestep=math.inf):
    """One adaptive run (:func:`dynamics.adaptive_step`) from t = 0 through the sample times.

    The step is chosen by the embedded pair's error estimate; the step before
    each sample time is trimmed to land on it (as
    :meth:`~openmm_hshake.VariableHSHAKEIntegrator.stepTo`), and after an
    accepted trimmed step the controller goes on from the untrimmed step.
    The first step is the integrator's
    (:func:`openmm_hshake.dynamics.first_adaptive_step`): the fastest bead
    moves √``error_tolerance`` · a, at most half the stable-step estimate.
    Returns (frames at the sample times, statistics).
    """
    targets = [float(t) * problem.time_factor for t in sample_times]
    x = np.array(problem.x0, dtype=np.float64)
    mobility, constraints = problem.mobility, problem.constraints
    kw = dict(scheme=scheme, solver=solver, tolerance=tolerance,
              max_iterations=max_iterations, max_timestep=max_timestep)
    n_forces = 0

    def force_fn(y):
        nonlocal n_forces
        n_forces += 1
        return problem.force_fn(y)

    def first_step(f0):  # as VariableHSHAKEIntegrator chooses it
        est = dynamics.estimate_stable_timestep(x, force_fn, mobility, scheme,
                                                max_iterations=10)
        return min(dynamics.first_adaptive_step(x, f0, mobility, error_tolerance,
                                                est.timestep), max_timestep, targets[-1])

    # untimed: one step (numba compilation of the projected stages)
    f0 = problem.force_fn(x)
    dynamics.adaptive_step(x, problem.force_fn, mobility, constraints, first_step(f0),
                           error_tolerance, forces0=f0, **kw)
    n_forces = 0
    frames = np.empty((len(targets), *x.shape))
    nit = nit_max = products = steps = rejections = 0
    calls = {"apply": 0, "pair_blocks": 0, "matrix": 0, "stage_one_sweep": 0}
    residual, taken_steps, longest, reasons = 0.0, [], 0.0, {}
    start = time.perf_counter()
    forces0 = force_fn(x)
    dt_next = first_step(forces0)
    t = 0.0
    for j, target in enumerate(targets):
        while t < target:
            trimmed = target - t < dt_next
            x, rep, dt_next, _ = dynamics.adaptive_step(
                x, force_fn, mobility, constraints, dt_next, error_tolerance,
                forces0=forces0, until=target - t, **kw)
            t += rep.timestep
            if math.isclose(t, target, rel_tol=1e-12):
                t = target
            steps += 1
            rejections += rep.rejections
            for reason in rep.substep_reasons:
                reasons[reason] = reasons.get(reason, 0) + 1
            longest = max(longest, rep.timestep)
            if not (trimmed and rep.rejections == 0):
                taken_steps.append(rep.timestep)
            nit += rep.solve.nit
            nit_max = max(nit_max, rep.solve.nit)
            products += rep.n_mobility_products
            for key in calls:
                calls[key] += rep.kernel_calls.get(key, 0)
            residual = max(residual, rep.solve.residual)
            if not np.isfinite(x).all():
                raise FloatingPointError("non-finite positions")
            forces0 = force_fn(x)
            if time_limit is not None and steps % 16 == 0 \
                    and time.perf_counter() - start > time_limit:
                tf = problem.time_factor
                raise _RunAborted(f"aborted after {steps} steps at t = {t / tf:.4g} of "
                                  f"{targets[-1] / tf:.4g}: over the time limit of "
                                  f"{time_limit:g} s")
        frames[j] = x
    wall = time.perf_counter() - start
    n_forces -= 1  # the forces at the end position are not needed
    if not taken_steps:  # every step was trimmed to a sample time
        taken_steps = [targets[-1] / steps]
    tf = problem.time_factor
    stats = {"n_steps": steps, "wall_time_s": wall, "timestep": targets[-1] / steps / tf,
             "rejections": rejections, "mean_timestep": targets[-1] / steps / tf,
             "min_timestep": min(taken_steps) / tf, "max_timestep": longest / tf,
             "force_evaluations_total": n_forces,
             "rejection_reasons": ";".join(f"{k}:{v}" for k, v in sorted(reasons.items())),
             "iterations_per_step": nit / steps, "max_iterations_step": nit_max,
             "mobility_products_per_step": products / steps,
             "force_evaluations_per_step": n_forces / steps,
             "max_residual": residual}
    for key, value in calls.items():
        stats[f"{key}_per_step"] = value / steps
    return frames, stats


def _rms(a, b, scale):
    """RMS over beads of |r_a − r_b| per frame, in units of ``scale``."""
    d = a - b
    return np.sqrt(np.einsum("...ik,...ik->...", d, d) / d.shape[-2]) / scale


# --------------------------------------------------------------------------
# the reference


@dataclass
class ReferenceRun:
    """The converged run errors are measured against.

    Attributes
    ----------
    scheme, solver : str
    timestep, tolerance, t_end : float
    sample_times : (n_samples,) ndarray
    frames : (n_samples, n_particles, 3) ndarray
    observable : (n_samples,) ndarray
    wall_time_s : float
    error_estimate : (n_samples,) ndarray
        Richardson estimate of the reference's own RMS error (units of D) at
        each sample time, ``spread / (2^p − 1)``; NaN when not estimated.
    spread : (n_samples,) ndarray
        RMS difference (units of D) between the reference and the same run at
        2 δt_ref; NaN when not estimated.
    """

    scheme: str
    solver: str
    timestep: float
    tolerance: float
    t_end: float
    sample_times: np.ndarray
    frames: np.ndarray
    observable: np.ndarray
    wall_time_s: float
    error_estimate: np.ndarray
    stats: dict = field(default_factory=dict)
    spread: np.ndarray | None = None

    def __post_init__(self):
        if self.spread is None:
            p = dynamics.get_scheme(self.scheme).step_order
            self.spread = np.asarray(self.error_estimate, dtype=float) * (2 ** p - 1)

    def as_dict(self):
        return {"scheme": self.scheme, "solver": self.solver, "timestep": self.timestep,
                "tolerance": self.tolerance, "t_end": self.t_end,
                "sample_times": self.sample_times.tolist(),
                "observable": self.observable.tolist(), "wall_time_s": self.wall_time_s,
                "error_estimate_D": self.error_estimate.tolist(),
                "spread_D": np.asarray(self.spread).tolist(), "stats": self.stats}


def compute_reference(problem, t_end, sample_times, timestep, scheme="rk4_projected",
                      solver="hshake", tolerance=1e-12, max_iterations=100000,
                      estimate_error=True):
    """Run the reference (and, optionally, a 2δt run for its error estimate)."""
    sample_times = np.asarray(sample_times, dtype=float)
    frames, stats = _run(problem, scheme, solver, timestep, tolerance, t_end, sample_times,
                         max_iterations)
    est = np.full(len(sample_times), np.nan)
    spread = est.copy()
    if estimate_error:
        try:
            coarse, _ = _run(problem, scheme, solver, 2 * timestep, tolerance, t_end,
                             sample_times, max_iterations)
            p = dynamics.get_scheme(scheme).step_order
            spread = _rms(coarse, frames, problem.length_scale)
            est = spread / (2 ** p - 1)
        except ValueError:  # sample times not multiples of 2 δt_ref
            pass
    obs = (problem.observable(frames, sample_times) if problem.observable is not None
           else np.full(len(sample_times), np.nan))
    return ReferenceRun(scheme, solver, float(timestep), float(tolerance), float(t_end),
                        sample_times, frames, np.asarray(obs, dtype=float),
                        stats["wall_time_s"], est, stats, spread)


# --------------------------------------------------------------------------
# the study


def pareto_mask(cost, error):
    """Boolean mask of the Pareto-optimal points (minimising cost and error).

    A point is on the front when no point is at most as expensive and strictly
    more accurate, or strictly cheaper and at most as inaccurate.  Exact
    duplicates keep only one representative.  Non-finite points are never on
    the front.
    """
    cost = np.asarray(cost, dtype=float)
    error = np.asarray(error, dtype=float)
    mask = np.zeros(len(cost), dtype=bool)
    ok = np.flatnonzero(np.isfinite(cost) & np.isfinite(error))
    order = ok[np.lexsort((error[ok], cost[ok]))]
    best = math.inf
    for i in order:  # increasing cost, then error: the front is where the error drops
        if error[i] < best:
            mask[i] = True
            best = error[i]
    return mask


def _fmt(v, spec=".3g"):
    if isinstance(v, (float, np.floating)):
        return "nan" if not np.isfinite(v) else format(float(v), spec)
    return str(v)


class ErrorStudy:
    """Result of :func:`error_vs_time`: one row per grid point.

    Columns (see :attr:`columns`): ``scene, scheme, solver, timestep,
    tolerance, n_steps, t_end, status`` (``"ok"`` or the failure), then the
    errors — ``rms_error`` (RMS bead-position error at t_end, in bead
    diameters D), ``rms_error_max`` (largest over the sample times),
    ``rms_error_at_<t>`` per sample time, ``observable_name``,
    ``observable``, ``observable_reference``, ``observable_error``
    (relative, or absolute for angles) at t_end and its maximum over the
    sample times ``observable_error_max`` — then the cost —
    ``wall_time_s`` (wall-clock seconds of the run), ``wall_per_sim_time``
    (seconds per simulated time unit), ``wall_per_step_ms``,
    ``force_evaluations_per_step``, ``mobility_products_per_step`` (as
    :class:`~openmm_hshake.results.StepReport` counts them),
    ``apply_per_step``, ``pair_blocks_per_step``, ``matrix_per_step``
    (mobility kernel calls), ``stage_one_sweep_per_step``,
    ``iterations_per_step``, ``max_iterations_step``, ``max_residual`` —
    and ``resolved`` (error above :attr:`resolution`) and
    ``pareto`` (on the error-vs-wall-time front).  Times are in the problem's
    time unit (seconds for the OpenMM scenes).

    Adaptive runs (:func:`error_vs_time`'s ``error_tolerances``) are rows
    like the others, told apart by ``mode`` (``"fixed"`` or
    ``"adaptive"``) and ``error_tolerance`` (bead radii; NaN for fixed
    steps).  For them ``timestep`` is the mean step t_end / ``n_steps``,
    ``n_steps`` the accepted steps, ``rejections`` the refused tries,
    ``min_timestep`` / ``max_timestep`` the shortest accepted step that was
    not trimmed to land on a sample time / the longest accepted step,
    ``force_evaluations_per_step`` counts every force evaluation of the run
    (refused tries and the first-step estimate included) per accepted step,
    and the other per-step counts are those of the accepted tries.  For
    fixed rows ``rejections`` is 0 and the three step columns are δt.
    ``rejection_reasons`` (adaptive rows) counts the accepted steps that had
    refused tries, per reason (``"error_estimate:9;ConvergenceError:2"``;
    the reasons of :attr:`~openmm_hshake.results.StepReport.substep_reasons`).
    ``force_evaluations_total`` is the run's number of force evaluations.
    """

    _BASE = ["scene", "scheme", "solver", "timestep", "tolerance", "n_steps", "t_end",
             "status", "mode", "error_tolerance"]
    _STEPS = ["rejections", "rejection_reasons", "mean_timestep", "min_timestep",
              "max_timestep", "force_evaluations_total"]
    _COST = ["wall_time_s", "wall_per_sim_time", "wall_per_step_ms",
             "force_evaluations_per_step", "mobility_products_per_step", "apply_per_step",
             "pair_blocks_per_step", "matrix_per_step", "stage_one_sweep_per_step",
             "iterations_per_step", "max_iterations_step", "max_residual"]

    def __init__(self, problem, rows, reference, sample_times, metadata):
        self.problem_name = problem.name
        self.observable_name = problem.observable_name
        self.time_unit = problem.time_unit
        self.rows = rows
        self.reference = reference
        self.sample_times = np.asarray(sample_times, dtype=float)
        self.metadata = metadata
        for r in self.rows:  # studies written before the adaptive runs
            if r.get("mode") in (None, ""):
                r["mode"] = "fixed"
            if r["mode"] == "fixed":
                r.setdefault("error_tolerance", float("nan"))
                r.setdefault("rejections", 0)
                r.setdefault("rejection_reasons", "")
                for c in ("mean_timestep", "min_timestep", "max_timestep"):
                    r.setdefault(c, r["timestep"])
                per_step = r.get("force_evaluations_per_step", float("nan"))
                r.setdefault("force_evaluations_total", per_step * r["n_steps"])
        self._mark()

    # -- derived columns ------------------------------------------------------
    @property
    def sample_columns(self):
        return [f"rms_error_at_{t:.6g}" for t in self.sample_times]

    @property
    def columns(self):
        return (self._BASE + ["rms_error", "rms_error_max"] + self.sample_columns
                + ["observable_name", "observable", "observable_reference",
                   "observable_error", "observable_error_max"]
                + self._COST + self._STEPS + ["resolved", "pareto"])

    @property
    def resolution(self):
        """Smallest error (in D) the study resolves.

        Twice the spread between the reference and its 2 δt_ref twin at
        t_end (= 30× the Richardson estimate of the reference's error while
        truncation error dominates; the accumulated round-off once it no
        longer does), but at least 10 ε max|x0| / D.
        """
        spread = float(np.asarray(self.reference.spread, dtype=float)[-1])
        floor = 10 * np.finfo(float).eps * self.metadata.get("position_magnitude_D", 1.0)
        return max(2.0 * spread, floor) if np.isfinite(spread) else floor

    def _mark(self):
        floor = self.resolution
        for r in self.rows:
            r["resolved"] = bool(np.isfinite(r["rms_error"]) and r["rms_error"] > floor)
        mask = self.pareto_front()
        for r, m in zip(self.rows, mask, strict=True):
            r["pareto"] = bool(m)

    def column(self, name):
        """One column as an ndarray (float where possible)."""
        values = [r.get(name) for r in self.rows]
        try:
            return np.array(values, dtype=float)
        except (TypeError, ValueError):
            return np.array(values, dtype=object)

    def pareto_front(self, error="rms_error", cost="wall_time_s"):
        """Boolean mask over :attr:`rows`: the non-dominated (cost, error) points."""
        return pareto_mask(self.column(cost), self.column(error))

    @property
    def fixed_rows(self):
        """The rows of fixed-step runs."""
        return [r for r in self.rows if r.get("mode", "fixed") == "fixed"]

    @property
    def adaptive_rows(self):
        """The rows of adaptive runs."""
        return [r for r in self.rows if r.get("mode") == "adaptive"]

    def orders(self, error="rms_error", resolved_only=True):
        """Observed order of every fixed-step (scheme, solver, tolerance) at ≥ 2 time steps.

        Adaptive runs have no single δt and are left out; see
        :meth:`tolerance_slopes`.

        Parameters
        ----------
        error : str
            Error column: ``"rms_error"`` (default) or ``"observable_error"``.
        resolved_only : bool
            Fit only errors above :attr:`resolution` (for ``rms_error``).

        Returns
        -------
        dict
            ``{(scheme, solver, tolerance): {"order": least-squares slope of
            log error against log δt (NaN with fewer than 2 usable points),
            "successive": slopes between consecutive δt (all finite points),
            "timesteps": [...], "errors": [...], "n_fitted": int}}``.
        """
        groups = {}
        for r in self.fixed_rows:
            groups.setdefault((r["scheme"], r["solver"], r["tolerance"]), []).append(r)
        out = {}
        for key, rows in groups.items():
            rows = sorted(rows, key=lambda r: r["timestep"])
            if len({r["timestep"] for r in rows}) < 2:
                continue
            dts = np.array([r["timestep"] for r in rows])
            errs = np.array([r[error] for r in rows], dtype=float)
            good = np.isfinite(errs) & (errs > 0)
            succ = []
            for a, b in zip(range(len(rows) - 1), range(1, len(rows)), strict=True):
                if good[a] and good[b]:
                    succ.append(float(np.log(errs[b] / errs[a]) / np.log(dts[b] / dts[a])))
                else:
                    succ.append(float("nan"))
            use = good.copy()
            if resolved_only and error == "rms_error":
                use &= np.array([r["resolved"] for r in rows])
            order = float("nan")
            if use.sum() >= 2:
                order = float(np.polyfit(np.log(dts[use]), np.log(errs[use]), 1)[0])
            out[key] = {"order": order, "successive": succ, "timesteps": dts.tolist(),
                        "errors": errs.tolist(), "n_fitted": int(use.sum())}
        return out

    def tolerance_slopes(self, error="rms_error", resolved_only=True):
        """How the error of each adaptive (scheme, solver, tolerance) follows its error tolerance.

        The least-squares slope of log error against log ``error_tolerance``
        (NaN with fewer than 2 usable points), and the slopes between
        consecutive error tolerances.  For an embedded pair of orders p(q)
        that advances the order-p solution, the estimate controls a local
        error of order q + 1 while the step's true error is of order p + 1,
        so the global error scales as roughly tol^(p/(q+1)): 1 for
        Heun–Euler (2(1)), 1 for Bogacki–Shampine (3(2)), in the asymptotic
        range; the measured slope shows whether the controller is there.

        Returns
        -------
        dict
            ``{(scheme, solver, tolerance): {"slope", "successive",
            "error_tolerances", "errors", "n_steps", "n_fitted"}}``.
        """
        groups = {}
        for r in self.adaptive_rows:
            groups.setdefault((r["scheme"], r["solver"], r["tolerance"]), []).append(r)
        out = {}
        for key, rows in groups.items():
            rows = sorted(rows, key=lambda r: r["error_tolerance"])
            if len({r["error_tolerance"] for r in rows}) < 2:
                continue
            tols = np.array([r["error_tolerance"] for r in rows], dtype=float)
            errs = np.array([r[error] for r in rows], dtype=float)
            good = np.isfinite(errs) & (errs > 0)
            succ = [float(np.log(errs[b] / errs[b - 1]) / np.log(tols[b] / tols[b - 1]))
                    if good[b] and good[b - 1] else float("nan") for b in range(1, len(rows))]
            use = good.copy()
            if resolved_only and error == "rms_error":
                use &= np.array([r["resolved"] for r in rows])
            slope = float("nan")
            if use.sum() >= 2:
                slope = float(np.polyfit(np.log(tols[use]), np.log(errs[use]), 1)[0])
            out[key] = {"slope": slope, "successive": succ, "error_tolerances": tols.tolist(),
                        "errors": errs.tolist(), "n_steps": [r["n_steps"] for r in rows],
                        "n_fitted": int(use.sum())}
        return out

    # -- output ---------------------------------------------------------------
    def to_csv(self, path):
        """Write the rows as CSV (header = :attr:`columns`)."""
        cols = self.columns
        with open(path, "w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(cols)
            for r in self.rows:
                w.writerow([repr(float(r[c])) if isinstance(r.get(c), (float, np.floating))
                            else r.get(c, "") for c in cols])
        return path

    def as_dict(self):
        orders = [{"scheme": k[0], "solver": k[1], "tolerance": k[2], **v}
                  for k, v in self.orders().items()]
        slopes = [{"scheme": k[0], "solver": k[1], "tolerance": k[2], **v}
                  for k, v in self.tolerance_slopes().items()]
        return {"scene": self.problem_name, "observable": self.observable_name,
                "time_unit": self.time_unit, "sample_times": self.sample_times.tolist(),
                "resolution_D": self.resolution, "reference": self.reference.as_dict(),
                "metadata": self.metadata, "orders": orders, "tolerance_slopes": slopes,
                "rows": [{c: r.get(c) for c in self.columns} for r in self.rows]}

    @classmethod
    def from_json(cls, path):
        """Read back a study written by :meth:`to_json` (without the reference frames).

        Enough to re-plot, re-tabulate and re-fit the orders without rerunning.
        """
        with open(path) as fh:
            data = json.load(fh)
        r = data["reference"]
        ref = ReferenceRun(r["scheme"], r["solver"], r["timestep"], r["tolerance"],
                           r["t_end"], np.asarray(r["sample_times"]), None,
                           np.asarray(r["observable"], dtype=float), r["wall_time_s"],
                           np.asarray(r["error_estimate_D"], dtype=float), r.get("stats", {}),
                           np.asarray(r["spread_D"], dtype=float) if "spread_D" in r else None)
        problem = Problem(data["scene"], data["metadata"].get("description", ""), None, None,
                          None, None, time_unit=data["time_unit"],
                          observable_name=data["observable"])
        rows = [{k: (float("nan") if v is None and k not in ("status", "mode") else v)
                 for k, v in row.items()} for row in data["rows"]]
        return cls(problem, rows, ref, data["sample_times"], data["metadata"])

    def to_json(self, path):
        with open(path, "w") as fh:
            json.dump(self.as_dict(), fh, indent=1, default=float)
        return path

    def table(self):
        """A plain-text table of the rows (adaptive rows: ``dt`` is the mean step)."""
        head = (f"{'scheme':16s} {'solver':18s} {'mode':8s} {'err tol':>7s} {'dt':>9s} "
                f"{'tol':>7s} {'steps':>6s} {'rej':>5s} {'RMS err/D':>10s} {'obs err':>9s} "
                f"{'wall s':>8s} {'ms/step':>8s} {'prod/st':>7s} {'it/st':>6s} "
                f"{'front':>5s}")
        lines = [head, "-" * len(head)]
        for r in self.rows:
            adaptive = r.get("mode") == "adaptive"
            etol = f"{r['error_tolerance']:7.0e}" if adaptive else f"{'-':>7s}"
            lead = (f"{r['scheme']:16s} {r['solver']:18s} {r.get('mode', 'fixed'):8s} {etol} "
                    f"{_fmt(r['timestep'], '9.3g')} {r['tolerance']:7.0e} ")
            if r["status"] != "ok":
                lines.append(lead + r["status"])
                continue
            lines.append(
                lead + f"{r['n_steps']:6d} {int(r.get('rejections', 0)):5d} "
                f"{_fmt(r['rms_error'], '10.3e')} "
                f"{_fmt(r['observable_error'], '9.2e')} {r['wall_time_s']:8.3f} "
                f"{r['wall_per_step_ms']:8.3f} {r['mobility_products_per_step']:7.1f} "
                f"{r['iterations_per_step']:6.2f} {'*' if r['pareto'] else '':>5s}")
        return "\n".join(lines)

    def orders_table(self):
        """Observed orders of the fixed-step runs."""
        lines = [f"{'scheme':16s} {'solver':18s} {'tol':>7s} {'order':>6s}  successive"]
        for (scheme, solver, tol), v in self.orders().items():
            lines.append(f"{scheme:16s} {solver:18s} {tol:7.0e} {_fmt(v['order'], '6.2f')}  "
                         + " ".join(_fmt(s, "5.2f") for s in v["successive"]))
        return "\n".join(lines)

    def tolerance_slopes_table(self):
        """Slopes of log error against log error tolerance of the adaptive runs."""
        lines = [f"{'scheme':16s} {'solver':18s} {'tol':>7s} {'slope':>6s}  successive"
                 "   (steps)"]
        for (scheme, solver, tol), v in self.tolerance_slopes().items():
            lines.append(f"{scheme:16s} {solver:18s} {tol:7.0e} {_fmt(v['slope'], '6.2f')}  "
                         + " ".join(_fmt(s, "5.2f") for s in v["successive"])
                         + "   (" + " ".join(str(n) for n in v["n_steps"]) + ")")
        return "\n".join(lines)

    def plot(self, path, title=None):
        """Log–log PNG: error against wall time (Pareto front marked), and against δt.

        Fixed-step runs are solid lines (colour: scheme, marker: solver);
        adaptive runs are dashed lines with star-like markers in their own
        colours, each point labelled with its error tolerance, and sit at
        their mean step in the δt panel.
        """
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure
        from matplotlib.ticker import NullFormatter

        fig = Figure(figsize=(13, 6.2), layout="constrained")
        FigureCanvasAgg(fig)
        ax1, ax2 = fig.subplots(1, 2)
        fixed_rows = self.fixed_rows
        schemes = sorted({r["scheme"] for r in fixed_rows})
        solvers = sorted({r["solver"] for r in self.rows})
        colours = dict(zip(schemes, ["tab:blue", "tab:orange", "tab:green", "tab:red",
                                     "tab:purple"], strict=False))
        markers = dict(zip(solvers, "osD^vP<>", strict=False))
        main_tol = self.metadata.get("main_tolerance")
        ok = [r for r in fixed_rows if r["status"] == "ok" and r["rms_error"] > 0
              and np.isfinite(r["rms_error"])]
        for scheme in schemes:
            for solver in solvers:
                pts = sorted([r for r in ok if r["scheme"] == scheme and r["solver"] == solver
                              and r["tolerance"] == main_tol], key=lambda r: r["timestep"])
                if not pts:
                    continue
                style = dict(color=colours[scheme], marker=markers[solver], ms=6, lw=1)
                ax1.plot([r["wall_time_s"] for r in pts], [r["rms_error"] for r in pts],
                         label=f"{scheme} + {solver}", **style)
                ax2.plot([r["timestep"] for r in pts], [r["rms_error"] for r in pts], **style)
                extra = [r for r in ok if r["scheme"] == scheme and r["solver"] == solver
                         and r["tolerance"] != main_tol]
                if extra:
                    ax1.plot([r["wall_time_s"] for r in extra],
                             [r["rms_error"] for r in extra], ls="none", mfc="none",
                             color=colours[scheme], marker=markers[solver], ms=8)
                    base = {r["timestep"]: r["rms_error"] for r in pts}
                    for r in extra:  # label the tolerances that change the error
                        b = base.get(r["timestep"])
                        if b is not None and abs(r["rms_error"] - b) <= 0.2 * b:
                            continue
                        ax1.annotate(f"{r['tolerance']:.0e}", (r["wall_time_s"], r["rms_error"]),
                                     xytext=(4, 3), textcoords="offset points", fontsize=5,
                                     color=colours[scheme])
        self._plot_adaptive(ax1, ax2, solvers)
        ok = [r for r in self.rows if r["status"] == "ok" and r["rms_error"] > 0
              and np.isfinite(r["rms_error"])]
        front = sorted([r for r in ok if r["pareto"]], key=lambda r: r["wall_time_s"])
        if front:
            ax1.step([r["wall_time_s"] for r in front], [r["rms_error"] for r in front],
                     where="post", color="k", lw=1.5, alpha=0.6, zorder=1)
            ax1.plot([r["wall_time_s"] for r in front], [r["rms_error"] for r in front],
                     ls="none", marker="o", ms=13, mfc="none", mec="k", mew=1.5,
                     label="Pareto front")
        res = self.resolution
        for ax in (ax1, ax2):
            ax.set_xscale("log")
            ax.set_yscale("log")
            ax.xaxis.set_minor_formatter(NullFormatter())
            ax.axhline(res, color="grey", ls=":", lw=1)
            ax.grid(True, which="major", alpha=0.3)
            ax.set_ylabel("RMS bead-position error at t_end (D)")
        ax1.set_xlabel("wall-clock time of the run (s)")
        ax2.set_xlabel(f"time step δt ({self.time_unit}; adaptive runs: mean step)")
        fig.legend(*ax1.get_legend_handles_labels(), loc="outside lower center", ncol=6,
                   fontsize="x-small")
        ax1.set_title(title or f"{self.problem_name}: error against run time\n(open markers: "
                      "other tolerances; dashed: adaptive, labelled with the error tolerance "
                      "in bead radii)", fontsize="medium")
        ax2.set_title(f"error against δt (tolerance {main_tol:g}); dotted: reference "
                      "resolution", fontsize="medium")
        fig.savefig(path, dpi=110)
        return path

    _ADAPTIVE_STYLE = (("tab:brown", "*"), ("tab:pink", "P"), ("tab:olive", "X"),
                       ("tab:cyan", "p"), ("tab:gray", "h"))

    def _plot_adaptive(self, ax1, ax2, solvers):
        """The adaptive runs: one dashed line per (scheme, solver, tolerance)."""
        ok = [r for r in self.adaptive_rows if r["status"] == "ok" and r["rms_error"] > 0
              and np.isfinite(r["rms_error"])]
        keys = sorted({(r["scheme"], r["solver"], r["tolerance"]) for r in ok})
        styles = {}
        for scheme, solver, _ in keys:
            styles.setdefault((scheme, solver),
                              self._ADAPTIVE_STYLE[len(styles) % len(self._ADAPTIVE_STYLE)])
        for scheme, solver, tol in keys:
            pts = sorted([r for r in ok if (r["scheme"], r["solver"], r["tolerance"])
                          == (scheme, solver, tol)], key=lambda r: -r["error_tolerance"])
            colour, marker = styles[(scheme, solver)]
            style = dict(color=colour, marker=marker, ms=9, lw=1.2, ls="--")
            label = f"{scheme} + {solver}, adaptive"
            if len({k[2] for k in keys if k[:2] == (scheme, solver)}) > 1:
                label += f" (tol {tol:.0e})"
            ax1.plot([r["wall_time_s"] for r in pts], [r["rms_error"] for r in pts],
                     label=label, **style)
            ax2.plot([r["mean_timestep"] for r in pts], [r["rms_error"] for r in pts], **style)
            for r in pts:
                ax1.annotate(f"{r['error_tolerance']:.0e}", (r["wall_time_s"], r["rms_error"]),
                             xytext=(5, -8), textcoords="offset points", fontsize=6,
                             color=colour)


def _machine():
    info = {"python": _pyplatform.python_version(), "machine": _pyplatform.machine(),
            "processor": _pyplatform.processor(), "cpus": os.cpu_count()}
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if line.startswith("model name"):
                    info["cpu_model"] = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    try:
        import numba

        info["numba_threads"] = numba.get_num_threads()
    except ImportError:
        pass
    return info


def error_vs_time(scene, schemes=FIXED_SCHEMES, timesteps=None, solvers=("hshake",),
                  tolerances=(1e-10,), t_end=None, sample_times=None, reference=None,
                  tolerance_timesteps=None, repeats=1, max_iterations=1000, time_limit=None,
                  openmm_platform="Reference", scene_kwargs=None, progress=None,
                  error_tolerances=ERROR_TOLERANCES, adaptive_schemes=ADAPTIVE_SCHEMES,
                  max_timestep=None):
    """Error against run time for every (scheme, solver, δt, tolerance) of a grid.

    Every run starts from the scene's initial positions and integrates to
    ``t_end`` with :func:`openmm_hshake.dynamics.step`; its bead positions
    at ``sample_times`` are compared with a converged reference run.  The
    adaptive runs — every (adaptive scheme, solver, error tolerance), at the
    main constraint tolerance — integrate the same problem with
    :func:`openmm_hshake.dynamics.adaptive_step` (the core of
    :class:`~openmm_hshake.VariableHSHAKEIntegrator`), landing exactly on
    the sample times, and join the same rows (``mode = "adaptive"``).

    Parameters
    ----------
    scene : str, SceneSetup or Problem
        A scene name (:func:`openmm_hshake.studies.scenes.all_scene_names`:
        :data:`openmm_hshake.studies.scenes.SCENES` and :data:`PROBLEMS`),
        a :class:`~openmm_hshake.studies.scenes.SceneSetup` or a :class:`Problem`.
    schemes : sequence of str
        Fixed-step schemes, of :data:`openmm_hshake.dynamics.SCHEMES`.
        Default :data:`FIXED_SCHEMES` (``euler``, ``rk4``, ``rk4_projected``);
        the embedded pairs can run here with fixed steps too.
    timesteps : sequence of float
        Time steps in the problem's time unit (seconds for the OpenMM
        scenes); ``t_end`` and the sample times must be integer multiples of
        each.  Default: the scene's :data:`DEFAULT_GRIDS` entry
        (:func:`default_grid`); for other problems the paper's δt × (4, 2, 1,
        1/2).
    solvers : sequence of str
        Of :data:`openmm_hshake.constraints.solvers.SOLVERS`.
    tolerances : sequence of float
        Constraint tolerances χ.  The tightest is the main one, run at every
        time step; the others run at ``tolerance_timesteps``.
    t_end : float
        End time; default 10 × the largest time step (which is the default
        grid's t_end when the time steps are the default).
    sample_times : sequence of float, optional
        Times at which errors are measured; default those of t_end × (1/4,
        1/2, 3/4, 1) that are multiples of every time step.
    reference : None, dict or ReferenceRun
        ``None``: ``rk4_projected`` + ``hshake`` at min(δt)/8 and tolerance
        min(min(tolerances), 1e-12).  A dict overrides any of ``scheme``,
        ``solver``, ``timestep``, ``tolerance``, ``estimate_error``.  A
        :class:`ReferenceRun` (same t_end and sample times) is reused.
    tolerance_timesteps : sequence of float or None
        Time steps at which the non-main tolerances run; ``None`` runs the
        full grid.
    repeats : int
        Timed repetitions of each run; the wall time is their median.
    max_iterations : int
        Iteration limit of the constraint solver.
    time_limit : float, optional
        Abort a run (status ``"aborted"``) after this many wall seconds.
    openmm_platform : str
        OpenMM platform for the forces; ``"Reference"`` (double precision).
    scene_kwargs : dict, optional
        Passed to the scene function when ``scene`` is a name.
    progress : callable, optional
        Called with one line of text per finished run.
    error_tolerances : sequence of float
        Error tolerances of the adaptive runs, in bead radii (the largest
        local error estimate of one step, ``VariableHSHAKEIntegrator``'s
        ``error_tolerance``); default :data:`ERROR_TOLERANCES` (1e-2 … 1e-5).
        Empty: no adaptive runs.
    adaptive_schemes : sequence of str
        Embedded pairs for the adaptive runs (``get_scheme(name).adaptive``);
        default :data:`ADAPTIVE_SCHEMES`.  Empty: no adaptive runs.
    max_timestep : float, optional
        Upper bound on an adaptive step, in the problem's time unit
        (``VariableHSHAKEIntegrator``'s ``max_step_size``); default none.

    Returns
    -------
    ErrorStudy

    Notes
    -----
    The wall time covers the OpenMM force evaluations, mobility products,
    constraint solves and Python overhead of the step loop; see the module
    docstring.  Failed runs (a solver that does not converge, a singular
    geometry) are kept with their ``status`` and NaN errors.  The adaptive
    runs use no stability check (energy, displacement), as the fixed-step
    runs; their step sizes come from the error estimate alone.
    """
    problem = make_problem(scene, openmm_platform, **(scene_kwargs or {}))
    schemes = list(schemes)
    solvers = list(solvers)
    for s in schemes:
        if s not in dynamics.SCHEMES:
            raise ValueError(f"unknown scheme {s!r}; choose from {dynamics.SCHEMES}")
    error_tolerances = sorted((float(e) for e in error_tolerances), reverse=True)
    adaptive_schemes = list(adaptive_schemes) if error_tolerances else []
    if not adaptive_schemes:
        error_tolerances = []
    adaptive_names = [n for n in dynamics.SCHEMES if dynamics.get_scheme(n).adaptive]
    for s in adaptive_schemes:
        if s not in adaptive_names:
            raise ValueError(f"scheme {s!r} has no embedded error estimate; adaptive runs "
                             f"need one of {adaptive_names}")
    for e in error_tolerances:
        if not (math.isfinite(e) and e > 0):
            raise ValueError(f"error tolerances must be positive numbers of bead radii, got {e!r}")
    from ..constraints.solvers import SOLVERS
    for s in solvers:
        if s not in SOLVERS:
            raise ValueError(f"unknown solver {s!r}; choose from {SOLVERS}")
    if timesteps is None:
        grid = default_grid(problem)
        if grid is None:
            raise ValueError("give the time steps")
        timesteps = grid["timesteps"]
        if t_end is None:
            t_end = grid["t_end"]
    timesteps = sorted(float(t) for t in timesteps)[::-1]
    tolerances = sorted(float(t) for t in tolerances)
    main_tol = tolerances[0]
    if t_end is None:
        t_end = 10.0 * timesteps[0]
    t_end = float(t_end)
    for dt in timesteps:
        _steps(t_end, dt)
    if sample_times is None:
        sample_times = []
        for frac in (0.25, 0.5, 0.75, 1.0):
            t = frac * t_end
            try:
                for dt in timesteps:
                    _steps(t, dt)
            except ValueError:
                continue
            sample_times.append(t)
    sample_times = sorted(float(t) for t in sample_times)
    if not sample_times or abs(sample_times[-1] - t_end) > 1e-9 * t_end:
        sample_times.append(t_end)
    sample_times = np.array(sample_times)
    if tolerance_timesteps is None:
        tol_dts = set(timesteps)
    else:
        tol_dts = {float(t) for t in tolerance_timesteps}

    say = progress or (lambda line: None)
    if not isinstance(reference, ReferenceRun):
        ref = {"scheme": "rk4_projected", "solver": "hshake",
               "timestep": timesteps[-1] / 8.0, "tolerance": min(main_tol, 1e-12),
               "estimate_error": True}
        ref.update(reference or {})
        start = time.perf_counter()
        reference = compute_reference(problem, t_end, sample_times, ref["timestep"],
                                      ref["scheme"], ref["solver"], ref["tolerance"],
                                      max(max_iterations, 100000), ref["estimate_error"])
        say(f"reference {ref['scheme']} + {ref['solver']} dt={ref['timestep']:g} "
            f"tol={ref['tolerance']:g}: {time.perf_counter() - start:.1f} s, "
            f"error estimate {reference.error_estimate[-1]:.2e} D")
    elif (abs(reference.t_end - t_end) > 1e-12 * t_end
          or not np.allclose(reference.sample_times, sample_times, rtol=1e-12)):
        raise ValueError("the reference run has a different t_end or sample times")

    grid = [(sc, so, dt, tol) for sc in schemes for so in solvers for tol in tolerances
            for dt in timesteps if tol == main_tol or any(
                math.isclose(dt, t, rel_tol=1e-9) for t in tol_dts)]
    rows = []
    scale = problem.length_scale
    tmax = math.inf if max_timestep is None else float(max_timestep) * problem.time_factor

    def finish(row, runner, label):
        """Run ``runner`` (``repeats`` times), fill ``row`` and report one line."""
        walls = []
        try:
            for rep in range(max(1, int(repeats))):
                frames, stats = runner()
                walls.append(stats["wall_time_s"])
                if rep == 0:
                    first = frames
            frames = first
            status = "ok"
        except (HSHAKEError, np.linalg.LinAlgError, FloatingPointError, _RunAborted) as exc:
            status = ("aborted: " if isinstance(exc, _RunAborted) else "failed: ") + \
                f"{type(exc).__name__}: {str(exc).splitlines()[0][:160]}"
        row["status"] = status
        if status == "ok":
            errs = _rms(frames, reference.frames, scale)
            stats["wall_time_s"] = float(statistics.median(walls))
            row.update(stats)
            row["wall_per_sim_time"] = row["wall_time_s"] / t_end
            row["wall_per_step_ms"] = 1e3 * row["wall_time_s"] / row["n_steps"]
            row["rms_error"] = float(errs[-1])
            row["rms_error_max"] = float(errs.max())
            for name, e in zip([f"rms_error_at_{t:.6g}" for t in sample_times], errs,
                               strict=True):
                row[name] = float(e)
            if problem.observable is not None:
                obs = np.asarray(problem.observable(frames, sample_times), dtype=float)
                oerr = np.abs(obs - reference.observable)
                if problem.observable_relative:
                    oerr = oerr / np.abs(reference.observable)
                row["observable"] = float(obs[-1])
                row["observable_error"] = float(oerr[-1])
                row["observable_error_max"] = float(oerr.max())
            else:
                row["observable"] = row["observable_error"] = float("nan")
                row["observable_error_max"] = float("nan")
            row["observable_reference"] = float(reference.observable[-1])
            say(f"{label} err={row['rms_error']:.3e} D  wall={row['wall_time_s']:.2f} s")
        else:
            for c in ["rms_error", "rms_error_max", "observable", "observable_error",
                      "observable_error_max", *ErrorStudy._COST,
                      *[c for c in ErrorStudy._STEPS if c not in row
                        and c != "rejection_reasons"],
                      *[f"rms_error_at_{t:.6g}" for t in sample_times]]:
                row[c] = float("nan")
            row.setdefault("rejection_reasons", "")
            row["observable_reference"] = float(reference.observable[-1])
            say(f"{label} {status}")
        rows.append(row)

    for scheme, solver, dt, tol in grid:
        n = _steps(t_end, dt)
        row = {"scene": problem.name, "scheme": scheme, "solver": solver, "timestep": dt,
               "tolerance": tol, "n_steps": n, "t_end": t_end,
               "observable_name": problem.observable_name, "mode": "fixed",
               "error_tolerance": float("nan"), "rejections": 0, "rejection_reasons": "",
               "mean_timestep": dt,
               "min_timestep": dt, "max_timestep": dt}

        def fixed(scheme=scheme, solver=solver, dt=dt, tol=tol, n=n):
            frames, stats = _run(problem, scheme, solver, dt, tol, t_end, sample_times,
                                 max_iterations, time_limit)
            stats["force_evaluations_total"] = stats["force_evaluations_per_step"] * n
            return frames, stats

        finish(row, fixed, f"{scheme:16s} {solver:17s} dt={dt:<9.3g} tol={tol:<7.0e}")
    for scheme in adaptive_schemes:
        for solver in solvers:
            for etol in error_tolerances:
                row = {"scene": problem.name, "scheme": scheme, "solver": solver,
                       "timestep": float("nan"), "tolerance": main_tol,
                       "n_steps": float("nan"), "t_end": t_end,
                       "observable_name": problem.observable_name, "mode": "adaptive",
                       "error_tolerance": etol}

                def adaptive(scheme=scheme, solver=solver, etol=etol):
                    return _run_adaptive(problem, scheme, solver, etol, main_tol,
                                         sample_times, max_iterations, time_limit, tmax)

                finish(row, adaptive, f"{scheme:16s} {solver:17s} adaptive "
                       f"err tol={etol:<7.0e} tol={main_tol:<7.0e}")
    metadata = {"machine": _machine(), "force_backend": problem.force_backend,
                "mobility": type(problem.mobility).__name__,
                "kernel_platform": problem.mobility.platform,
                "main_tolerance": main_tol, "repeats": int(repeats),
                "max_iterations": int(max_iterations), "time_unit": problem.time_unit,
                "length_scale": problem.length_scale,
                "position_magnitude_D": float(np.abs(problem.x0).max() / scale),
                "description": problem.description,
                "fixed_schemes": schemes, "adaptive_schemes": adaptive_schemes,
                "error_tolerances": error_tolerances,
                "error_tolerance_unit": "bead radii (largest local error estimate of a step)",
                "max_timestep": None if max_timestep is None else float(max_timestep),
                "timing": "median of `repeats` runs of the step loop (time.perf_counter)"}
    return ErrorStudy(problem, rows, reference, sample_times, metadata)
