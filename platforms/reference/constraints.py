"""Reference (numpy) constraint kernels: values, Wilson gradients, HSHAKE stage I.

Written for readability and vectorised over constraints of one kind.  Every
other platform is tested against these functions.

Constraint encoding (shared by every platform)
----------------------------------------------
``kinds`` (l,) int64
    0 = distance, 1 = angle, 2 = torsion.
``indices`` (l, 4) int64
    Particle indices per slot, padded with -1: a distance uses slots 0-1
    (i, j), an angle slots 0-2 (a, b, c; the angle is at b), a torsion all four
    slots (a, b, c, d; the dihedral about the b-c bond).
``targets`` (l,) float64
    d (not d²) for a distance, α or β in radians for an angle or a torsion.

Constraint functions (Kutteh 2004, Sec. III D)
----------------------------------------------
* distance (Eq. 40): σ = |r_i - r_j|² - d², ∇_i σ = 2 r_ij, ∇_j σ = -2 r_ij;
* angle (Eq. 43): σ = φ - α with φ = atan2(|u × v|, u · v), u = r_a - r_b,
  v = r_c - r_b; the gradients are the Wilson B vectors
  ∇_a φ = (ê_u × n̂)/|u|, ∇_c φ = (n̂ × ê_v)/|v|, ∇_b φ = -∇_a φ - ∇_c φ with
  n̂ = (u × v)/|u × v|;
* torsion (Eq. 46, signed): σ = wrap(τ - β) in (-π, π], where, with
  b1 = r_b - r_a, b2 = r_c - r_b, b3 = r_d - r_c, n1 = b1 × b2, n2 = b2 × b3,
  τ = atan2(|b2| b1 · n2, n1 · n2) (IUPAC sign: positive for a clockwise
  rotation of the near bond onto the far one, viewed along b → c).  The
  gradient is the Blondel–Karplus (Bekker) form
  ∇_a τ = -|b2| n1/|n1|², ∇_d τ = |b2| n2/|n2|²,
  ∇_b τ = -(1 + p) ∇_a τ + q ∇_d τ, ∇_c τ = p ∇_a τ - (1 + q) ∇_d τ,
  with p = b1 · b2/|b2|², q = b3 · b2/|b2|².

Singular geometry
-----------------
:func:`constraint_singularities` returns one code per constraint (see the
``REGULAR`` ... ``NONFINITE`` constants).  A gradient is singular where a
distance constraint's beads coincide (|r_ij| <= 1e-6 d), a bond of an angle or
torsion has (relative) zero length (<= 1e-6 of the constraint's longest bond),
an angle is within sin φ < 1e-6 of 0 or π, or a torsion's bond angle at b or
c is.  The value and gradient kernels do no validation: for a singular
constraint the gradient rows are NaN (deliberately, never a silent finite
number), and the public :class:`openmm_hshake.constraints.ConstraintSet`
raises before it hands them out.
"""

from __future__ import annotations

import math

import numpy as np

from ..protocol import (ANGLE, COINCIDENT, COLLINEAR_ANGLE, COLLINEAR_TORSION_B,
                        COLLINEAR_TORSION_C, DISTANCE, NONFINITE, REGULAR, SINGULAR_LENGTH,
                        SINGULAR_SIN, TORSION)

from openmm_hshake.constraints.geometry import wrap_angle

__all__ = ["constraint_values", "constraint_gradients", "constraint_singularities",
           "stage_one_sweep"]



def _norm(v):
    return np.sqrt(np.einsum("...i,...i->...", v, v))


def _dot(u, v):
    return np.einsum("...i,...i->...", u, v)


def _safe(den):
    """Denominator with zeros replaced by 1 (the rows are masked afterwards)."""
    return np.where(den > 0.0, den, 1.0)


def _distance(x, idx, d):
    """Values, gradients (m, 2, 3) and codes of distance constraints."""
    rij = x[idx[:, 0]] - x[idx[:, 1]]
    r2 = _dot(rij, rij)
    sigma = r2 - d * d
    grad = np.stack([2.0 * rij, -2.0 * rij], axis=1)
    code = np.where(r2 <= (SINGULAR_LENGTH * d) ** 2, COINCIDENT, REGULAR)
    return sigma, grad, code


def _angle(x, idx, alpha):
    """Values, Wilson B vectors (m, 3, 3) and codes of angle constraints."""
    u = x[idx[:, 0]] - x[idx[:, 1]]
    v = x[idx[:, 2]] - x[idx[:, 1]]
    lu, lv = _norm(u), _norm(v)
    w = np.cross(u, v)
    lw = _norm(w)
    phi = np.arctan2(lw, _dot(u, v))
    longest = np.maximum(lu, lv)
    coincident = np.minimum(lu, lv) <= SINGULAR_LENGTH * longest
    sin_phi = lw / _safe(lu * lv)
    code = np.where(
        coincident, COINCIDENT, np.where(sin_phi < SINGULAR_SIN, COLLINEAR_ANGLE, REGULAR)
    )
    n_hat = w / _safe(lw)[:, None]
    g_a = np.cross(u, n_hat) / _safe(lu * lu)[:, None]
    g_c = np.cross(n_hat, v) / _safe(lv * lv)[:, None]
    grad = np.stack([g_a, -g_a - g_c, g_c], axis=1)
    return phi - alpha, grad, code


