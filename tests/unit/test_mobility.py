"""Unit tests of the mobility operators against independent references.

Every assertion compares the library with something it does not compute
itself: an exact symmetry, a limit, or a formula typed here from the
literature (Rotne–Prager–Yamakawa with the overlap forms of Wajnryb et al.
2013; the Swan–Brady 2007 self terms above a wall).  Lengths are in units
of an arbitrary radius A and viscosity ETA (bare floats, one consistent unit
system) so that a misplaced power of a or η shows up.
"""

import math

import numpy as np
import openmm.unit as u
import pytest

from helpers import grand_blocks, random_rotation
from openmm_hshake import RPY, FreeDraining, RPYWall
from openmm_hshake.errors import NonFinitePositionError, WallPenetrationError

A = 1.3
ETA = 0.7
MU_T = 1.0 / (6.0 * math.pi * ETA * A)          # translational Stokes mobility
MU_R = 1.0 / (8.0 * math.pi * ETA * A**3)       # rotational Stokes mobility
MU_C = 1.0 / (8.0 * math.pi * ETA * A**2)       # natural scale of the coupling blocks

MODELS = (FreeDraining, RPY, RPYWall)


# ---------------------------------------------------------------------------
# helpers
# ---------------------------------------------------------------------------
def cross_matrix(v):
    """[v]x with [v]x w = v x w."""
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])




BLOCK_SCALE = {"UF": MU_T, "UT": MU_C, "WF": MU_C, "WT": MU_R}


def nondimensional(m6, n):
    """S M S with S = diag(MU_T^-1/2 (3n), MU_R^-1/2 (3n)): a dimensionless grand matrix."""
    s = np.r_[np.full(3 * n, MU_T**-0.5), np.full(3 * n, MU_R**-0.5)]
    return s[:, None] * m6 * s[None, :]




def z_rotation(theta):
    c, s = math.cos(theta), math.sin(theta)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def grand_transform(n, q_trans, q_rot):
    """Block-diagonal map acting on (U_1..U_n, W_1..W_n)."""
    return np.block([
        [np.kron(np.eye(n), q_trans), np.zeros((3 * n, 3 * n))],
        [np.zeros((3 * n, 3 * n)), np.kron(np.eye(n), q_rot)],
    ])


def random_unit(rng):
    v = rng.normal(size=3)
    return v / np.linalg.norm(v)


def min_pair_distance(x):
    d = np.linalg.norm(x[:, None, :] - x[None, :, :], axis=-1)
    return d[np.triu_indices(len(x), 1)].min()


# Rotne–Prager–Yamakawa for r < 2a (Wajnryb, Mizerski, Zuk & Szymczak 2013),
# typed independently here; e = r_ij / r, target i, source j.
def rpy_overlap_blocks(r_vec):
    r = np.linalg.norm(r_vec)
    e = r_vec / r
    ee = np.outer(e, e)
    s = r / A
    uf = MU_T * ((1.0 - 9.0 * s / 32.0) * np.eye(3) + (3.0 * s / 32.0) * ee)
    wt = MU_R * ((1.0 - 27.0 * s / 32.0 + 5.0 * s**3 / 64.0) * np.eye(3)
                 + (9.0 * s / 32.0 - 3.0 * s**3 / 64.0) * ee)
    # W_i = (1 - 3r/8a) F_j x r_ij / (16 pi eta a^3)  ->  matrix -c [r_ij]x
    c = (1.0 - 3.0 * s / 8.0) / (16.0 * math.pi * ETA * A**3)
    wf = -c * cross_matrix(r_vec)
    return uf, wf, wt


# Swan & Brady (2007) single-sphere wall self terms, h = z / a >= 1.
def wall_self_reference(h):
    uf = MU_T * np.diag([
        1.0 - (9.0 / h - 2.0 / h**3 + 1.0 / h**5) / 16.0,
        1.0 - (9.0 / h - 2.0 / h**3 + 1.0 / h**5) / 16.0,
        1.0 - (9.0 / h - 4.0 / h**3 + 1.0 / h**5) / 8.0,
    ])
    wt = MU_R * np.diag([1.0 - 5.0 / (16.0 * h**3), 1.0 - 5.0 / (16.0 * h**3),
                         1.0 - 1.0 / (8.0 * h**3)])
    # W = (a^2 / (64 pi eta z^4)) z_hat x F, in right-handed convention
    wf = (A**2 / (64.0 * math.pi * ETA * (h * A) ** 4)) * cross_matrix([0.0, 0.0, 1.0])
    return uf, wf, wt


