"""FTS far-field grand mobility (``openmm_hshake.stresslet``) against independent references.

References used here, none of them the code under test:

* the package's FT-level RPY grand mobility (``RPY(a, eta).matrix``), which
  the FT blocks must reproduce;
* the Galerkin definition of the generalised Rotne–Prager tensor (Wajnryb et
  al. 2013): the Oseen tensor integrated numerically over both sphere
  surfaces against the surface densities of force, torque and stresslet
  (Gauss–Legendre × trapezoid quadrature, written out below).  It checks
  every block, the Faxén corrections included, without any of the algebra;
* Batchelor's (1970) stresslet of a rigid sphere in a straining flow,
  S = (20/3)πηa³ E;
* the exact two-sphere resistance (``two_sphere.pair_resistance``: Wilson's
  reflection table for s ≤ 4.5, the Jeffrey–Onishi series beyond) and the
  Jeffrey–Onishi (1984) far-field mobility series x^a_11 = 1 − 15/4 s⁻⁴ +
  11/2 s⁻⁶ + …, y^a_11 = 1 − 17/16 s⁻⁶ + … (equal spheres);
* symmetry: rotating or inverting the configuration rotates the matrix.

Run with ``pytest -s`` to see the accuracy tables.
"""

import itertools
import math
import time

import numpy as np
import pytest

from openmm_hshake import RPY
from openmm_hshake.hydro import stresslet as st
from openmm_hshake.hydro import two_sphere as ts

A, ETA = 1.3, 0.7
NAMES = ts.SCALAR_NAMES


# ---------------------------------------------------------------------------
# helpers
# ---------------------------------------------------------------------------
def random_cluster(n, a, rng, box=None, contact_fraction=0.3):
    """Random non-overlapping cluster (r ≥ 2a); some beads placed touching another."""
    box = box if box is not None else 2.2 * a * n ** (1.0 / 3.0) + 2.0 * a
    pts = [rng.uniform(0.0, box, 3)]
    while len(pts) < n:
        if rng.random() < contact_fraction:
            d = rng.normal(size=3)
            p = pts[rng.integers(len(pts))] + 2.0 * a * d / np.linalg.norm(d)
        else:
            p = rng.uniform(0.0, box, 3)
        if all(np.linalg.norm(p - q) >= 2.0 * a * (1.0 - 1e-14) for q in pts):
            pts.append(p)
    return np.array(pts)


def cuboctahedron(a):
    """13 touching spheres: a centre and its 12 close-packed neighbours."""
    v = []
    for i, j in itertools.combinations(range(3), 2):
        for si, sj in itertools.product((1.0, -1.0), repeat=2):
            p = np.zeros(3)
            p[i], p[j] = si, sj
            v.append(p)
    return np.vstack([np.zeros(3), math.sqrt(2.0) * a * np.array(v)])


def unit_scaling(n, a, eta):
    """Congruence making the self blocks of M∞ the identity."""
    return np.concatenate([np.full(3 * n, math.sqrt(6 * math.pi * eta * a)),
                           np.full(3 * n, math.sqrt(8 * math.pi * eta * a**3)),
                           np.full(5 * n, math.sqrt(20 * math.pi * eta * a**3 / 3))])


def particle_index(n, p):
    """Rows of particle p in the 11N layout: its U, Ω and 5 strain components."""
    return ([3 * p + k for k in range(3)] + [3 * n + 3 * p + k for k in range(3)]
            + [6 * n + 5 * p + k for k in range(5)])


def cross_matrix(e):
    return np.array([[0.0, -e[2], e[1]], [e[2], 0.0, -e[0]], [-e[1], e[0], 0.0]])


def scalars(R, e, a=A, eta=ETA):
    """The ten Jeffrey–Onishi scalars of a 12×12 [U1; U2; Ω1; Ω2] resistance."""
    fa, fb, fc = 6 * math.pi * eta * a, 4 * math.pi * eta * a**2, 8 * math.pi * eta * a**3
    ex = cross_matrix(e)
    out = {}
    for name, blk, f in (("A11", R[0:3, 0:3], fa), ("A12", R[0:3, 3:6], fa),
                         ("C11", R[6:9, 6:9], fc), ("C12", R[6:9, 9:12], fc)):
        x = e @ blk @ e / f
        out["X" + name[0] + name[1:]] = x
        out["Y" + name[0] + name[1:]] = (np.trace(blk) / f - x) / 2.0
    # B_ab = Y^B_ab ε·e = −Y^B_ab [e]×, torque rows, velocity columns
    out["YB11"] = -np.sum(R[6:9, 0:3] * ex) / 2.0 / fb
    out["YB12"] = -np.sum(R[6:9, 3:6] * ex) / 2.0 / fb
    return {k: float(out[k]) for k in NAMES}


