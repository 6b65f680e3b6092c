"""The ``openmm-hshake`` command line.

``openmm-hshake run SCENE``
    Simulate a named scene (see ``openmm-hshake scenes``), writing a DCD
    trajectory, a topology (mmCIF, readable by mdtraj), per-frame observables
    (CSV), a JSON summary and a PNG plot into ``OUTPUT/SCENE/``.
``openmm-hshake error-vs-time SCENE``
    Error against run time: every scheme × solver × time step × tolerance of
    a grid, and the adaptive integrator (embedded pairs × error tolerances),
    against a converged reference run; prints a table, the observed orders
    and the adaptive runs' slopes, writes CSV, JSON and a PNG (Pareto front
    marked) into ``OUTPUT/`` (:func:`openmm_hshake.studies.accuracy.error_vs_time`).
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
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np
import openmm
import openmm.app as app
import openmm.unit as u

from . import analysis, dynamics, hydro, platforms
from .constraints import solvers as hshake
from .openmm import AggregationReporter, HSHAKEIntegrator, HSHAKEReporter
from .studies import accuracy, scenes

__all__ = ["main"]


class _Progress:
    """A one-line progress bar on stderr (an OpenMM reporter)."""

    def __init__(self, total, interval, stream=sys.stderr, enabled=True):
        self.total, self.interval, self.stream, self.enabled = total, interval, stream, enabled
        self.start = time.perf_counter()

    def describeNextReport(self, simulation):
        steps = self.interval - simulation.currentStep % self.interval
        return {"steps": steps, "periodic": None, "include": []}

    def report(self, simulation, state):
        if not self.enabled:
            return
        done = simulation.currentStep
        frac = done / self.total
        elapsed = time.perf_counter() - self.start
        eta = elapsed / frac - elapsed if frac > 0 else float("nan")
        bar = "#" * int(30 * frac)
        self.stream.write(f"\r[{bar:<30}] {done}/{self.total} steps  {elapsed:6.1f} s"
                          f"  (eta {eta:5.1f} s)")
        if done >= self.total:
            self.stream.write("\n")
        self.stream.flush()


def _observables(setup, frames, times):
    """Per-frame observables of the scene's particles."""
    rows = {"time_s": times}
    for name, idx in setup.groups.items():
        com = analysis.center_of_mass(frames, idx)
        for k, axis in enumerate("xyz"):
            rows[f"{name}_com_{axis}_um"] = com[:, k] / 1000.0
        if len(idx) > 2:
            rows[f"{name}_end_to_end_um"] = np.linalg.norm(
                analysis.end_to_end(frames, idx), axis=1) / 1000.0
        else:
            rows[f"{name}_Q_deg"] = np.degrees(analysis.orientation_angle(frames, idx))
    # from the single-precision DCD frames: limited by their rounding
    rows["dcd_max_relative_residual"] = analysis.compute_constraint_violations(
        frames, setup.scene.constraints).max(axis=1, initial=0.0)
    return rows


def _write_csv(path, rows):
    keys = list(rows)
    data = np.column_stack([np.asarray(rows[k], dtype=float) for k in keys])
    np.savetxt(path, data, delimiter=",", header=",".join(keys), comments="")


def _plot(path, setup, rows, solver_log, frames):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax1, ax2, ax3) = plt.subplots(1, 3, figsize=(14, 4))
    for name in setup.groups:
        ax1.plot(rows[f"{name}_com_x_um"], rows[f"{name}_com_z_um"], label=name)
    ax1.set_xlabel("centre of mass x (µm)")
    ax1.set_ylabel("centre of mass z (µm)")
    ax1.set_title(f"{setup.name}: centre-of-mass paths")
    ax1.legend(fontsize="small")
    for k in np.linspace(0, len(frames) - 1, 5).astype(int):
        x = frames[k] / 1000.0
        line, = ax2.plot(x[:, 0], x[:, 1], "-", lw=0.8)
        ax2.plot(x[:, 0], x[:, 1], "o", ms=3, color=line.get_color(),
                 label=f"t = {rows['time_s'][k]:.3g} s")
    ax2.set_aspect("equal", adjustable="datalim")
    ax2.set_xlabel("x (µm)")
    ax2.set_ylabel("y (µm)")
    ax2.set_title("bead snapshots (top view)")
    ax2.legend(fontsize="x-small")
    log = np.atleast_2d(np.loadtxt(solver_log, delimiter=",", comments="#"))
    ax3.semilogy(log[:, 1] * 1e-12, np.maximum(log[:, 5], 1e-18), label="integrator (float64)")
    ax3.axhline(setup.tolerance, color="k", ls="--", lw=0.8, label="tolerance")
    ax3.set_xlabel("time (s)")
    ax3.set_ylabel("largest relative constraint residual")
    ax3.legend(fontsize="small")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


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


