"""The axisymmetric N-sphere oracle (``tests/axisymmetric_oracle.py``) against exact results.

Each check uses a reference that does not come from the oracle:

* one sphere: Stokes' drag 6πηaU;
* two spheres moving together: Stimson & Jeffery's (1926) bispherical series;
* two spheres moving apart: Brenner's (1961) series for a sphere moving
  normal to a free surface (the symmetry plane between two equal spheres
  moving with opposite velocities is a plane of zero normal velocity and
  zero shear stress);
* the tabulated two-sphere functions X11A, X12A
  (``openmm_hshake/hydro/data/two_sphere_resistance``);
* far apart: the far-field expansions x11a = 1 − 15/(4s⁴) + O(s⁻⁶),
  x12a = 3/(2s) − 1/s³ + O(s⁻⁷) of the mobility, and the Rotne–Prager
  (Oseen + Faxén) mobility of a widely spaced chain up to O(s⁻⁴);
* symmetry: reciprocal theorem (ζ = ζᵀ), mirror symmetry, positive definiteness.

Lengths in units of the radius a; s is the centre distance; the surface gap
in units of the diameter is (s − 2)/2.

Accuracy found (default ``tol = 1e-6``): the returned level is converged to
~1e-9 relative to the largest force (its error estimate, the change from the
previous level, is 10–100× pessimistic).  Against the series: agreement to
≤ 1e-12 at s ≥ 2.02 for both motions; at s = 2.002 (gap 0.001 D) to ≤ 1e-10
(together) and ~1e-9 (apart).

The table agrees with the oracle (and with both series) to ≤ 3e-8 only for
s' ≥ 2.4.  Below that the tabulated *pair difference* X11A − X12A is in
error — 7.6e-8 at 2.2, 3e-7 at 2.1, 1.6e-6 at 2.05, 7e-6 at 2.025 — and the
rows s' = 2.01, 2.02 are not reflection values, as the source claims, but the
near-field forms (the table's README says so; their X11A + X12A misses Stimson–Jeffery by 7e-4
and 1.6e-3; X11A is off by 4.4e-5 and 1.7e-4).  The tests below pin those
differences.

``--validate`` adds the slow cases (N = 30 at gap 0.001 D, the table's
near-contact asymptotic rows, the global least-squares comparison near
contact).
"""

import math
from functools import lru_cache
from importlib import resources
from pathlib import Path

import numpy as np
import pytest

from axisymmetric_oracle import (_solve_global, axial_chain_friction, axial_forces,
                                 axial_resistance)

TABLE = Path(str(resources.files("openmm_hshake.hydro") / "data" / "two_sphere_resistance"
                 / "equal_spheres.txt"))
SEPARATIONS = [2.002, 2.02, 2.2, 2.4, 3.0, 4.0, 6.0]
SIX_PI = 6.0 * math.pi


# ---------------------------------------------------------------------------
# independent references
# ---------------------------------------------------------------------------
def _bispherical_terms(s, n_max=20000):
    alpha = math.acosh(s / 2.0)
    n = np.arange(1, n_max + 1, dtype=float)
    m = 2.0 * n + 1.0
    q = np.exp(-np.minimum(m * alpha, 700.0))          # e^{−(2n+1)α}
    weight = n * (n + 1) / ((2 * n - 1) * (2 * n + 3))
    return alpha, m, q, weight


def stimson_jeffery(s):
    """λ of two equal spheres moving together along their line of centres.

    λ = (4/3) sinh α Σ n(n+1)/((2n−1)(2n+3)) [1 − (4 sinh²((n+½)α) − (2n+1)² sinh²α)
    / (2 sinh((2n+1)α) + (2n+1) sinh 2α)], cosh α = s/2.  The bracket is evaluated
    as q [2(1−q) + m sinh 2α + m² sinh²α] / [1 − q² + m q sinh 2α]
    (m = 2n+1, q = e^{−mα}), which has no cancellation.
    """
    alpha, m, q, weight = _bispherical_terms(s)
    sh, sh2 = math.sinh(alpha), math.sinh(2 * alpha)
    bracket = q * (2 * (1 - q) + m * sh2 + m * m * sh * sh) / (1 - q * q + m * q * sh2)
    terms = weight * bracket
    assert terms[-1] < 1e-18 * terms.sum()
    return 4.0 / 3.0 * sh * terms.sum()