def three_models(s, e):
    """Scalars of the exact, FT-RPY-inverse and FTS-effective pair resistance."""
    r = e * s * A
    return (scalars(ts.pair_resistance(r, A, ETA), e),
            scalars(ts.pair_far_field_resistance(r, A, ETA), e),
            scalars(st.pair_ft_effective_resistance(r, A, ETA), e))


def rel_errors(s_values, e):
    rows = {}
    for s in s_values:
        ex, ft, fts = three_models(s, e)
        rows[s] = {n: (ft[n] / ex[n] - 1.0, fts[n] / ex[n] - 1.0, ex[n]) for n in NAMES}
    return rows


def print_table(rows, title):
    print(f"\n{title}\n relative error vs exact: FT-RPY inverse | FTS effective")
    print("  s    " + "".join(f"{n:>22s}" for n in NAMES))
    for s, row in rows.items():
        print(f"{s:5.2f} " + "".join(f"  {row[n][0]:+9.2e}|{row[n][1]:+9.2e}" for n in NAMES))


def galerkin_pair_block(x_target, x_source, a, eta, n_theta=16):
    """11×11 generalised-RPY block by double surface quadrature of the Oseen tensor.

    Surface densities (and, by duality, the velocity moments) on a sphere
    of radius a, unit normal n:  force e_b/(4πa²), torque (3/(8πa³)) e_b × n,
    stresslet (3/(4πa³)) B_q·n (B_q the module's basis).  Their first
    moments are the unit force, torque and stresslet, and the same weights
    average a surface velocity into U, Ω and the strain components.
    """
    c, w = np.polynomial.legendre.leggauss(n_theta)
    n_phi = 2 * n_theta
    phi = np.arange(n_phi) * 2.0 * math.pi / n_phi
    cos_t = np.repeat(c, n_phi)
    sin_t = np.sqrt(1.0 - cos_t**2)
    ph = np.tile(phi, n_theta)
    n = np.c_[sin_t * np.cos(ph), sin_t * np.sin(ph), cos_t]
    dA = np.repeat(w, n_phi) * (2.0 * math.pi / n_phi) * a * a
    P = len(n)
    W = np.zeros((P, 3, 11))
    W[:, :, 0:3] = np.eye(3) / (4.0 * math.pi * a * a)
    for b in range(3):
        W[:, :, 3 + b] = 3.0 / (8.0 * math.pi * a**3) * np.cross(np.eye(3)[b], n)
    for q in range(5):
        W[:, :, 6 + q] = 3.0 / (4.0 * math.pi * a**3) * n @ st.STRESSLET_BASIS[q]
    W *= dA[:, None, None]
    d = (x_target + a * n)[:, None, :] - (x_source + a * n)[None, :, :]
    r = np.linalg.norm(d, axis=-1)[..., None, None]
    J = (np.eye(3) / r + d[..., :, None] * d[..., None, :] / r**3) / (8.0 * math.pi * eta)
    Jm = J.transpose(0, 2, 1, 3).reshape(3 * P, 3 * P)
    Wm = W.reshape(3 * P, 11)
    return Wm.T @ Jm @ Wm


def strain_rotation(Q):
    """5×5 matrix D with components(Q S Qᵀ) = D components(S)."""
    B = st.STRESSLET_BASIS
    return np.einsum("pkl,km,qmn,ln->pq", B, Q, B, Q)


def random_rotation(rng):
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    q = q * np.sign(np.diag(r))
    return q if np.linalg.det(q) > 0 else -q


