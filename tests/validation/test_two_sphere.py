"""Exact two-sphere resistance (``openmm_hshake.two_sphere``) against independent references.

References used here, none of them the code under test:

* the shipped table itself (Wilson's reflection code for s ≥ 2.025, the
  near-field forms below), read here straight from the package data
  ``openmm_hshake/hydro/data/two_sphere_resistance/``, not through ``ts``;
* Stimson & Jeffery's (1926) series for X11A + X12A and Jeffery's (1915)
  series for X11C − X12C (``test_exact_two_sphere``), and the same-sense
  rotation series for X11C + X12C written out below;
* the package's RPY grand mobility (far apart the exact mobility tends to it);
* classical facts: the Oseen coupling 3/(2s), Reynolds' squeeze force, the
  symmetry of a dumb-bell, and that a rigid pair of touching spheres has a
  finite resistance (only relative motion at the gap is singular).
"""

import hashlib
import math
from importlib import resources
from pathlib import Path

import numpy as np
import pytest
from scipy.special import zeta

from openmm_hshake import RPY
from openmm_hshake.hydro import two_sphere as ts
from test_exact_two_sphere import jeffery_normal_rotation, stimson_jeffery

DATA = Path(str(resources.files("openmm_hshake.hydro") / "data" / "two_sphere_resistance"))
#: SHA-256 of the shipped ``equal_spheres.txt`` (λ = 1 rows of Townsend's table, unchanged).
TABLE_SHA256 = "0a543a1381305f4db0167527411fa93b29018787028762188c8562c624f2d80d"
NAMES = ts.SCALAR_NAMES
FIRST_EXACT = 2.025   # first table row from the exact solution


@pytest.fixture(scope="module")
def table():
    """(s, {name: values}) read from the shipped table."""
    data = np.loadtxt(DATA / "equal_spheres.txt", skiprows=1)
    own, pair = data[data[:, 2] == 0], data[data[:, 2] == 1]
    assert np.array_equal(own[:, 0], pair[:, 0])
    out = {}
    for col, fam in enumerate(("XA", "YA", "YB", "XC", "YC"), start=3):
        out[fam + "11"], out[fam + "12"] = own[:, col], pair[:, col]
    return own[:, 0], out


def co_rotation(s, n_max=400000):
    """X11C + X12C: two spheres spinning the same way about their line of centres.

    The mid-plane is then free of shear stress, so the images alternate in
    sign: Σ (−1)^{n+1} (sinh α / sinh nα)³ with cosh α = s/2.
    """
    alpha = math.acosh(s / 2.0)
    n = np.arange(1, n_max + 1, dtype=float)
    t = (math.sinh(alpha) / np.sinh(np.minimum(n * alpha, 700.0))) ** 3
    assert t[-1] < 1e-18
    return float(np.sum(t * np.where(n % 2 == 1, 1.0, -1.0)))


def rel(a, b):
    return abs(a / b - 1.0)


def frame(e):
    """Orthonormal t1, t2 perpendicular to e."""
    t1 = np.cross(e, [1.0, 0.0, 0.0] if abs(e[0]) < 0.9 else [0.0, 1.0, 0.0])
    t1 /= np.linalg.norm(t1)
    return t1, np.cross(e, t1)


def rigid_modes(e, s, a):
    """12×6 velocities [U1; U2; Ω1; Ω2] of a rigid pair: translations along e, t1, t2,
    then rotations about e, t1, t2 through the midpoint."""
    x1, x2 = -0.5 * s * a * e, 0.5 * s * a * e
    cols = []
    for d in (e, *frame(e)):
        cols.append(np.concatenate([d, d, 0 * d, 0 * d]))
    for w in (e, *frame(e)):
        cols.append(np.concatenate([np.cross(w, x1), np.cross(w, x2), w, w]))
    return np.array(cols).T


def unit(v):
    v = np.asarray(v, dtype=float)
    return v / np.linalg.norm(v)


