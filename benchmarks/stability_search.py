"""Largest stable time step of each stress case, and how it fails beyond.

For every case of ``tests/stress/stress_cases.py`` and each solver (hshake,
newton) the script searches the largest δt for which a run of K steps
(default 20) from the case's start is *stable*: every step completes, no
exception, every constraint within tolerance, no NaN, no bead below the
wall, the case's invariant holds (rigid motion, second-part flow, fixed
centroid) and, for cases with a potential, the energy never rises.

Search: from the case's start δt, double until a run fails (or halve until
one succeeds, at most 12 times), then bisect on log δt until the bracket [stable, unstable]
is narrower than ``--ratio`` (default 1.1).  Doubling stops without a failure
once a bead moves more than 100 D in one step.  Stability need not be
monotone in δt; the search reports the first boundary it brackets.

Iteration limits: hshake the case's (1000, the integrator's default), newton
100 (``--newton-max-iterations``).

For the stable end it records the solver iterations per step (mean, max)
and the largest bead displacement in one step (in D); for the unstable end
the failure mode: the exception and its message, or the silent failure.
With ``--halving K`` (default 3) the search is repeated with automatic step
halving (``max_halvings=K``) to show what halving buys.

Prints a table and one line ``JSON {...}`` per case.

Usage::

    python benchmarks/stability_search.py                # every case
    python benchmarks/stability_search.py --cases chain_256 angle_179deg -K 20
    python benchmarks/stability_search.py --markdown-from run.log   # tables for the docs
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
sys.path.insert(0, os.path.join(os.path.dirname(HERE), "tests", "stress"))

import stress_cases as sc  # noqa: E402
from common import machine_info  # noqa: E402

SOLVERS = ("hshake", "newton")


def search(problem, solver, n_steps, ratio, max_halvings=0, max_doublings=30,
           max_reductions=12, max_iterations=None, max_disp=100.0):
    """Bracket the largest stable δt; returns a dict of the findings."""
    trials = []

    def trial(dt):
        t = sc.run_trial(problem, dt, n_steps, solver=solver, max_halvings=max_halvings,
                         max_iterations=max_iterations)
        trials.append((dt, t))
        return t

    dt = problem.dt_start
    first = trial(dt)
    good = bad = None
    if first.ok:
        good = (dt, first)
        for _ in range(max_doublings):
            dt *= 2.0
            t = trial(dt)
            if not t.ok:
                bad = (dt, t)
                break
            good = (dt, t)
            if t.max_disp > max_disp:
                break  # no instability up to max_disp D per step: give up
    else:
        bad = (dt, first)
        for _ in range(max_reductions):
            dt *= 0.5
            t = trial(dt)
            if t.ok:
                good = (dt, t)
                break
            bad = (dt, t)
    if good is not None and bad is not None:
        while bad[0] / good[0] > ratio:
            mid = math.sqrt(good[0] * bad[0])
            t = trial(mid)
            if t.ok:
                good = (mid, t)
            else:
                bad = (mid, t)
    out = {"solver": solver, "max_halvings": max_halvings, "n_steps": n_steps,
           "n_trials": len(trials), "search_wall_s": sum(t.wall_time for _, t in trials)}
    if good is None:
        out.update(stable_dt_s=None, stable_dt_ps=None)
    else:
        dt_ok, t_ok = good
        out.update(stable_dt_s=dt_ok / sc.PS_PER_S, stable_dt_ps=dt_ok,
                   disp_per_step_D=t_ok.max_disp, nit_mean=t_ok.nit_mean,
                   nit_max=t_ok.nit_max, halved_steps=t_ok.halved_steps,
                   s_per_step=t_ok.wall_time / max(t_ok.steps, 1))
    if bad is None:
        out.update(failure_dt_s=None, failure=None)
    else:
        dt_bad, t_bad = bad
        f = t_bad.failure
        out.update(failure_dt_s=dt_bad / sc.PS_PER_S, failure=f["kind"],
                   failure_clear=f["clear"], failure_step=f["step"],
                   failure_message=f["message"], nit_mean_before_failure=t_bad.nit_mean)
    return out


def _fmt_dt(value):
    return "none" if value is None else f"{value:.3g}"


def _row(name, res):
    if res["stable_dt_s"] is None:
        stable = "none found"
        extra = ""
    else:
        stable = f"{res['stable_dt_s']:.3g} s ({res['disp_per_step_D']:.3g} D/step)"
        extra = f"{res['nit_mean']:.1f}/{res['nit_max']}"
    fail = res["failure"] or "none up to 100 D/step"
    return (f"{name:30s} {res['solver']:7s} h{res['max_halvings']} {stable:32s} "
            f"{extra:>10s}  {_fmt_dt(res['failure_dt_s']):>9s}  {fail}")


def _short_failure(res):
    if res.get("failure") is None:
        return "none up to 100 D/step"
    kind = res["failure"]
    msg = res.get("failure_message", "")
    if kind.startswith("WallPenetrationError"):
        return "WallPenetrationError"
    if kind == "energy rise":
        return f"energy rise ({msg.split('by ')[-1].split(' in')[0]})"
    return kind


def _md_cell(res):
    if res["stable_dt_s"] is None:
        return "none", "–", "–"
    return (f"{res['stable_dt_s']:.3g} s ({res['disp_per_step_D']:.3g} D)",
            f"{res['nit_mean']:.1f} / {res['nit_max']}", _short_failure(res))


def markdown(records, halvings):
    """Markdown tables (one row per case) from the JSON records."""
    lines = []
    for k in halvings:
        lines.append(f"max_halvings = {k}:")
        lines.append("")
        lines.append("| case | hshake: largest stable δt (D/step) | it/step mean / max | fails "
                     "beyond (hshake) | newton: largest stable δt (D/step) | it/step mean / max "
                     "| fails beyond (newton) |")
        lines.append("|---|---|---|---|---|---|---|")
        for rec in records:
            cells = {}
            for res in rec["results"]:
                if res["max_halvings"] == k:
                    cells[res["solver"]] = _md_cell(res)
            row = [rec["case"]]
            for solver in ("hshake", "newton"):
                row += list(cells.get(solver, ("–", "–", "–")))
            lines.append("| " + " | ".join(row) + " |")
        lines.append("")
    return "\n".join(lines)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cases", nargs="+", default=None,
                        help=f"cases to search (default all): {', '.join(sc.CASES)}")
    parser.add_argument("--solvers", nargs="+", default=list(SOLVERS))
    parser.add_argument("-K", "--steps", type=int, default=20, help="steps per trial (20)")
    parser.add_argument("--ratio", type=float, default=1.1,
                        help="stop bisecting when unstable/stable δt < ratio (1.1)")
    parser.add_argument("--halving", type=int, default=3,
                        help="also search with max_halvings=K (0: skip; default 3)")
    parser.add_argument("--max-iterations", type=int, default=None,
                        help="hshake iteration limit (default: the case's, 1000)")
    parser.add_argument("--newton-max-iterations", type=int, default=100,
                        help="newton iteration limit (default 100: Newton converges in a "
                             "few iterations or not at all, and each costs a factorisation)")
    parser.add_argument("--platform", default=None, help="kernel platform (default fastest)")
    parser.add_argument("--markdown-from", metavar="LOG", default=None,
                        help="print the markdown tables of the JSON lines of an earlier run "
                             "(its printed output) and exit")
    args = parser.parse_args(argv)
    if args.markdown_from:
        with open(args.markdown_from, encoding="utf-8") as fh:
            records = [json.loads(line[5:]) for line in fh if line.startswith("JSON ")]
        levels = sorted({r["max_halvings"] for rec in records for r in rec["results"]})
        print(markdown(records, levels))
        return
    names = args.cases or list(sc.CASES)
    unknown = [n for n in names if n not in sc.CASES]
    if unknown:
        parser.error(f"unknown cases {unknown}; choose from {list(sc.CASES)}")

    info = machine_info()
    print(f"# machine: {info}")
    print(f"# K = {args.steps} steps per trial, bracket ratio {args.ratio}, "
          f"halving search max_halvings = {args.halving}, iteration limits: hshake "
          f"{args.max_iterations or 'per case (1000)'}, newton {args.newton_max_iterations}")
    print(f"{'case':30s} {'solver':7s} hK {'largest stable dt':32s} {'it/step':>10s}  "
          f"{'fails at':>9s}  failure beyond")
    start = time.perf_counter()
    for name in names:
        problem = sc.make(name, platform=args.platform)
        record = {"case": name, "description": problem.description,
                  "newton_max_iterations": args.newton_max_iterations,
                  "n_beads": problem.n, "n_constraints": len(problem.constraints),
                  "scheme": problem.scheme, "tolerance": problem.tolerance, "results": []}
        for solver in args.solvers:
            levels = [0] + ([args.halving] if args.halving > 0 else [])
            for k in levels:
                limit = args.newton_max_iterations if solver == "newton" \
                    else args.max_iterations
                res = search(problem, solver, args.steps, args.ratio, max_halvings=k,
                             max_iterations=limit)
                record["results"].append(res)
                print(_row(name, res), flush=True)
        print("JSON " + json.dumps(record), flush=True)
    print(f"# total {time.perf_counter() - start:.0f} s")


if __name__ == "__main__":
    main()