# ---------------------------------------------------------------------------
# basis and single sphere
# ---------------------------------------------------------------------------
def test_basis_orthonormal_symmetric_traceless(rng):
    B = st.STRESSLET_BASIS
    assert B.shape == (5, 3, 3)
    np.testing.assert_allclose(np.einsum("pkl,qkl->pq", B, B), np.eye(5), atol=1e-15)
    np.testing.assert_allclose(B, np.swapaxes(B, 1, 2), atol=0)
    np.testing.assert_allclose(np.trace(B, axis1=1, axis2=2), 0.0, atol=1e-15)
    T = rng.normal(size=(4, 3, 3))
    sym = 0.5 * (T + np.swapaxes(T, 1, 2))
    dev = sym - np.trace(sym, axis1=1, axis2=2)[:, None, None] * np.eye(3) / 3.0
    np.testing.assert_allclose(st.from_components(st.to_components(T)), dev, atol=1e-14)
    # the Frobenius product is the dot product of the components
    np.testing.assert_allclose(np.einsum("mkl,mkl->m", dev, dev),
                               np.sum(st.to_components(dev) ** 2, axis=1), rtol=1e-13)


def test_single_sphere_stresslet_in_straining_flow(rng):
    """Rigid sphere held in E∞: S_on_fluid = −(20/3)πηa³ E∞ (Batchelor 1970)."""
    M = st.fts_mobility(np.zeros((1, 3)), A, ETA)
    expect = np.diag(np.r_[np.full(3, 1 / (6 * math.pi * ETA * A)),
                           np.full(3, 1 / (8 * math.pi * ETA * A**3)),
                           np.full(5, 3 / (20 * math.pi * ETA * A**3))])
    np.testing.assert_allclose(M, expect, rtol=1e-15, atol=0)
    g = rng.normal(size=(3, 3))
    E_inf = 0.5 * (g + g.T) - np.trace(g) * np.eye(3) / 3.0
    # rigid, force- and torque-free: [U; Ω; −E∞] = M [0; 0; S]
    S = np.linalg.solve(M[6:, 6:], -st.to_components(E_inf))
    np.testing.assert_allclose(st.from_components(S), -(20.0 / 3.0) * math.pi * ETA * A**3 * E_inf,
                               rtol=1e-13, atol=1e-15)
    np.testing.assert_allclose(M[:6, 6:], 0.0, atol=0)


# ---------------------------------------------------------------------------
# the matrix: FT blocks, Galerkin reference, symmetry, definiteness
# ---------------------------------------------------------------------------
def test_ft_blocks_equal_package_rpy(rng, platform):
    for x in (random_cluster(9, A, rng), cuboctahedron(A),
              np.array([[0.0, 0, 0], [2 * A, 0, 0], [4 * A, 0, 0], [4 * A, 2 * A, 0]])):
        n = len(x)
        M = st.fts_mobility(x, A, ETA)
        ref = RPY(A, ETA, platform=platform).matrix(x, rotation=True)
        assert M.shape == (11 * n, 11 * n)
        np.testing.assert_allclose(M[:6 * n, :6 * n], ref, rtol=0, atol=1e-14 * np.abs(ref).max())


@pytest.mark.parametrize("s, n_theta, tol", [(2.5, 24, 2e-8), (3.0, 16, 1e-12),
                                             (4.0, 16, 1e-13), (7.0, 12, 1e-13)])
def test_pair_blocks_match_galerkin_quadrature(rng, s, n_theta, tol):
    e = rng.normal(size=3)
    e /= np.linalg.norm(e)
    x = np.array([[0.3, -0.2, 0.5], [0.3, -0.2, 0.5] + s * A * e])
    M = st.fts_mobility(x, A, ETA)
    for i, j in ((1, 0), (0, 1)):
        blk = M[np.ix_(particle_index(2, i), particle_index(2, j))]
        ref = galerkin_pair_block(x[i], x[j], A, ETA, n_theta)
        assert np.abs(blk - ref).max() <= tol * np.abs(ref).max()


def test_three_body_assembly_matches_galerkin(rng):
    x = np.array([[0.0, 0, 0], [3.1 * A, 0.4 * A, -0.5 * A], [0.7 * A, -2.9 * A, 1.8 * A]])
    M = st.fts_mobility(x, A, ETA)
    for i, j in itertools.permutations(range(3), 2):
        blk = M[np.ix_(particle_index(3, i), particle_index(3, j))]
        ref = galerkin_pair_block(x[i], x[j], A, ETA, 16)
        assert np.abs(blk - ref).max() <= 1e-11 * np.abs(ref).max()