# ---------------------------------------------------------------------------
# the data and the series behind the scalars
# ---------------------------------------------------------------------------
def test_shipped_table_is_unchanged_and_licensed():
    path = Path(str(ts._table_path()))
    assert path.is_file()
    assert path.resolve() == (DATA / "equal_spheres.txt").resolve()
    assert hashlib.sha256(path.read_bytes()).hexdigest() == TABLE_SHA256
    licence = (DATA / "LICENSE").read_text(encoding="utf-8")
    assert "MIT License" in licence and "2019 Adam K. Townsend" in licence
    readme = (DATA / "README.md").read_text(encoding="utf-8")
    for needle in ("Pecnut/stokesian-dynamics", "MIT", "λ ≠ 1", "Jeffrey & Onishi",
                   "6πηa", "Wilson"):
        assert needle in readme, needle


def test_series_coefficients_recomputed_and_oseen_terms():
    fresh = ts._jeffrey_onishi_coefficients(24)
    for fam, c in fresh.items():
        np.testing.assert_allclose(c, ts._FAR_COEFFICIENTS[fam][:25], rtol=1e-14, atol=1e-17)
    # isolated sphere (c0 = 1) and the Oseen coupling: X12A ≈ −3/(2s), Y12A ≈ −3/(4s)
    assert fresh["XA"][0] == fresh["YA"][0] == fresh["YC"][0] == 1.0
    assert fresh["XA"][1] * 2 == pytest.approx(1.5)
    assert fresh["YA"][1] * 2 == pytest.approx(0.75)


@pytest.mark.validate
def test_near_field_constants_and_all_coefficients_recomputed():
    """Regenerates the tabulated data from the Jeffrey–Onishi recurrences (~40 s)."""
    coeffs = ts._jeffrey_onishi_coefficients(100)
    for fam, c in ts._FAR_COEFFICIENTS.items():
        np.testing.assert_allclose(coeffs[fam][:len(c)], c, rtol=1e-14, atol=1e-17)
    constants = ts._near_field_constants(coeffs, terms=100)
    for name, value in constants.items():
        assert value == pytest.approx(ts._NEAR_CONSTANTS[name], rel=1e-13, abs=1e-15)


def test_near_field_forms_reproduce_the_table_rows(table):
    """Rows s ≤ 2.02 are the (corrected) Jeffrey–Onishi forms with the series cut at 100."""
    s, tab = table
    near = s < 2.021
    assert near.sum() == 11        # 2.00001 … 2.02, incl. 2.01 and 2.02
    forms = ts.near_field_resistance_scalars(s[near])
    for name in NAMES:
        np.testing.assert_allclose(forms[name], tab[name][near], rtol=1e-8, err_msg=name)


def test_table_rows_up_to_2_02_are_asymptotic_not_exact(table):
    """Why those rows are not used as spline knots: they miss the exact drag by O(s − 2)."""
    s, tab = table
    for sp, lo in ((2.01, 5e-4), (2.02, 1.2e-3)):
        i = int(np.argmin(abs(s - sp)))
        assert rel(tab["XA11"][i] + tab["XA12"][i], stimson_jeffery(sp)) > lo
    # the first exact row, by contrast, is off the forms by up to 1 % (Y^B_11)
    i = int(np.argmin(abs(s - FIRST_EXACT)))
    forms = ts.near_field_resistance_scalars(s[i])
    assert rel(forms["YB11"], tab["YB11"][i]) > 5e-3


def test_far_field_series_reproduce_the_table_rows(table):
    s, tab = table
    far = s >= 3.3
    series = ts.far_field_resistance_scalars(s[far])
    for name in NAMES:
        np.testing.assert_allclose(series[name], tab[name][far], rtol=1e-7, atol=1e-10,
                                   err_msg=name)


# ---------------------------------------------------------------------------
# the interpolant
# ---------------------------------------------------------------------------
def test_interpolant_passes_through_the_exact_rows(table):
    s, tab = table
    keep = s >= FIRST_EXACT - 1e-9
    got = ts.pair_resistance_scalars(s[keep])
    for name in NAMES:
        np.testing.assert_allclose(got[name], tab[name][keep], rtol=1e-12, err_msg=name)


