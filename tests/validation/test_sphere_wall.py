"""Resistance functions of one sphere above a no-slip wall (sphere_wall).

Every check compares with something the module does not compute itself:
published table values (Brenner 1961; O'Neill 1964, Dean & O'Neill 1963 as
tabulated by Goldman, Cox & Brenner 1967a), the analytic lubrication and
far-field (method of reflections) forms, the reciprocal theorem, and the
package's Rotne–Prager–Blake mobility far from the wall.  The table against
the direct series (its accuracy claim) is the one check of the module against
a slower path of its own.

Units: f_perp, f_tt in 6πηaU; f_tr in 6πηa²Ω; t_tt in 8πηa²U; t_rr, t_perp in
8πηa³Ω.  δ = h/a − 1; s = a/h; cosh α = h/a.
"""

import math
import time

import numpy as np
import pytest

from openmm_hshake import RPYWall
from openmm_hshake.hydro.sphere_wall import (DELTA_NEAR, WallResistance, near_contact_forms,
                                       wall_resistance_functions, wall_resistance_matrix,
                                       wall_resistance_series)

ZETA3 = 1.2020569031595942

#: dense grid of gaps for the matrix properties
GRID = np.logspace(-6, 3, 361)


def functions(delta):
    return np.array(wall_resistance_functions(delta))


# ---------------------------------------------------------------------------
# f_perp: Brenner (1961), Cox & Brenner (1967), Lorentz
# ---------------------------------------------------------------------------
# Brenner (1961), his table of λ = F/(6πηaU) against α (h/a = cosh α), 4 decimals.
BRENNER_TABLE = [(0.5, 9.2518), (1.0, 3.0361), (1.5, 1.8375), (2.0, 1.4129),
                 (2.5, 1.2220), (3.0, 1.1252)]


@pytest.mark.parametrize("alpha, lam", BRENNER_TABLE)
def test_f_perp_brenner_table(alpha, lam):
    r = wall_resistance_functions(math.cosh(alpha) - 1.0)
    assert abs(float(r.f_perp) - lam) < 6e-5


@pytest.mark.parametrize("delta", [1e-4, 1e-5, 1e-6])
def test_f_perp_cox_brenner(delta):
    # 1/δ − (1/5) ln δ + 0.9713 (Cox & Brenner 1967), next term O(δ ln δ)
    f = float(wall_resistance_functions(delta).f_perp)
    cb = 1.0 / delta - 0.2 * math.log(delta) + 0.9713
    assert abs(f - cb) < 1e-4 + 0.1 * delta * abs(math.log(delta))


@pytest.mark.parametrize("h", [1e2, 1e3, 1e4, 1e6])
def test_f_perp_lorentz_far(h):
    # f_perp = 1 + (9/8) s + (81/64) s² + O(s³)
    s = 1.0 / h
    f = float(wall_resistance_functions(h - 1.0).f_perp)
    assert abs((f - 1.0) / s - 9.0 / 8.0 - 81.0 / 64.0 * s) < 1.0 * s * s + 1e-9 / s


# ---------------------------------------------------------------------------
# parallel motions: O'Neill (1964), Dean & O'Neill (1963), tabulated by
# Goldman, Cox & Brenner (1967a), their table of exact values (4 decimals)
# ---------------------------------------------------------------------------
# α, f_tt, t_tt, f_tr, t_rr   (None: below the table's resolution)
GCB_TABLE = [
    (3.0, 1.0591, None, None, 1.0003),
    (2.0, 1.1738, 0.0004, 0.0006, 1.0059),
    (1.0, 1.5675, 0.0146, 0.0195, 1.0998),
    (0.5, 2.1515, 0.0737, 0.0983, 1.3877),
    (0.3, 2.6475, 0.1455, 0.1940, 1.6996),
    (0.1, 3.7863, 0.3419, 0.4558, 2.5056),
]


@pytest.mark.parametrize("alpha, f_tt, t_tt, f_tr, t_rr", GCB_TABLE)
def test_parallel_published_table(alpha, f_tt, t_tt, f_tr, t_rr):
    r = wall_resistance_functions(math.cosh(alpha) - 1.0)
    for name, ref in (("f_tt", f_tt), ("t_tt", t_tt), ("f_tr", f_tr), ("t_rr", t_rr)):
        if ref is not None:
            assert abs(float(getattr(r, name)) - ref) < 6e-5, name