def _positive_int(text):
    """argparse type: an integer ≥ 1."""
    value = int(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1, got {value}")
    return value


def run(args):
    kwargs = {"platform": args.platform}
    if args.mobility:
        kwargs["mobility"] = args.mobility
    setup = scenes.make_scene(args.scene, **kwargs)
    n_steps = args.steps if args.steps is not None else setup.n_steps
    dt = args.timestep * u.second if args.timestep is not None else setup.timestep
    scheme = args.scheme or setup.scheme
    tolerance = args.tolerance if args.tolerance is not None else setup.tolerance
    out = Path(args.output) / setup.name
    out.mkdir(parents=True, exist_ok=True)

    contact = setup.parameters.get("contact_distance")
    integrator = HSHAKEIntegrator(dt, setup.mobility, scheme=scheme, solver=args.solver,
                                  tolerance=tolerance, max_iterations=args.max_iterations,
                                  platform=args.platform,
                                  runtime_constraints=contact is not None)
    platform = openmm.Platform.getPlatformByName(args.openmm_platform)
    sim = app.Simulation(setup.scene.topology, setup.scene.system, integrator, platform)
    sim.context.setPositions(setup.scene.positions)
    interval = max(1, args.report_interval or n_steps // 200)
    dcd = out / "trajectory.dcd"
    with open(out / "topology.cif", "w") as fh:
        app.PDBxFile.writeFile(setup.scene.topology, setup.scene.positions, fh)
    sim.reporters.append(app.DCDReporter(str(dcd), interval))
    sim.reporters.append(HSHAKEReporter(str(out / "solver.csv"), interval))
    aggregator = None
    if contact is not None:  # type-(2) scene: rigid bonds form on contact
        aggregator = AggregationReporter(integrator, contact, reportInterval=5,
                                         log=str(out / "bonds.jsonl"))
        sim.reporters.append(aggregator)
    sim.reporters.append(_Progress(n_steps, max(1, n_steps // 50), enabled=not args.quiet))
    start = time.perf_counter()
    sim.step(n_steps)
    wall = time.perf_counter() - start
    for reporter in sim.reporters:
        if hasattr(reporter, "close"):
            reporter.close()
    del sim.reporters[:]

    traj = analysis.load_dcd(str(dcd), setup.scene.topology)
    frames = np.vstack([setup.scene.positions.value_in_unit(u.nanometer)[None],
                        traj.xyz])
    times = np.concatenate([[0.0], traj.time]) * 1e-12  # ps -> s
    rows = _observables(setup, frames, times)
    _write_csv(out / "observables.csv", rows)
    _plot(out / "summary.png", setup, rows, out / "solver.csv", frames)
    stats = integrator.statistics.as_dict()
    summary = {
        "scene": setup.name, "description": setup.description,
        "mobility": type(setup.mobility).__name__, "kernel_platform": setup.mobility.platform,
        "openmm_platform": args.openmm_platform, "scheme": scheme, "solver": args.solver,
        "timestep_s": dt.value_in_unit(u.second), "tolerance": tolerance, "steps": n_steps,
        "simulated_time_s": n_steps * dt.value_in_unit(u.second), "wall_time_s": wall,
        "seconds_per_step": wall / n_steps, "frames": len(frames),
        "final_max_relative_residual": integrator.last_report.solve.residual,
        "solver_statistics": stats,
    }
    if aggregator is not None:
        summary.update(_aggregation_output(out, aggregator, dt))
    summary["files"] = sorted({p.name for p in out.iterdir()} | {"summary.json"})
    (out / "summary.json").write_text(json.dumps(summary, indent=2))
    print(json.dumps(summary, indent=2) if args.json else
          f"{setup.name}: {n_steps} steps of {dt} in {wall:.1f} s "
          f"({1e3 * wall / n_steps:.2f} ms/step), mean {stats['mean_iterations']:.1f} "
          f"{args.solver} iterations/step, max residual {stats['max_residual']:.2e}"
          + (f", {stats['halved_steps']} steps needed sub-steps (up to "
             f"{2 ** stats['max_halvings']})" if stats["halved_steps"] else "")
          + f"; output in {out}/")
    return 0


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
    total = time.perf_counter() - start
    out = Path(args.output)
    out.mkdir(parents=True, exist_ok=True)
    stem = out / f"{args.name or args.scene}_error_vs_time"
    files = [study.to_csv(f"{stem}.csv"), study.to_json(f"{stem}.json"),
             study.plot(f"{stem}.png")]
    if args.json:
        summary = study.as_dict()
        summary["study_wall_time_s"] = total
        summary["files"] = [str(f) for f in files]
        print(json.dumps(summary, indent=1, default=float))
        return 0
    ref = study.reference
    print(f"{study.problem_name}: {len(study.rows)} runs to t_end = {study.rows[0]['t_end']:g} "
          f"{study.time_unit} in {total:.1f} s; reference {ref.scheme} + {ref.solver}, "
          f"dt = {ref.timestep:g}, tolerance {ref.tolerance:g} (own error ~"
          f"{ref.error_estimate[-1]:.1e} D); observable: {study.observable_name} = "
          f"{ref.observable[-1]:.8g}")
    print(study.table())
    print("\nobserved orders of the fixed-step runs (slope of log RMS error against log dt, "
          "resolved points):")
    print(study.orders_table())
    if study.adaptive_rows:
        print("\nadaptive runs: slope of log RMS error against log error tolerance (resolved "
              "points; accepted steps in brackets):")
        print(study.tolerance_slopes_table())
    print("\nfiles: " + ", ".join(str(f) for f in files))
    return 0


def reproduce(args):
    from .studies import paper as rep
    from .studies.paper.common import _json_value

    out = Path(args.output) / args.name
    say = None if args.quiet else (lambda line: print(line, file=sys.stderr, flush=True))
    result = rep.reproduce(args.name, output=out, quick=args.quick, progress=say,
                           mobility=args.mobility)
    if args.json:
        summary = {"name": result.name, "quick": result.quick, "passed": result.passed,
                   "wall_time_s": result.wall_time_s, "summary": result.summary,
                   "checks": result.checks, "files": sorted(str(p) for p in out.iterdir())}
        print(json.dumps(_json_value(summary), indent=1))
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


def run_sweep(args):
    from .studies.sweep import parse_grid, sweep

    grid = parse_grid(args.param)
    result = sweep(args.scene, grid, steps=args.steps, scheduler=args.scheduler,
                   n_workers=args.workers, platform=args.platform)
    out = Path(args.output)
    out.mkdir(parents=True, exist_ok=True)
    path = result.to_csv(out / f"sweep_{args.scene}.csv")
    rows = [{k: v for k, v in r.items() if k != "traceback"} for r in result.rows]
    if args.json:
        print(json.dumps(rows, indent=2, default=float))
    else:
        for r in rows:
            params = ", ".join(f"{k}={r[k]}" for k in grid)
            status = r["status"] if r["status"] == "ok" else f"FAILED ({r['error']})"
            print(f"{params}: {status} after {r['attempts']} attempt(s)")
        print(f"{len(rows)} members, {len(result.failed)} failed; table in {path}")
    return 1 if result.failed else 0


def main(argv=None):
    parser = argparse.ArgumentParser(prog="openmm-hshake", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("run", help="simulate a named scene")
    p.add_argument("scene", choices=sorted(scenes.SCENES))
    p.add_argument("--steps", type=_positive_int, help="number of steps (default: the paper's)")
    p.add_argument("--timestep", type=float, help="time step in seconds")
    p.add_argument("--scheme", choices=dynamics.SCHEMES)
    p.add_argument("--solver", choices=hshake.SOLVERS, default="hshake")
    p.add_argument("--mobility", choices=list(hydro.MODELS))
    p.add_argument("--tolerance", type=float, help="relative constraint tolerance")
    p.add_argument("--max-iterations", type=_positive_int, default=1000)
    p.add_argument("--platform", choices=list(platforms.PLATFORMS), default=None,
                   help="kernel platform (default: fastest)")
    p.add_argument("--openmm-platform", default="CPU", help="OpenMM platform for forces")
    p.add_argument("--report-interval", type=_positive_int, help="steps between frames")
    p.add_argument("--output", default="out", help="output folder")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=run)
    p = sub.add_parser("error-vs-time", help="error against run time over a grid of "
                       "schemes, solvers, time steps and tolerances")
    p.add_argument("scene", choices=sorted(scenes.SCENES) + sorted(accuracy.PROBLEMS))
    p.add_argument("--schemes", nargs="+", choices=dynamics.SCHEMES,
                   default=list(accuracy.FIXED_SCHEMES),
                   help="fixed-step schemes (default: %(default)s)")
    adaptive = [n for n in dynamics.SCHEMES if dynamics.get_scheme(n).adaptive]
    p.add_argument("--adaptive-schemes", nargs="+", choices=adaptive,
                   default=list(accuracy.ADAPTIVE_SCHEMES),
                   help="embedded pairs run with adaptive steps, as VariableHSHAKEIntegrator "
                   "(default: %(default)s)")
    p.add_argument("--error-tolerances", nargs="+", type=float,
                   default=list(accuracy.ERROR_TOLERANCES),
                   help="error tolerances of the adaptive runs, in bead radii: the largest "
                   "local error estimate of one step (default: %(default)s)")
    p.add_argument("--no-adaptive", action="store_true", help="no adaptive runs")
    p.add_argument("--max-timestep", type=float,
                   help="upper bound on an adaptive step, in seconds (dimensionless for "
                   "rpy-chain5); default none")
    p.add_argument("--solvers", nargs="+", choices=hshake.SOLVERS, default=["hshake"])
    p.add_argument("--timesteps", nargs="+", type=float,
                   help="time steps in seconds (dimensionless for rpy-chain5); default the "
                   "paper's x 4, 2, 1, 1/2")
    p.add_argument("--tolerances", nargs="+", type=float,
                   help="constraint tolerances; the tightest runs at every time step "
                   "(default: the scene's)")
    p.add_argument("--tolerance-timesteps", nargs="+", type=float,
                   help="time steps at which the looser tolerances run (default: all)")
    p.add_argument("--t-end", type=float, help="end time (default 10 x the largest step)")
    p.add_argument("--sample-times", nargs="+", type=float, help="times of the error samples")
    p.add_argument("--reference-scheme", choices=dynamics.SCHEMES)
    p.add_argument("--reference-solver", choices=hshake.SOLVERS)
    p.add_argument("--reference-timestep", type=float, help="default: smallest step / 8")
    p.add_argument("--reference-tolerance", type=float)
    p.add_argument("--no-reference-estimate", action="store_true",
                   help="skip the 2 dt reference run that estimates the reference's error")
    p.add_argument("--repeats", type=_positive_int, default=1, help="timed runs per point (median)")
    p.add_argument("--max-iterations", type=_positive_int, default=1000)
    p.add_argument("--time-limit", type=float, help="abort a run after this many seconds")
    p.add_argument("--mobility", choices=list(hydro.MODELS))
    p.add_argument("--n-beads", type=_positive_int, help="beads of chain32 / friction-chain")
    p.add_argument("--platform", choices=list(platforms.PLATFORMS), default=None,
                   help="kernel platform (default: fastest)")
    p.add_argument("--openmm-platform", default="Reference",
                   help="OpenMM platform for forces (default Reference: double precision)")
    p.add_argument("--name", help="file name stem (default: the scene)")
    p.add_argument("--output", default="out", help="output folder")
    p.add_argument("--json", action="store_true", help="print the study as JSON")
    p.add_argument("--quiet", action="store_true", help="no per-run progress on stderr")
    p.set_defaults(func=error_vs_time)
    p = sub.add_parser("sweep", help="independent runs over a parameter grid, on Dask")
    p.add_argument("scene", choices=sorted(scenes.SCENES))
    p.add_argument("--param", action="append", required=True, metavar="NAME=v1,v2,...",
                   help="a scene or run parameter and its values (repeatable; the sweep is "
                        "the Cartesian product)")
    p.add_argument("--steps", type=_positive_int, help="steps per member (default: the scene's)")
    p.add_argument("--scheduler", help="address of an existing Dask scheduler "
                                       "(default: a local cluster)")
    p.add_argument("--workers", type=_positive_int, default=2, help="local cluster worker processes")
    p.add_argument("--platform", choices=["reference", "cpu"], default="cpu")
    p.add_argument("--output", default="out", help="output folder")
    p.add_argument("--json", action="store_true", help="print the rows as JSON")
    p.set_defaults(func=run_sweep)
    from .studies.paper import REPRODUCTIONS

    p = sub.add_parser("reproduce", help="regenerate a result of the paper (tables, figures)")
    p.add_argument("name", choices=list(REPRODUCTIONS),
                   help="; ".join(f"{k}: {v.description}" for k, v in REPRODUCTIONS.items()))
    p.add_argument("--output", default="out", help="output folder (files go to OUTPUT/NAME/)")
    p.add_argument("--json", action="store_true", help="print the key figures as JSON")
    p.add_argument("--quick", action="store_true",
                   help="the short (CI) version of the same claims")
    p.add_argument("--quiet", action="store_true", help="no progress lines on stderr")
    p.add_argument("--mobility", choices=["rpy", "rpy_wall", "lubricated_rpy",
                                          "lubricated_rpy_wall"], default=None,
                   help="mobility of table-iv, table-v (default lubricated_rpy_wall) and "
                        "tilted-wall-* (default rpy_wall)")
    p.set_defaults(func=reproduce)
    p = sub.add_parser("scenes", help="list the scenes")
    p.set_defaults(func=lambda a: print("\n".join(f"{k:18s} {v}" for k, v in
                                                  scenes.describe().items())) or 0)
    p = sub.add_parser("check", help="compare kernel platforms with reference")
    p.set_defaults(func=check)
    args = parser.parse_args(argv)
    return args.func(args)