def test_leave_one_out(table):
    """Drop one exact row, refit, predict it.

    Measured, relative to each function: < 1e-5 from s = 2.3 on (9.3e-6 at
    2.3, 2e-7 at 4); at 2.025–2.2, where the exact rows are 0.025–0.1 apart
    and dropping one doubles the gap, up to 5.5e-5 (the small pair functions
    X12C, Y12C; 1.8e-5 for X11A at 2.1).  Relative to the larger function of
    the same block (the size of the matrix entries): < 1.8e-5 below 2.3,
    < 5e-6 from 2.3.  At the full spacing the error is smaller (cubic:
    ~16×); the off-row checks against exact series below measure it.
    """
    s, tab = table
    keep = np.flatnonzero(s >= FIRST_EXACT - 1e-9)
    scale = {n: np.maximum(abs(tab[n[:2] + "11"]), abs(tab[n[:2] + "12"])) for n in NAMES}
    worst_own, worst_block = {}, {}
    for i in keep[:-1]:          # the last row anchors the far end
        rest = keep[keep != i]
        splines = ts._fit_remainders(s[rest], {n: tab[n][rest] for n in NAMES})
        pred = ts._interpolate(splines, s[i:i + 1])
        err = {n: abs(pred[n][0] - tab[n][i]) for n in NAMES}
        worst_own[s[i]] = max(err[n] / abs(tab[n][i]) for n in NAMES)
        worst_block[s[i]] = max(err[n] / scale[n][i] for n in NAMES)
    for sp in worst_own:
        assert worst_own[sp] < (1e-5 if sp >= 2.3 else 6e-5), (sp, worst_own[sp])
        assert worst_block[sp] < (5e-6 if sp >= 2.3 else 2e-5), (sp, worst_block[sp])


OFF_ROW = (2.0001, 2.001, 2.003, 2.007, 2.012, 2.017, 2.0225, 2.035, 2.075, 2.15,
           2.25, 2.45, 2.65, 3.05, 3.75, 4.25, 4.45, 5.0, 8.0)


@pytest.mark.parametrize("sp", OFF_ROW)
def test_interpolated_xa_sum_is_stimson_jeffery(sp):
    f = ts.pair_resistance_scalars(sp)
    # below 2.02 the error is the series truncation of the near-field constant
    # (1.9e-4 at contact, shared with the table), fading to 0 at the first exact row
    tol = 2.5e-4 if sp < 2.02 else 1.5e-5
    assert rel(f["XA11"] + f["XA12"], stimson_jeffery(sp, n_max=200000)) < tol


@pytest.mark.parametrize("sp", OFF_ROW)
def test_interpolated_xc_is_jeffery_rotation(sp):
    f = ts.pair_resistance_scalars(sp)
    assert rel(f["XC11"] - f["XC12"], jeffery_normal_rotation(sp / 2.0, n_max=200000)) < 3e-6
    assert rel(f["XC11"] + f["XC12"], co_rotation(sp)) < 3e-7


def test_interpolant_meets_far_field_series():
    """Between the rows from 3.3 on, and across the switch at s = 4.5."""
    mid = np.arange(3.35, 4.5, 0.1)
    a, b = ts.pair_resistance_scalars(mid), ts.far_field_resistance_scalars(mid)
    for name in NAMES:
        np.testing.assert_allclose(a[name], b[name], rtol=1e-7, atol=1e-10, err_msg=name)
    edge = ts.pair_resistance_scalars([4.5, np.nextafter(4.5, 5.0)])
    for name in NAMES:
        assert abs(edge[name][1] - edge[name][0]) < 1e-8 * abs(edge[name][0]), name