def brenner_free_surface(s):
    """λ of two equal spheres moving apart (or together) with opposite velocities.

    Brenner (1961), sphere moving normal to a free surface at h = s/2:
    λ = (4/3) sinh α Σ n(n+1)/((2n−1)(2n+3)) [(4 cosh²((n+½)α) + (2n+1)² sinh²α)
    / (2 sinh((2n+1)α) − (2n+1) sinh 2α) − 1], cosh α = s/2; the bracket as
    q [2(1+q) + m sinh 2α + m² sinh²α] / [1 − q² − m q sinh 2α].
    """
    alpha, m, q, weight = _bispherical_terms(s)
    sh, sh2 = math.sinh(alpha), math.sinh(2 * alpha)
    den = 1 - q * q - m * q * sh2
    assert np.all(den > 0)
    terms = weight * q * (2 * (1 + q) + m * sh2 + m * m * sh * sh) / den
    assert terms[-1] < 1e-18 * terms.sum()
    return 4.0 / 3.0 * sh * terms.sum()


def test_reference_series_limits():
    # far apart: λ → 1 ∓ 3/(2s)
    for s in (1e3, 1e4):
        assert (stimson_jeffery(s) - 1) * s == pytest.approx(-1.5, abs=3.0 / s)
        assert (brenner_free_surface(s) - 1) * s == pytest.approx(1.5, abs=3.0 / s)
    # near contact: together → 0.6451 (touching chain of two); apart → lubrication 1/(2ξ)
    assert stimson_jeffery(2.00001) == pytest.approx(0.6451, abs=1e-4)
    xi = 1e-4
    assert brenner_free_surface(2 + xi) * 2 * xi == pytest.approx(1.0, rel=0.01)


@lru_cache(maxsize=None)
def pair(s, tol=1e-6):
    """(ζ / 6πηa, solution) of two unit spheres at centre distance ``s`` (cached)."""
    zeta, sol = axial_resistance([0.0, s], tol=tol, full_output=True)
    zeta = zeta / SIX_PI
    zeta.setflags(write=False)
    return zeta, sol


@pytest.fixture(scope="module")
def table():
    """{s': (X11A, X12A)} from the two-sphere table (units of 6πηa)."""
    data = np.loadtxt(TABLE, skiprows=1)
    out = {}
    for row in data:
        out.setdefault(round(float(row[0]), 6), [None, None])[int(row[2])] = float(row[3])
    return out


# ---------------------------------------------------------------------------
# one sphere
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("radius,viscosity", [(1.0, 1.0), (2.5, 0.3), (0.01, 7.0)])
def test_one_sphere_is_stokes_drag(radius, viscosity):
    zeta = axial_resistance([0.37], radius=radius, viscosity=viscosity)
    assert zeta.shape == (1, 1)
    assert zeta[0, 0] == pytest.approx(6 * math.pi * viscosity * radius, rel=1e-10)
    for order in (2, 5, 60):          # one sphere is exact at every order
        z = axial_resistance([0.0], radius=radius, viscosity=viscosity, order=order)
        assert z[0, 0] == pytest.approx(6 * math.pi * viscosity * radius, rel=1e-12)
    assert axial_chain_friction(1, 0.5) == pytest.approx(1.0, rel=1e-12)


# ---------------------------------------------------------------------------
# two spheres: both exact series
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("s", SEPARATIONS)
def test_two_spheres_together_is_stimson_jeffery(s):
    ref = stimson_jeffery(s)
    lam, sol = axial_chain_friction(2, (s - 2) / 2, full_output=True)
    assert lam == pytest.approx(ref, rel=3e-9)
    assert sol.error_estimate < 1e-6
    # the same from the resistance matrix
    zeta, _ = pair(s)
    assert zeta[0, 0] + zeta[0, 1] == pytest.approx(ref, rel=2e-8 * max(1.0, zeta[0, 0]))


@pytest.mark.parametrize("s", [2.2, 3.0])
def test_two_spheres_radius_and_viscosity_scale_out(s):
    zeta = axial_resistance([1.0, 1.0 + 1.7 * s], radius=1.7, viscosity=0.4) / (SIX_PI * 1.7 * 0.4)
    assert np.abs(zeta - pair(s)[0]).max() < 1e-12 * np.abs(zeta).max()


