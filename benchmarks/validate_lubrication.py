"""The lubricated mobilities against exact solutions and the paper: the figures of
``docs/validation.md`` (section "Lubrication").

Prints

1. straight chains of N = 2 … 30 equal spheres moving along their axis at
   surface gaps 0.001, 0.01, 0.1, 0.2 D in unbounded fluid: the relative error
   of the per-bead friction against the exact collocation solution
   (``tests/axisymmetric_oracle.py``) for RPY, for the lubricated model with
   FT-level pair terms only (``stresslets=False``, cut-offs 2.05 and 3 a) and
   for the default lubricated model (FTS far field, pair terms below 3 a);
2. Kutteh's Tables IV and V from Eq. 62 with RPYWall and LubricatedRPYWall,
   next to the paper;
3. an isolated pair (s' = 2.2 … 4.5) and one sphere at a wall (δ = 1e-6 … 10):
   the largest relative difference of the lubricated mobility from the exact
   one.

    python benchmarks/validate_lubrication.py
"""

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from axisymmetric_oracle import axial_chain_friction  # noqa: E402

from openmm_hshake import RPY, LubricatedRPY, LubricatedRPYWall, RPYWall  # noqa: E402
from openmm_hshake.hydro import sphere_wall, two_sphere  # noqa: E402
from openmm_hshake.analysis import friction_eq62  # noqa: E402
from openmm_hshake.studies.paper.data import PAPER_TABLE_IV, PAPER_TABLE_V  # noqa: E402

MU0 = 1.0 / (6.0 * np.pi)


def chain_friction(model, n, gap):
    x = np.zeros((n, 3))
    x[:, 2] = 2.0 * (1.0 + gap) * np.arange(n)
    e = np.zeros(3 * n)
    e[2::3] = 1.0
    return e @ np.linalg.solve(model.matrix(x), e) / n * MU0


def chains():
    models = {"RPY": RPY(1.0, 1.0),
              "FT pairs < 2.05a": LubricatedRPY(1.0, 1.0, pair_cutoff=2.05, stresslets=False),
              "FT pairs < 3a": LubricatedRPY(1.0, 1.0, pair_cutoff=3.0, stresslets=False),
              "FTS + pairs < 3a": LubricatedRPY(1.0, 1.0)}
    print("1. axial chains: per-bead friction, relative error against the exact solution (%)")
    print(f"{'gap/D':>6} {'N':>3} {'exact':>10} " + " ".join(f"{k:>17}" for k in models))
    worst = dict.fromkeys(models, 0.0)
    for gap in (0.001, 0.01, 0.1, 0.2):
        for n in (2, 3, 5, 10, 15, 20, 25, 30):
            exact = axial_chain_friction(n, gap)
            errs = {k: 100.0 * (chain_friction(m, n, gap) / exact - 1.0) for k, m in models.items()}
            for k, v in errs.items():
                worst[k] = max(worst[k], abs(v))
            print(f"{gap:>6g} {n:>3} {exact:>10.6f} " + " ".join(f"{v:>+17.3f}" for v in errs.values()))
    print("largest |error| (%): " + ", ".join(f"{k}: {v:.2f}" for k, v in worst.items()))


def tables():
    print("\n2. Tables IV and V, Eq. 62 (C = F/(3πηDU)), against the paper")
    print(f"{'table':>5} {'N':>3} {'paper':>9} {'RPYWall':>9} {'diff %':>8} {'lubricated':>10} "
          f"{'diff %':>8}")
    for name, paper in (("IV", PAPER_TABLE_IV), ("V", PAPER_TABLE_V)):
        for n, row in paper.items():
            length = n + 0.1 * (n - 1)
            x = np.zeros((n, 3))
            x[:, 0] = 1.1 * np.arange(n)
            x[:, 2] = (0.5 + 1e-6) if name == "IV" else 10.0 * length
            c_rpb = friction_eq62(RPYWall(0.5, 1.0), x, 1.0, 1.0)
            c_lub = friction_eq62(LubricatedRPYWall(0.5, 1.0), x, 1.0, 1.0)
            print(f"{name:>5} {n:>3} {row['C']:>9.4f} {c_rpb:>9.4f} "
                  f"{100 * (c_rpb / row['C'] - 1):>+8.2f} {c_lub:>10.4f} "
                  f"{100 * (c_lub / row['C'] - 1):>+8.2f}")


def exactness():
    print("\n3. exact by construction: largest |M − M_exact| / max|M_exact|")
    for s in (2.0001, 2.2, 2.9, 3.01, 3.5, 4.5):
        x = np.array([[0.0, 0.0, 0.0], [s, 0.0, 0.0]])
        m = LubricatedRPY(1.0, 1.0).matrix(x, rotation=True)
        exact = np.linalg.inv(two_sphere.pair_resistance(x[1] - x[0], 1.0, 1.0))
        rpy = RPY(1.0, 1.0).matrix(x, rotation=True)
        scale = np.abs(exact).max()
        print(f"   pair s' = {s:<7g} lubricated {np.abs(m - exact).max() / scale:.2e}   "
              f"RPY {np.abs(rpy - exact).max() / scale:.2e}")
    for delta in (1e-6, 1e-3, 0.1, 1.0, 10.0):
        x = np.array([[0.0, 0.0, 1.0 + delta]])
        m = LubricatedRPYWall(1.0, 1.0).matrix(x, rotation=True)
        exact = np.linalg.inv(sphere_wall.wall_resistance_matrix([1.0 + delta], 1.0, 1.0,
                                                                 series=True)[0])
        diag = np.abs(np.diag(m) / np.diag(exact) - 1.0).max()
        rpb = RPYWall(1.0, 1.0).matrix(x, rotation=True)
        print(f"   wall δ = {delta:<6g} lubricated: largest relative error of the six "
              f"mobilities {diag:.2e};  RPB: normal {rpb[2, 2] / exact[2, 2]:.4g}×, "
              f"parallel {rpb[0, 0] / exact[0, 0]:.4g}× exact")


if __name__ == "__main__":
    chains()
    tables()
    exactness()