def random_cluster(rng, n, wall=False):
    """Random beads in a cube small enough that many pairs overlap."""
    side = A * rng.uniform(1.0, 4.0) * n ** (1.0 / 3.0)
    x = rng.uniform(-side / 2, side / 2, size=(n, 3))
    if wall:
        x[:, 2] = rng.uniform(0.05 * A, 2.5 * A, size=n)
    return x


# ---------------------------------------------------------------------------
# FreeDraining
# ---------------------------------------------------------------------------
def test_free_draining_is_stokes_drag_only(platform, rng):
    n = 5
    x = rng.normal(scale=3 * A, size=(n, 3))
    x[1] = x[0] + [0.1 * A, 0.0, 0.0]  # overlapping beads do not interact either
    m = FreeDraining(A, ETA, platform=platform)
    m6 = m.matrix(x, rotation=True)
    expected = np.diag(np.r_[np.full(3 * n, 1.0 / (6.0 * math.pi * ETA * A)),
                             np.full(3 * n, 1.0 / (8.0 * math.pi * ETA * A**3))])
    np.testing.assert_allclose(np.diag(m6), np.diag(expected), rtol=1e-15, atol=0)
    off = m6 - np.diag(np.diag(m6))
    assert np.all(off == 0.0)
    np.testing.assert_allclose(m.matrix(x), m6[:3 * n, :3 * n], rtol=0, atol=0)
    f = rng.normal(size=(n, 3))
    t = rng.normal(size=(n, 3))
    vel, omega = m.apply(x, f, t)
    np.testing.assert_allclose(vel, f / (6.0 * math.pi * ETA * A), rtol=1e-14)
    np.testing.assert_allclose(omega, t / (8.0 * math.pi * ETA * A**3), rtol=1e-14)
    assert not m.has_hydrodynamic_interactions


# ---------------------------------------------------------------------------
# symmetry and positive definiteness
# ---------------------------------------------------------------------------
def _check_spd_over_clusters(model, rng, wall):
    overlaps = wall_overlaps = 0
    worst = np.inf
    for _ in range(200):
        n = int(rng.integers(2, 11))
        x = random_cluster(rng, n, wall=wall)
        overlaps += min_pair_distance(x) < 2 * A
        if wall:
            wall_overlaps += np.any(x[:, 2] < A)
        m6 = model.matrix(x, rotation=True)
        np.testing.assert_allclose(m6, m6.T, rtol=0, atol=1e-13 * np.abs(m6).max())
        lam6 = np.linalg.eigvalsh(nondimensional(m6, n)).min()
        lam3 = np.linalg.eigvalsh(m6[:3 * n, :3 * n] / MU_T).min()
        worst = min(worst, lam6, lam3)
        assert lam6 > 0.0 and lam3 > 0.0, (x, lam6, lam3)
    # the sample must actually probe the regularised regimes
    assert overlaps > 100
    if wall:
        assert wall_overlaps > 100
    return worst


def test_rpy_symmetric_positive_definite_with_overlaps(platform, rng):
    worst = _check_spd_over_clusters(RPY(A, ETA, platform=platform), rng, wall=False)
    assert worst > 1e-6


def test_rpy_wall_symmetric_positive_definite_with_wall_overlap(platform, rng):
    worst = _check_spd_over_clusters(RPYWall(A, ETA, platform=platform), rng, wall=True)
    assert worst > 1e-8


