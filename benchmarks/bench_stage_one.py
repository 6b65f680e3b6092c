"""Time one HSHAKE stage I sweep (Gauss–Seidel over constraints) per platform.

The case is a random chain of N beads with N - 1 distance constraints and a
free-draining g (g = -c ∇σ(x0)).  The tolerance is 0, so every constraint is
updated in every sweep and repeated sweeps do the same work in place.

Run::

    python benchmarks/bench_stage_one.py            # 1000 constraints
    python benchmarks/bench_stage_one.py -N 100 1000 10000 --platform cpu
"""

from __future__ import annotations

import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from common import Benchmark, machine_info, make_parser  # noqa: E402

from openmm_hshake.constraints import (  # noqa: E402
    ConstraintSet,
    DistanceConstraint,
    constraint_kernels,
)
from openmm_hshake.platforms import available_platforms  # noqa: E402


def chain_case(n_constraints, seed=0):
    rng = np.random.default_rng(seed)
    n = n_constraints + 1
    steps = rng.normal(size=(n - 1, 3))
    steps *= 1.4 / np.linalg.norm(steps, axis=1)[:, None]
    x0 = np.vstack([np.zeros(3), np.cumsum(steps, axis=0)])
    cs = ConstraintSet([DistanceConstraint(i, i + 1, 1.4) for i in range(n - 1)],
                       platform="reference")
    g = np.ascontiguousarray(-0.05 * cs.gradients(x0))
    x = np.ascontiguousarray(x0 + 0.01 * rng.normal(size=x0.shape))
    return cs, x, g


def main():
    parser = make_parser(__doc__.splitlines()[0])
    args = parser.parse_args()
    sizes = args.sizes or [1000]
    platforms = args.platform or available_platforms()
    bench = Benchmark(warmup=args.warmup, repeat=args.repeat, quiet=args.json_only)
    bench.note(f"machine: {machine_info()}")
    for n_con in sizes:
        medians = {}
        for name in platforms:
            kernels = constraint_kernels(name)
            cs, x, g = chain_case(n_con)
            tol = np.zeros(len(cs))
            gamma = np.zeros(len(cs))

            def sweep(kernels=kernels, cs=cs, x=x, g=g, tol=tol, gamma=gamma):
                kernels.stage_one_sweep(x, cs.kinds, cs.indices, cs.targets, g, tol, gamma)

            sweep()  # compile (cpu) outside the timing
            res = bench.run("stage_one_sweep distance", sweep, n_constraints=n_con,
                            platform=name)
            medians[name] = res["median_ms"]
        if "reference" in medians:
            for name, ms in medians.items():
                if name != "reference":
                    bench.note(f"  {name}: {medians['reference'] / ms:.0f}x faster than "
                               f"reference at {n_con} constraints")


if __name__ == "__main__":
    main()