def test_symmetric_positive_definite(rng):
    clusters = [random_cluster(n, A, rng) for n in (2, 5, 12, 20, 24)]
    clusters += [cuboctahedron(A), np.c_[2.0 * A * np.arange(10), np.zeros(10), np.zeros(10)]]
    for x in clusters:
        n = len(x)
        M = st.fts_mobility(x, A, ETA)
        assert np.array_equal(M, M.T)
        d = unit_scaling(n, A, ETA)
        lam = np.linalg.eigvalsh(M * d[:, None] * d[None, :])
        assert lam.min() > 1e-3, lam.min()
        R = st.ft_effective_resistance(x, A, ETA)
        assert R.shape == (6 * n, 6 * n)
        np.testing.assert_allclose(R, R.T, rtol=0, atol=1e-14 * np.abs(R).max())
        assert np.linalg.eigvalsh(R / d[:6 * n, None] / d[None, :6 * n]).min() > 0.0
        # R is the FT block of the inverse, and stiffer than the FT-RPY inverse
        Minv = np.linalg.inv(M)
        np.testing.assert_allclose(R, Minv[:6 * n, :6 * n], rtol=0, atol=1e-9 * np.abs(R).max())
        gap = R - np.linalg.inv(M[:6 * n, :6 * n])
        assert np.linalg.eigvalsh(gap / d[:6 * n, None] / d[None, :6 * n]).min() > -1e-10


def test_overlap_and_bad_input_raise():
    with pytest.raises(ValueError, match="overlapping"):
        st.fts_mobility(np.array([[0.0, 0, 0], [1.99 * A, 0, 0]]), A, ETA)
    with pytest.raises(ValueError, match="overlapping"):
        st.pair_ft_effective_resistance(np.array([[3.0 * A, 0, 0], [0, 1.5 * A, 0]]), A, ETA)
    with pytest.raises(ValueError):
        st.pair_ft_effective_resistance(np.ones((2, 2)), A, ETA)
    st.fts_mobility(np.array([[0.0, 0, 0], [2.0 * A, 0, 0]]), A, ETA)  # contact is fine


def test_pair_function_is_the_two_bead_matrix(rng):
    r = rng.normal(size=(6, 3))
    r *= (A * rng.uniform(2.0, 9.0, 6) / np.linalg.norm(r, axis=1))[:, None]
    R = st.pair_ft_effective_resistance(r, A, ETA)
    assert R.shape == (6, 12, 12)
    for k in range(6):
        ref = st.ft_effective_resistance(np.array([np.zeros(3), r[k]]), A, ETA)
        np.testing.assert_allclose(R[k], ref, rtol=0, atol=1e-12 * np.abs(ref).max())
    assert st.pair_ft_effective_resistance(r[0], A, ETA).shape == (12, 12)


def test_rotation_and_parity_invariance(rng):
    x = random_cluster(6, A, rng)
    n = len(x)
    M = st.fts_mobility(x, A, ETA)
    Q = random_rotation(rng)
    G = np.zeros((11 * n, 11 * n))
    G[:3 * n, :3 * n] = np.kron(np.eye(n), Q)
    G[3 * n:6 * n, 3 * n:6 * n] = np.kron(np.eye(n), Q)    # pseudovectors: det Q = 1
    G[6 * n:, 6 * n:] = np.kron(np.eye(n), strain_rotation(Q))
    np.testing.assert_allclose(st.fts_mobility(x @ Q.T, A, ETA), G @ M @ G.T,
                               rtol=0, atol=1e-13 * np.abs(M).max())
    # inversion x → −x: U, F flip; Ω, T (pseudovectors) and E, S (even tensors) do not
    P = np.diag(np.r_[-np.ones(3 * n), np.ones(8 * n)])
    np.testing.assert_allclose(st.fts_mobility(-x, A, ETA), P @ M @ P,
                               rtol=0, atol=1e-13 * np.abs(M).max())
    # pair function
    r = rng.normal(size=3) * 2.0 * A
    r *= 2.7 * A / np.linalg.norm(r)
    R = st.pair_ft_effective_resistance(r, A, ETA)
    G4 = np.kron(np.eye(4), Q)
    np.testing.assert_allclose(st.pair_ft_effective_resistance(Q @ r, A, ETA), G4 @ R @ G4.T,
                               rtol=0, atol=1e-13 * np.abs(R).max())