@pytest.mark.parametrize("s", SEPARATIONS)
def test_two_spheres_apart_is_brenner_free_surface(s):
    ref = brenner_free_surface(s)
    zeta, sol = pair(s)
    assert zeta[0, 0] - zeta[0, 1] == pytest.approx(ref, rel=2e-8)
    assert zeta[1, 1] - zeta[1, 0] == pytest.approx(ref, rel=2e-8)
    assert sol.error_estimate < 1e-6
    # relative motion converges like e^{−αM}, cosh α = s/2: M ≈ 20/α near contact
    alpha = math.acosh(s / 2)
    assert sol.order < max(40, 25 / alpha)


# ---------------------------------------------------------------------------
# two spheres: the tabulated resistance functions
# ---------------------------------------------------------------------------
def test_table_sign_convention(table):
    """F_1 = 6πηa (X11A U_1 + X12A U_2): X12A < 0 pulls a held sphere along."""
    x11, x12 = table[3.0]
    zeta, _ = pair(3.0)
    assert x12 < 0 and zeta[0, 1] < 0
    assert zeta[0, 1] == pytest.approx(x12, rel=1e-7)
    assert zeta[0, 0] == pytest.approx(x11, rel=1e-7)


@pytest.mark.parametrize("s", [2.4, 2.5, 2.7, 3.0, 3.3, 3.6, 4.0, 4.5])
def test_table_accurate_rows(table, s):
    x11, x12 = table[s]
    zeta, _ = pair(s)
    assert zeta[0, 0] == pytest.approx(x11, rel=5e-8)
    assert zeta[0, 1] == pytest.approx(x12, rel=5e-8)


@pytest.mark.parametrize("s,table_error", [(2.025, 7.2e-6), (2.05, 1.7e-6), (2.1, 3.7e-7),
                                           (2.2, 8.7e-8), (2.3, 5e-8)])
def test_table_rows_below_2p4_err_in_the_pair_difference(table, s, table_error):
    """Here the table's X11A − X12A is off; X11A + X12A (Stimson–Jeffery) is not."""
    x11, x12 = table[s]
    zeta, _ = pair(s, tol=1e-9)
    # the oracle is exact here: both series to 1e-9
    assert zeta[0, 0] - zeta[0, 1] == pytest.approx(brenner_free_surface(s), rel=1e-9)
    assert zeta[0, 0] + zeta[0, 1] == pytest.approx(stimson_jeffery(s), rel=1e-8)
    assert x11 + x12 == pytest.approx(stimson_jeffery(s), rel=2e-7)     # 9 printed digits
    dev = max(abs(zeta[0, 0] / x11 - 1), abs(zeta[0, 1] / x12 - 1))
    assert 0.3 * table_error < dev < 1.5 * table_error
    assert (x11 - x12) < brenner_free_surface(s)          # the table underestimates it


@pytest.mark.parametrize("s,dev11", [(2.01, 4.41e-5), (2.02, 1.698e-4)])
def test_table_rows_2p01_2p02_are_not_the_accurate_values(table, s, dev11):
    x11, x12 = table[s]
    zeta, _ = pair(s, tol=1e-9)
    assert zeta[0, 0] - zeta[0, 1] == pytest.approx(brenner_free_surface(s), rel=1e-9)
    assert zeta[0, 0] + zeta[0, 1] == pytest.approx(stimson_jeffery(s), rel=1e-8)
    assert zeta[0, 0] / x11 - 1 == pytest.approx(dev11, rel=0.01)
    assert abs((x11 + x12) / stimson_jeffery(s) - 1) > 5e-4


@pytest.mark.validate
@pytest.mark.parametrize("s,dev11", [(2.002, 1.56e-6), (2.005, 1.09e-5)])
def test_table_asymptotic_rows(table, s, dev11):
    """s' < 2.01: the table holds near-field asymptotic forms, accurate to ~1e-5 here."""
    x11, x12 = table[s]
    zeta, _ = pair(s)
    assert zeta[0, 0] - zeta[0, 1] == pytest.approx(brenner_free_surface(s), rel=1e-8)
    assert zeta[0, 0] / x11 - 1 == pytest.approx(dev11, rel=0.05)
    assert abs(zeta[0, 1] / x12 - 1) < 2e-5


