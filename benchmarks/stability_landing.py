"""Flat particles landing on walls: outcome, sub-steps and cost over a grid of δt.

Runs the grid of ``tests/stress/test_stress_landing.py`` (particles: flat
rigid dimer, flat rigid quadrimer, straight 6-bead chain; walls: LJ 0.1 kT,
1 kT and the README's 25 kJ/mol over 50 nm, double layer 2500 kJ/mol with
λ_D = 20 nm; δt = 1e-4 … 1 s) with the same case builder and checks
(``run_case``, imported from the test module), and prints:

* the estimated stable Euler step at rest of each wall
  (``HSHAKEIntegrator.stable_timestep`` with the particle at the predicted
  rest gap s*), and the linear limit 2/(μ⊥k) of the dimer there: k the
  wall's stiffness at s*, μ⊥ the vertical mobility of the flat dimer
  (both beads pushed down together);
* a markdown table: particle × wall × δt → outcome (stable, or the name of
  the error), steps and simulated time, whether the particle reached rest,
  sub-steps per step (max / mean), the final gaps of the beads and s*, the
  largest energy rise of one step (kT) and the wall-clock time per
  simulated second;
* one ``JSON {...}`` line per case;
* with ``--variable TOL ...``: the flat dimer landing on each wall under
  ``VariableHSHAKEIntegrator(TOL)`` up to 1 s (``stepTo``): accepted steps,
  rejected tries, wall-clock.

Usage::

    python benchmarks/stability_landing.py
    python benchmarks/stability_landing.py --particles dimer --walls lj_readme --timesteps 0.01 1
    python benchmarks/stability_landing.py --timesteps --variable 1e-2   # only the variable step
"""

from __future__ import annotations

import json
import os
import sys
import time
import warnings

import numpy as np
import openmm as mm
import openmm.unit as u

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
sys.path.insert(0, os.path.join(os.path.dirname(HERE), "tests", "stress"))

import stress_cases as sc  # noqa: E402
import test_stress_landing as landing  # noqa: E402
from common import machine_info, make_parser  # noqa: E402


def table_row(o):
    outcome = o.outcome if not o.silent else f"SILENT: {'; '.join(o.failures)[:120]}"
    return (f"| {o.particle} | {o.wall} | {o.dt:g} | {outcome} | {o.steps} ({o.time:.3g} s) | "
            f"{'yes' if o.reached_rest else 'no'} | {o.max_substeps} / {o.mean_substeps:.1f} | "
            f"{o.final_gaps[0]:.3f}–{o.final_gaps[1]:.3f} | {o.rest_gap:.3f} | "
            f"{o.max_energy_rise / sc.KT:.2g} | {o.wall_per_simulated_second:.3g} |")


HEADER = ("| particle | wall | δt (s) | outcome | steps (simulated) | at rest | "
          "sub-steps per step max / mean | final gaps (nm) | s* (nm) | "
          "largest energy rise of a step (kT) | wall-clock per simulated s (s) |\n"
          "|---|---|---|---|---|---|---|---|---|---|---|")


def linear_limit(wall_name):
    """(k at s* kJ/mol/nm², μ⊥/μ0 of the flat dimer at s*, 2/(μ⊥k) in s)."""
    wall = landing.WALLS[wall_name]
    s_star = landing.rest_gap(wall)
    half = 0.5 * 1.001 * sc.DIAMETER
    x = np.array([[-half, 0.0, sc.RADIUS + s_star], [half, 0.0, sc.RADIUS + s_star]])
    push = np.zeros_like(x)
    push[:, 2] = 1.0
    mu = float(landing.mobility().apply(x, push)[0, 2])
    k = landing.rest_stiffness(wall)
    return k, mu / sc.MU0, 2.0 / (mu * k) / sc.PS_PER_S


def variable_landing(wall_name, tolerance, end=1.0):
    """The flat dimer landing under VariableHSHAKEIntegrator(tolerance) up to ``end`` s."""
    from openmm_hshake.openmm.variable import VariableHSHAKEIntegrator

    wall = landing.WALLS[wall_name]
    scene = landing.build_scene("dimer", wall, landing.start_gap(wall))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        integrator = VariableHSHAKEIntegrator(tolerance, landing.mobility())
        context = mm.Context(scene.system, integrator,
                             mm.Platform.getPlatformByName(landing.PLATFORM))
        context.setPositions(scene.positions)
        integrator.bind(context)
        start = time.perf_counter()
        integrator.stepTo(end * u.second)
        wall_time = time.perf_counter() - start
    x = context.getState(getPositions=True).getPositions(asNumpy=True).value_in_unit(u.nanometer)
    gaps = x[:, 2] - sc.RADIUS
    return {"name": "variable_landing", "wall": wall_name, "error_tolerance": tolerance,
            "simulated_s": end, "steps": context.getStepCount(),
            "rejections": integrator.statistics.rejections,
            "last_step_s": integrator.getStepSize().value_in_unit(u.second),
            "final_gaps_nm": (float(gaps.min()), float(gaps.max())), "wall_s": wall_time}


