"""Validation of the mobility operators against classical exact results.

* the Oseen tensor as the far-field limit of RPY;
* RPY (r >= 2a) and the Rotne–Prager–Blake wall corrections rebuilt here from
  first principles -- the Oseen and Blake (1971) Green's functions with
  Faxén's laws, differentiated numerically -- for all four blocks;
* single-sphere mobilities near a wall: Brenner's (1961) exact bispherical
  series (perpendicular) and the Faxén reflection series (parallel), Lorentz's
  leading coefficients, and the Stokes limit far from the wall;
* RPYWall -> RPY far above the wall.

These cases are fast and run by default.
"""

import math

import numpy as np
import pytest

from helpers import grand_blocks
from openmm_hshake import RPY, RPYWall

A = 1.3
ETA = 0.7
MU_T = 1.0 / (6.0 * math.pi * ETA * A)
MU_R = 1.0 / (8.0 * math.pi * ETA * A**3)
MU_C = 1.0 / (8.0 * math.pi * ETA * A**2)
BLOCK_SCALE = {"UF": MU_T, "UT": MU_C, "WF": MU_C, "WT": MU_R}

EPS = np.zeros((3, 3, 3))
EPS[0, 1, 2] = EPS[1, 2, 0] = EPS[2, 0, 1] = 1.0
EPS[0, 2, 1] = EPS[2, 1, 0] = EPS[1, 0, 2] = -1.0




def random_unit(rng):
    v = rng.normal(size=3)
    return v / np.linalg.norm(v)


# ---------------------------------------------------------------------------
# Green's functions (vectorised over leading axes: x, x0 (..., 3) -> (..., 3, 3))
# ---------------------------------------------------------------------------
def _stokeslet(r):
    rn = np.linalg.norm(r, axis=-1)[..., None, None]
    return np.eye(3) / rn + r[..., :, None] * r[..., None, :] / rn**3


def oseen(x, x0):
    """Free-space Green's function: u(x) = G(x, x0) F for a point force at x0."""
    return _stokeslet(x - x0) / (8.0 * math.pi * ETA)


def blake_image(x, x0):
    """Image part of Blake's (1971) Green's function for a no-slip wall z = 0.

    G_ij = (1/8 pi eta) [S_ij(r) - S_ij(R) + 2h M_jk d/dR_k (h R_i/R^3
           - (delta_i3/R + R_i R_3/R^3))],  R = x - x0*, x0* = (x0, y0, -h),
    M = diag(1, 1, -1).  Returned without the free term S(r).
    """
    h = x0[..., 2][..., None, None]
    big_r = x - x0 * np.array([1.0, 1.0, -1.0])
    rn = np.linalg.norm(big_r, axis=-1)[..., None, None]
    ri = big_r[..., :, None]
    rk = big_r[..., None, :]
    r3 = big_r[..., 2][..., None, None]
    e3_col = np.zeros(big_r.shape[:-1] + (3, 1))
    e3_col[..., 2, 0] = 1.0
    e3_row = np.zeros(big_r.shape[:-1] + (1, 3))
    e3_row[..., 0, 2] = 1.0
    eye = np.eye(3)
    deriv = (h * (eye / rn**3 - 3.0 * ri * rk / rn**5)
             + e3_col * rk / rn**3
             - (eye * r3 + ri * e3_row) / rn**3
             + 3.0 * ri * r3 * rk / rn**5)
    return (-_stokeslet(big_r) + 2.0 * h * deriv * np.array([1.0, 1.0, -1.0])) / (8.0 * math.pi * ETA)


# ---------------------------------------------------------------------------
# Faxén's laws by finite differences (4th-order central stencils)
# ---------------------------------------------------------------------------
STEP = 0.015 * A
_D1 = ((-2, 1.0 / 12), (-1, -8.0 / 12), (1, 8.0 / 12), (2, -1.0 / 12))
_D2 = ((-2, -1.0 / 12), (-1, 16.0 / 12), (0, -30.0 / 12), (1, 16.0 / 12), (2, -1.0 / 12))


def _shift(k, s):
    o = np.zeros(3)
    o[k] = s * STEP
    return o


def d_dx(fun, k, source):
    """Partial derivative along axis k of the target (source=False) or source position."""
    def g(x, x0):
        out = 0.0
        for s, w in _D1:
            o = _shift(k, s)
            out = out + w * (fun(x, x0 + o) if source else fun(x + o, x0))
        return out / STEP
    return g