# ---------------------------------------------------------------------------
# far apart
# ---------------------------------------------------------------------------
def test_far_apart_two_spheres():
    """Mobility x11a = 1 − 15/(4s⁴) + O(s⁻⁶), x12a = 3/(2s) − 1/s³ + O(s⁻⁷)."""
    rem11, rem12, rem_lam = [], [], []
    for s in (8.0, 16.0, 32.0, 64.0):
        mob = np.linalg.inv(axial_resistance([0.0, s], tol=1e-12) / SIX_PI)
        rem11.append(((mob[0, 0] - 1) * s**4 + 15 / 4) * s**2)
        rem12.append((mob[0, 1] - 3 / (2 * s) + 1 / s**3) * s**7)
        lam = axial_chain_friction(2, (s - 2) / 2, tol=1e-12)
        assert lam * (1 + 3 / (2 * s)) - 1 == pytest.approx(0, abs=3 / s**3)
        rem_lam.append((lam - 1 / (1 + 3 / (2 * s) - 1 / s**3 - 15 / (4 * s**4))) * s**6)
    for rem in (rem11, rem12, rem_lam):
        assert max(abs(r) for r in rem) < 25            # the stated orders of the remainders
        assert rem[-1] == pytest.approx(rem[-2], rel=0.02)   # ... which settle to constants


def test_far_apart_chain_tends_to_rotne_prager():
    """inv(ζ) − RP mobility (1 on the diagonal, 3/(2s) − 1/s³ off it) is O(s⁻⁴)."""
    shape = np.array([0.0, 1.0, 2.5, 3.2, 5.0])
    errors = []
    for scale in (10.0, 20.0, 40.0):
        z = shape * scale
        mob = np.linalg.inv(axial_resistance(z, tol=1e-12) / SIX_PI)
        d = np.abs(z[:, None] - z[None, :])
        np.fill_diagonal(d, 1.0)
        rp = 3 / (2 * d) - 1 / d**3
        np.fill_diagonal(rp, 1.0)
        errors.append(np.abs(mob - rp).max())
    assert errors[0] / errors[1] == pytest.approx(16, rel=0.05)
    assert errors[1] / errors[2] == pytest.approx(16, rel=0.02)


# ---------------------------------------------------------------------------
# symmetry
# ---------------------------------------------------------------------------
IRREGULAR = np.array([0.0, 2.3, 4.35, 7.9, 10.02, 12.1])


def test_reciprocity_mirror_and_positive_definite():
    zeta = axial_resistance(IRREGULAR)
    scale = np.abs(zeta).max()
    assert np.abs(zeta - zeta.T).max() < 1e-9 * scale            # reciprocal theorem
    assert np.linalg.eigvalsh(0.5 * (zeta + zeta.T)).min() > 0
    # z → −z maps U → −U, F → −F: the same matrix in the same labels
    assert np.abs(axial_resistance(-IRREGULAR) - zeta).max() < 1e-9 * scale
    # translation invariance and any input order
    perm = np.array([3, 0, 5, 1, 4, 2])
    moved = axial_resistance(IRREGULAR[perm] + 17.25)
    assert np.abs(moved - zeta[np.ix_(perm, perm)]).max() < 1e-9 * scale
    # every sphere of a co-moving group is held back; the off-diagonal terms pull along
    assert np.all(zeta @ np.ones(6) > 0)
    assert np.all(zeta[~np.eye(6, dtype=bool)] < 0)


@pytest.mark.parametrize("n,gap", [(5, 0.01), (12, 0.1), (30, 0.2)])
def test_regular_chain_end_to_end_symmetry(n, gap):
    zeta, sol = axial_resistance(np.arange(n) * 2 * (1 + gap), full_output=True)
    scale = np.abs(zeta).max()
    assert np.abs(zeta - zeta.T).max() < 1e-9 * scale
    assert np.abs(zeta - zeta[::-1, ::-1]).max() < 1e-9 * scale
    assert np.linalg.eigvalsh(zeta).min() > 0
    # the rigid-chain friction is 1ᵀζ1 / (N 6πηa)
    lam = axial_chain_friction(n, gap)
    assert zeta.sum() / (n * SIX_PI) == pytest.approx(lam, abs=1e-8 * scale / SIX_PI)
    assert sol.error_estimate < 1e-6


