"""The ``openmm-hshake`` command line.

``openmm-hshake run SCENE``
    Simulate a named scene (see ``openmm-hshake scenes``), writing a DCD
    trajectory, a topology (mmCIF, readable by mdtraj), per-frame observables
    and solver diagnostics (CSV), the final float64 positions (``.npy``), a
    JSON summary and a PNG plot into ``OUTPUT/SCENE/``.  The run writes into
    ``OUTPUT/SCENE.partial/`` and renames it to ``OUTPUT/SCENE/`` only when
    it has finished, so a failed or interrupted run never leaves output that
    looks finished; ``--checkpoint-interval`` and ``--resume`` continue a
    killed run (see ``openmm-hshake run --help``).
``openmm-hshake error-vs-time SCENE``
    Error against run time: every scheme × solver × time step × tolerance of
    a grid, and the adaptive integrator (embedded pairs × error tolerances),
    against a converged reference run; prints a short table (the key
    columns), the observed orders and the adaptive runs' slopes, writes CSV,
    JSON, the full text table and a PNG (Pareto front marked) into
    ``OUTPUT/`` (:func:`openmm_hshake.studies.accuracy.error_vs_time`).
``openmm-hshake sweep SCENE --param NAME=v1,v2,...``
    Independent runs over a parameter grid, on Dask; prints a short table,
    writes the full one as CSV.
``openmm-hshake reproduce NAME [--output DIR] [--json] [--quick]``
    Regenerate a result of the paper (``table-iv``, ``table-v``,
    ``pair-rsd``, ``pair-rsq``, ``tilted-wall-rsd``, ``tilted-wall-rsq``,
    ``chain32``) into ``DIR/NAME/``: one CSV per table, PNG figures and
    ``summary.json``; prints the tables next to the paper's values
    (:mod:`openmm_hshake.studies.paper`).  ``--quick`` runs the short version of
    the same claims; the exit status is 1 if a check fails.
``openmm-hshake scenes``
    List the scenes.
``openmm-hshake check``
    Print each kernel platform's difference from ``reference``.

Every command prints exactly one JSON document on stdout with ``--json``
(non-finite numbers as ``null``); progress goes to stderr.  Exit status: 0
success, 1 a failed run (an :class:`~openmm_hshake.errors.HSHAKEError`, a
failed sweep member or reproduction check), 2 a mistake in the command line
(one line on stderr naming the problem), 130/143 interrupted (SIGINT/SIGTERM).
``--debug`` (or the environment variable ``OPENMM_HSHAKE_DEBUG=1``) shows
the traceback of an error.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import os
import shutil
import signal
import sys
import time
import traceback
from pathlib import Path

import numpy as np
import openmm
import openmm.app as app
import openmm.unit as u

from . import analysis, dynamics, hydro, platforms
from .constraints import solvers as hshake
from .errors import HSHAKEError
from .openmm import AggregationReporter, HSHAKEIntegrator
from .studies import accuracy, figures, scenes

__all__ = ["main"]

#: Exit statuses.
EXIT_FAILED, EXIT_USAGE, EXIT_SIGINT, EXIT_SIGTERM = 1, 2, 130, 143
#: Environment variable that shows tracebacks (like ``--debug``).
DEBUG_ENV = "OPENMM_HSHAKE_DEBUG"
#: Suffix of the folder a run writes into until it has finished.
PARTIAL_SUFFIX = ".partial"
#: Metadata of the checkpoints (what ``--resume`` needs besides the OpenMM checkpoint).
_CHECKPOINT, _CHECKPOINT_META = "checkpoint.chk", "checkpoint.json"
_STREAMED = ("trajectory.dcd", "observables.csv", "solver.csv", "bonds.jsonl")
_SOLVER_COLUMNS = ("step", "time_s", "iterations", "mean_iterations", "mobility_products",
                   "max_relative_residual", "worst_constraint", "step_wall_time_s", "substeps")


class UsageError(Exception):
    """A mistake in the command line: one line on stderr, exit status 2."""


class _Terminated(BaseException):
    """SIGTERM arrived (raised from the signal handler, like KeyboardInterrupt)."""


class _ArgumentParser(argparse.ArgumentParser):
    """argparse, but an error is the one line ``PROG: error: MESSAGE`` (status 2)."""

    def error(self, message):
        self.exit(EXIT_USAGE, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


# --------------------------------------------------------------------------
# output helpers


def _json_safe(value):
    """``value`` with numpy scalars and arrays as Python ones and non-finite floats as None."""
    if isinstance(value, dict):
        return {str(k): _json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple, set)):
        return [_json_safe(v) for v in value]
    if isinstance(value, np.ndarray):
        return _json_safe(value.tolist())
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        value = float(value)
        return value if math.isfinite(value) else None
    if value is None or isinstance(value, str):
        return value
    if isinstance(value, os.PathLike):
        return os.fspath(value)
    return str(value)  # a Quantity, an enum, ...: its text


def _dumps(value, indent=2):
    """Strict JSON (no NaN/Infinity tokens): what ``json.loads`` of any language reads."""
    return json.dumps(_json_safe(value), indent=indent, allow_nan=False)


def _atomic_write(path, data):
    """Write ``data`` (bytes) to ``path`` through a temporary file and os.replace."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.tmp")
    with open(tmp, "wb") as fh:
        fh.write(data)
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)


def _format(value):
    """A CSV field: integers as such, floats as the shortest text that reads back exactly."""
    if value is None:
        return "-1"
    if isinstance(value, (bool, np.bool_)):
        return str(int(value))
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    return repr(float(value))


class _CsvFile:
    """A CSV file written row by row (flushed), opened to append when resuming."""

    def __init__(self, path, columns, append=False, comment_header=False):
        self.path, self.columns = Path(path), tuple(columns)
        self._fh = open(self.path, "a" if append else "w", newline="")
        if not append:
            self._fh.write(("#" if comment_header else "") + ",".join(self.columns) + "\n")
            self._fh.flush()

    def write(self, row):
        self._fh.write(",".join(_format(row[c]) for c in self.columns) + "\n")
        self._fh.flush()

    def sync(self):
        self._fh.flush()
        os.fsync(self._fh.fileno())

    def close(self):
        if not self._fh.closed:
            self._fh.close()


def _write_csv(path, rows):
    keys = list(rows)
    with open(path, "w", newline="") as fh:
        fh.write(",".join(keys) + "\n")
        for values in zip(*(rows[k] for k in keys)):
            fh.write(",".join(_format(v) for v in values) + "\n")


