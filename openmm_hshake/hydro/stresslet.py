"""Force–torque–stresslet (FTS) far-field grand mobility of equal spheres.

The FT-level RPY mobility of the package (``RPY(a, eta).matrix(x,
rotation=True)``) treats every bead as a point force and a point torque with
finite-size (Faxén) corrections.  Rigid spheres also resist being strained by
the flow of their neighbours: each one exerts a *stresslet* on the fluid, and
the flow of that stresslet changes the motion of the others.  Stokesian
dynamics (Durlofsky, Brady & Bossis 1987) keeps the stresslets in the
far-field mobility; this module builds that 11N × 11N grand mobility at the
Rotne–Prager level and the force–torque resistance it implies for rigid
spheres.

Conventions
-----------
Particles i = 1 … N, equal radius a, viscosity η, in unbounded fluid at rest
at infinity (or in a linear ambient flow U∞, Ω∞, E∞; see below).

* F_i, T_i, S_i: force, torque and stresslet *exerted by particle i on the
  fluid* (the package's sign: minus the hydrodynamic force on the bead).
* U_i, Ω_i: velocity and angular velocity of particle i; E_i: the rate of
  strain of its surface motion (E_i = 0 for a rigid sphere).
* The grand mobility M∞ is defined by

      [U − U∞; Ω − Ω∞; E − E∞] = M∞ [F; T; S],

  where U∞, Ω∞, E∞ are the ambient velocity, angular velocity (half the
  vorticity) and rate of strain at the particle centres.  For rigid spheres
  the strain rows read −E∞ = M_EF F + M_ET T + M_ES S: the sign convention
  of Durlofsky, Brady & Bossis (1987), §2.
  A single rigid sphere held in a pure straining flow E∞ therefore exerts
  S = −(20/3)πηa³ E∞ on the fluid, i.e. the fluid exerts +(20/3)πηa³ E∞ on it.
* Layout of vectors and of the matrix rows and columns: all U components,
  particle-major (U1x, U1y, U1z, U2x, …, 3N rows), then all Ω (3N rows), then
  all strain components (5N rows, five per particle), and likewise F, T, S.
  The first 6N rows and columns are exactly the package's RPY grand mobility.
* Symmetric traceless tensors are stored as five components in the
  orthonormal basis :data:`STRESSLET_BASIS` (Frobenius product A:B = A_kl B_kl):

      B1 = (x̂x̂ − ŷŷ)/√2,          B2 = (2ẑẑ − x̂x̂ − ŷŷ)/√6,
      B3 = (x̂ŷ + ŷx̂)/√2,          B4 = (x̂ẑ + ẑx̂)/√2,
      B5 = (ŷẑ + ẑŷ)/√2,

  with components s_p = B_p : S and S = Σ_p s_p B_p.  Because the basis is
  orthonormal, E : S = Σ_p e_p s_p, the dissipation is a plain dot product
  and M∞ is a symmetric matrix; its strain self block is 3/(20πηa³) times the
  5 × 5 identity.  :func:`to_components` and :func:`from_components` convert.

Model
-----
Each sphere is represented by the exact single-sphere flow of its force,
torque and stresslet (Stokeslet with its degenerate quadrupole, rotlet,
stresslet with its potential quadrupole), and the motion it induces on
another sphere is read off with the Faxén laws.  This is the generalised
Rotne–Prager tensor of Wajnryb et al. (2013) at the FTS level, equivalently
the far-field mobility M∞ of Durlofsky, Brady & Bossis (1987) and Kim &
Karrila (1991), ch. 9.  For non-overlapping spheres it is symmetric positive
definite (it is the Galerkin projection of the Stokes single-layer operator
on the rigid-motion-plus-strain surface velocities).  Overlapping spheres (r < 2a)
are not handled and raise ValueError.

Far-field accuracy for two spheres (see ``tests/validation/test_stresslet.py``):
the FT-level RPY inverse misses the stresslet reflections, so its resistance
functions err at O(s⁻⁴) (s = r/a; X^A_11 by 15/4 s⁻⁴, X^A_12 at s⁻⁵, Y^C_11
at s⁻⁶).  The FTS effective resistance :func:`pair_ft_effective_resistance`
contains every reflection through a stresslet and reproduces the
Jeffrey–Onishi series of all ten functions through s⁻⁵.  Its first errors
are those of the first missing multipole, the response of a sphere to the
second gradient of the incident flow (a degenerate octupole): X^A_11 and
Y^A_11 at s⁻⁶ (by 13/2 and 17/16), X^A_12, Y^A_12, Y^B_11 at s⁻⁷, Y^B_12,
Y^C_11 at s⁻⁸, Y^C_12 at s⁻⁹.  The stresslet does not couple to rotation
about the line of centres, so X^C is that of the FT-RPY inverse; Y^A gains
little (a transverse Stokeslet strains the other sphere only through its
Faxén term); Y^C_12 is *less* accurate than with the FT-RPY inverse (both
O(s⁻⁹), e.g. 1 % against 0.13 % relative at s = 3, for a function that is
itself only 0.02 there).

References
----------
.. [1] L. Durlofsky, J. F. Brady and G. Bossis, "Dynamic simulation of
   hydrodynamically interacting particles", J. Fluid Mech. 180, 21–49 (1987).
.. [2] S. Kim and S. J. Karrila, *Microhydrodynamics*, Butterworth–Heinemann
   (1991), ch. 3 (Faxén laws) and ch. 9 (multipole mobility).
.. [3] E. Wajnryb, K. A. Mizerski, P. J. Zuk and P. Szymczak, "Generalization
   of the Rotne–Prager–Yamakawa mobility and shear disturbance tensors",
   J. Fluid Mech. 731, R3 (2013).
.. [4] D. J. Jeffrey and Y. Onishi, J. Fluid Mech. 139, 261–290 (1984).
"""