def test_n100_is_fast():
    rng = np.random.default_rng(7)
    x = random_cluster(100, A, rng, box=30 * A, contact_fraction=0.1)
    st.fts_mobility(x, A, ETA)
    t0 = time.perf_counter()
    M = st.fts_mobility(x, A, ETA)
    elapsed = time.perf_counter() - t0
    assert M.shape == (1100, 1100)
    assert elapsed < 0.5, elapsed


# ---------------------------------------------------------------------------
# two spheres: against the exact resistance
# ---------------------------------------------------------------------------
E_DIR = np.array([1.0, 2.0, -2.0]) / 3.0


def test_two_spheres_far_apart_closer_to_exact():
    """FTS effective resistance against the exact table, s = 3 … 8.

    The stresslet reflections carry the O(s⁻⁴) error of the FT-RPY inverse,
    so where they enter (X^A, Y^B, Y^C_11) the FTS error is several times
    smaller.  They do not enter X^C (a rotlet on the line of centres strains
    nothing there) and enter Y^A only at O(s⁻⁸) (a transverse Stokeslet
    strains the other sphere only through its Faxén term): the leading Y^A
    error of both is the missing degenerate octupole, O(s⁻⁶).
    """
    s_values = (3.0, 3.5, 4.0, 4.5, 6.0, 8.0)
    rows = rel_errors(s_values, E_DIR)
    print_table(rows, "two spheres, moderate and large separations")
    for s, row in rows.items():
        for name in ("XA11", "XA12", "YB11", "YC11", "YB12"):
            ft, fts, _ = row[name]
            assert abs(fts) < 0.4 * abs(ft), (s, name, ft, fts)
        for name in ("YA11", "YA12"):
            ft, fts, _ = row[name]
            assert abs(fts) <= abs(ft), (s, name, ft, fts)
        for name in ("XC11", "XC12"):
            ft, fts, ex = row[name]
            assert abs(fts - ft) * abs(ex) < 1e-12, (s, name)
        # Y^C_12 (itself O(s⁻³)) is the exception: the FTS error is larger than
        # the FT-RPY one (both O(s⁻⁹) absolute, 2e-4 vs 3e-5 at s = 3), but tiny
        # against the self term Y^C_11 ≈ 1
        ft, fts, ex = row["YC12"]
        assert abs(fts * ex) < 6.0 * s**-9
    # the FTS errors at s = 3 … 8, summed over the ten functions, shrink 3–30×
    for s, row in rows.items():
        tot_ft = sum(abs(row[n][0] * row[n][2]) for n in NAMES)
        tot_fts = sum(abs(row[n][1] * row[n][2]) for n in NAMES)
        assert tot_fts < 0.35 * tot_ft, (s, tot_ft, tot_fts)


def test_error_decays_like_s_minus_6():
    """|R_FTS − R_exact| decays like s⁻⁶ or faster; the FT-RPY error like s⁻⁴."""
    s1, s2 = 10.0, 20.0
    (ex1, ft1, fts1), (ex2, ft2, fts2) = three_models(s1, E_DIR), three_models(s2, E_DIR)
    print("\neffective decay exponents of |error| between s = 10 and 20 (FT-RPY, FTS):")
    for name in NAMES:
        p_fts = math.log(abs(fts1[name] - ex1[name]) / abs(fts2[name] - ex2[name])) / math.log(2)
        p_ft = math.log(abs(ft1[name] - ex1[name]) / abs(ft2[name] - ex2[name])) / math.log(2)
        print(f"  {name}: {p_ft:5.2f}  {p_fts:5.2f}")
        assert p_fts > 5.8, (name, p_fts)
    p = math.log(abs(ft1["XA11"] - ex1["XA11"]) / abs(ft2["XA11"] - ex2["XA11"])) / math.log(2)
    assert 3.8 < p < 4.2