def _read_csv(path):
    """Columns of a CSV file written by :class:`_CsvFile` (header first, ``#`` optional)."""
    with open(path) as fh:
        header = fh.readline().lstrip("#").strip().split(",")
        data = np.loadtxt(fh, delimiter=",", ndmin=2)
    if data.size == 0:
        data = np.zeros((0, len(header)))
    return {name: data[:, k] for k, name in enumerate(header)}


class _Progress:
    """A one-line progress bar on stderr.

    The first step (numba compilation on a first run, the integrator's checks)
    is shown as warm-up; the eta counts from the end of it.
    """

    def __init__(self, total, start_step=0, stream=None, enabled=True, min_interval=0.2):
        self.total, self.enabled = total, enabled
        self.stream = stream if stream is not None else sys.stderr
        self.min_interval = min_interval
        self.t0, self.s0, self.last = None, start_step, -math.inf
        self.width = 0

    def _write(self, text, end=""):
        pad = max(0, self.width - len(text))
        self.stream.write("\r" + text + " " * pad + end)
        self.width = 0 if end else len(text)
        self.stream.flush()

    def warmup(self, step):
        if self.enabled:
            self._write(f"[{'':<30}] {step}/{self.total} steps  warm-up: first step "
                        "(compiles the kernels on a first run) ...")

    def started(self, step):
        """The warm-up has ended at ``step``: the eta counts from here."""
        self.t0, self.s0 = time.perf_counter(), step

    def update(self, step):
        if not self.enabled:
            return
        now = time.perf_counter()
        if step < self.total and now - self.last < self.min_interval:
            return
        self.last = now
        frac = step / self.total
        bar = "#" * int(30 * frac)
        elapsed = now - self.t0 if self.t0 is not None else 0.0
        if step > self.s0 and self.t0 is not None:
            eta = f"eta {elapsed / (step - self.s0) * (self.total - step):5.1f} s"
        else:
            eta = "eta  -"
        self._write(f"[{bar:<30}] {step}/{self.total} steps  {elapsed:6.1f} s  ({eta})",
                    end="\n" if step >= self.total else "")

    def close(self):
        if self.enabled and self.width:
            self._write("", end="\n")


# --------------------------------------------------------------------------
# the observables of a frame


def _group_kinds(setup):
    """(name, indices, kind, axis_beads) of every analysis group of the scene.

    ``kind`` is ``"chain"`` (a particle built by :func:`builders.chain`: its
    end-to-end distance is reported), ``"axis"`` (a rigid particle with an
    axis: its angle Q to +z) or ``"com"`` (anything else, e.g. a suspension
    of free spheres: the centre of mass only).
    """
    templates = {}
    particles = getattr(setup.scene, "particles", [])
    for pname, pidx in particles:
        templates[tuple(int(i) for i in pidx)] = setup.scene.template(pname)
    out = []
    for name, idx in setup.groups.items():
        idx = [int(i) for i in idx]
        template = templates.get(tuple(idx))
        axis = getattr(template, "axis_beads", None)
        if template is not None and getattr(template, "residue_name", "") == "CHN":
            out.append((name, idx, "chain", None))
        elif template is not None and axis is not None:
            out.append((name, idx, "axis", axis))
        else:
            out.append((name, idx, "com", None))
    return out


def _observable_columns(groups):
    cols = ["step", "time_s"]
    for name, _, kind, _ in groups:
        cols += [f"{name}_com_{a}_um" for a in "xyz"]
        if kind == "chain":
            cols.append(f"{name}_end_to_end_um")
        elif kind == "axis":
            cols.append(f"{name}_Q_deg")
    return cols + ["max_relative_residual"]


def _observables(groups, x, constraints, step, dt_s):
    """One row of observables.csv from float64 positions ``x`` (nm) at ``step``.

    The time is ``step · δt`` (exact to rounding, not read back from a DCD);
    the residual is that of the Context's float64 positions (not of the
    single-precision DCD frame).
    """
    frame = np.asarray(x, dtype=np.float64)[None]
    row = {"step": int(step), "time_s": step * dt_s}
    for name, idx, kind, axis in groups:
        com = analysis.center_of_mass(frame, idx)[0]
        for k, a in enumerate("xyz"):
            row[f"{name}_com_{a}_um"] = com[k] / 1000.0
        if kind == "chain":
            row[f"{name}_end_to_end_um"] = float(
                np.linalg.norm(analysis.end_to_end(frame, idx)[0])) / 1000.0
        elif kind == "axis":
            row[f"{name}_Q_deg"] = float(np.degrees(
                analysis.orientation_angle(frame, idx, axis_beads=axis)[0]))
    residuals = analysis.compute_constraint_violations(frame, constraints)
    row["max_relative_residual"] = float(residuals.max(initial=0.0))
    return row


def _solver_row(integrator, step, dt_s):
    rep = integrator.last_report
    return {"step": int(step), "time_s": step * dt_s, "iterations": rep.solve.nit,
            "mean_iterations": integrator.statistics.mean_iterations,
            "mobility_products": rep.n_mobility_products,
            "max_relative_residual": rep.solve.residual,
            "worst_constraint": rep.solve.worst_constraint, "step_wall_time_s": rep.wall_time,
            "substeps": rep.n_substeps}


def _aggregation_output(out, aggregator, dt):
    """Cluster sizes over time (CSV + PNG) and a summary of the bonding events."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    steps = np.array([s for s, _ in aggregator.size_history])
    t = steps * dt.value_in_unit(u.second)
    largest = np.array([sizes[0] for _, sizes in aggregator.size_history])
    count = np.array([len(sizes) for _, sizes in aggregator.size_history])
    mean = np.array([np.mean(sizes) for _, sizes in aggregator.size_history])
    _write_csv(out / "clusters.csv", {"step": steps, "time_s": t, "n_clusters": count,
                                      "largest_cluster": largest, "mean_cluster_size": mean})
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.step(t, largest, where="post", label="largest cluster (beads)")
    ax.step(t, mean, where="post", label="mean cluster size (beads)")
    ax.step(t, count, where="post", label="number of clusters")
    ax.set_xlabel("time (s)")
    ax.set_title(f"aggregation: {len(aggregator.events)} rigid bonds formed")
    ax.legend(fontsize="small")
    fig.tight_layout()
    fig.savefig(out / "clusters.png", dpi=100)
    plt.close(fig)
    aggregator.close()
    return {"bonding_events": len(aggregator.events),
            "final_cluster_sizes": aggregator.size_history[-1][1] if aggregator.size_history
            else []}


# --------------------------------------------------------------------------
# argument types (a bad value is a one-line usage error, status 2)


def _positive_int(text):
    """argparse type: an integer ≥ 1."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a whole number, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1, got {value}")
    return value