from __future__ import annotations

import math

import numpy as np
from scipy.linalg import cho_factor, cho_solve

from .. import units
from .._linalg import serial_blas
from .blocks import cross_matrix

__all__ = [
    "STRESSLET_BASIS",
    "to_components",
    "from_components",
    "fts_mobility",
    "ft_effective_resistance",
    "pair_ft_effective_resistance",
]


def _basis():
    b = np.zeros((5, 3, 3))
    r2, r6 = 1.0 / math.sqrt(2.0), 1.0 / math.sqrt(6.0)
    b[0, 0, 0], b[0, 1, 1] = r2, -r2
    b[1, 0, 0], b[1, 1, 1], b[1, 2, 2] = -r6, -r6, 2.0 * r6
    b[2, 0, 1] = b[2, 1, 0] = r2
    b[3, 0, 2] = b[3, 2, 0] = r2
    b[4, 1, 2] = b[4, 2, 1] = r2
    b.setflags(write=False)
    return b


#: Orthonormal basis (5, 3, 3) of the symmetric traceless 3 × 3 tensors, in
#: the order used for the stresslet / strain components (module docstring).
STRESSLET_BASIS = _basis()

# Tolerance on contact: pairs with r ≥ 2a(1 − _CONTACT_TOL) count as touching,
# so that beads placed at contact by arithmetic are accepted.
_CONTACT_TOL = 1e-12


def to_components(tensor):
    """Components s_p = B_p : S of (the symmetric traceless part of) tensors.

    Parameters
    ----------
    tensor : array_like, shape (..., 3, 3)

    Returns
    -------
    numpy.ndarray, shape (..., 5)
        Components in :data:`STRESSLET_BASIS`.  The antisymmetric part and the
        trace of ``tensor`` are orthogonal to the basis and drop out.
    """
    t = np.asarray(tensor, dtype=float)
    return np.einsum("pkl,...kl->...p", STRESSLET_BASIS, t)


def from_components(components):
    """Symmetric traceless tensors S = Σ_p s_p B_p from their five components.

    Parameters
    ----------
    components : array_like, shape (..., 5)

    Returns
    -------
    numpy.ndarray, shape (..., 3, 3)
    """
    c = np.asarray(components, dtype=float)
    return np.einsum("...p,pkl->...kl", c, STRESSLET_BASIS)