def test_below_the_table_the_near_field_forms_take_over():
    for xi in (1e-5, 1e-7, 1e-10):
        got = ts.pair_resistance_scalars(2.0 + xi)
        forms = ts.near_field_resistance_scalars(2.0 + xi)
        for name in NAMES:
            assert rel(got[name], forms[name]) < 3e-6 * xi / 1e-5, (xi, name)


def test_scalars_vectorised_and_out_of_range():
    s = np.array([[2.0001, 2.5], [4.5, 7.0]])
    grid = ts.pair_resistance_scalars(s)
    for name in NAMES:
        assert grid[name].shape == (2, 2)
        for idx in np.ndindex(2, 2):
            assert grid[name][idx] == ts.pair_resistance_scalars(s[idx])[name]
    for bad in (2.0, 1.5, [2.5, 1.99], np.nan, np.inf):
        with pytest.raises(ValueError):
            ts.pair_resistance_scalars(bad)
    # far away: no error, the exact series, tending to the isolated sphere
    far = ts.pair_resistance_scalars(1e3)
    assert far["XA11"] == pytest.approx(1.0, abs=1e-5)
    assert far["XA12"] * 1e3 == pytest.approx(-1.5, rel=1e-5)


# ---------------------------------------------------------------------------
# the 12×12 matrices
# ---------------------------------------------------------------------------
def test_resistance_is_symmetric_positive_definite(rng):
    s = np.concatenate([2.0 + np.logspace(-9, 0, 40), [3.3, 4.5, 4.6, 9.0, 30.0]])
    r = rng.normal(size=(s.size, 3))
    r *= (1.3 * s / np.linalg.norm(r, axis=1))[:, None]
    R = ts.pair_resistance(r, 1.3, 0.7)
    assert R.shape == (s.size, 12, 12)
    assert np.array_equal(R, np.swapaxes(R, 1, 2))
    assert np.all(np.linalg.eigvalsh(R)[:, 0] > 0.0)


def test_block_layout_and_swap_rules():
    """Sphere 1 at the origin, 2 on +z: the JO forms, element by element."""
    a, eta, s = 1.0, 1.0, 2.7
    R = ts.pair_resistance([0.0, 0.0, s * a], a, eta)
    f = ts.pair_resistance_scalars(s)
    fa, fb, fc = 6 * np.pi, 4 * np.pi, 8 * np.pi
    assert R[2, 2] == pytest.approx(fa * f["XA11"]) and R[0, 0] == pytest.approx(fa * f["YA11"])
    assert R[2, 5] == pytest.approx(fa * f["XA12"]) and R[0, 3] == pytest.approx(fa * f["YA12"])
    assert R[8, 8] == pytest.approx(fc * f["XC11"]) and R[6, 9] == pytest.approx(fc * f["YC12"])
    # torque_y on 1 from U_x of 1: Y^B_11 ε_yxz = −Y^B_11; on 2 the sign flips (e → −e)
    assert R[7, 0] == pytest.approx(-fb * f["YB11"]) and R[10, 3] == pytest.approx(fb * f["YB11"])
    assert R[7, 3] == pytest.approx(-fb * f["YB12"]) and R[10, 0] == pytest.approx(fb * f["YB12"])
    assert R[0, 7] == R[7, 0]