@pytest.mark.parametrize("name, slope", [("f_tt", -8 / 15), ("t_tt", -1 / 10),
                                         ("f_tr", -2 / 15), ("t_rr", -2 / 5)])
def test_parallel_lubrication_slopes(name, slope):
    # d f / d ln δ → the lubrication coefficient; the O(δ ln δ) rest is < 1e-4 here
    d1, d2 = 1e-6, 1e-5
    f1 = float(getattr(wall_resistance_functions(d1), name))
    f2 = float(getattr(wall_resistance_functions(d2), name))
    assert abs((f2 - f1) / math.log(d2 / d1) - slope) < 1e-4


@pytest.mark.parametrize("delta", [1e-4, 1e-5, 1e-6])
def test_f_tt_oneill_stewartson(delta):
    # f_tt = −(8/15) ln δ + 0.9543 + O(δ ln δ) (O'Neill & Stewartson 1967)
    f = float(wall_resistance_functions(delta).f_tt)
    ref = -8.0 / 15.0 * math.log(delta) + 0.9543
    assert abs(f - ref) < 1e-4 + 0.2 * delta * abs(math.log(delta))


@pytest.mark.parametrize("delta", [1e-4, 1e-5, 1e-6])
def test_parallel_gcb_near_contact_forms(delta):
    # Goldman, Cox & Brenner's near-contact forms.  Their constants were matched
    # to the exact values of the time and are good to about 1e-2 only (see
    # near_contact_forms); the log terms are exact.
    r = wall_resistance_functions(delta)
    ln = math.log(delta)
    refs = {"f_tt": -8 / 15 * ln + 0.9588, "t_tt": -1 / 10 * ln - 0.1895,
            "f_tr": -2 / 15 * ln - 0.2526, "t_rr": -2 / 5 * ln + 0.3817}
    for name, ref in refs.items():
        assert abs(float(getattr(r, name)) - ref) < 1.2e-2, name


def test_parallel_faxen_far_field():
    # method of reflections at h = 10a: Faxén's f_tt; t_rr = 1 + (5/16) s³;
    # t_tt = (3/32) s⁴ (1 − (3/8) s), f_tr = (1/8) s⁴ (1 − (3/8) s)
    h = 10.0
    s = 1.0 / h
    r = wall_resistance_functions(h - 1.0)
    faxen = 1.0 / (1.0 - 9 / 16 * s + 1 / 8 * s**3 - 45 / 256 * s**4 - 1 / 16 * s**5)
    assert abs(float(r.f_tt) / faxen - 1.0) < 2.0 * s**6
    assert abs(float(r.t_rr) - 1.0 - 5 / 16 * s**3) < 0.5 * s**6
    assert abs(float(r.t_tt) / (3 / 32 * s**4 * (1 - 3 / 8 * s)) - 1.0) < 0.3 * s**2
    assert abs(float(r.f_tr) / (1 / 8 * s**4 * (1 - 3 / 8 * s)) - 1.0) < 0.3 * s**2


def test_stokes_limits():
    r = wall_resistance_functions([1e5, 1e8, 1e12])
    assert np.allclose(r.f_perp, 1.0, atol=2e-5) and np.allclose(r.f_tt, 1.0, atol=1e-5)
    assert np.allclose(r.t_rr, 1.0, atol=1e-14) and np.allclose(r.t_perp, 1.0, atol=1e-14)
    assert np.all(r.t_tt < 1e-20) and np.all(r.f_tr < 1e-20)
    assert np.all(r.t_tt >= 0.0)


# ---------------------------------------------------------------------------
# t_perp: Jeffery (1915)
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("delta", [1e-4, 1e-5, 1e-6])
def test_t_perp_contact_zeta3(delta):
    # sinh³α Σ csch³ nα → ζ(3); the correction is (δ/2) ln δ + O(δ)
    t = float(wall_resistance_functions(delta).t_perp)
    assert abs(t - ZETA3) < delta * (0.5 * abs(math.log(delta)) + 1.0)
    assert t < ZETA3