# ---------------------------------------------------------------------------
# pair blocks
# ---------------------------------------------------------------------------
def _pair_blocks(r, a, eta):
    """Grand-mobility blocks for target i, source j, r = x_i − x_j (m, 3), r ≥ 2a.

    Returns a dict of arrays: UF, WT, WF (m, 3, 3), US, WS (m, 3, 5) and
    ES (m, 5, 5).  The remaining blocks follow by reciprocity:
    UT_ij = WF_ij, EF_ij = −US_ijᵀ, ET_ij = WS_ijᵀ.
    """
    dist = np.linalg.norm(r, axis=-1)
    e = r / dist[:, None]
    rho = a / dist                              # 1/s
    rho2 = rho * rho
    ee = e[:, :, None] * e[:, None, :]
    eye = np.eye(3)

    def c(v):
        return v[:, None, None]

    k8 = 1.0 / (8.0 * math.pi * eta)
    # RPY, eqs. of Rotne & Prager (1969) / Yamakawa (1970) for r ≥ 2a:
    # UF = [(3/4)(a/r) + (1/2)(a/r)³] I + [(3/4)(a/r) − (3/2)(a/r)³] ee, over 6πηa
    uf = (c(0.75 * rho + 0.5 * rho**3) * eye + c(0.75 * rho - 1.5 * rho**3) * ee) \
        / (6.0 * math.pi * eta * a)
    # WT = [−(1/2) I + (3/2) ee] (a/r)³ / (8πηa³)
    wt = c(rho**3 * k8 / a**3) * (-0.5 * eye + 1.5 * ee)
    # Ω_i = F_j × r / (8πη r³)  →  WF = −[e]× / (8πη r²)
    wf = -c(k8 / dist**2) * cross_matrix(e)

    be = np.einsum("pkl,ml->mpk", STRESSLET_BASIS, e)   # (B_p e), (m, 5, 3)
    v = np.einsum("mpk,mk->mp", be, e)                  # e·B_p·e, (m, 5)
    # U_i = (1 + a²/6 ∇²)(1 + a²/10 ∇²) u_S(x_i):
    # U = [(3 − 8ρ²) e (e·S·e) + (16/5) ρ² S·e] / (8πη r²)
    us = (c(3.0 - 8.0 * rho2) * e[:, :, None] * v[:, None, :]
          + c(3.2 * rho2) * np.swapaxes(be, 1, 2)) * c(k8 / dist**2)
    # Ω_i = ½ ∇ × u_S(x_i) = 3 (S·e) × e / (8πη r³)
    ws = np.swapaxes(np.cross(be, e[:, None, :]), 1, 2) * c(3.0 * k8 / dist**3)
    # E_i = (1 + a²/10 ∇²) e[u_S](x_i), contracted with B_p:
    # [6 (B_p e)·(S e) − 15 v_p (e·S·e)
    #  + ρ² (42 v_p (e·S·e) − 24 (B_p e)·(S e) + (12/5) B_p:S)] / (8πη r³)
    bb = be @ np.swapaxes(be, 1, 2)                     # (B_p e)·(B_q e)
    vv = v[:, :, None] * v[:, None, :]
    es = (c(6.0 - 24.0 * rho2) * bb + c(42.0 * rho2 - 15.0) * vv
          + c(2.4 * rho2) * np.eye(5)) * c(k8 / dist**3)
    return {"UF": uf, "WT": wt, "WF": wf, "US": us, "WS": ws, "ES": es}


def _self_factors(a, eta):
    return (1.0 / (6.0 * math.pi * eta * a), 1.0 / (8.0 * math.pi * eta * a**3),
            3.0 / (20.0 * math.pi * eta * a**3))


def _check_contacts(dist, a, labels):
    bad = dist < 2.0 * a * (1.0 - _CONTACT_TOL)
    if np.any(bad):
        k = np.flatnonzero(bad)[:5]
        raise ValueError(
            f"overlapping spheres ({labels(k)}, r/a = {(dist[k] / a).tolist()} < 2): "
            "the FTS far-field mobility is defined for non-overlapping beads only"
        )


def _scalars(radius, viscosity):
    a = units.positive_scalar(radius, units.LENGTH, "radius")
    eta = units.positive_scalar(viscosity, units.VISCOSITY, "viscosity")
    return a, eta


def _place(big, blocks, n, row0, col0, p, q):
    """Write (n*n, p, q) row-major pair blocks into big[row0:, col0:] particle-major."""
    big[row0:row0 + p * n, col0:col0 + q * n] = (
        blocks.reshape(n, n, p, q).transpose(0, 2, 1, 3).reshape(p * n, q * n))


