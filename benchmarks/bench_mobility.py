"""Time the torque-free mobility product U = M·F (``apply``) per platform.

For RPY and RPYWall at N = 256, 1000, 4000 beads it prints the median time,
the pair rate N²/time and, measured in the same run,

* the ratio cpu/reference (the reference builds the dense 3N×3N matrix, so it
  is timed only up to N = 1000);
* the speed-up of the cpu kernel over a *straightforward* compiled loop: a
  numba ``prange`` over i with an inner loop over all j that evaluates every
  3×3 block M_ij in full (textbook formulas, no use of M_ji = M_ij^T), which
  is what one writes first.

Run ``python benchmarks/bench_mobility.py`` (well under a minute);
``--platform cpu -N 1000 4000`` narrows it down.
"""

from __future__ import annotations

import math
import os
import sys

import numpy as np
from numba import njit, prange

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from common import Benchmark, machine_info, make_parser  # noqa: E402

from openmm_hshake.mobility import RPY, RPYWall  # noqa: E402
from openmm_hshake.platforms import available_platforms, get_platform  # noqa: E402

REFERENCE_MAX_N = 1000
RADIUS = 1.0
VISCOSITY = 1.0


# ---------------------------------------------------------------------------
# The straightforward baseline: full N² loop, one full block per pair
# ---------------------------------------------------------------------------
@njit(parallel=True, cache=True, error_model="numpy", fastmath={"nsz", "arcp", "contract", "reassoc"})
def straightforward_apply(pos, b, f, wall):
    """U_i = Σ_j b_i b_j M̃_ij F_j, dimensionless (units of 1/(6πηa)).

    ``pos`` is (n, 3) in units of a with heights already max(z, a)/a.  The
    block of every ordered pair is built in full from the textbook formulas
    (unit vectors, ĥ = h_j/R_z, branches for overlap and self), in scalars,
    with the same compiler flags as the cpu platform.
    """
    n = pos.shape[0]
    u = np.zeros((n, 3))
    for i in prange(n):
        ux = 0.0
        uy = 0.0
        uz = 0.0
        for j in range(n):
            rx = pos[i, 0] - pos[j, 0]
            ry = pos[i, 1] - pos[j, 1]
            rz = pos[i, 2] - pos[j, 2]
            s = math.sqrt(rx * rx + ry * ry + rz * rz)
            if i == j or s == 0.0:
                ftt = 1.0
                gtt = 0.0
                ex = ey = ez = 0.0
            else:
                ex = rx / s
                ey = ry / s
                ez = rz / s
                if s >= 2.0:
                    ftt = 0.75 / s + 0.5 / s**3
                    gtt = 0.75 / s - 1.5 / s**3
                else:
                    ftt = 1.0 - 9.0 * s / 32.0
                    gtt = 3.0 * s / 32.0
            m00 = ftt + gtt * ex * ex
            m01 = gtt * ex * ey
            m02 = gtt * ex * ez
            m10 = m01
            m11 = ftt + gtt * ey * ey
            m12 = gtt * ey * ez
            m20 = m02
            m21 = m12
            m22 = ftt + gtt * ez * ez
            if wall:
                Rz = pos[i, 2] + pos[j, 2]
                Rn = math.sqrt(rx * rx + ry * ry + Rz * Rz)
                wx = rx / Rn
                wy = ry / Rn
                wz = Rz / Rn
                hh = pos[j, 2] / Rz
                z2 = wz * wz
                A = -0.25 * (3.0 * (1.0 + 2.0 * hh * (1.0 - hh) * z2) / Rn
                             + 2.0 * (1.0 - 3.0 * z2) / Rn**3 - 2.0 * (1.0 - 5.0 * z2) / Rn**5)
                B = -0.25 * (3.0 * (1.0 - 6.0 * hh * (1.0 - hh) * z2) / Rn
                             - 6.0 * (1.0 - 5.0 * z2) / Rn**3 + 10.0 * (1.0 - 7.0 * z2) / Rn**5)
                C = 0.5 * wz * (3.0 * hh * (1.0 - 6.0 * (1.0 - hh) * z2) / Rn
                                - 6.0 * (1.0 - 5.0 * z2) / Rn**3 + 10.0 * (2.0 - 7.0 * z2) / Rn**5)
                D = 0.5 * wz * (3.0 * hh / Rn - 10.0 / Rn**5)
                E = -(3.0 * hh**2 * z2 / Rn + 3.0 * z2 / Rn**3 + (2.0 - 15.0 * z2) / Rn**5)
                m00 += A + B * wx * wx
                m01 += B * wx * wy
                m02 += B * wx * wz + C * wx
                m10 += B * wy * wx
                m11 += A + B * wy * wy
                m12 += B * wy * wz + C * wy
                m20 += B * wz * wx + D * wx
                m21 += B * wz * wy + D * wy
                m22 += A + B * wz * wz + C * wz + D * wz + E
            c = b[i] * b[j]
            fx = f[j, 0]
            fy = f[j, 1]
            fz = f[j, 2]
            ux += c * (m00 * fx + m01 * fy + m02 * fz)
            uy += c * (m10 * fx + m11 * fy + m12 * fz)
            uz += c * (m20 * fx + m21 * fy + m22 * fz)
        u[i, 0] = ux
        u[i, 1] = uy
        u[i, 2] = uz
    return u