def test_rpy_wall_bead_on_the_wall_is_immobile_and_psd(platform, rng):
    n = 5
    x = random_cluster(rng, n, wall=True)
    x[2, 2] = 0.0
    m6 = RPYWall(A, ETA, platform=platform).matrix(x, rotation=True)
    rows = [6, 7, 8, 3 * n + 6, 3 * n + 7, 3 * n + 8]
    assert np.all(m6[rows, :] == 0.0)
    assert np.all(m6[:, rows] == 0.0)
    lam = np.linalg.eigvalsh(nondimensional(m6, n))
    assert lam.min() > -1e-13
    assert np.sum(np.abs(lam) < 1e-13) == 6  # exactly the immobile bead's 6 dofs
    keep = np.setdiff1d(np.arange(6 * n), rows)
    assert np.linalg.eigvalsh(nondimensional(m6, n)[np.ix_(keep, keep)]).min() > 0.0
    vel, omega = RPYWall(A, ETA, platform=platform).apply(
        x, rng.normal(size=(n, 3)), rng.normal(size=(n, 3)))
    assert np.all(vel[2] == 0.0) and np.all(omega[2] == 0.0)


# ---------------------------------------------------------------------------
# free-space RPY: overlap forms, continuity, divergence
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("s", [0.05, 0.5, 1.0, 1.7, 1.99])
def test_rpy_overlap_blocks_match_wajnryb(platform, rng, s):
    e = random_unit(rng)
    x = np.array([[0.1, -0.2, 0.3], [0.1, -0.2, 0.3]]) + np.outer([1.0, 0.0], s * A * e)
    m6 = RPY(A, ETA, platform=platform).matrix(x, rotation=True)
    uf, wf, wt = rpy_overlap_blocks(x[0] - x[1])
    b01 = grand_blocks(m6, 2, 0, 1)
    np.testing.assert_allclose(b01["UF"], uf, rtol=1e-12, atol=1e-14 * MU_T)
    np.testing.assert_allclose(b01["WF"], wf, rtol=1e-12, atol=1e-14 * MU_C)
    np.testing.assert_allclose(b01["WT"], wt, rtol=1e-12, atol=1e-14 * MU_R)
    # reciprocal coupling: U_0 from T_1 uses r_10 = -r_01, transposed
    _, wf10, _ = rpy_overlap_blocks(x[1] - x[0])
    np.testing.assert_allclose(b01["UT"], wf10.T, rtol=1e-12, atol=1e-14 * MU_C)


def test_rpy_pair_tends_to_self_block_as_r_to_zero(platform, rng):
    e = random_unit(rng)
    x = np.array([[0.0, 0.0, 0.0], 1e-9 * A * e])
    m6 = RPY(A, ETA, platform=platform).matrix(x, rotation=True)
    b = grand_blocks(m6, 2, 0, 1)
    self_ = grand_blocks(m6, 2, 0, 0)
    np.testing.assert_allclose(self_["UF"], MU_T * np.eye(3), rtol=1e-15, atol=0)
    np.testing.assert_allclose(self_["WT"], MU_R * np.eye(3), rtol=1e-15, atol=0)
    assert np.all(self_["UT"] == 0.0) and np.all(self_["WF"] == 0.0)
    for name, scale in BLOCK_SCALE.items():
        np.testing.assert_allclose(b[name], self_[name], rtol=0, atol=1e-8 * scale)


def test_rpy_blocks_continuous_at_contact(platform, rng):
    model = RPY(A, ETA, platform=platform)
    for _ in range(10):
        e = random_unit(rng)
        base = rng.normal(size=3)
        inner = np.array([base, base - 2 * A * (1 - 1e-9) * e])
        outer = np.array([base, base - 2 * A * (1 + 1e-9) * e])
        m_in = model.matrix(inner, rotation=True)
        m_out = model.matrix(outer, rotation=True)
        for i, j in ((0, 1), (1, 0)):
            b_in = grand_blocks(m_in, 2, i, j)
            b_out = grand_blocks(m_out, 2, i, j)
            for name, scale in BLOCK_SCALE.items():
                assert np.abs(b_in[name]).max() > 1e-3 * scale or name in ("UT", "WF")
                np.testing.assert_allclose(b_in[name], b_out[name], rtol=0,
                                           atol=1e-7 * scale, err_msg=name)
        # coupling blocks at contact are F x r/(8 pi eta r^3) with r = 2a: not zero
        assert np.abs(grand_blocks(m_out, 2, 0, 1)["WF"]).max() > 0.05 * MU_C