def fts_mobility(x, radius, viscosity):
    """Rotne–Prager-level force–torque–stresslet grand mobility M∞.

    Parameters
    ----------
    x : (N, 3) array_like or openmm.unit.Quantity
        Bead centres (bare floats in the unit system of ``radius``).
    radius : float or openmm.unit.Quantity
        Bead radius a (all beads equal).
    viscosity : float or openmm.unit.Quantity
        Fluid viscosity η.

    Returns
    -------
    numpy.ndarray, shape (11N, 11N)
        M∞ with [U − U∞; Ω − Ω∞; E − E∞] = M∞ [F; T; S]: rows and columns
        all U / F components (3N, particle-major), then all Ω / T (3N), then
        all strain / stresslet components (5N, five per particle in
        :data:`STRESSLET_BASIS`).  F, T, S are exerted by the particles on
        the fluid.  Symmetric positive definite; its leading 6N × 6N block
        is ``RPY(radius, viscosity).matrix(x, rotation=True)``.

    Raises
    ------
    ValueError
        If two beads overlap (r < 2a(1 − 1e-12); contact r = 2a is
        accepted), two centres coincide, or on bad shapes / non-finite
        positions.

    Notes
    -----
    Each particle j is represented by the exact flow of a single rigid
    sphere carrying F_j, T_j, S_j (k = 1/(8πη), J = I/r + rr/r³ the Oseen
    tensor, r the vector from the centre):

    (1) u = k (1 + a²/6 ∇²) J·F + k T × r/r³ − k (1 + a²/10 ∇²) ∂_l J_kn S_nl,

    and the motion it imposes on particle i follows from the Faxén laws
    (Kim & Karrila 1991, ch. 3; Durlofsky, Brady & Bossis 1987, §2)

    (2) U_i = (1 + a²/6 ∇²) u(x_i),   Ω_i = ½ ∇ × u(x_i),
        E_i = (1 + a²/10 ∇²) ½(∇u + ∇uᵀ)(x_i).

    With r = x_i − x_j, r = |r|, e = r/r and ρ = a/r this gives the pair
    blocks (target i, source j):

    (3) UF = [(3/4 ρ + 1/2 ρ³) I + (3/4 ρ − 3/2 ρ³) ee] / (6πηa),
        WT = k (−I + 3ee)/(2r³),   WF = UT = −k [e]×/r²
        (RPY: Rotne & Prager 1969, Yamakawa 1970; Ω_i = k F_j × r/r³);
    (4) US: U_i = k/r² [(3 − 8ρ²) e (e·S_j·e) + (16/5) ρ² S_j·e]
        (the two Faxén operators combine to 1 + (4a²/15) ∇²);
    (5) WS: Ω_i = 3k (S_j·e) × e / r³ (the potential quadrupole is a
        gradient and has no curl);
    (6) ES: E_i : B = k/r³ [6 (B·e)·(S_j·e) − 15 (e·B·e)(e·S_j·e)
        + ρ² (42 (e·B·e)(e·S_j·e) − 24 (B·e)·(S_j·e) + (12/5) B : S_j)]
        (the operators combine to 1 + (a²/5) ∇²; ∇⁴J = 0);
    (7) by reciprocity EF_ij = (US_ji)ᵀ = −(US_ij)ᵀ and ET_ij = (WS_ji)ᵀ,
        i.e. E_i = k/r² [−(3 − 8ρ²)(e·F_j) ee − (8/5) ρ² (F_j e + e F_j)]
        (traceless part) and E_i = −(3k/2r³) [(T_j × e) e + e (T_j × e)],
        the Faxén strain
        of the Stokeslet and of the rotlet in (1), as it must be.

    Self blocks: I/(6πηa), I/(8πηa³) and 3/(20πηa³) I₅ (a rigid sphere in a
    straining flow carries S = −(20/3)πηa³ E∞; Batchelor 1970); the other
    self blocks vanish by isotropy.  Equations (3)–(7) are the Galerkin
    (surface-averaged) Oseen tensor of Wajnryb et al. (2013) for r ≥ 2a;
    the test suite checks them against that definition by quadrature.

    Building the matrix for N = 100 takes a few tens of milliseconds.
    """
    a, eta = _scalars(radius, viscosity)
    x = units.positions_to_md(x)
    if not np.all(np.isfinite(x)):
        raise ValueError("positions must be finite")
    n = len(x)
    i, j = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
    i, j = i.ravel(), j.ravel()
    off = i != j
    r = x[i] - x[j]
    dist = np.linalg.norm(r, axis=1)
    _check_contacts(dist[off], a, lambda k: f"beads {np.c_[i[off][k], j[off][k]].tolist()}")

    safe = r.copy()
    safe[~off] = (2.0 * a, 0.0, 0.0)             # dummy, overwritten below
    blk = _pair_blocks(safe, a, eta)
    mu_t, mu_r, mu_s = _self_factors(a, eta)
    diag = ~off
    for key in blk:
        blk[key][diag] = 0.0
    blk["UF"][diag] = mu_t * np.eye(3)
    blk["WT"][diag] = mu_r * np.eye(3)
    blk["ES"][diag] = mu_s * np.eye(5)

    M = np.empty((11 * n, 11 * n))
    u0, w0, e0 = 0, 3 * n, 6 * n
    _place(M, blk["UF"], n, u0, u0, 3, 3)
    _place(M, blk["WF"], n, w0, u0, 3, 3)
    _place(M, blk["WF"], n, u0, w0, 3, 3)        # UT_ij = WF_ij
    _place(M, blk["WT"], n, w0, w0, 3, 3)
    _place(M, blk["US"], n, u0, e0, 3, 5)
    _place(M, blk["WS"], n, w0, e0, 3, 5)
    _place(M, blk["ES"], n, e0, e0, 5, 5)
    # reciprocity: the strain rows are the transposes of the stresslet columns
    M[e0:, :e0] = M[:e0, e0:].T
    return M