def baseline_apply(x, f, wall):
    """Straightforward kernel with the same units as the public ``apply``.

    It gets the same thread policy as the cpu platform (one thread below
    ``SERIAL_PAIRS`` pair evaluations), so that small-N ratios compare the
    kernels rather than the cost of waking the thread pool.
    """
    from openmm_hshake.platforms.cpu import _threads_for

    z = x[:, 2]
    pos = x / RADIUS
    b = np.ones(len(x))
    if wall:
        pos[:, 2] = np.maximum(z, RADIUS) / RADIUS
        b = np.clip(z / RADIUS, 0.0, 1.0)
    with _threads_for(len(x) ** 2 // 2):
        u = straightforward_apply(pos, b, f, wall)
    return u / (6.0 * math.pi * VISCOSITY * RADIUS)


# ---------------------------------------------------------------------------
def configuration(n, wall, rng, volume_fraction=0.1):
    """n beads at the given volume fraction in a cube; with a wall, the
    heights start at 0.5a, so some beads overlap the wall (damped)."""
    side = (n * 4.0 / 3.0 * math.pi * RADIUS**3 / volume_fraction) ** (1.0 / 3.0)
    x = rng.uniform(0.0, side, size=(n, 3))
    if wall:
        x[:, 2] = rng.uniform(0.5 * RADIUS, side, size=n)
    return x


def main(argv=None):
    parser = make_parser(__doc__.splitlines()[0])
    parser.set_defaults(sizes=[256, 1000, 4000])
    args = parser.parse_args(argv)
    platforms = args.platform or available_platforms()
    for name in platforms:
        get_platform(name)  # fail early on an unknown platform
    bench = Benchmark(warmup=args.warmup, repeat=args.repeat, quiet=args.json_only)
    bench.note(f"machine: {machine_info()}")
    bench.note(f"platforms: {platforms}; reference timed only for N <= {REFERENCE_MAX_N} "
               "(it builds the dense 3N x 3N matrix)")
    rng = np.random.default_rng(2024)

    summary = []
    for model_cls, wall in ((RPY, False), (RPYWall, True)):
        label = model_cls.__name__
        for n in args.sizes:
            x = configuration(n, wall, rng)
            f = rng.normal(size=(n, 3))
            row = {"model": label, "n": n}
            results = {}
            for name in platforms:
                if name == "reference" and n > REFERENCE_MAX_N:
                    bench.note(f"{label} N={n}: reference skipped (dense matrix, N > "
                               f"{REFERENCE_MAX_N})")
                    continue
                model = model_cls(RADIUS, VISCOSITY, platform=name)
                model.apply(x, f)  # compile / warm caches outside the timing
                rep = args.repeat if name != "reference" or n < 1000 else min(args.repeat, 3)
                old = bench.repeat
                bench.repeat = rep
                res = bench.run(f"apply {label}", lambda m=model: m.apply(x, f),
                                pairs=n * n, platform=name, n=n)
                bench.repeat = old
                results[name] = res["median_ms"]
            if "cpu" in platforms:
                u_cpu = model_cls(RADIUS, VISCOSITY, platform="cpu").apply(x, f)
                u_base = baseline_apply(x, f, wall)
                err = np.max(np.abs(u_cpu - u_base)) / np.max(np.abs(u_base))
                if err > 1e-10:
                    raise RuntimeError(f"baseline and cpu kernel disagree: {err:.2e}")
                res = bench.run(f"apply {label}", lambda: baseline_apply(x, f, wall),
                                pairs=n * n, platform="straightforward", n=n)
                results["straightforward"] = res["median_ms"]
            row.update({f"{k}_ms": v for k, v in results.items()})
            if "cpu" in results and "reference" in results:
                row["cpu_over_reference"] = results["cpu"] / results["reference"]
            if "cpu" in results and "straightforward" in results:
                row["speedup_vs_straightforward"] = results["straightforward"] / results["cpu"]
            summary.append(row)

    if not args.json_only:
        print("\nsummary (median ms; ratios from the same run)")
        head = f"{'model':<8s} {'N':>6s} {'cpu':>10s} {'reference':>10s} {'straightfwd':>12s}" \
               f" {'cpu/ref':>9s} {'speed-up':>9s}"
        print(head)
        for row in summary:
            def fmt(key, spec):
                return format(row[key], spec) if key in row else "-"
            print(f"{row['model']:<8s} {row['n']:>6d} {fmt('cpu_ms', '10.3f'):>10s} "
                  f"{fmt('reference_ms', '10.3f'):>10s} {fmt('straightforward_ms', '12.3f'):>12s} "
                  f"{fmt('cpu_over_reference', '9.4f'):>9s} "
                  f"{fmt('speedup_vs_straightforward', '9.2f'):>9s}")
    for row in summary:
        print("JSON " + __import__("json").dumps({"summary": row}, sort_keys=True))
    return summary


if __name__ == "__main__":
    main()