def laplacian(fun, source):
    def g(x, x0):
        out = 0.0
        for k in range(3):
            for s, w in _D2:
                o = _shift(k, s)
                out = out + w * (fun(x, x0 + o) if source else fun(x + o, x0))
        return out / STEP**2
    return g


def faxen_grand_blocks(green, x, x0):
    """UF, UT, WF, WT of spheres of radius A at x (target) and x0 (source).

    UF = (1 + a²/6 ∇²)(1 + a²/6 ∇0²) G  (Faxén's first law at both spheres);
    WF = ½ ∇ × [(1 + a²/6 ∇0²) G]       (Faxén's second law at the target);
    UT = (1 + a²/6 ∇²) ½ ∇0 × G          (a point torque is ½ ∇0 × G);
    WT = ¼ ∇ × ∇0 × G.
    The curls act on the velocity index (WF, WT) and the force index (UT, WT).
    """
    c = A * A / 6.0
    lap_t = laplacian(green, source=False)
    lap_s = laplacian(green, source=True)
    lap_ts = laplacian(lap_s, source=False)
    uf = green(x, x0) + c * lap_t(x, x0) + c * lap_s(x, x0) + c * c * lap_ts(x, x0)

    def g_src(xx, xx0):
        return green(xx, xx0) + c * lap_s(xx, xx0)

    def g_tgt(xx, xx0):
        return green(xx, xx0) + c * lap_t(xx, xx0)

    wf = 0.0
    ut = 0.0
    wt = 0.0
    for p in range(3):
        wf = wf + 0.5 * np.einsum("ni,...il->...nl", EPS[:, p, :], d_dx(g_src, p, False)(x, x0))
        ut = ut + 0.5 * np.einsum("ml,...il->...im", EPS[:, p, :], d_dx(g_tgt, p, True)(x, x0))
        for k in range(3):
            mixed = d_dx(d_dx(green, k, True), p, False)(x, x0)
            wt = wt + 0.25 * np.einsum("ni,ml,...il->...nm", EPS[:, p, :], EPS[:, k, :], mixed)
    return {"UF": uf, "UT": ut, "WF": wf, "WT": wt}


def brenner_lambda(h):
    """Brenner (1961) drag factor λ for a sphere moving normal to a plane wall, h = z/a."""
    alpha = math.acosh(h)
    total = 0.0
    for n in range(1, 2000):
        num = 2.0 * math.sinh((2 * n + 1) * alpha) + (2 * n + 1) * math.sinh(2 * alpha)
        den = 4.0 * math.sinh((n + 0.5) * alpha) ** 2 - (2 * n + 1) ** 2 * math.sinh(alpha) ** 2
        term = n * (n + 1) / ((2 * n - 1) * (2 * n + 3)) * (num / den - 1.0)
        total += term
        if abs(term) < 1e-17 * abs(total):
            break
    return 4.0 / 3.0 * math.sinh(alpha) * total


def faxen_parallel(h):
    """Method-of-reflections series for translation parallel to a wall, h = z/a."""
    return 1 - 9 / (16 * h) + 1 / (8 * h**3) - 45 / (256 * h**4) - 1 / (16 * h**5)


# ---------------------------------------------------------------------------
# free space
# ---------------------------------------------------------------------------
def test_rpy_tends_to_oseen_far_field(platform, rng):
    """RPY = (1 + a²/3 ∇²) Oseen, so |RPY − O| / |O| = (2/3)(a/r)² in Frobenius norm."""
    model = RPY(A, ETA, platform=platform)
    ratios = []
    for s in (10.0, 100.0, 1e3, 1e4):
        e = random_unit(rng)
        r = s * A
        block = model.pair_blocks(np.array([r * e, [0.0, 0.0, 0.0]]), [[0, 1]])[0]
        ose = (np.eye(3) + np.outer(e, e)) / (8.0 * math.pi * ETA * r)
        rel = np.linalg.norm(block - ose) / np.linalg.norm(ose)
        ratios.append(rel / s**-2)
    np.testing.assert_allclose(ratios, 2.0 / 3.0, rtol=1e-6)