def _scaling(n, a, eta):
    """Congruence D with D M∞ D having unit self blocks."""
    mu_t, mu_r, mu_s = _self_factors(a, eta)
    return np.concatenate([np.full(3 * n, mu_t**-0.5), np.full(3 * n, mu_r**-0.5),
                           np.full(5 * n, mu_s**-0.5)])


def ft_effective_resistance(x, radius, viscosity):
    """Force–torque resistance of rigid spheres in the far-field FTS approximation.

    Parameters
    ----------
    x : (N, 3) array_like or openmm.unit.Quantity
        Bead centres.
    radius, viscosity : float or openmm.unit.Quantity
        As in :func:`fts_mobility`.

    Returns
    -------
    numpy.ndarray, shape (6N, 6N)
        R with [F; T] = R [U; Ω] (F, T exerted on the fluid, zero ambient
        flow, stresslets free): rows and columns all U (3N, particle-major)
        then all Ω (3N), the layout of the package's 6N × 6N matrices.
        Symmetric positive definite.

    Raises
    ------
    ValueError
        As :func:`fts_mobility`.

    Notes
    -----
    R is the FT–FT block of (M∞)⁻¹.  Rigid spheres in fluid at rest have
    E = 0, so the strain rows of M∞ fix the stresslets,
    S = −M_SS⁻¹ M_S,FT [F; T], and [U; Ω] = (M_FT,FT − M_FT,S M_SS⁻¹ M_S,FT)
    [F; T]; R is the inverse of this Schur complement, computed here with
    Cholesky factorisations of the rescaled (unit self blocks) matrices
    (Durlofsky, Brady & Bossis 1987, §2).  Relative to the inverse of the
    FT-level RPY mobility it adds the stresslet reflections, which carry the
    leading O(s⁻⁴) two-body error of the latter; R − (M_FT,FT)⁻¹ is positive
    semi-definite.  Two-body accuracy: see the module docstring (exact
    through s⁻⁵; X^C unchanged, Y^C_12 slightly worse than FT-RPY).
    """
    a, eta = _scalars(radius, viscosity)
    M = fts_mobility(x, a, eta)
    n = M.shape[0] // 11
    d = _scaling(n, a, eta)
    Ms = M * d[:, None] * d[None, :]
    k = 6 * n
    with serial_blas():  # small dense solves: see openmm_hshake._linalg
        css = cho_factor(Ms[k:, k:], lower=True)
        schur = Ms[:k, :k] - Ms[:k, k:] @ cho_solve(css, Ms[k:, :k])
        schur = 0.5 * (schur + schur.T)
        R = cho_solve(cho_factor(schur, lower=True), np.eye(k))
    R = R * d[:k, None] * d[None, :k]
    return 0.5 * (R + R.T)