@pytest.mark.parametrize("h", [5.0, 10.0, 100.0])
def test_t_perp_far(h):
    # 1 + s³/8 (the n = 2 term of Jeffery's sum exactly) + O(s⁶)
    s = 1.0 / h
    t = float(wall_resistance_functions(h - 1.0).t_perp)
    assert abs(t - 1.0 - s**3 / 8.0) < s**6 / 32.0


# ---------------------------------------------------------------------------
# reciprocal theorem, symmetry, positive definiteness
# ---------------------------------------------------------------------------
def test_reciprocal_theorem_couplings():
    # R symmetric: R_{Fx,Ωy} = R_{Ty,Ux}.  The first is 6πηa²·f_tr, the second
    # 8πηa²·t_tt (same sign), so f_tr = (8/6) t_tt = (4/3) t_tt.  The two come
    # from different problems (rotation / translation), so this is a check.
    exact = wall_resistance_series([1e-4, 0.01, 0.3, 2.0, 30.0, 500.0])
    assert np.allclose(exact.f_tr, 4.0 / 3.0 * exact.t_tt, rtol=1e-9, atol=0.0)
    tab = wall_resistance_functions(GRID)
    assert np.allclose(tab.f_tr, 4.0 / 3.0 * tab.t_tt, rtol=1e-7, atol=0.0)


def test_matrix_symmetric_positive_definite():
    a, eta = 0.37, 2.1
    R = wall_resistance_matrix(a * (1.0 + GRID), a, eta)
    assert R.shape == (GRID.size, 6, 6)
    assert np.array_equal(R, np.transpose(R, (0, 2, 1)))
    # scale rows/columns to O(1) before the eigenvalues
    scale = np.array([6 * math.pi * eta * a] * 3 + [8 * math.pi * eta * a**3] * 3)
    Rs = R / np.sqrt(np.outer(scale, scale))
    assert np.all(np.linalg.eigvalsh(Rs) > 0.0)
    # every coupling satisfies the strict 2×2 bound; the z motions decouple
    assert np.all(R[:, 0, 0] * R[:, 4, 4] > R[:, 0, 4] ** 2)
    assert np.all(R[:, 2, 3:] == 0.0) and np.all(R[:, 5, :5] == 0.0)


def _rpb_inverse(h, a, eta, model):
    M = model.matrix(np.array([[0.0, 0.0, h]]), rotation=True)
    R = np.linalg.inv(M)
    return 0.5 * (R + R.T)


@pytest.mark.parametrize("h_over_a", [5.0, 7.0, 10.0, 20.0, 50.0])
def test_matrix_matches_rpb_far_from_wall(h_over_a):
    """Inverse of the RPB self block vs R: signs equal, differences of the
    order of what RPB truncates.  Measured: parallel translation 0.18 s⁴
    (the −45/256 s⁴ of Faxén's series RPB lacks), normal translation
    0.53–0.83 s⁴ (−135/256 s⁴ in the exact normal mobility), rotation
    0.06 s⁶, coupling 0.10–0.11 s⁵ (relative −15/16 s); normalised by
    6πηa, 8πηa³ and √(6πηa·8πηa³)."""
    a, eta = 0.7, 1.3
    h = h_over_a * a
    s = 1.0 / h_over_a
    model = RPYWall(a, eta)
    R = wall_resistance_matrix([h], a, eta)[0]
    Rb = _rpb_inverse(h, a, eta, model)
    scale = np.array([6 * math.pi * eta * a] * 3 + [8 * math.pi * eta * a**3] * 3)
    D = (R - Rb) / np.sqrt(np.outer(scale, scale))
    # same zero pattern and signs (in particular of the tr coupling)
    big = np.abs(Rb) > 1e-12 * np.abs(Rb).max()
    assert np.array_equal(big, np.abs(R) > 1e-12 * np.abs(R).max())
    assert np.array_equal(np.sign(R[big]), np.sign(Rb[big]))
    assert R[0, 4] < 0.0 < R[1, 3]
    assert abs(D[0, 0]) < 0.25 * s**4 and abs(D[1, 1]) < 0.25 * s**4
    assert abs(D[2, 2]) < 1.0 * s**4
    assert abs(D[3, 3]) < 0.1 * s**6 and abs(D[5, 5]) < 0.01 * s**6
    assert abs(D[0, 4]) < 0.15 * s**5 and abs(D[1, 3]) < 0.15 * s**5
    off = D.copy()
    for i, j in ((0, 0), (1, 1), (2, 2), (3, 3), (4, 4), (5, 5), (0, 4), (4, 0), (1, 3), (3, 1)):
        off[i, j] = 0.0
    assert np.abs(off).max() < 1e-12