@pytest.mark.parametrize("s", [0.3, 1.2, 1.9, 2.1, 3.0, 7.0])
def test_rpy_translational_block_is_divergence_free(platform, rng, s):
    """sum_k d M_kl / d r_k = 0 for the free tt pair block, inside and outside contact."""
    model = RPY(A, ETA, platform=platform)
    h = 1e-5 * A
    for _ in range(3):
        e = random_unit(rng)
        xj = rng.normal(size=3)
        xi = xj + s * A * e
        div = np.zeros(3)
        for k in range(3):
            dk = np.zeros(3)
            dk[k] = h
            plus = model.pair_blocks(np.array([xi + dk, xj]), [[0, 1]])[0]
            minus = model.pair_blocks(np.array([xi - dk, xj]), [[0, 1]])[0]
            div += (plus[k, :] - minus[k, :]) / (2 * h)
        # each single derivative is O(MU_T / a); their sum must cancel
        assert np.abs(div).max() < 1e-7 * MU_T / A, div


# ---------------------------------------------------------------------------
# RPYWall: self terms (Swan & Brady 2007), damping, rolling sign
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("h", [1.0, 1.3, 2.0, 3.5, 10.0, 100.0])
def test_wall_self_terms_match_swan_brady(platform, h):
    x = np.array([[0.4, -1.1, h * A]])
    m6 = RPYWall(A, ETA, platform=platform).matrix(x, rotation=True)
    uf, wf, wt = wall_self_reference(h)
    b = grand_blocks(m6, 1, 0, 0)
    np.testing.assert_allclose(b["UF"], uf, rtol=1e-13, atol=1e-15 * MU_T)
    np.testing.assert_allclose(b["WT"], wt, rtol=1e-13, atol=1e-15 * MU_R)
    np.testing.assert_allclose(b["WF"], wf, rtol=1e-12, atol=1e-16 * MU_C)
    np.testing.assert_allclose(b["UT"], wf.T, rtol=1e-12, atol=1e-16 * MU_C)


def test_wall_rolling_sign_right_handed(platform):
    """A sphere pushed along +x near a floor rotates as if rolling: W_y > 0."""
    model = RPYWall(A, ETA, platform=platform)
    x = np.array([[0.0, 0.0, 1.5 * A]])
    _, omega = model.apply(x, [[1.0, 0.0, 0.0]], [[0.0, 0.0, 0.0]])
    assert omega[0, 1] > 0.0
    assert omega[0, 0] == pytest.approx(0.0, abs=1e-15 * MU_C)
    assert omega[0, 2] == pytest.approx(0.0, abs=1e-15 * MU_C)
    # pushing along +y: rolling gives W_x < 0
    _, omega = model.apply(x, [[0.0, 1.0, 0.0]], [[0.0, 0.0, 0.0]])
    assert omega[0, 0] < 0.0
    # reciprocally, a torque about +y drives the sphere along +x (like a wheel)
    vel, _ = model.apply(x, [[0.0, 0.0, 0.0]], [[0.0, 1.0, 0.0]])
    assert vel[0, 0] > 0.0
    # and a vertical force causes no rotation
    _, omega = model.apply(x, [[0.0, 0.0, 1.0]], [[0.0, 0.0, 0.0]])
    assert np.abs(omega).max() < 1e-15 * MU_C


def test_wall_pair_tends_to_self_block(platform, rng):
    model = RPYWall(A, ETA, platform=platform)
    for _ in range(5):
        xi = np.array([rng.normal(), rng.normal(), rng.uniform(1.2, 3.0) * A])
        x = np.array([xi, xi + 1e-8 * A * random_unit(rng)])
        m6 = model.matrix(x, rotation=True)
        for name, scale in BLOCK_SCALE.items():
            np.testing.assert_allclose(grand_blocks(m6, 2, 0, 1)[name],
                                       grand_blocks(m6, 2, 0, 0)[name],
                                       rtol=0, atol=1e-6 * scale, err_msg=name)


@pytest.mark.parametrize("h", [0.05, 0.37, 0.8, 0.999])
def test_wall_overlap_damping_scales_self_block(platform, h):
    """For z < a the self block is (z/a)^2 times the Swan–Brady block at z = a."""
    m6 = RPYWall(A, ETA, platform=platform).matrix([[1.0, 2.0, h * A]], rotation=True)
    uf, wf, wt = wall_self_reference(1.0)
    b = grand_blocks(m6, 1, 0, 0)
    np.testing.assert_allclose(b["UF"], h**2 * uf, rtol=1e-12, atol=1e-16 * MU_T)
    np.testing.assert_allclose(b["WF"], h**2 * wf, rtol=1e-12, atol=1e-16 * MU_C)
    np.testing.assert_allclose(b["WT"], h**2 * wt, rtol=1e-12, atol=1e-16 * MU_R)