def pair_ft_effective_resistance(r_vec, radius, viscosity):
    """FTS effective force–torque resistance of isolated pairs of spheres.

    Parameters
    ----------
    r_vec : array_like or openmm.unit.Quantity, shape (m, 3) or (3,)
        Separation vectors r = x2 − x1, |r| ≥ 2a.
    radius, viscosity : float or openmm.unit.Quantity
        As in :func:`fts_mobility`.

    Returns
    -------
    numpy.ndarray, shape (m, 12, 12) or (12, 12)
        R with [F1; F2; T1; T2] = R [U1; U2; Ω1; Ω2], the layout of
        :func:`openmm_hshake.hydro.two_sphere.pair_resistance`; for each pair it
        equals ``ft_effective_resistance([x1, x2], radius, viscosity)``.

    Raises
    ------
    ValueError
        For overlapping pairs (|r| < 2a), bad shapes or non-finite input.

    Notes
    -----
    Vectorised over pairs: the 22 × 22 FTS mobility of each pair is built
    from the blocks of :func:`fts_mobility` and its FT–FT Schur complement
    inverted in one batched solve.  Suitable as the far-field term R_ff of a
    pairwise lubrication correction R_exact − R_ff that does not double
    count the stresslet reflections.
    """
    a, eta = _scalars(radius, viscosity)
    r = np.asarray(units.to_md(r_vec, units.LENGTH, "r_vec"), dtype=float)
    one = r.ndim == 1
    r = np.atleast_2d(r)
    if r.ndim != 2 or r.shape[1] != 3:
        raise ValueError(f"r_vec must have shape (m, 3) or (3,), got {np.shape(r_vec)}")
    if not np.all(np.isfinite(r)):
        raise ValueError("r_vec must be finite")
    m = r.shape[0]
    dist = np.linalg.norm(r, axis=1)
    _check_contacts(dist, a, lambda k: f"pairs {k.tolist()}")

    # blocks (target, source) = (1, 2) with r_12 = x1 − x2 = −r, and (2, 1) with +r
    b12 = _pair_blocks(-r, a, eta)
    b21 = _pair_blocks(r, a, eta)
    mu_t, mu_r, mu_s = _self_factors(a, eta)
    M = np.zeros((m, 22, 22))
    U, W, E = (0, 3), (6, 9), (12, 17)        # row offsets of particles 1, 2
    for p in range(2):
        M[:, U[p]:U[p] + 3, U[p]:U[p] + 3] = mu_t * np.eye(3)
        M[:, W[p]:W[p] + 3, W[p]:W[p] + 3] = mu_r * np.eye(3)
        M[:, E[p]:E[p] + 5, E[p]:E[p] + 5] = mu_s * np.eye(5)
    for (p, q), b in (((0, 1), b12), ((1, 0), b21)):
        M[:, U[p]:U[p] + 3, U[q]:U[q] + 3] = b["UF"]
        M[:, W[p]:W[p] + 3, U[q]:U[q] + 3] = b["WF"]
        M[:, U[p]:U[p] + 3, W[q]:W[q] + 3] = b["WF"]
        M[:, W[p]:W[p] + 3, W[q]:W[q] + 3] = b["WT"]
        M[:, U[p]:U[p] + 3, E[q]:E[q] + 5] = b["US"]
        M[:, W[p]:W[p] + 3, E[q]:E[q] + 5] = b["WS"]
        M[:, E[p]:E[p] + 5, E[q]:E[q] + 5] = b["ES"]
    M[:, 12:, :12] = np.swapaxes(M[:, :12, 12:], 1, 2)

    d = _scaling(2, a, eta)
    Ms = M * d[:, None] * d[None, :]
    schur = Ms[:, :12, :12] - Ms[:, :12, 12:] @ np.linalg.solve(Ms[:, 12:, 12:], Ms[:, 12:, :12])
    R = np.linalg.inv(0.5 * (schur + np.swapaxes(schur, 1, 2)))
    R = R * d[:12, None] * d[None, :12]
    R = 0.5 * (R + np.swapaxes(R, 1, 2))
    return R[0] if one else R