def test_far_apart_inverse_is_the_rpy_mobility():
    """inv(R) → RPY with an error O(s⁻⁴) (the first term RPY lacks)."""
    direction = unit([0.3, -0.5, 0.8])
    scaled_err = {}
    for s in (4.5, 9.0, 18.0):
        r = direction * s
        exact = np.linalg.inv(ts.pair_resistance(r, 1.0, 1.0))
        rpy = RPY(1.0, 1.0, platform="reference").matrix(np.array([np.zeros(3), r]),
                                                         rotation=True)
        scale = np.sqrt(np.outer(np.diag(rpy), np.diag(rpy)))
        err = np.abs(exact - rpy) / scale
        scaled_err[s] = err.max()
        if s == 4.5:
            big = np.abs(rpy) > 1e-3 * scale
            assert big.sum() == 72
            assert np.array_equal(np.sign(exact[big]), np.sign(rpy[big]))
            # the rotation–translation coupling (W from F; U from T is its transpose):
            # RPY has only the pair part, 1/(8πηr²); the exact one agrees to 2e-3 of
            # it and adds a self part of O(s⁻⁵), 0.2 % of it here
            wf, wf_rpy = exact[6:, :6], rpy[6:, :6]
            pair = np.abs(wf_rpy) > 1e-12
            assert pair.sum() == 12
            assert np.array_equal(np.sign(wf[pair]), np.sign(wf_rpy[pair]))
            assert np.abs(wf - wf_rpy).max() < 3e-3 * np.abs(wf_rpy).max()
            assert err.max() < 0.01
    for s, e in scaled_err.items():
        assert 2.0 < e * s**4 < 2.6, (s, e)


@pytest.mark.parametrize("direction", [[0.0, 0.0, 1.0], [0.36, -0.48, 0.8]])
def test_rigid_pair_motions(direction):
    """A rigid pair of (nearly) touching spheres: a dumb-bell.

    No translation–rotation coupling and no cross terms (its symmetry);
    finite as the gap closes, since the 1/ξ and ln(1/ξ) terms of A, B and C
    cancel only for the index-swap signs used; the two axial modes equal
    Stimson & Jeffery's drag and the co-rotation torque (1.5 ζ(3) at contact).
    """
    e = unit(direction)
    a, eta = 1.0, 1.0
    diag = {}
    for xi in (1e-1, 1e-3, 1e-5, 1e-7):
        s = 2.0 + xi
        V = rigid_modes(e, s, a)
        R = ts.pair_resistance(e * s * a, a, eta)
        G = V.T @ R @ V
        off = G - np.diag(np.diag(G))
        assert np.abs(off).max() < 1e-14 * np.abs(R).max(), xi   # round-off of the 1/ξ terms
        assert np.all(np.diag(G) > 0)
        diag[xi] = np.diag(G)
        if xi >= 1e-3:
            assert rel(G[0, 0], 12 * np.pi * eta * a * stimson_jeffery(s, n_max=200000)) < 2.5e-4
            assert rel(G[3, 3], 16 * np.pi * eta * a**3 * co_rotation(s)) < 3e-7
    # converging like O(ξ), where a log divergence would change G by O(1) per step
    np.testing.assert_allclose(diag[1e-5], diag[1e-3], rtol=1e-3)
    np.testing.assert_allclose(diag[1e-7], diag[1e-5], rtol=1e-5)
    # rotation about the axis: 2 (X11C + X12C) → 2 · (3/4) ζ(3)
    assert diag[1e-7][3] == pytest.approx(16 * np.pi * 0.75 * zeta(3.0), rel=1e-6)


def test_relative_motion_at_contact_is_reynolds_lubrication():
    """Squeeze: F = (3/2)πηa² V/h for equal spheres (reduced radius a/2)."""
    a, eta = 2.0, 0.5
    for xi in (1e-6, 1e-9):
        s = 2.0 + xi
        R = ts.pair_resistance([0.0, 0.0, s * a], a, eta)
        v = np.zeros(12)
        v[2], v[5] = 1.0, -1.0          # approach at relative speed 2
        force_on_fluid = (R @ v)[2]
        assert force_on_fluid == pytest.approx(1.5 * np.pi * eta * a**2 * 2.0 / (xi * a),
                                               rel=5 * xi * math.log(1 / xi) + 1e-9)


