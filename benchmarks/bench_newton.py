"""Newton against HSHAKE: iterations, mobility products and wall time per step.

The Sec. IV D friction chain (straight, spacing 1.1 D, force F_s x̂ per
sphere, RK4 predictor, tolerance 1e-10) and random chains, unbounded (RPY)
and at Table IV's height above a wall (RPYWall).  For each case it prints the
solver iterations per step, the mobility products per step (Krylov iterations
included), the median wall time of one step, the Newton/HSHAKE speed-up, and
the largest position difference between the two solvers relative to the
step's displacement.

    python benchmarks/bench_newton.py            # N = 30, 120 (HSHAKE) and up to 1000 (Newton)
    python benchmarks/bench_newton.py -N 120
"""

import numpy as np

from common import Benchmark, machine_info, make_parser

from openmm_hshake import builders, dynamics
from openmm_hshake.mobility import RPY, RPYWall

D = 1000.0  # nm
ETA = 602.2140760  # 1e-3 Pa·s in kJ/mol·ps/nm³
F_S = 0.0030901410881788  # 5.1313e-15 N in kJ/mol/nm
DT = 1e8  # 1e-4 s in ps
TOL = 1e-10
HSHAKE_LIMIT = 200  # HSHAKE needs thousands of iterations beyond this; too slow to time


def chain_case(n, shape, wall, seed=1):
    particle = builders.chain(n, D, 1.1 * D, shape=shape, seed=seed)
    x = particle.coordinates.copy()
    mobility = RPYWall(D / 2, ETA) if wall else RPY(D / 2, ETA)
    if wall:
        x[:, 2] += (0.5 + 1e-6) * D - x[:, 2].min()
    f = np.zeros_like(x)
    f[:, 0] = F_S
    return x, particle.constraints, mobility, f


def main():
    parser = make_parser(__doc__.splitlines()[0])
    parser.set_defaults(repeat=3)
    args = parser.parse_args()
    sizes = args.sizes or [30, 120, 1000]
    bench = Benchmark(warmup=1, repeat=args.repeat)
    bench.note(f"machine: {machine_info()}")
    for wall in (False, True):
        for shape in ("straight", "random"):
            for n in sizes:
                x, cs, mob, f = chain_case(n, shape, wall)
                label = f"{shape} N={n} {'RPYWall' if wall else 'RPY'}"
                out = {}
                for solver in ("newton", "hshake"):
                    if solver == "hshake" and n > HSHAKE_LIMIT:
                        continue
                    box = {}

                    def one_step():
                        box["x"], box["r"] = dynamics.step(
                            x, lambda y: f, mob, cs, DT, scheme="rk4", solver=solver,
                            tolerance=TOL, max_iterations=100000)

                    res = bench.run(f"{solver:7s} {label}", one_step, solver=solver, n=n)
                    r = box["r"]
                    out[solver] = (box["x"], res["median_ms"])
                    bench.note(f"    iterations/step {r.solve.nit}, mobility products/step "
                               f"{r.n_mobility_products} (Krylov {r.solve.krylov_iterations}), "
                               f"residual {r.solve.residual:.2e}")
                if "hshake" in out:
                    displacement = np.abs(out["hshake"][0] - x).max()
                    diff = np.abs(out["newton"][0] - out["hshake"][0]).max()
                    bench.note(f"    speed-up newton/hshake {out['hshake'][1] / out['newton'][1]:.1f}x;"
                               f" max position difference / displacement {diff / displacement:.2e}")


if __name__ == "__main__":
    main()
