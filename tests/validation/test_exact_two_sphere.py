"""The exact two-sphere resistance table, and how far RPY is from it.

Pins the cheap claims of ``docs/validation.md`` (numbers printed by
``benchmarks/validate_mobility.py``):

* the table's X11A + X12A is Stimson & Jeffery's (1926) drag of two spheres
  moving along their line of centres, computed here from its series;
* the table's X11C − X12C is Jeffery's (1915) torque on a sphere rotating
  about the normal of a plane wall at h = s'/2 (the same azimuthal flow);
* inverting the table gives the exact torque-free translational mobility,
  which tends to RPY far apart and differs from it by the stated per cent
  near contact.

The inversion here uses the reduced axial (2×2) and transverse (4×4)
systems, independently of the script's full 12×12 inversion.

The table (Pecnut/stokesian-dynamics, MIT) ships with the package in
``openmm_hshake/hydro/data/two_sphere_resistance/`` (provenance: the README
there).
"""

import math
from importlib import resources
from pathlib import Path

import numpy as np
import pytest

from openmm_hshake import RPY
from openmm_hshake.analysis import friction_eq62

TABLE = Path(str(resources.files("openmm_hshake.hydro") / "data" / "two_sphere_resistance"
                 / "equal_spheres.txt"))


@pytest.fixture(scope="module")
def table():
    """{s': (self row, pair row)} with XA, YA, YB, XC, YC in Jeffrey–Onishi notation."""
    data = np.loadtxt(TABLE, skiprows=1)
    names = ("XA", "YA", "YB", "XC", "YC")
    out = {}
    for row in data:
        s, gamma = round(float(row[0]), 6), int(row[2])
        out.setdefault(s, [None, None])[gamma] = dict(zip(names, row[3:8]))
    return out


# ---------------------------------------------------------------------------
# classical series (vectorised over n)
# ---------------------------------------------------------------------------
def stimson_jeffery(sp, n_max=20000, variant="sinh"):
    """λ = (4/3) sinh α Σ n(n+1)/((2n−1)(2n+3)) [1 − (4 sinh²((n+½)α) − (2n+1)² sinh²α)
    / (2 sinh((2n+1)α) + (2n+1) sinh 2α)], cosh α = s'/2; ``variant="cosh"`` puts cosh² in the
    numerator instead (the misprint this test rules out)."""
    alpha = math.acosh(sp / 2.0)
    n = np.arange(1, n_max + 1, dtype=float)
    m = 2.0 * n + 1.0
    x = np.minimum(m * alpha, 700.0)
    q = np.exp(-x)
    # both sides divided by e^{mα}
    if variant == "sinh":
        num = np.expm1(-x) ** 2 - m * m * math.sinh(alpha) ** 2 * q
    else:
        num = (1.0 + q) ** 2 - m * m * math.sinh(alpha) ** 2 * q
    den = 1.0 - q * q + m * math.sinh(2.0 * alpha) * q
    terms = n * (n + 1) / ((2 * n - 1) * (2 * n + 3)) * (den - num) / den
    assert abs(terms[-1]) < 1e-15 * abs(terms.sum())
    return 4.0 / 3.0 * math.sinh(alpha) * terms.sum()


def jeffery_normal_rotation(h, n_max=20000):
    """T/(8πηa³Ω) = Σ_{n≥1} (sinh α / sinh nα)³, cosh α = h/a."""
    alpha = math.acosh(h)
    n = np.arange(1, n_max + 1, dtype=float)
    x = np.minimum(n * alpha, 700.0)
    terms = (math.sinh(alpha) / np.sinh(x)) ** 3
    assert terms[-1] < 1e-15
    return terms.sum()


# ---------------------------------------------------------------------------
# exact mobility from the table: axial 2×2 and transverse 4×4 systems
# ---------------------------------------------------------------------------
def exact_mobility(table, sp):
    """x11a, x12a, y11a, y12a (units of 1/(6πηa)) of the torque-free translational mobility.

    Axial: [[X11A, X12A], [X12A, X11A]] in units of 6πηa, no rotation coupling.
    Transverse (motion along x, d = z, rotation about y): unknowns
    (U1, U2, Ω1, Ω2) with B_yx^{αβ} = −4π Y^B_αβ, Y^B_21 = −Y^B_12, Y^B_22 = −Y^B_11.
    """
    own, pair = table[round(sp, 6)]
    xa = np.array([[own["XA"], pair["XA"]], [pair["XA"], own["XA"]]])
    mx = np.linalg.inv(xa)
    yb = np.array([[own["YB"], pair["YB"]], [-pair["YB"], -own["YB"]]])
    r = np.zeros((4, 4))
    r[:2, :2] = 6 * math.pi * np.array([[own["YA"], pair["YA"]], [pair["YA"], own["YA"]]])
    r[2:, 2:] = 8 * math.pi * np.array([[own["YC"], pair["YC"]], [pair["YC"], own["YC"]]])
    r[2:, :2] = -4 * math.pi * yb          # torque on α from translation of β
    r[:2, 2:] = r[2:, :2].T
    my = 6 * math.pi * np.linalg.inv(r)[:2, :2]
    return {"x11a": mx[0, 0], "x12a": mx[0, 1], "y11a": my[0, 0], "y12a": my[0, 1]}