def test_lubrication_correction_positive_semidefinite():
    """ΔR = R_exact − inv(RPB self block) ⪰ 0 at every height of the grid."""
    a, eta = 1.0, 1.0
    model = RPYWall(a, eta)
    R = wall_resistance_matrix(a * (1.0 + GRID), a, eta)
    worst = np.inf
    for delta, Rk in zip(GRID, R):
        dR = Rk - _rpb_inverse(a * (1.0 + delta), a, eta, model)
        lam = np.linalg.eigvalsh(dR).min() / np.linalg.norm(Rk, 2)
        worst = min(worst, lam)
        assert lam >= -1e-12, f"ΔR not PSD at δ = {delta:.4g}: λ_min/‖R‖ = {lam:.3e}"
    assert worst >= -1e-12


# ---------------------------------------------------------------------------
# the table, the switch to the near-contact forms, speed, input checks
# ---------------------------------------------------------------------------
def test_table_against_direct_series():
    # off-grid points (the nodes are 0.1 apart in ln δ)
    rng = np.random.default_rng(7)
    delta = np.exp(rng.uniform(math.log(1e-6), math.log(2e3), 40))
    tab = functions(delta)
    exact = np.array(wall_resistance_series(delta))
    assert np.max(np.abs(tab / exact - 1.0)) < 1e-5


def test_switch_to_near_contact_forms_is_smooth():
    # the forms used below DELTA_NEAR and the series agree at the switch, and
    # so does the published leading-order form of f_tt
    d = DELTA_NEAR
    exact = np.array(wall_resistance_series(d))
    near = np.array(near_contact_forms(d))
    assert np.max(np.abs(near / exact - 1.0)) < 1e-4
    leading = -8.0 / 15.0 * math.log(d) + 0.9543
    assert abs(leading / exact[1] - 1.0) < 1e-4
    below, above = functions(d * (1 - 1e-9)), functions(d * (1 + 1e-9))
    assert np.max(np.abs(below / above - 1.0)) < 1e-8


def test_evaluation_speed():
    rng = np.random.default_rng(3)
    delta = 10.0 ** rng.uniform(-4, 2, 100_000)
    wall_resistance_functions(delta)          # build the table, compile
    best = min(_timed(wall_resistance_functions, delta) for _ in range(10))
    assert best < 0.010, f"best of 10: {best * 1e3:.2f} ms for 1e5 heights"


def _timed(fn, arg):
    t0 = time.perf_counter()
    fn(arg)
    return time.perf_counter() - t0


def test_numpy_fallback_matches_compiled(monkeypatch):
    # without numba the lookup runs in numpy; both must give the same numbers
    import openmm_hshake.hydro.sphere_wall as sw
    delta = np.logspace(-7, 6, 1301)   # table, near-contact and far-field ranges
    compiled = functions(delta)
    monkeypatch.setattr(sw, "_njit", None)  # _evaluate falls back to numpy
    assert np.allclose(functions(delta), compiled, rtol=1e-14, atol=0.0)


def test_shapes_and_input_checks():
    r = wall_resistance_functions(0.5)
    assert isinstance(r, WallResistance) and r.f_tt.shape == ()
    assert wall_resistance_functions(np.full((2, 3), 0.5)).t_rr.shape == (2, 3)
    for bad in (0.0, -1e-3, np.nan, np.inf, [0.1, 0.0]):
        with pytest.raises(ValueError):
            wall_resistance_functions(bad)
    with pytest.raises(ValueError):
        wall_resistance_matrix([2.0, 1.0], 1.0, 1.0)      # h = a: touching
    with pytest.raises(ValueError):
        wall_resistance_matrix([np.nan], 1.0, 1.0)
    with pytest.raises(ValueError):
        wall_resistance_matrix([2.0], -1.0, 1.0)
