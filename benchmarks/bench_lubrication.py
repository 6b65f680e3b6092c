"""Cost of the lubricated wall mobility against Rotne–Prager–Blake.

One mobility evaluation at fresh positions (what a time step needs: the
torque-free velocities U = M F), for suspensions of rigid-dimer-like bead
pairs (surface gap 0.01 a within a pair, the pairs 0.05…1 a above the wall
and apart) of N = 32, 100, 200, 1000 beads on the cpu platform.  Up to
``lubrication.DENSE_BEAD_LIMIT`` beads the lubricated model forms M densely
(one Cholesky solve of the 6N×6N resistance with stresslets, one LU of
I + M_ff ΔR without); above it, without stresslets only, GMRES on
(I + M_ff ΔR) u = M_ff f with matrix-free far-field products.

    python benchmarks/bench_lubrication.py [-N 32 100] [--repeat 5]

Prints the median times and the ratio lubricated / RPB.
"""

import numpy as np

from common import Benchmark, machine_info, make_parser

from openmm_hshake import LubricatedRPYWall, RPYWall
from openmm_hshake.hydro import lubricated as lubrication


def suspension(n, seed=0):
    """n beads as n/2 near-touching pairs above the wall at z = 0 (a = 1)."""
    rng = np.random.default_rng(seed)
    side = int(np.ceil(np.sqrt(n / 2)))
    x = []
    for k in range(n // 2):
        c = np.array([(k % side) * 5.0, (k // side) * 5.0, 0.0])
        c += rng.uniform(-0.5, 0.5, 3)
        e = rng.normal(size=3)
        e /= np.linalg.norm(e)
        half = 0.5 * 2.01 * e
        c[2] = 1.0 + abs(half[2]) + rng.uniform(0.05, 1.0)
        x += [c - half, c + half]
    return np.array(x)


def main():
    parser = make_parser(__doc__.splitlines()[0])
    args = parser.parse_args()
    sizes = args.sizes or [32, 100, 200, 1000]
    bench = Benchmark(warmup=args.warmup, repeat=args.repeat, quiet=args.json_only)
    bench.note(f"machine: {machine_info()}")
    rng = np.random.default_rng(1)
    for n in sizes:
        x0 = suspension(n)
        f = rng.normal(size=x0.shape)
        jitter = iter(range(10**9))

        def fresh():
            return x0 + 1e-9 * (next(jitter) % 7)  # new positions: no cached factorisation

        rpb = RPYWall(1.0, 1.0, platform="cpu")
        base = bench.run(f"RPYWall apply N={n}", lambda: rpb.apply(fresh(), f), n=n)
        dense = n <= lubrication.DENSE_BEAD_LIMIT
        for stresslets in ((True, False) if dense else (False,)):
            lub = LubricatedRPYWall(1.0, 1.0, stresslets=stresslets, platform="cpu")
            mode = "dense" if dense else "gmres"
            res = bench.run(f"LubricatedRPYWall apply N={n}", lambda: lub.apply(fresh(), f),
                            n=n, mode=mode, stresslets=stresslets)
            pairs = len(lub.lubricated_pairs(x0))
            bench.note(f"    ratio lubricated / RPB = {res['median_ms'] / base['median_ms']:.1f}x "
                       f"({mode}, stresslets={stresslets}, {pairs} lubricated pairs)")


if __name__ == "__main__":
    main()