def test_wall_matrix_continuous_at_damping_onset(platform, rng):
    model = RPYWall(A, ETA, platform=platform)
    x = random_cluster(rng, 4, wall=True)
    x[:, 2] = np.maximum(x[:, 2], 1.1 * A)
    lo, hi = x.copy(), x.copy()
    lo[1, 2] = A * (1 - 1e-9)
    hi[1, 2] = A * (1 + 1e-9)
    d = nondimensional(model.matrix(lo, rotation=True), 4) - \
        nondimensional(model.matrix(hi, rotation=True), 4)
    assert np.abs(d).max() < 1e-7


@pytest.mark.parametrize("h", [1.0, 1.5, 3.0, 8.0])
def test_wall_self_drift_matches_derivative_of_swan_brady(platform, h):
    """d M_zz / dz of the self block: (1/(6 pi eta a^2)) (9/h^2 - 12/h^4 + 5/h^6)/8.

    The wall breaks the divergence-free property of free-space RPY.
    """
    model = RPYWall(A, ETA, platform=platform)
    dz = 1e-5 * A
    zc = h * A + (dz if h == 1.0 else 0.0)  # stay on the undamped side at h = 1
    plus = model.pair_blocks([[0.0, 0.0, zc + dz]], [[0, 0]])[0, 2, 2]
    minus = model.pair_blocks([[0.0, 0.0, zc - dz]], [[0, 0]])[0, 2, 2]
    hh = zc / A
    expected = (9 / hh**2 - 12 / hh**4 + 5 / hh**6) / (8 * 6 * math.pi * ETA * A**2)
    assert (plus - minus) / (2 * dz) == pytest.approx(expected, rel=1e-6)


# ---------------------------------------------------------------------------
# symmetries
# ---------------------------------------------------------------------------
def test_rpy_invariant_under_proper_rotation_translation_permutation(platform, rng):
    model = RPY(A, ETA, platform=platform)
    n = 6
    for _ in range(5):
        x = random_cluster(rng, n)
        q = random_rotation(rng)
        t = rng.normal(scale=10 * A, size=3)
        m = model.matrix(x, rotation=True)
        big = grand_transform(n, q, q)  # pseudovectors rotate like vectors (det q = +1)
        m_rot = model.matrix(x @ q.T + t, rotation=True)
        np.testing.assert_allclose(m_rot, big @ m @ big.T, rtol=0, atol=1e-12 * np.abs(m).max())
        perm = rng.permutation(n)
        idx = np.r_[(3 * perm[:, None] + np.arange(3)).ravel(),
                    3 * n + (3 * perm[:, None] + np.arange(3)).ravel()]
        m_perm = model.matrix(x[perm], rotation=True)
        np.testing.assert_allclose(m_perm, m[np.ix_(idx, idx)], rtol=0,
                                   atol=1e-13 * np.abs(m).max())


def test_rpy_wall_invariant_under_wall_preserving_motions(platform, rng):
    model = RPYWall(A, ETA, platform=platform)
    n = 6
    for _ in range(5):
        x = random_cluster(rng, n, wall=True)
        q = z_rotation(rng.uniform(0, 2 * math.pi))
        t = np.array([rng.normal(scale=10 * A), rng.normal(scale=10 * A), 0.0])
        m = model.matrix(x, rotation=True)
        big = grand_transform(n, q, q)
        m_rot = model.matrix(x @ q.T + t, rotation=True)
        np.testing.assert_allclose(m_rot, big @ m @ big.T, rtol=0, atol=1e-12 * np.abs(m).max())