def _positive_float(text):
    """argparse type: a positive, finite number."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a number, got {text!r}") from None
    if not (math.isfinite(value) and value > 0.0):
        raise argparse.ArgumentTypeError(f"must be a positive, finite number, got {text!r}")
    return value


def _timestep(text):
    """argparse type: a time step in seconds (positive, finite also in ps)."""
    value = _positive_float(text)
    if not math.isfinite(value * 1e12) or value * 1e12 < 1e-300:
        raise argparse.ArgumentTypeError(f"{text!r} s cannot be a time step (it is not a "
                                         "finite, positive number of ps)")
    return value


def _tolerance(text):
    """argparse type: a relative tolerance in (0, 1)."""
    value = _positive_float(text)
    if value >= 1.0:
        raise argparse.ArgumentTypeError(f"is relative: it must lie between 0 and 1, e.g. "
                                         f"1e-6, got {text!r}")
    return value


def _openmm_platforms():
    return [openmm.Platform.getPlatform(k).getName()
            for k in range(openmm.Platform.getNumPlatforms())]


def _openmm_platform(text):
    """argparse type: the name of an OpenMM platform that loads here (any case)."""
    names = _openmm_platforms()
    for name in names:
        if name.lower() == text.strip().lower():
            return name
    raise argparse.ArgumentTypeError(
        f"OpenMM platform {text!r} is not available here; choose one of {', '.join(names)} "
        "(openmm.Platform.getPluginLoadFailures() says why a plugin did not load)")


# --------------------------------------------------------------------------
# run


def _positions64(sim, integrator):
    """The Context's positions in nm, float64: the integrator's own copy where the
    platform stores single precision."""
    state = sim.context.getState(getPositions=True)
    if getattr(integrator, "_scene", None) is not None and integrator._scene.get("mirror"):
        return np.asarray(integrator._positions(sim.context, state)[0], dtype=np.float64)
    return np.array(state.getPositions(asNumpy=True).value_in_unit(u.nanometer),
                    dtype=np.float64)


def _encode_statistics(stats):
    return {k: v for k, v in vars(stats).items()}


def _decode_statistics(stats, data):
    fresh = type(stats)()
    for key, value in data.items():
        if value is None:  # a non-finite float in strict JSON
            default = getattr(fresh, key, None)
            value = default if isinstance(default, float) and not math.isfinite(default) \
                else float("nan")
        setattr(stats, key, value)


def _set_dcd_frame_count(path, frames, first_step, interval):
    """Make an OpenMM DCD header describe ``frames`` frames (after truncating the file)."""
    import struct

    with open(path, "r+b") as fh:
        fh.seek(8)
        fh.write(struct.pack("<i", frames))
        if frames:
            fh.seek(20)
            fh.write(struct.pack("<i", first_step + (frames - 1) * interval))


def _run_settings(args, setup, n_steps, dt_s, scheme, tolerance, interval, threads):
    """What determines the trajectory and its files: ``--resume`` needs the same."""
    return {"scene": setup.name, "steps": n_steps, "timestep_s": dt_s, "scheme": scheme,
            "solver": args.solver, "mobility": type(setup.mobility).__name__,
            "tolerance": tolerance, "max_iterations": args.max_iterations,
            "kernel_platform": setup.mobility.platform,
            "openmm_platform": args.openmm_platform, "openmm_threads": threads,
            "report_interval": interval}


_SETTING_OPTIONS = {"steps": "--steps", "timestep_s": "--timestep", "scheme": "--scheme",
                    "solver": "--solver", "mobility": "--mobility", "tolerance": "--tolerance",
                    "max_iterations": "--max-iterations", "kernel_platform": "--platform",
                    "openmm_platform": "--openmm-platform",
                    "openmm_threads": "--openmm-threads",
                    "report_interval": "--report-interval"}


def _load_resume(work, target, settings):
    """The checkpoint metadata of the interrupted run in ``work``, checked against ``settings``."""
    meta_path, chk_path = work / _CHECKPOINT_META, work / _CHECKPOINT
    if not (meta_path.is_file() and chk_path.is_file()):
        if target.is_dir() and not work.exists():
            raise UsageError(f"nothing to resume: {target}/ holds a finished run (run without "
                             "--resume to run it again)")
        raise UsageError(f"nothing to resume in {work}/: no checkpoint there (a run writes "
                         "checkpoints with --checkpoint-interval STEPS)")
    meta = json.loads(meta_path.read_text())
    old = meta["settings"]
    diff = [k for k in settings if old.get(k) != settings[k]]
    if diff:
        raise UsageError(
            "--resume continues the interrupted run with its own options; this command "
            "differs in " + ", ".join(f"{_SETTING_OPTIONS.get(k, k)} (was {old.get(k)!r}, "
                                      f"now {settings[k]!r})" for k in diff)
            + ": repeat the interrupted command's options")
    return meta


def _publish(work, target):
    """Rename the finished ``work`` folder to ``target`` (replacing an older ``target``)."""
    if target.exists():
        old = target.with_name(f"{target.name}.old-{os.getpid()}")
        os.replace(target, old)
        os.replace(work, target)
        shutil.rmtree(old, ignore_errors=True)
    else:
        os.replace(work, target)


@contextlib.contextmanager
def _sigterm_raises():
    """SIGTERM raises :class:`_Terminated` (so that the run can say it did not finish)."""
    def handler(signum, frame):
        raise _Terminated()

    try:
        previous = signal.signal(signal.SIGTERM, handler)
    except (ValueError, OSError):  # not the main thread
        yield
        return
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def run(args):
    """Simulate a scene into OUTPUT/SCENE/ (through OUTPUT/SCENE.partial/); see ``run --help``."""
    kwargs = {"platform": args.platform}
    if args.mobility:
        kwargs["mobility"] = args.mobility
    setup = scenes.make_scene(args.scene, **kwargs)
    n_steps = args.steps if args.steps is not None else setup.n_steps
    dt = args.timestep * u.second if args.timestep is not None else setup.timestep
    dt_s = dt.value_in_unit(u.second)
    scheme = args.scheme or setup.scheme
    tolerance = args.tolerance if args.tolerance is not None else setup.tolerance
    interval = args.report_interval or max(1, n_steps // 200)
    if interval > n_steps:
        raise UsageError(f"--report-interval {interval} is longer than the run ({n_steps} "
                         f"steps), so no frame would be written: use at most {n_steps}")
    threads = (args.openmm_threads or 1) if args.openmm_platform == "CPU" else None
    root = Path(args.output)
    target, work = root / setup.name, root / f"{setup.name}{PARTIAL_SUFFIX}"
    settings = _run_settings(args, setup, n_steps, dt_s, scheme, tolerance, interval, threads)
    meta = _load_resume(work, target, settings) if args.resume else None
    if meta is None and (work / _CHECKPOINT_META).exists():
        raise UsageError(f"{work}/ holds an interrupted run with a checkpoint: continue it "
                         "with --resume (and the same options), or delete that folder")
    ckpt = args.checkpoint_interval
    if ckpt is None and meta is not None:
        ckpt = meta.get("checkpoint_interval")

    contact = setup.parameters.get("contact_distance")
    try:
        integrator = HSHAKEIntegrator(dt, setup.mobility, scheme=scheme, solver=args.solver,
                                      tolerance=tolerance, max_iterations=args.max_iterations,
                                      platform=args.platform,
                                      runtime_constraints=contact is not None)
    except HSHAKEError:
        raise
    except ValueError as exc:  # the integrator validates the options
        raise UsageError(str(exc)) from exc
    platform = openmm.Platform.getPlatformByName(args.openmm_platform)
    properties = {"Threads": str(threads)} if threads else {}
    try:
        sim = app.Simulation(setup.scene.topology, setup.scene.system, integrator, platform,
                             properties)
    except openmm.OpenMMException as exc:
        first = (str(exc).strip().splitlines() or [""])[0]
        raise UsageError(f"OpenMM platform {args.openmm_platform} could not start here "
                         f"({first}); choose another --openmm-platform") from exc

    groups = _group_kinds(setup)
    x0 = np.array(setup.scene.positions.value_in_unit(u.nanometer), dtype=np.float64)
    last_entry = None
    timing = {"warmup_s": 0.0, "timed_wall_s": 0.0, "timed_steps": 0, "resumed_at_steps": []}
    if meta is not None:
        sim.context.loadCheckpoint((work / _CHECKPOINT).read_bytes())
        start = sim.context.getStepCount()
        last_entry = next((e for e in meta["entries"] if e["step"] == start), None)
        if last_entry is None:
            raise UsageError(f"{work / _CHECKPOINT} is at step {start}, which "
                             f"{_CHECKPOINT_META} does not describe; delete {work}/ to start "
                             "again")
        for name in _STREAMED:
            path = work / name
            if path.exists():
                with open(path, "r+b") as fh:
                    fh.truncate(last_entry["files"].get(name, 0))
        frames_written = int(last_entry["dcd_frames"])
        _set_dcd_frame_count(work / "trajectory.dcd", frames_written, interval, interval)
        _decode_statistics(integrator.statistics, last_entry["statistics"])
        timing.update(last_entry["timing"])
        timing["resumed_at_steps"] = list(timing["resumed_at_steps"]) + [start]
        (work / "summary.json").unlink(missing_ok=True)
    else:
        if work.exists():
            shutil.rmtree(work)  # a failed run without checkpoints: nothing to keep
        work.mkdir(parents=True)
        sim.context.setPositions(setup.scene.positions)
        start, frames_written = 0, 0
        with open(work / "topology.cif", "w") as fh:
            app.PDBxFile.writeFile(setup.scene.topology, setup.scene.positions, fh)
    out = work
    append = meta is not None
    obs = _CsvFile(out / "observables.csv", _observable_columns(groups), append=append)
    # a commented header, as before: np.loadtxt(..., comments="#") reads the numbers
    solver_log = _CsvFile(out / "solver.csv", _SOLVER_COLUMNS, append=append,
                          comment_header=True)
    dcd_fh = open(out / "trajectory.dcd", "r+b" if append else "wb")
    dcd = app.DCDFile(dcd_fh, setup.scene.topology, integrator.getStepSize(), interval,
                      interval, append=append)
    aggregator = None
    if contact is not None:  # type-(2) scene: rigid bonds form on contact
        aggregator = AggregationReporter(integrator, contact, reportInterval=5,
                                         log=str(out / "bonds.jsonl"))
        if last_entry is not None:
            with open(out / "bonds.jsonl") as fh:
                aggregator.events = [json.loads(line) for line in fh if line.strip()]
            aggregator.size_history = [(s, list(sizes)) for s, sizes in
                                       last_entry["aggregator"]["size_history"]]
        sim.reporters.append(aggregator)
    if not append:
        obs.write(_observables(groups, x0, setup.scene.constraints, 0, dt_s))

    def save_checkpoint(step):
        nonlocal last_entry
        obs.sync()
        solver_log.sync()
        dcd_fh.flush()
        os.fsync(dcd_fh.fileno())
        entry = {"step": step,
                 "files": {name: (out / name).stat().st_size for name in _STREAMED
                           if (out / name).exists()},
                 "dcd_frames": frames_written,
                 "statistics": _encode_statistics(integrator.statistics),
                 "timing": {**timing, "timed_wall_s": timing["timed_wall_s"] + session_timed(),
                            "timed_steps": timing["timed_steps"] + session_steps(step)},
                 "aggregator": None if aggregator is None else
                 {"size_history": aggregator.size_history}}
        # the metadata first, holding the entry of the checkpoint still on disk: a kill
        # between the two replacements leaves a checkpoint that it describes
        data = {"version": 1, "settings": settings, "checkpoint_interval": ckpt,
                "entries": [e for e in (last_entry, entry) if e is not None]}
        _atomic_write(out / _CHECKPOINT_META, _dumps(data, indent=None).encode())
        _atomic_write(out / _CHECKPOINT, sim.context.createCheckpoint())
        last_entry = entry

    warm_end = timed_from = None

    def session_timed():
        """Wall time of this process's steps after its warm-up step."""
        return time.perf_counter() - warm_end if warm_end is not None else 0.0

    def session_steps(step):
        return step - timed_from if timed_from is not None else 0

    progress = _Progress(n_steps, start, enabled=not args.quiet)
    chunk = max(1, n_steps // 100)  # the progress bar moves at least this often
    step = start
    wall_start = time.perf_counter()
    try:
        with _sigterm_raises():
            while step < n_steps:
                if warm_end is None:  # warm-up: the first step of this process, timed apart
                    progress.warmup(step)
                    t = time.perf_counter()
                    sim.step(1)
                    timing["warmup_s"] += time.perf_counter() - t
                    step += 1
                    warm_end = time.perf_counter()
                    progress.started(step)
                    timed_from = step
                else:
                    nxt = min(n_steps, (step // interval + 1) * interval,
                              (step // chunk + 1) * chunk,
                              (step // ckpt + 1) * ckpt if ckpt else n_steps)
                    sim.step(nxt - step)
                    step = nxt
                if step % interval == 0:
                    x = _positions64(sim, integrator)
                    dcd.writeModel(x)
                    frames_written += 1
                    obs.write(_observables(groups, x, integrator.constraints, step, dt_s))
                    solver_log.write(_solver_row(integrator, step, dt_s))
                if ckpt and step % ckpt == 0 and step < n_steps:
                    save_checkpoint(step)
                progress.update(step)
            x_final = _positions64(sim, integrator)
            final_residual = float(analysis.compute_constraint_violations(
                x_final[None], integrator.constraints).max(initial=0.0))
            np.save(out / "final_positions.npy", x_final)
            if ckpt:
                save_checkpoint(n_steps)
            timing["timed_wall_s"] += session_timed()
            timing["timed_steps"] += session_steps(n_steps)
    except (HSHAKEError, KeyboardInterrupt, _Terminated) as exc:
        progress.close()
        for f in (obs, solver_log, dcd_fh):
            f.close()
        if aggregator is not None:
            aggregator.close()
        return _run_failed(args, setup, out, exc, sim.context.getStepCount(), n_steps,
                           last_entry)
    except BaseException as exc:
        progress.close()
        _write_incomplete(out, setup, f"{type(exc).__name__}: {exc}",
                          sim.context.getStepCount(), n_steps, last_entry)
        raise
    for f in (obs, solver_log, dcd_fh):
        f.close()
    wall = time.perf_counter() - wall_start

    # (load_dcd keeps mdtraj's DCD plugin from printing to the C streams)
    traj = analysis.load_dcd(str(out / "trajectory.dcd"), setup.scene)
    frames = np.vstack([x0[None], traj.xyz])
    rows = _read_csv(out / "observables.csv")
    figures.plot_run(out / "summary.png", setup, rows, out / "solver.csv", frames)
    stats = integrator.statistics.as_dict()
    timed, n_timed = timing["timed_wall_s"], timing["timed_steps"]
    summary = {
        "scene": setup.name, "description": setup.description, "completed": True,
        "mobility": type(setup.mobility).__name__, "kernel_platform": setup.mobility.platform,
        "openmm_platform": args.openmm_platform, "openmm_threads": threads, "scheme": scheme,
        "solver": args.solver, "timestep_s": dt_s, "tolerance": tolerance, "steps": n_steps,
        "simulated_time_s": n_steps * dt_s,
        "wall_time_s": timing["warmup_s"] + timed,
        "warmup_s": timing["warmup_s"],
        "warmup_steps": 1 + len(timing["resumed_at_steps"]),
        "seconds_per_step": timed / n_timed if n_timed else None,
        "this_session_wall_s": wall,
        "resumed_at_steps": timing["resumed_at_steps"],
        "checkpoint_interval": ckpt, "report_interval": interval,
        "frames": frames_written + 1,
        "final_max_relative_residual": final_residual,
        "solver_statistics": stats,
    }
    if aggregator is not None:
        summary.update(_aggregation_output(out, aggregator, dt))
    (out / _CHECKPOINT_META).unlink(missing_ok=True)
    for stray in out.glob(".*.tmp"):
        stray.unlink()
    summary["files"] = sorted({p.name for p in out.iterdir()} | {"summary.json"})
    summary["output"] = str(target)
    (out / "summary.json").write_text(_dumps(summary))
    _publish(work, target)
    if args.json:
        print(_dumps(summary))
    else:
        per_step = (f"then {1e3 * summary['seconds_per_step']:.2f} ms/step"
                    if summary["seconds_per_step"] is not None else "no steps after it")
        print(f"{setup.name}: {n_steps} steps of {dt} in {summary['wall_time_s']:.1f} s "
              f"(warm-up {summary['warmup_s']:.2f} s, {per_step}), mean "
              f"{stats['mean_iterations']:.1f} {args.solver} iterations/step, max residual "
              f"{stats['max_residual']:.2e}"
              + (f", {stats['halved_steps']} steps needed sub-steps (up to "
                 f"{2 ** stats['max_halvings']})" if stats["halved_steps"] else "")
              + f"; output in {target}/")
    return 0


def _write_incomplete(out, setup, reason, step, n_steps, last_entry):
    """summary.json of a run that did not finish (in its .partial folder)."""
    summary = {"scene": setup.name, "completed": False, "reason": reason,
               "stopped_at_step": step, "steps": n_steps,
               "resumable_from_step": None if last_entry is None else last_entry["step"],
               "output": str(out)}
    try:
        (out / "summary.json").write_text(_dumps(summary))
    except OSError:  # pragma: no cover - the folder itself is gone
        pass
    return summary


def _run_failed(args, setup, out, exc, step, n_steps, last_entry):
    """Report a run stopped by an HSHAKEError or a signal: status 1, 130 or 143."""
    if isinstance(exc, KeyboardInterrupt):
        reason, status = "interrupted (SIGINT)", EXIT_SIGINT
    elif isinstance(exc, _Terminated):
        reason, status = "terminated (SIGTERM)", EXIT_SIGTERM
    else:
        reason, status = f"{type(exc).__name__}: {exc}", EXIT_FAILED
    summary = _write_incomplete(out, setup, reason, step, n_steps, last_entry)
    if _debug(args) and not isinstance(exc, (KeyboardInterrupt, _Terminated)):
        traceback.print_exception(exc)
    print(f"openmm-hshake run: {setup.name} stopped at step {step} of {n_steps}: {reason}",
          file=sys.stderr)
    again = (f"continue from step {last_entry['step']} with the same command and --resume"
             if last_entry is not None else "nothing to resume (no checkpoint)")
    print(f"openmm-hshake run: not finished: partial output in {out}/ (its summary.json "
          f"says why); {again}"
          + ("" if _debug(args) or status != EXIT_FAILED
             else f"; --debug or {DEBUG_ENV}=1 shows the traceback"), file=sys.stderr)
    if args.json:
        print(_dumps(summary))
    return status


# --------------------------------------------------------------------------
# error-vs-time


def _short_study_table(study):
    """The key columns of the study's rows (the full table is in the .txt and .csv files)."""
    def num(v, spec):
        if isinstance(v, (float, np.floating)):
            return format(float(v), spec) if np.isfinite(v) else "nan"
        return "-" if v is None else str(v)

    head = ["scheme", "solver", "mode", "err tol", "dt", "tol", "steps", "RMS err/D",
            "ms/step", "front"]
    body = []
    for r in study.rows:
        adaptive = r.get("mode") == "adaptive"
        ok = r["status"] == "ok"
        body.append([r["scheme"], r["solver"], r.get("mode", "fixed"),
                     num(r.get("error_tolerance"), ".0e") if adaptive else "-",
                     num(r["timestep"], ".3g"), num(r["tolerance"], ".0e"),
                     str(r["n_steps"]) if ok else r["status"],
                     num(r["rms_error"], ".3e") if ok else "",
                     num(r["wall_per_step_ms"], ".3f") if ok else "",
                     "*" if ok and r.get("pareto") else ""])
    widths = [max(len(row[k]) for row in [head] + body) for k in range(len(head))]
    left = 3  # scheme, solver, mode: left-aligned

    def line(row):
        return " ".join(c.ljust(w) if k < left else c.rjust(w)
                        for k, (c, w) in enumerate(zip(row, widths)))

    lines = [line(head), "-" * len(line(head))] + [line(row) for row in body]
    return "\n".join(x.rstrip() for x in lines)


def error_vs_time(args):
    kwargs = {}
    if args.mobility:
        kwargs["mobility"] = args.mobility
    if args.n_beads is not None:
        kwargs["n_beads"] = args.n_beads
    if args.scene in scenes.SCENES:
        kwargs["platform"] = args.platform
    reference = {}
    for key in ("scheme", "solver", "timestep", "tolerance"):
        value = getattr(args, f"reference_{key}")
        if value is not None:
            reference[key] = value
    if args.no_reference_estimate:
        reference["estimate_error"] = False
    say = None if args.quiet else (lambda line: print(line, file=sys.stderr, flush=True))
    start = time.perf_counter()
    try:
        study = accuracy.error_vs_time(
            args.scene, schemes=args.schemes, timesteps=args.timesteps, solvers=args.solvers,
            tolerances=args.tolerances or ([1e-10] if args.scene in accuracy.PROBLEMS else
                                           [scenes.make_scene(args.scene, **kwargs).tolerance]),
            t_end=args.t_end, sample_times=args.sample_times, reference=reference,
            tolerance_timesteps=args.tolerance_timesteps, repeats=args.repeats,
            max_iterations=args.max_iterations, time_limit=args.time_limit,
            openmm_platform=args.openmm_platform, scene_kwargs=kwargs, progress=say,
            error_tolerances=[] if args.no_adaptive else args.error_tolerances,
            adaptive_schemes=args.adaptive_schemes, max_timestep=args.max_timestep)
    except HSHAKEError:
        raise
    except (ValueError, TypeError) as exc:  # the grid is checked before anything runs
        raise UsageError(str(exc)) from exc
    total = time.perf_counter() - start
    out = Path(args.output)
    out.mkdir(parents=True, exist_ok=True)
    stem = out / f"{args.name or args.scene}_error_vs_time"
    ref = study.reference
    heading = (f"{study.problem_name}: {len(study.rows)} runs to t_end = "
               f"{study.rows[0]['t_end']:g} {study.time_unit} in {total:.1f} s; reference "
               f"{ref.scheme} + {ref.solver}, dt = {ref.timestep:g}, tolerance "
               f"{ref.tolerance:g} (own error ~{ref.error_estimate[-1]:.1e} D); observable: "
               f"{study.observable_name} = {ref.observable[-1]:.8g}") if study.rows else \
        f"{study.problem_name}: no runs"
    orders = ("\nobserved orders of the fixed-step runs (slope of log RMS error against log "
              "dt, resolved points):\n" + study.orders_table())
    slopes = ("\nadaptive runs: slope of log RMS error against log error tolerance (resolved "
              "points; accepted steps in brackets):\n" + study.tolerance_slopes_table()
              ) if study.adaptive_rows else ""
    text_path = Path(f"{stem}.txt")
    text_path.write_text("\n".join([heading, study.table(), orders, slopes]).rstrip() + "\n")
    files = [study.to_csv(f"{stem}.csv"), study.to_json(f"{stem}.json"), text_path,
             study.plot(f"{stem}.png")]
    if args.json:
        summary = study.as_dict()
        summary["study_wall_time_s"] = total
        summary["files"] = [str(f) for f in files]
        print(_dumps(summary, indent=1))
        return 0
    print(heading)
    print(_short_study_table(study))
    print(orders)
    if slopes:
        print(slopes)
    print(f"\nfull table in {text_path}; files: " + ", ".join(str(f) for f in files))
    return 0


# --------------------------------------------------------------------------
# reproduce, check, sweep


def reproduce(args):
    from .studies import paper as rep
    from .studies.paper.common import _json_value

    out = Path(args.output) / args.name
    say = None if args.quiet else (lambda line: print(line, file=sys.stderr, flush=True))
    try:
        result = rep.reproduce(args.name, output=out, quick=args.quick, progress=say,
                               mobility=args.mobility)
    except HSHAKEError:
        raise
    except ValueError as exc:
        if "mobility" not in str(exc):
            raise
        raise UsageError(str(exc)) from exc
    if args.json:
        summary = {"name": result.name, "quick": result.quick, "passed": result.passed,
                   "wall_time_s": result.wall_time_s, "summary": result.summary,
                   "checks": result.checks, "files": sorted(str(p) for p in out.iterdir())}
        print(_dumps(_json_value(summary), indent=1))
    else:
        print(result.format())
        print(f"files in {out}/")
    return 0 if result.passed else 1


def check(args):
    from .hydro import RPY, RPYWall
    from .platforms import available_platforms, platform_load_failures

    rng = np.random.default_rng(0)
    x = rng.uniform(0.0, 8.0, size=(40, 3))
    x[:, 2] += 0.5
    f = rng.normal(size=x.shape)
    print("platforms:", ", ".join(available_platforms()))
    for name, reason in platform_load_failures().items():
        print(f"  {name}: not available ({reason})")
    for cls in (RPY, RPYWall):
        ref = cls(1.0, 1.0, platform="reference").apply(x, f)
        for name in available_platforms():
            other = cls(1.0, 1.0, platform=name).apply(x, f)
            err = np.abs(other - ref).max() / np.abs(ref).max()
            print(f"  {cls.__name__:7s} apply   {name:10s} relative difference {err:.2e}")
    return 0


def _short_sweep_table(result, grid):
    """Parameters, status and the key results of each member."""
    def num(v, spec):
        if isinstance(v, (float, np.floating)):
            return format(float(v), spec) if np.isfinite(v) else "nan"
        return "" if v is None else str(v)

    head = list(grid) + ["status", "tries", "max residual", "it/step", "wall s"]
    body = []
    for r in result.rows:
        ok = r["status"] == "ok"
        body.append([str(r.get(k, "")) for k in grid]
                    + [r["status"], str(r.get("attempts", "")),
                       num(r.get("max_relative_residual"), ".2e") if ok else "",
                       num(r.get("mean_iterations"), ".2f") if ok else "",
                       num(r.get("wall_time_s"), ".2f") if ok else ""])
    widths = [max(len(row[k]) for row in [head] + body) for k in range(len(head))]

    def line(row):
        return " ".join(c.rjust(w) for c, w in zip(row, widths))

    lines = [line(head).rstrip(), "-" * len(line(head))] + [line(row).rstrip() for row in body]
    for r in result.failed:
        params = ", ".join(f"{k}={r.get(k)}" for k in grid)
        lines.append(f"FAILED {params}: {r.get('error', '')}")
    return "\n".join(lines)


def run_sweep(args):
    from .studies.sweep import _check_parameters, parse_grid, sweep

    try:
        grid = parse_grid(args.param)
        _check_parameters(args.scene, grid)
    except ValueError as exc:
        raise UsageError(f"--param: {exc}") from exc
    if "platform" in grid:
        raise UsageError("--param platform=...: the kernel platform of a sweep is the option "
                         "--platform, not a parameter")
    for name, known in (("solver", hshake.SOLVERS), ("scheme", dynamics.SCHEMES)):
        unknown = [v for v in grid.get(name, []) if v not in known]
        if unknown:
            raise UsageError(f"--param {name}=...: unknown {name} {unknown[0]!r}; choose from "
                             f"{', '.join(known)}")
    result = sweep(args.scene, grid, steps=args.steps, scheduler=args.scheduler,
                   n_workers=args.workers, platform=args.platform)
    out = Path(args.output)
    out.mkdir(parents=True, exist_ok=True)
    path = result.to_csv(out / f"sweep_{args.scene}.csv")
    rows = [{k: v for k, v in r.items() if k != "traceback"} for r in result.rows]
    if args.json:
        print(_dumps(rows))
    else:
        print(_short_sweep_table(result, grid))
        print(f"{len(rows)} members, {len(result.failed)} failed; full table in {path}")
    return 1 if result.failed else 0


# --------------------------------------------------------------------------
# the parser


_RUN_EPILOG = """\
output: the run writes into OUTPUT/SCENE.partial/ and renames that folder to
OUTPUT/SCENE/ (replacing an older one) only when it has finished, so a folder
OUTPUT/SCENE/ always holds a finished run.  A run that fails (an HSHAKEError:
status 1) or is interrupted (SIGINT 130, SIGTERM 143) leaves its files in
OUTPUT/SCENE.partial/ with a summary.json saying "completed": false and why.

checkpoints: --checkpoint-interval STEPS writes an OpenMM checkpoint
(checkpoint.chk, replaced atomically, with checkpoint.json describing the
files at that step) every STEPS steps.  After a kill, repeat the command with
--resume: the run continues from the last checkpoint, cuts the trajectory and
CSV files back to that step and appends to them; the result equals that of an
uninterrupted run bit for bit (with the CPU platform's default of one thread).
The finished folder keeps the final checkpoint.

files: trajectory.dcd (single precision, one frame every --report-interval
steps), topology.cif, observables.csv (time_s = step x timestep; centre of
mass, end-to-end distance of chains, axis angle Q of rigid particles, and the
largest relative constraint residual of the float64 positions), solver.csv
(per-frame solver diagnostics), final_positions.npy (float64, nm),
summary.json (warmup_s: the first step, including numba compilation on a first
run; seconds_per_step: the steps after it), summary.png; aggregation adds
bonds.jsonl, clusters.csv and clusters.png.
"""


def _build_parser():
    common = _ArgumentParser(add_help=False)
    common.add_argument("--debug", action="store_true",
                        help=f"show the traceback of an error (or set {DEBUG_ENV}=1)")
    parser = _ArgumentParser(prog="openmm-hshake", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("run", help="simulate a named scene", parents=[common],
                       description="Simulate a named scene into OUTPUT/SCENE/.",
                       epilog=_RUN_EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("scene", choices=sorted(scenes.SCENES))
    p.add_argument("--steps", type=_positive_int, help="number of steps (default: the paper's)")
    p.add_argument("--timestep", type=_timestep, help="time step in seconds")
    p.add_argument("--scheme", choices=dynamics.SCHEMES)
    p.add_argument("--solver", choices=hshake.SOLVERS, default="hshake")
    p.add_argument("--mobility", choices=list(hydro.MODELS))
    p.add_argument("--tolerance", type=_tolerance, help="relative constraint tolerance")
    p.add_argument("--max-iterations", type=_positive_int, default=1000)
    p.add_argument("--platform", choices=list(platforms.PLATFORMS), default=None,
                   help="kernel platform (default: fastest)")
    p.add_argument("--openmm-platform", type=_openmm_platform, default="CPU",
                   help="OpenMM platform for forces (default CPU)")
    p.add_argument("--openmm-threads", type=_positive_int, default=None,
                   help="threads of the OpenMM CPU platform (default 1: more threads sum "
                        "forces in a varying order, so runs are not reproducible bit for bit)")
    p.add_argument("--report-interval", type=_positive_int,
                   help="steps between frames (default: steps // 200)")
    p.add_argument("--checkpoint-interval", type=_positive_int, metavar="STEPS",
                   help="write a checkpoint every STEPS steps (for --resume)")
    p.add_argument("--resume", action="store_true",
                   help="continue the interrupted run in OUTPUT/SCENE.partial/ from its last "
                        "checkpoint (give the same options)")
    p.add_argument("--output", default="out", help="output folder")
    p.add_argument("--json", action="store_true", help="print the summary as JSON on stdout")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=run)
    p = sub.add_parser("error-vs-time", help="error against run time over a grid of "
                       "schemes, solvers, time steps and tolerances", parents=[common])
    p.add_argument("scene", choices=scenes.all_scene_names())
    p.add_argument("--schemes", nargs="+", choices=dynamics.SCHEMES,
                   default=list(accuracy.FIXED_SCHEMES),
                   help="fixed-step schemes (default: %(default)s)")
    adaptive = [n for n in dynamics.SCHEMES if dynamics.get_scheme(n).adaptive]
    p.add_argument("--adaptive-schemes", nargs="+", choices=adaptive,
                   default=list(accuracy.ADAPTIVE_SCHEMES),
                   help="embedded pairs run with adaptive steps, as VariableHSHAKEIntegrator "
                   "(default: %(default)s)")
    p.add_argument("--error-tolerances", nargs="+", type=_positive_float,
                   default=list(accuracy.ERROR_TOLERANCES),
                   help="error tolerances of the adaptive runs, in bead radii: the largest "
                   "local error estimate of one step (default: %(default)s)")
    p.add_argument("--no-adaptive", action="store_true", help="no adaptive runs")
    p.add_argument("--max-timestep", type=_positive_float,
                   help="upper bound on an adaptive step, in seconds (dimensionless for "
                   "rpy-chain5); default none")
    p.add_argument("--solvers", nargs="+", choices=hshake.SOLVERS, default=["hshake"])
    p.add_argument("--timesteps", nargs="+", type=_positive_float,
                   help="time steps in seconds (dimensionless for rpy-chain5); default the "
                   "scene's grid (openmm_hshake.studies.accuracy.DEFAULT_GRIDS), chosen so "
                   "that every scheme's observed order is finite and positive")
    p.add_argument("--tolerances", nargs="+", type=_tolerance,
                   help="constraint tolerances; the tightest runs at every time step "
                   "(default: the scene's)")
    p.add_argument("--tolerance-timesteps", nargs="+", type=_positive_float,
                   help="time steps at which the looser tolerances run (default: all)")
    p.add_argument("--t-end", type=_positive_float,
                   help="end time (default 10 x the largest step)")
    p.add_argument("--sample-times", nargs="+", type=_positive_float,
                   help="times of the error samples")
    p.add_argument("--reference-scheme", choices=dynamics.SCHEMES)
    p.add_argument("--reference-solver", choices=hshake.SOLVERS)
    p.add_argument("--reference-timestep", type=_positive_float,
                   help="default: smallest step / 8")
    p.add_argument("--reference-tolerance", type=_tolerance)
    p.add_argument("--no-reference-estimate", action="store_true",
                   help="skip the 2 dt reference run that estimates the reference's error")
    p.add_argument("--repeats", type=_positive_int, default=1, help="timed runs per point (median)")
    p.add_argument("--max-iterations", type=_positive_int, default=1000)
    p.add_argument("--time-limit", type=_positive_float,
                   help="abort a run after this many seconds")
    p.add_argument("--mobility", choices=list(hydro.MODELS))
    p.add_argument("--n-beads", type=_positive_int, help="beads of chain32 / friction-chain")
    p.add_argument("--platform", choices=list(platforms.PLATFORMS), default=None,
                   help="kernel platform (default: fastest)")
    p.add_argument("--openmm-platform", type=_openmm_platform, default="Reference",
                   help="OpenMM platform for forces (default Reference: double precision)")
    p.add_argument("--name", help="file name stem (default: the scene)")
    p.add_argument("--output", default="out", help="output folder")
    p.add_argument("--json", action="store_true", help="print the study as JSON on stdout")
    p.add_argument("--quiet", action="store_true", help="no per-run progress on stderr")
    p.set_defaults(func=error_vs_time)
    p = sub.add_parser("sweep", help="independent runs over a parameter grid, on Dask",
                       parents=[common])
    p.add_argument("scene", choices=sorted(scenes.SCENES))
    p.add_argument("--param", action="append", required=True, metavar="NAME=v1,v2,...",
                   help="a scene or run parameter and its values (repeatable; the sweep is "
                        "the Cartesian product)")
    p.add_argument("--steps", type=_positive_int, help="steps per member (default: the scene's)")
    p.add_argument("--scheduler", help="address of an existing Dask scheduler "
                                       "(default: a local cluster)")
    p.add_argument("--workers", type=_positive_int, default=2,
                   help="local cluster worker processes")
    p.add_argument("--platform", choices=["reference", "cpu"], default="cpu")
    p.add_argument("--output", default="out", help="output folder")
    p.add_argument("--json", action="store_true", help="print the rows as JSON on stdout")
    p.set_defaults(func=run_sweep)
    from .studies.paper import REPRODUCTIONS

    p = sub.add_parser("reproduce", help="regenerate a result of the paper (tables, figures)",
                       parents=[common])
    p.add_argument("name", choices=list(REPRODUCTIONS),
                   help="; ".join(f"{k}: {v.description}" for k, v in REPRODUCTIONS.items()))
    p.add_argument("--output", default="out", help="output folder (files go to OUTPUT/NAME/)")
    p.add_argument("--json", action="store_true", help="print the key figures as JSON on stdout")
    p.add_argument("--quick", action="store_true",
                   help="the short (CI) version of the same claims")
    p.add_argument("--quiet", action="store_true", help="no progress lines on stderr")
    p.add_argument("--mobility", choices=["rpy", "rpy_wall", "lubricated_rpy",
                                          "lubricated_rpy_wall"], default=None,
                   help="mobility of table-iv, table-v (default lubricated_rpy_wall) and "
                        "tilted-wall-* (default rpy_wall)")
    p.set_defaults(func=reproduce)
    p = sub.add_parser("scenes", help="list the scenes", parents=[common])
    p.set_defaults(func=lambda a: print("\n".join(f"{k:18s} {v}" for k, v in
                                                  scenes.describe().items())) or 0)
    p = sub.add_parser("check", help="compare kernel platforms with reference", parents=[common])
    p.set_defaults(func=check)
    return parser


def _debug(args):
    return bool(getattr(args, "debug", False)) or os.environ.get(DEBUG_ENV, "") not in ("", "0")


def main(argv=None):
    """Run the command line; returns the exit status (argparse errors exit with 2)."""
    args = _build_parser().parse_args(argv)
    prog = f"openmm-hshake {args.command}"
    try:
        return args.func(args)
    except UsageError as exc:
        if _debug(args):
            traceback.print_exc()
        print(f"{prog}: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except HSHAKEError as exc:
        if _debug(args):
            traceback.print_exc()
        print(f"{prog}: {type(exc).__name__}: {exc}", file=sys.stderr)
        if not _debug(args):
            print(f"{prog}: --debug or {DEBUG_ENV}=1 shows the traceback", file=sys.stderr)
        return EXIT_FAILED
    except KeyboardInterrupt:
        print(f"\n{prog}: interrupted", file=sys.stderr)
        return EXIT_SIGINT