def test_overlap_handling_and_shapes():
    a, eta = 1.0, 1.0
    with pytest.raises(ValueError, match="min_gap"):
        ts.pair_resistance([[0.0, 0.0, 3.0], [0.0, 0.0, 1.9]], a, eta)
    with pytest.raises(ValueError):
        ts.pair_resistance([0.0, 0.0, 0.0], a, eta, min_gap=1e-5)
    with pytest.raises(ValueError):
        ts.pair_resistance([0.0, 0.0, 1.0], a, eta, min_gap=-1.0)
    with pytest.raises(ValueError):
        ts.pair_resistance(np.zeros((2, 2)), a, eta)
    clipped = ts.pair_resistance([[0.0, 1.0, 0.0], [0.0, 2.0, 0.0]], a, eta, min_gap=1e-5)
    at_gap = ts.pair_resistance([0.0, 2.00001, 0.0], a, eta)
    assert clipped.shape == (2, 12, 12) and at_gap.shape == (12, 12)
    np.testing.assert_allclose(clipped[0], at_gap, rtol=1e-13)
    np.testing.assert_allclose(clipped[1], at_gap, rtol=1e-13)
    # a pair that is not overlapping is left alone by min_gap
    np.testing.assert_array_equal(ts.pair_resistance([0.0, 3.0, 0.0], a, eta, min_gap=1e-5),
                                  ts.pair_resistance([0.0, 3.0, 0.0], a, eta))
    corr = ts.pair_lubrication_correction([0.0, 1.0, 0.0], a, eta, min_gap=1e-5)
    np.testing.assert_allclose(
        corr, ts.pair_lubrication_correction([0.0, 2.00001, 0.0], a, eta), rtol=1e-12)


def test_far_field_resistance_is_the_inverse_rpy():
    a, eta = 0.8, 1.7
    r = np.array([[0.4, 1.1, -2.0], [0.0, 1.0, 0.5]])   # the second pair overlaps
    Rff = ts.pair_far_field_resistance(r, a, eta)
    for k in range(2):
        M = RPY(a, eta, platform="reference").matrix(np.array([np.zeros(3), r[k]]),
                                                     rotation=True)
        np.testing.assert_allclose(Rff[k] @ M, np.eye(12), atol=1e-10)
        assert np.array_equal(Rff[k], Rff[k].T)


def test_lubrication_correction_symmetric_and_positive():
    """R_exact − R_ff for 2 < s ≤ 12: symmetric and, at every s sampled, positive definite.

    RPY under-resists every motion of the pair (it over-estimates the
    mobility), so nothing needs clipping.  The lowest eigenvalue, in units
    where each block is scaled by its Stokes factor, falls from 6.9e-3 near
    contact to 1.9e-5 at s = 4.5 (it vanishes like the correction far apart).
    """
    s = np.unique(np.concatenate([2.0 + np.logspace(-8, np.log10(2.5), 300),
                                  np.linspace(4.5, 12.0, 40)]))
    r = np.zeros((s.size, 3))
    r[:, 1] = s
    D = ts.pair_lubrication_correction(r, 1.0, 1.0)
    assert np.array_equal(D, np.swapaxes(D, 1, 2))
    stokes = np.sqrt(np.r_[np.full(6, 6 * np.pi), np.full(6, 8 * np.pi)])
    low = np.linalg.eigvalsh(D / np.outer(stokes, stokes))[:, 0]
    assert np.all(low > 0.0), s[low <= 0.0]
    assert low[s <= 4.5].min() == pytest.approx(1.93e-5, rel=0.05)
    assert low[0] == pytest.approx(6.94e-3, rel=0.01)
    # decays like s^-4
    d10, d20 = (np.abs(ts.pair_lubrication_correction([0.0, 0.0, x], 1.0, 1.0)).max()
                for x in (10.0, 20.0))
    assert 12.0 < d10 / d20 < 20.0


def test_quantities_are_converted():
    import openmm.unit as u
    from openmm_hshake import units
    a = 5.0 * u.nanometer
    eta = 1.0e-3 * u.pascal * u.second
    r = np.array([0.0, 0.0, 12.0]) * u.nanometer
    plain = ts.pair_resistance([0.0, 0.0, 12.0], 5.0, units.to_md(eta, units.VISCOSITY))
    np.testing.assert_allclose(ts.pair_resistance(r, a, eta), plain, rtol=1e-14)