def _mirror_check(model, x, p):
    """Under the reflection p (det -1), polar blocks map with p, pseudovector ones with -p."""
    n = len(x)
    m = model.matrix(x, rotation=True)
    m_mir = model.matrix(x @ p.T, rotation=True)
    parity = grand_transform(n, p, -p)
    np.testing.assert_allclose(m_mir, parity @ m @ parity.T, rtol=0,
                               atol=1e-12 * np.abs(m).max())
    # treating W as a polar vector must fail: the coupling blocks are not zero
    wrong = grand_transform(n, p, p)
    assert np.abs(m_mir - wrong @ m @ wrong.T).max() > 1e-3 * MU_C


def test_rpy_mirror_parity_of_pseudovector_blocks(platform, rng):
    model = RPY(A, ETA, platform=platform)
    for _ in range(5):
        x = random_cluster(rng, 5)
        nvec = random_unit(rng)
        householder = np.eye(3) - 2 * np.outer(nvec, nvec)
        _mirror_check(model, x, householder)
        _mirror_check(model, x, np.diag([-1.0, 1.0, 1.0]))


def test_rpy_wall_mirror_parity_of_pseudovector_blocks(platform, rng):
    model = RPYWall(A, ETA, platform=platform)
    for _ in range(5):
        x = random_cluster(rng, 5, wall=True)
        _mirror_check(model, x, np.diag([-1.0, 1.0, 1.0]))
        _mirror_check(model, x, np.diag([1.0, -1.0, 1.0]))
        # any vertical mirror plane preserves the wall
        q = z_rotation(rng.uniform(0, 2 * math.pi))
        _mirror_check(model, x, q @ np.diag([-1.0, 1.0, 1.0]) @ q.T)


# ---------------------------------------------------------------------------
# the three verbs agree
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("cls", MODELS)
def test_matrix_apply_and_pair_blocks_agree(platform, rng, cls):
    model = cls(A, ETA, platform=platform)
    n = 7
    x = random_cluster(rng, n, wall=True)  # z > 0 is valid for every model
    f = rng.normal(size=(n, 3))
    t = rng.normal(size=(n, 3))
    m6 = model.matrix(x, rotation=True)
    m3 = model.matrix(x)
    scale = np.abs(m6).max()
    np.testing.assert_allclose(m3, m6[:3 * n, :3 * n], rtol=0, atol=1e-14 * scale)
    ref = m6 @ np.r_[f.ravel(), t.ravel()]
    vel, omega = model.apply(x, f, t)
    np.testing.assert_allclose(vel.ravel(), ref[:3 * n], rtol=1e-12, atol=1e-13 * scale)
    np.testing.assert_allclose(omega.ravel(), ref[3 * n:], rtol=1e-12, atol=1e-13 * scale)
    vel_free = model.apply(x, f)
    np.testing.assert_allclose(vel_free.ravel(), m3 @ f.ravel(), rtol=1e-12,
                               atol=1e-13 * scale)
    np.testing.assert_allclose(model.apply(x, f.ravel()).ravel(), m3 @ f.ravel(),
                               rtol=1e-12, atol=1e-13 * scale)
    pairs = np.array([[0, 0], [0, 3], [3, 0], [6, 2], [5, 5], [1, 4]])
    blocks = model.pair_blocks(x, pairs)
    assert blocks.shape == (len(pairs), 3, 3)
    for (i, j), b in zip(pairs, blocks):
        np.testing.assert_allclose(b, m3[3 * i:3 * i + 3, 3 * j:3 * j + 3], rtol=0,
                                   atol=1e-14 * scale)


def test_pair_blocks_rejects_bad_indices():
    model = RPY(A, ETA)
    with pytest.raises(IndexError):
        model.pair_blocks(np.zeros((2, 3)) + [[0, 0, 0], [3, 0, 0]], [[0, 2]])
    with pytest.raises(IndexError):
        model.pair_blocks(np.zeros((2, 3)) + [[0, 0, 0], [3, 0, 0]], [[-1, 0]])


def test_apply_rejects_wrong_force_shape():
    with pytest.raises(ValueError):
        RPY(A, ETA).apply(np.zeros((2, 3)) + [[0, 0, 0], [3, 0, 0]], np.ones((3, 3)))