def _torsion(x, idx, beta):
    """Values, Blondel–Karplus gradients (m, 4, 3) and codes of torsions."""
    b1 = x[idx[:, 1]] - x[idx[:, 0]]
    b2 = x[idx[:, 2]] - x[idx[:, 1]]
    b3 = x[idx[:, 3]] - x[idx[:, 2]]
    l1, l2, l3 = _norm(b1), _norm(b2), _norm(b3)
    n1 = np.cross(b1, b2)
    n2 = np.cross(b2, b3)
    n1sq, n2sq = _dot(n1, n1), _dot(n2, n2)
    tau = np.arctan2(l2 * _dot(b1, n2), _dot(n1, n2))
    longest = np.maximum(np.maximum(l1, l2), l3)
    coincident = np.minimum(np.minimum(l1, l2), l3) <= SINGULAR_LENGTH * longest
    sin_b = np.sqrt(n1sq) / _safe(l1 * l2)
    sin_c = np.sqrt(n2sq) / _safe(l2 * l3)
    code = np.where(
        coincident,
        COINCIDENT,
        np.where(
            sin_b < SINGULAR_SIN,
            COLLINEAR_TORSION_B,
            np.where(sin_c < SINGULAR_SIN, COLLINEAR_TORSION_C, REGULAR),
        ),
    )
    g_a = -(l2 / _safe(n1sq))[:, None] * n1
    g_d = (l2 / _safe(n2sq))[:, None] * n2
    l2sq = _safe(l2 * l2)
    p = (_dot(b1, b2) / l2sq)[:, None]
    q = (_dot(b3, b2) / l2sq)[:, None]
    g_b = -(1.0 + p) * g_a + q * g_d
    g_c = p * g_a - (1.0 + q) * g_d
    grad = np.stack([g_a, g_b, g_c, g_d], axis=1)
    return wrap_angle(tau - beta), grad, code


_EVALUATORS = ((DISTANCE, 2, _distance), (ANGLE, 3, _angle), (TORSION, 4, _torsion))


def evaluate(x, kinds, indices, targets):
    """Values (l,), gradients (l, 4, 3) and singularity codes (l,) together.

    The one implementation of the constraint geometry on this platform: the
    public kernels and :func:`stage_one_sweep` all call it.  Gradient rows
    of singular constraints are NaN; padded slots are zero.
    """
    x = np.asarray(x, dtype=np.float64)
    kinds = np.asarray(kinds, dtype=np.int64)
    indices = np.asarray(indices, dtype=np.int64)
    targets = np.asarray(targets, dtype=np.float64)
    n_con = kinds.shape[0]
    sigma = np.zeros(n_con)
    grad = np.zeros((n_con, 4, 3))
    code = np.zeros(n_con, dtype=np.int64)
    with np.errstate(invalid="ignore", over="ignore"):
        for kind, n_slots, evaluator in _EVALUATORS:
            sel = np.flatnonzero(kinds == kind)
            if sel.size == 0:
                continue
            idx = indices[sel, :n_slots]
            s, g, c = evaluator(x, idx, targets[sel])
            finite = np.all(np.isfinite(x[idx]), axis=(1, 2))
            c = np.where(finite, c, NONFINITE)
            sigma[sel] = s
            grad[sel, :n_slots] = np.where((c == REGULAR)[:, None, None], g, np.nan)
            code[sel] = c
    return sigma, grad, code


def constraint_values(x, kinds, indices, targets):
    """σ_k for every constraint, shape (l,) (Eqs. 40, 43, 46)."""
    return evaluate(x, kinds, indices, targets)[0]


def constraint_gradients(x, kinds, indices, targets):
    """∇_{slot s} σ_k, shape (l, 4, 3); padded slots are zero, singular rows NaN."""
    return evaluate(x, kinds, indices, targets)[1]


def constraint_singularities(x, kinds, indices, targets):
    """Singularity code per constraint, shape (l,) int64 (0 = regular)."""
    return evaluate(x, kinds, indices, targets)[2]


def stage_one_sweep(x, kinds, indices, targets, g, tol, gamma):
    """One Gauss–Seidel sweep of HSHAKE stage I, in place (Eqs. 26, 29).

    For k = 0 .. l-1, with σ_k and ∇σ_k at the current ``x``: if
    |σ_k| < tol[k], ``gamma[k] = 0``; otherwise
    γ = -σ_k / Σ_s ∇_s σ_k · g[k, s], ``x[p_s] += γ g[k, s]`` for each slot s
    of constraint k and ``gamma[k] = γ``.

    Parameters
    ----------
    x : ndarray, shape (n_particles, 3)
        Positions, updated in place.
    kinds, indices, targets : ndarray
        The constraint encoding (see the module docstring).
    g : ndarray, shape (l, 4, 3)
        Displacement of constraint k's own particle in slot s per unit γ_k.
    tol : ndarray, shape (l,)
        Absolute tolerance on |σ_k|.
    gamma : ndarray, shape (l,)
        Output: this sweep's γ_k.

    Returns
    -------
    int
        The number of constraints found out of tolerance, or -(k+1) if
        constraint k is singular at the current positions (or its
        denominator is zero or not finite); the sweep stops there.
    """
    n_out = 0
    for k in range(kinds.shape[0]):
        row = slice(k, k + 1)
        sigma, grad, code = evaluate(x, kinds[row], indices[row], targets[row])
        if code[0] != REGULAR or not math.isfinite(sigma[0]):
            return -(k + 1)
        if abs(sigma[0]) < tol[k]:
            gamma[k] = 0.0
            continue
        slots = indices[k] >= 0
        denominator = float(np.sum(grad[0, slots] * g[k, slots]))
        if denominator == 0.0 or not math.isfinite(denominator):
            return -(k + 1)
        step = -sigma[0] / denominator
        x[indices[k, slots]] += step * g[k, slots]
        gamma[k] = step
        n_out += 1
    return n_out