# ---------------------------------------------------------------------------
# convergence in the truncation order
# ---------------------------------------------------------------------------
def test_convergence_in_order():
    """Gap 0.01 D, spheres moving apart: geometric convergence towards Brenner's value."""
    s = 2.02
    ref = brenner_free_surface(s)
    orders = range(20, 201, 20)
    errors = []
    for m in orders:
        f = axial_forces([0.0, s], [1.0, -1.0], order=m).forces
        errors.append(abs(f[0] / SIX_PI / ref - 1))
    # measured: 0.48, 1.3e-2, 3.0e-4, 9.4e-6, 3.6e-7, 1.5e-8, 6.7e-10, 3.0e-11, 1.4e-12, 8.5e-14
    # every 20 orders gain more than a factor 15 once the gap is resolved (M ≳ 40)
    for e0, e1 in zip(errors[1:], errors[2:]):
        assert e1 < e0 / 15 or e1 < 1e-12
    assert errors[1] > 1e-3 and errors[-1] < 1e-12
    # the automatic choice: its estimate bounds the error it reports
    sol = axial_forces([0.0, s], [1.0, -1.0])
    err = abs(sol.forces[0] / SIX_PI / ref - 1)
    assert sol.error_estimate < 1e-6 and err < sol.error_estimate
    assert [m for m, _ in sol.history][-1] == sol.order


def test_projected_equals_global_least_squares():
    """The sphere-by-sphere projection and the global least-squares collocation agree."""
    z = [0.0, 2.2, 4.6]
    u = np.eye(3)
    glob = _solve_global(z, u, 40)
    proj = axial_resistance(z, order=40) / SIX_PI
    ref = axial_resistance(z) / SIX_PI
    assert np.abs(glob - ref).max() < 1e-8 * np.abs(ref).max()
    assert np.abs(proj - ref).max() < 1e-8 * np.abs(ref).max()


@pytest.mark.validate
def test_projected_equals_global_least_squares_near_contact():
    s = 2.02
    glob = _solve_global([0.0, s], [[1.0], [-1.0]], 200)[0, 0]
    assert glob == pytest.approx(brenner_free_surface(s), rel=1e-9)


def test_invalid_input():
    with pytest.raises(ValueError):
        axial_resistance([0.0, 2.0])              # touching
    with pytest.raises(ValueError):
        axial_resistance([0.0, 3.0, 1.5])         # overlapping after sorting
    with pytest.raises(ValueError):
        axial_chain_friction(3, 0.0)
    with pytest.raises(ValueError):
        axial_resistance([0.0, 3.0], order=1)


# ---------------------------------------------------------------------------
# long chains
# ---------------------------------------------------------------------------
def test_chain_friction_sanity():
    # decreasing with N (more shielding), increasing with the gap
    values = [axial_chain_friction(n, 0.1) for n in (2, 3, 5, 10)]
    assert all(a > b for a, b in zip(values, values[1:]))
    assert axial_chain_friction(5, 0.01) < axial_chain_friction(5, 0.1) < \
        axial_chain_friction(5, 0.2)
    assert axial_chain_friction(2, 0.1) == pytest.approx(stimson_jeffery(2.2), rel=1e-9)


@pytest.mark.validate
@pytest.mark.parametrize("gap", [0.001, 0.01])
def test_thirty_sphere_chain_near_contact(gap):
    n = 30
    zeta, sol = axial_resistance(np.arange(n) * 2 * (1 + gap), full_output=True)
    scale = np.abs(zeta).max()
    assert sol.error_estimate < 1e-6
    assert np.abs(zeta - zeta.T).max() < 1e-9 * scale
    assert np.abs(zeta - zeta[::-1, ::-1]).max() < 1e-9 * scale
    assert np.linalg.eigvalsh(zeta).min() > 0
    lam = axial_chain_friction(n, gap, tol=1e-9)
    assert zeta.sum() / (n * SIX_PI) == pytest.approx(lam, abs=1e-8 * scale / SIX_PI)
    # the relative motion of an end pair approaches the two-sphere lubrication 1/(2ξ)
    xi = 2 * gap * 1.0
    assert (zeta[0, 0] - zeta[0, 1]) / SIX_PI > 0.5 / xi * 0.9
