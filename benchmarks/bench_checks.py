"""Cost of the default stability checks of HSHAKEIntegrator on chain32.

The checks (energy of the integration groups read with the forces at the
end of each step, the displacement limit, the sub-step machinery, the
careless-input checks of positions) against the same integrator with all of
them off (``energy_tolerance=None, displacement_limit=None, step_halving=0``),
on the OpenMM platforms Reference and CPU.  Blocks of steps alternate between
the two integrators, each on its own Context, so that both see the same
machine load; the median per-step time of each and their ratio are printed,
in wall-clock and in process CPU time (less sensitive to other jobs on a
shared machine).

    python benchmarks/bench_checks.py [--steps 200] [--repeat 7]
"""

import time

import numpy as np
import openmm

from common import machine_info, make_parser

from openmm_hshake import HSHAKEIntegrator, scenes

OFF = dict(energy_tolerance=None, displacement_limit=None, step_halving=0)


def context(setup, platform, **options):
    integrator = HSHAKEIntegrator(setup.timestep, setup.mobility, scheme=setup.scheme,
                                  tolerance=setup.tolerance, **options)
    ctx = openmm.Context(setup.scene.system, integrator,
                         openmm.Platform.getPlatformByName(platform))
    ctx.setPositions(setup.scene.positions)
    integrator.step(20)  # bind, compile, warm up
    return integrator, ctx


def main():
    parser = make_parser(__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=200, help="steps per timed block")
    args = parser.parse_args()
    print(machine_info())
    setup = scenes.make_scene("chain32", mobility="rpy", platform="cpu")
    for platform in ("Reference", "CPU"):
        (on, ctx_on), (off, ctx_off) = context(setup, platform), context(setup, platform, **OFF)
        wall = {"checks on": [], "checks off": []}
        cpu = {"checks on": [], "checks off": []}
        for _ in range(args.repeat):
            for name, integ in (("checks on", on), ("checks off", off)):
                start, start_cpu = time.perf_counter(), time.process_time()
                integ.step(args.steps)
                wall[name].append((time.perf_counter() - start) / args.steps)
                cpu[name].append((time.process_time() - start_cpu) / args.steps)
        for clock, times in (("wall", wall), ("CPU", cpu)):
            med = {k: float(np.median(v)) * 1e3 for k, v in times.items()}
            print(f"chain32, OpenMM {platform}, {clock} time: checks on "
                  f"{med['checks on']:.3f} ms/step, off {med['checks off']:.3f} ms/step, "
                  f"ratio {med['checks on'] / med['checks off']:.3f} (median of "
                  f"{args.repeat} blocks of {args.steps} steps; sub-stepped steps with "
                  f"checks: {on.statistics.halved_steps})")


if __name__ == "__main__":
    main()