def test_oseen_faxen_reference_is_sound():
    """The finite-difference machinery reproduces known closed forms for Oseen."""
    x0 = np.array([0.2, -0.1, 0.4])
    r = np.array([2.0, -1.5, 1.0]) * A
    d = np.linalg.norm(r)
    e = r / d
    b = faxen_grand_blocks(oseen, x0 + r, x0)
    # rotlet: W = F x r / (8 pi eta r^3), i.e. half the Stokeslet vorticity
    f = np.array([0.3, 1.0, -0.7])
    np.testing.assert_allclose(b["WF"] @ f, np.cross(f, r) / (8 * math.pi * ETA * d**3),
                               rtol=0, atol=1e-9 * MU_C)
    # rotlet-rotlet: (3ee - I) / (16 pi eta r^3)
    np.testing.assert_allclose(b["WT"], (3 * np.outer(e, e) - np.eye(3)) / (16 * math.pi * ETA * d**3),
                               rtol=0, atol=1e-9 * MU_R)


def test_free_rpy_blocks_from_oseen_and_faxen(platform, rng):
    """All four free blocks for r >= 2a follow from the Oseen tensor and Faxén's laws."""
    model = RPY(A, ETA, platform=platform)
    n = 8
    x = rng.uniform(-6 * A, 6 * A, size=(n, 3))
    x[1] = x[0] + 2.05 * A * random_unit(rng)
    i, j = np.triu_indices(n, 1)
    i, j = np.r_[i, j], np.r_[j, i]
    keep = np.linalg.norm(x[i] - x[j], axis=-1) >= 2 * A
    i, j = i[keep], j[keep]
    assert len(i) > 20
    ref = faxen_grand_blocks(oseen, x[i], x[j])
    m6 = model.matrix(x, rotation=True)
    for name, scale in BLOCK_SCALE.items():
        got = np.array([grand_blocks(m6, n, a, b)[name] for a, b in zip(i, j)])
        np.testing.assert_allclose(got, ref[name], rtol=0, atol=2e-7 * scale, err_msg=name)


# ---------------------------------------------------------------------------
# wall: Blake + Faxén
# ---------------------------------------------------------------------------
def test_blake_image_reference_satisfies_no_slip():
    x0 = np.array([[0.3, -0.2, 1.7], [1.0, 1.0, 0.4]])
    on_wall = np.array([[1.0, 2.0, 0.0], [-3.0, 0.5, 0.0]])
    total = blake_image(on_wall, x0) + oseen(on_wall, x0)
    assert np.abs(total).max() < 1e-15 * MU_T


def test_wall_corrections_from_blake_and_faxen(platform, rng):
    """RPYWall − RPY equals Faxén's laws applied to the Blake image system (z >= a).

    Covers every block of every pair, the self terms and overlapping pairs, and
    pins the right-handed sign of the coupling blocks from first principles.
    """
    n = 7
    x = rng.uniform(-3 * A, 3 * A, size=(n, 3))
    x[:, 2] = rng.uniform(1.0 * A, 4.0 * A, size=n)
    x[1] = x[0] + [0.9 * A, 0.3 * A, 0.0]          # an overlapping pair
    x[2, 2] = 1.0 * A                             # touching the wall
    i, j = (g.ravel() for g in np.meshgrid(np.arange(n), np.arange(n), indexing="ij"))
    ref = faxen_grand_blocks(blake_image, x[i], x[j])
    wall = RPYWall(A, ETA, platform=platform).matrix(x, rotation=True)
    free = RPY(A, ETA, platform=platform).matrix(x, rotation=True)
    delta = wall - free
    for name, scale in BLOCK_SCALE.items():
        got = np.array([grand_blocks(delta, n, a, b)[name] for a, b in zip(i, j)])
        np.testing.assert_allclose(got, ref[name], rtol=0, atol=2e-6 * scale, err_msg=name)


def test_wall_damped_pair_from_blake_and_faxen(platform):
    """A bead overlapping the wall (z < a): M_ij = b_i M̃_ij(z_eff = a), b_i = z_i / a."""
    x = np.array([[0.0, 0.0, 0.4 * A], [2.3 * A, -0.8 * A, 1.6 * A]])
    shifted = x.copy()
    shifted[0, 2] = A
    ref = faxen_grand_blocks(blake_image, shifted[[0]], shifted[[1]])
    free = faxen_grand_blocks(oseen, shifted[[0]], shifted[[1]])  # r > 2a here
    assert np.linalg.norm(shifted[0] - shifted[1]) > 2 * A
    m6 = RPYWall(A, ETA, platform=platform).matrix(x, rotation=True)
    got = grand_blocks(m6, 2, 0, 1)
    for name, scale in BLOCK_SCALE.items():
        np.testing.assert_allclose(got[name], 0.4 * (ref[name][0] + free[name][0]), rtol=0,
                                   atol=2e-6 * scale, err_msg=name)