def test_jeffrey_onishi_series_orders():
    """Which terms of the far-field series each approximation captures.

    Exact (Jeffrey & Onishi 1984; Batchelor 1976), equal spheres, s = r/a:
    mobility x^a_11 = 1 − 15/4 s⁻⁴ + 11/2 s⁻⁶ + O(s⁻⁸), y^a_11 = 1 −
    17/16 s⁻⁶ + O(s⁻⁸).  The s⁻⁴ term is one stresslet reflection; the FT-RPY
    inverse has none, so its X^A_11 errs by 15/4 s⁻⁴ (and X^A_12 by −45/4 s⁻⁵,
    Y^C_11 by 15/4 s⁻⁶).  The FTS approximation contains every reflection
    through a stresslet with its Faxén terms; the first missing one is the
    response of a sphere to the second gradient of the incident flow (a
    degenerate octupole, disturbance ~ a⁵/r³ after an incident gradient
    ~ s⁻³), so all ten functions must match the series through s⁻⁵, and the
    mobility errs at s⁻⁶: its single stresslet reflection gives x^a_11 =
    1 − (5/12)(3 − (24/5) s⁻²)² s⁻⁴ + O(s⁻⁸) = 1 − 15/4 s⁻⁴ + 12 s⁻⁶, so
    X^A_11 errs by 12 − 11/2 = 13/2 at s⁻⁶; a transverse Stokeslet strains
    the other sphere only at O(s⁻⁴), so y^a_11 = 1 + O(s⁻⁸) and Y^A_11 misses
    the whole 17/16 s⁻⁶.
    """
    fa = 6 * math.pi * ETA * A

    def mobility_11(R):
        m = np.linalg.inv(R) * fa
        return m[2, 2], m[0, 0]      # e = ẑ: x^a_11, y^a_11

    for s in (16.0, 32.0):
        r = np.array([0.0, 0.0, s * A])
        ez = np.array([0.0, 0.0, 1.0])
        ex, ft, fts = (scalars(R, ez) for R in (
            ts.pair_resistance(r, A, ETA), ts.pair_far_field_resistance(r, A, ETA),
            st.pair_ft_effective_resistance(r, A, ETA)))
        # FT-RPY: stresslet reflection missing at s⁻⁴ (and s⁻⁵, s⁻⁶)
        assert (ex["XA11"] - ft["XA11"]) * s**4 == pytest.approx(15 / 4, rel=0.1 * (16 / s) ** 2)
        assert (ex["XA12"] - ft["XA12"]) * s**5 == pytest.approx(-45 / 4, rel=0.2 * (16 / s) ** 2)
        assert (ex["YC11"] - ft["YC11"]) * s**6 == pytest.approx(15 / 4, rel=0.1 * (16 / s) ** 2)
        # FTS: every function exact through s⁻⁵
        for name in NAMES:
            assert abs(ex[name] - fts[name]) * s**6 < 7.0, name
        assert (ex["XA11"] - fts["XA11"]) * s**6 == pytest.approx(13 / 2, rel=0.1 * (16 / s) ** 2)
        assert (ex["YA11"] - fts["YA11"]) * s**6 == pytest.approx(17 / 16, rel=0.1 * (16 / s) ** 2)
        # mobility level: the exact series, and what FTS keeps of it
        x_ex, y_ex = mobility_11(ts.pair_resistance(r, A, ETA))
        x_fts, y_fts = mobility_11(st.pair_ft_effective_resistance(r, A, ETA))
        assert (x_ex - 1 + 15 / 4 * s**-4) * s**6 == pytest.approx(11 / 2, rel=0.05)
        assert (y_ex - 1) * s**6 == pytest.approx(-17 / 16, rel=0.05)
        assert (x_fts - 1 + 15 / 4 * s**-4) * s**6 == pytest.approx(12.0, rel=0.05)
        assert abs(y_fts - 1) * s**6 < 0.05


def test_near_contact_table():
    """Record the accuracy near contact (s = 2.2 … 4.5); FTS still helps X^A, Y^B, Y^C_11."""
    rows = rel_errors((2.2, 2.5, 3.0, 4.0, 4.5), E_DIR)
    print_table(rows, "two spheres near contact")
    for s, row in rows.items():
        for name in ("XA11", "XA12", "YA11", "YA12", "YB11", "YB12", "YC11"):
            ft, fts, _ = row[name]
            assert abs(fts) < abs(ft), (s, name)