# ---------------------------------------------------------------------------
# bad input
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("cls", MODELS)
@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_positions_raise_naming_the_bead(cls, bad):
    x = np.array([[0.0, 0.0, 2.0], [3.0, 0.0, 2.0], [0.0, 3.0, 2.0], [3.0, 3.0, 2.0]])
    x[2, 1] = bad
    model = cls(A, ETA)
    for call in (lambda: model.matrix(x), lambda: model.apply(x, np.ones((4, 3))),
                 lambda: model.pair_blocks(x, [[0, 1]])):
        with pytest.raises(NonFinitePositionError, match=r"\b2\b") as info:
            call()
        assert info.value.particle_indices == (2,)
        assert isinstance(info.value, ValueError)


@pytest.mark.parametrize("cls", MODELS)
@pytest.mark.parametrize("bad", [0.0, -1.0, np.nan, np.inf])
def test_bad_radius_or_viscosity_raise_value_error(cls, bad):
    with pytest.raises(ValueError):
        cls(bad, ETA)
    with pytest.raises(ValueError):
        cls(A, bad)


def test_bad_quantity_radius_raises_value_error():
    with pytest.raises(ValueError):
        RPY(-1.0 * u.nanometer, 1e-3 * u.pascal * u.second)
    with pytest.raises(ValueError):
        RPY(1.0 * u.nanometer, 0.0 * u.pascal * u.second)


@pytest.mark.parametrize("cls", MODELS)
def test_mixed_radii_raise(cls):
    with pytest.raises(ValueError, match=r"same radius|equal radi"):
        cls(np.array([1.0, 1.0, 1.2]), ETA)
    with pytest.raises(ValueError, match=r"same radius|equal radi"):
        cls([1.0, 2.0] * u.nanometer, ETA)
    # an array of equal radii is the scalar case
    m = cls(np.array([A, A, A]), ETA)
    assert m.stokes_mobility == pytest.approx(MU_T, rel=1e-15)


def test_bead_below_wall_raises_naming_the_bead():
    model = RPYWall(A, ETA)
    x = np.array([[0.0, 0.0, 2.0], [3.0, 0.0, 0.5], [0.0, 3.0, -0.1],
                  [3.0, 3.0, 2.0], [6.0, 0.0, -0.4]])
    with pytest.raises(WallPenetrationError, match=r"bead 4") as info:
        model.matrix(x)
    assert info.value.particle_indices == (2, 4)
    assert info.value.height == pytest.approx(-0.4)
    assert isinstance(info.value, ValueError)
    x[4, 2] = 1.0
    with pytest.raises(WallPenetrationError, match=r"bead 2") as info:
        model.apply(x, np.ones((5, 3)))
    assert info.value.particle_indices == (2,)
    # free-space models do not care about z < 0
    assert np.isfinite(RPY(A, ETA).matrix(x)).all()


def test_beads_overlapping_the_wall_are_allowed(platform):
    model = RPYWall(A, ETA, platform=platform)
    x = np.array([[0.0, 0.0, 0.3 * A], [1.5 * A, 0.0, 0.9 * A], [0.0, 0.0, 2 * A]])
    m6 = model.matrix(x, rotation=True)
    assert np.isfinite(m6).all()
    assert np.linalg.eigvalsh(nondimensional(m6, 3)).min() > 0


@pytest.mark.parametrize("wall_z", [-3.2, 0.75, 41.0])
def test_wall_z_shifts_the_wall(platform, rng, wall_z):
    x = random_cluster(rng, 5, wall=True)
    shifted = x + [0.0, 0.0, wall_z]
    ref = RPYWall(A, ETA, platform=platform).matrix(x, rotation=True)
    got = RPYWall(A, ETA, wall_z=wall_z, platform=platform).matrix(shifted, rotation=True)
    np.testing.assert_allclose(got, ref, rtol=1e-9, atol=1e-12 * np.abs(ref).max())
    model = RPYWall(A, ETA, wall_z=wall_z * u.nanometer, platform=platform)
    assert model.wall_z.value_in_unit(u.nanometer) == pytest.approx(wall_z)
    below = shifted.copy()
    below[3, 2] = wall_z - 0.01
    with pytest.raises(WallPenetrationError) as info:
        model.matrix(below)
    assert info.value.particle_indices == (3,)


def test_non_finite_wall_z_raises():
    with pytest.raises(ValueError):
        RPYWall(A, ETA, wall_z=np.nan)