def rpy_mobility(sp):
    uf = 6 * math.pi * RPY(1.0, 1.0, platform="reference").matrix([[0.0, 0.0, 0.0], [0.0, 0.0, sp]])
    return {"x11a": uf[2, 2], "x12a": uf[2, 5], "y11a": uf[0, 0], "y12a": uf[0, 3]}


def rpy_error_percent(table, sp):
    ex, rp = exact_mobility(table, sp), rpy_mobility(sp)
    return {k: 100.0 * (rp[k] - ex[k]) / ex[k] for k in ex}


# ---------------------------------------------------------------------------
# the classical series themselves
# ---------------------------------------------------------------------------
def test_stimson_jeffery_limits():
    # far apart each sphere moves in the other's Stokeslet: λ = 1 − 3/(2s') + O(s'^-2)
    for sp in (1e3, 1e4):
        assert (stimson_jeffery(sp) - 1.0) * sp == pytest.approx(-1.5, abs=3.0 / sp)
    # touching spheres: the classical 0.645
    assert stimson_jeffery(2.00001, n_max=20000) == pytest.approx(0.6451, abs=1e-4)


def test_jeffery_rotation_limits():
    assert jeffery_normal_rotation(1.0 + 1e-6) == pytest.approx(1.2020569, abs=1e-3)  # ζ(3)
    h = 100.0
    assert (jeffery_normal_rotation(h) - 1.0) * h**3 == pytest.approx(1.0 / 8.0, rel=1e-3)


# ---------------------------------------------------------------------------
# the table against the series
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("sp", [2.025, 2.05, 2.1, 2.5, 3.0, 4.0, 4.5])
def test_table_xa_sum_is_stimson_jeffery(table, sp):
    own, pair = table[sp]
    assert own["XA"] + pair["XA"] == pytest.approx(stimson_jeffery(sp), rel=2e-7)


def test_cosh_variant_of_the_series_does_not_match(table):
    own, pair = table[3.0]
    assert abs(stimson_jeffery(3.0, variant="cosh") / (own["XA"] + pair["XA"]) - 1.0) > 0.1


@pytest.mark.parametrize("sp", [2.00001, 2.001, 2.01, 2.02])
def test_table_near_field_rows_match_stimson_jeffery_to_0p2_percent(table, sp):
    own, pair = table[sp]
    assert own["XA"] + pair["XA"] == pytest.approx(stimson_jeffery(sp), rel=2e-3)


@pytest.mark.parametrize("sp", [2.025, 2.5, 3.0, 4.5])
def test_table_xc_difference_is_jeffery_wall_rotation(table, sp):
    own, pair = table[sp]
    assert own["XC"] - pair["XC"] == pytest.approx(jeffery_normal_rotation(sp / 2.0), rel=1e-7)


# ---------------------------------------------------------------------------
# exact mobility against RPY
# ---------------------------------------------------------------------------
def test_exact_mobility_tends_to_rpy_far_apart(table):
    err = rpy_error_percent(table, 4.5)
    assert err["x11a"] == pytest.approx(0.852, abs=0.005)
    assert err["x12a"] == pytest.approx(-0.151, abs=0.002)
    assert err["y11a"] == pytest.approx(0.0137, abs=0.0005)
    assert abs(err["y12a"]) < 1e-3
    # leading far-field difference of the self term: x11a = 1 − 15/(4 s'^4) + O(s'^-6)
    coef = [(exact_mobility(table, s)["x11a"] - 1.0) * s**4 for s in (3.5, 4.0, 4.5)]
    assert coef[0] > coef[1] > coef[2] > -15.0 / 4.0
    assert coef[2] == pytest.approx(-15.0 / 4.0, rel=0.1)


def test_rpy_error_near_contact(table):
    err = rpy_error_percent(table, 2.00001)
    assert err["x11a"] == pytest.approx(29.04, abs=0.05)
    assert err["x12a"] == pytest.approx(-19.35, abs=0.05)
    assert err["y11a"] == pytest.approx(8.82, abs=0.05)
    assert err["y12a"] == pytest.approx(-8.02, abs=0.05)
    # relative motion along the line of centres: exact ~ 2ξ (lubrication), RPY stays 3/8
    ex = exact_mobility(table, 2.00001)
    assert ex["x11a"] - ex["x12a"] == pytest.approx(2e-5, rel=0.01)
    rp = rpy_mobility(2.00001)
    assert rp["x11a"] - rp["x12a"] == pytest.approx(0.375, rel=1e-4)


def test_two_sphere_chain_friction_rpy_vs_exact():
    """Two spheres 0.1 D apart moving along their axis: RPY's C is 4.08 % below Stimson–Jeffery."""
    c_rpy = friction_eq62(RPY(0.5, 1.0, platform="reference"), [[0.0, 0.0, 0.0], [1.1, 0.0, 0.0]])
    c_exact = 2.0 * stimson_jeffery(2.2)
    assert 100 * (c_rpy / c_exact - 1) == pytest.approx(-4.08, abs=0.01)