def main():
    parser = make_parser(__doc__.splitlines()[0])
    parser.add_argument("--particles", nargs="+", default=list(landing.PARTICLES))
    parser.add_argument("--walls", nargs="+", default=list(landing.WALLS))
    parser.add_argument("--timesteps", type=float, nargs="*", default=list(landing.TIMESTEPS),
                        help="δt in seconds (none: no grid)")
    parser.add_argument("--variable", type=float, nargs="*", default=[],
                        help="error tolerances of VariableHSHAKEIntegrator to compare")
    parser.add_argument("--max-steps", type=int, default=landing.MAX_STEPS)
    parser.add_argument("--end-time", type=float, default=landing.END_TIME,
                        help="simulated seconds at most")
    args = parser.parse_args()
    quiet = args.json_only
    if not quiet:
        print(machine_info(), flush=True)
        print("\nEstimated stable Euler step at rest, HSHAKEIntegrator.stable_timestep (s):\n")
        print("| wall | s* (nm) | " + " | ".join(args.particles)
              + " | k at s* (kJ/mol/nm²) | μ⊥/μ0, dimer | 2/(μ⊥k), dimer (s) |")
        print("|---|---|" + "---|" * len(args.particles) + "---|---|---|")
    for wall in args.walls:
        estimates = {p: landing.stable_timestep_at_rest(wall, p) for p in args.particles}
        s_star = landing.rest_gap(landing.WALLS[wall])
        k, mu_ratio, limit = linear_limit(wall)
        if not quiet:
            print(f"| {wall} | {s_star:.3f} | "
                  + " | ".join(f"{estimates[p]:.3g}" for p in args.particles)
                  + f" | {k:.4g} | {mu_ratio:.3f} | {limit:.3g} |", flush=True)
        print("JSON " + json.dumps({"name": "stable_timestep_at_rest", "wall": wall,
                                    "rest_gap_nm": s_star, "seconds": estimates,
                                    "stiffness": k, "mu_perp_over_mu0": mu_ratio,
                                    "linear_limit_s": limit}), flush=True)
    rows = []
    start = time.perf_counter()
    for particle in args.particles:
        for wall in args.walls:
            for dt in args.timesteps:
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")  # run_case records them itself
                    o = landing.run_case(particle, wall, dt, max_steps=args.max_steps,
                                         end_time=args.end_time)
                rows.append(o)
                print("JSON " + json.dumps({
                    "name": "landing", "particle": particle, "wall": wall, "dt_s": dt,
                    "outcome": o.outcome, "silent_failures": o.failures, "steps": o.steps,
                    "simulated_s": o.time, "reached_rest": o.reached_rest,
                    "max_substeps": o.max_substeps, "mean_substeps": o.mean_substeps,
                    "final_gaps_nm": o.final_gaps, "rest_gap_nm": o.rest_gap,
                    "max_energy_rise_kT": o.max_energy_rise / sc.KT, "wall_s": o.wall_time,
                    "wall_per_simulated_s": o.wall_per_simulated_second,
                    "warnings": o.warnings, "error": o.error_message[:500]}), flush=True)
    if not quiet and rows:
        print(f"\n{len(rows)} cases in {time.perf_counter() - start:.0f} s; silent failures: "
              f"{sum(o.silent for o in rows)}\n")
        print(HEADER)
        for o in rows:
            print(table_row(o))
    if args.variable:
        results = []
        for tolerance in args.variable:
            for wall in args.walls:
                res = variable_landing(wall, tolerance)
                results.append(res)
                print("JSON " + json.dumps(res), flush=True)
        if not quiet:
            print("\nFlat dimer, VariableHSHAKEIntegrator, stepTo(1 s):\n")
            print("| wall | error_tolerance | accepted steps | rejected tries | last step (s) | "
                  "final gap (nm) | wall-clock (s) |\n|---|---|---|---|---|---|---|")
            for r in results:
                print(f"| {r['wall']} | {r['error_tolerance']:g} | {r['steps']} | "
                      f"{r['rejections']} | {r['last_step_s']:.3g} | "
                      f"{r['final_gaps_nm'][0]:.3f} | {r['wall_s']:.3g} |")


if __name__ == "__main__":
    main()