# ---------------------------------------------------------------------------
# wall: single sphere against exact solutions
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("alpha, lam", [(0.5, 9.2518), (1.0, 3.0361), (1.5, 1.8375),
                                        (2.0, 1.4129), (2.5, 1.2220), (3.0, 1.1252)])
def test_brenner_series_reproduces_published_table(alpha, lam):
    assert brenner_lambda(math.cosh(alpha)) == pytest.approx(lam, abs=1e-4)


@pytest.mark.parametrize("h", [3.0, 3.7622, 5.0, 10.0, 30.0])
def test_wall_perpendicular_mobility_against_brenner(platform, h):
    m = RPYWall(A, ETA, platform=platform).matrix([[0.0, 0.0, h * A]])
    ratio = m[2, 2] / MU_T
    exact = 1.0 / brenner_lambda(h)
    assert ratio == pytest.approx(exact, rel=0.01)
    # RPB is a far-field theory: its error decays like (a/h)^4
    assert abs(ratio / exact - 1.0) < 1.0 / h**4


@pytest.mark.parametrize("h", [3.0, 4.0, 6.0, 10.0, 30.0])
def test_wall_parallel_mobility_against_reflection_series(platform, h):
    m = RPYWall(A, ETA, platform=platform).matrix([[0.3, 0.2, h * A]])
    for k in (0, 1):
        assert m[k, k] / MU_T == pytest.approx(faxen_parallel(h), rel=0.01)
        assert abs(m[k, k] / MU_T / faxen_parallel(h) - 1.0) < 0.25 / h**4
    assert m[0, 1] == pytest.approx(0.0, abs=1e-15 * MU_T)


def test_wall_mobility_tends_to_stokes_with_lorentz_coefficients(platform):
    model = RPYWall(A, ETA, platform=platform)
    h = 1e6
    m6 = model.matrix([[0.0, 0.0, h * A]], rotation=True)
    b = grand_blocks(m6, 1, 0, 0)
    np.testing.assert_allclose(np.diag(b["UF"]) / MU_T, 1.0, rtol=0, atol=1e-5)
    np.testing.assert_allclose(np.diag(b["WT"]) / MU_R, 1.0, rtol=0, atol=1e-12)
    # Lorentz (1907): 1 - mu/mu0 ~ 9/(16h) parallel, 9/(8h) perpendicular
    assert (1 - b["UF"][0, 0] / MU_T) * h == pytest.approx(9 / 16, rel=1e-5)
    assert (1 - b["UF"][1, 1] / MU_T) * h == pytest.approx(9 / 16, rel=1e-5)
    assert (1 - b["UF"][2, 2] / MU_T) * h == pytest.approx(9 / 8, rel=1e-5)
    # rotation-translation coupling: W = (3/32) h^-4 (z x F) / (6 pi eta a^2)
    coupling = 3.0 / 32.0 / (6.0 * math.pi * ETA * A**2) / h**4
    assert b["WF"][1, 0] == pytest.approx(coupling, rel=1e-9)
    assert b["WF"][0, 1] == pytest.approx(-coupling, rel=1e-9)
    # rotation at h = 1e3: 1 - mu_r/mu_r0 ~ 5/(16 h^3) parallel, 1/(8 h^3) perpendicular
    h = 1e3
    b = grand_blocks(model.matrix([[0.0, 0.0, h * A]], rotation=True), 1, 0, 0)
    assert (1 - b["WT"][0, 0] / MU_R) * h**3 == pytest.approx(5 / 16, rel=1e-4)
    assert (1 - b["WT"][2, 2] / MU_R) * h**3 == pytest.approx(1 / 8, rel=1e-4)


def test_rpy_wall_far_above_wall_is_free_rpy(platform, rng):
    z = 1e7 * A
    wall = RPYWall(A, ETA, platform=platform)
    free = RPY(A, ETA, platform=platform)
    for s in (0.7, 1.5, 2.0, 3.0, 10.0):
        x = np.array([[0.0, 0.0, z], [0.0, 0.0, z]])
        x[1] += s * A * random_unit(rng)
        m_w = wall.matrix(x, rotation=True)
        m_f = free.matrix(x, rotation=True)
        for i in (0, 1):
            for j in (0, 1):
                bw = grand_blocks(m_w, 2, i, j)
                bf = grand_blocks(m_f, 2, i, j)
                for name, scale in BLOCK_SCALE.items():
                    np.testing.assert_allclose(bw[name], bf[name], rtol=0, atol=1e-6 * scale,
                                               err_msg=f"{name} {i}{j} s={s}")
