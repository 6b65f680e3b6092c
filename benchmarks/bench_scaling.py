"""Step time against the number of beads, with the fitted exponent.

Random flexible chains (distance constraints, RPY) and suspensions of rigid
dimers above a wall (RPYWall), N = 32 … 4000 beads, on the cpu platform.
One step is ``dynamics.step`` (Euler predictor + constraint solve) with
constant sedimentation forces, so the figures are the algorithm's own cost
without the OpenMM force evaluation.  The exponent b of t ∝ N^b is fitted
to the three largest N.

    python benchmarks/bench_scaling.py
    python benchmarks/bench_scaling.py -N 32 128 512
"""

import numpy as np

from common import Benchmark, machine_info, make_parser

from openmm_hshake import builders, dynamics
from openmm_hshake.constraints import ConstraintSet
from openmm_hshake.mobility import RPY, RPYWall

D = 1000.0
ETA = 602.2140760
F_S = 0.0030901410881788
DT = 1e10  # 0.01 s in ps


def chain(n):
    p = builders.chain(n, D, 1.4 * D, shape="random", seed=3)
    f = np.zeros((n, 3))
    f[:, 0] = F_S
    return p.coordinates.copy(), p.constraints, RPY(D / 2, ETA, platform="cpu"), f


def dimers(n):
    m = n // 2
    rng = np.random.default_rng(5)
    side = int(np.ceil(np.sqrt(m)))
    dimer = builders.rigid_dimer(D)
    x, cons = [], []
    for k in range(m):
        rot = builders.orientation_from_axis_angle(rng.uniform(0, np.pi), rng.uniform(0, 2 * np.pi))
        centre = np.array([(k % side) * 3.2 * D, (k // side) * 3.2 * D, 2.0 * D])
        x.append(dimer.coordinates @ rot.T + centre)
        cons += [type(c)(*(p + 2 * k for p in c.particles), c.target) for c in dimer.constraints]
    x = np.vstack(x)
    f = np.zeros_like(x)
    f[:, 2] = -F_S
    return x, ConstraintSet(cons, len(x)), RPYWall(D / 2, ETA, platform="cpu"), f


def main():
    parser = make_parser(__doc__.splitlines()[0])
    parser.set_defaults(repeat=3)
    args = parser.parse_args()
    sizes = args.sizes or [32, 128, 512, 1000, 2000, 4000]
    bench = Benchmark(warmup=1, repeat=args.repeat)
    bench.note(f"machine: {machine_info()}")
    for name, build in (("random chain, RPY", chain), ("rigid dimers near wall, RPYWall", dimers)):
        for solver in ("hshake", "newton"):
            times = []
            for n in sizes:
                x, cs, mob, f = build(n)
                box = {}

                def one_step():
                    box["r"] = dynamics.step(x, lambda y: f, mob, cs, DT, solver=solver,
                                             tolerance=1e-6, max_iterations=10000)[1]

                res = bench.run(f"{name} {solver}", one_step, n=n, solver=solver)
                times.append(res["median_ms"])
                bench.note(f"    iterations {box['r'].solve.nit}, products "
                           f"{box['r'].n_mobility_products}")
            if len(sizes) >= 3:
                b = np.polyfit(np.log(sizes[-3:]), np.log(times[-3:]), 1)[0]
                bench.note(f"  {name} {solver}: fitted exponent t ∝ N^{b:.2f} "
                           f"(N = {sizes[-3]}…{sizes[-1]})")


if __name__ == "__main__":
    main()
