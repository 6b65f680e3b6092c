"""Compiled (numba) constraint kernels: values, Wilson gradients, HSHAKE stage I.

Same formulas, encoding and singularity codes as
:mod:`openmm_hshake.platforms.reference.constraints` (the ground truth, whose
docstring states them); here each constraint is evaluated by one scalar
routine, :func:`_evaluate_one`, that the array kernels and the sequential
Gauss–Seidel sweep of stage I share.  The sweep is one compiled loop: no
Python runs per constraint.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..protocol import (
    ANGLE,
    COINCIDENT,
    COLLINEAR_ANGLE,
    COLLINEAR_TORSION_B,
    COLLINEAR_TORSION_C,
    DISTANCE,
    NONFINITE,
    REGULAR,
    SINGULAR_LENGTH,
    SINGULAR_SIN,
)

__all__ = [
    "constraint_values",
    "constraint_gradients",
    "constraint_singularities",
    "stage_one_sweep",
]

_PI = math.pi
_TWO_PI = 2.0 * math.pi


@njit(cache=True, inline="always")
def _wrap(a):
    # numba's float % follows Python: the result has the sign of the divisor
    return _PI - (_PI - a) % _TWO_PI


@njit(cache=True, inline="always")
def _distance(x, i, j, d, grad):
    rx = x[i, 0] - x[j, 0]
    ry = x[i, 1] - x[j, 1]
    rz = x[i, 2] - x[j, 2]
    r2 = rx * rx + ry * ry + rz * rz
    grad[0, 0] = 2.0 * rx
    grad[0, 1] = 2.0 * ry
    grad[0, 2] = 2.0 * rz
    grad[1, 0] = -2.0 * rx
    grad[1, 1] = -2.0 * ry
    grad[1, 2] = -2.0 * rz
    code = REGULAR
    if r2 <= (SINGULAR_LENGTH * d) ** 2:
        code = COINCIDENT
    return r2 - d * d, code


@njit(cache=True, inline="always")
def _angle(x, a, b, c, alpha, grad):
    ux = x[a, 0] - x[b, 0]
    uy = x[a, 1] - x[b, 1]
    uz = x[a, 2] - x[b, 2]
    vx = x[c, 0] - x[b, 0]
    vy = x[c, 1] - x[b, 1]
    vz = x[c, 2] - x[b, 2]
    lu = math.sqrt(ux * ux + uy * uy + uz * uz)
    lv = math.sqrt(vx * vx + vy * vy + vz * vz)
    wx = uy * vz - uz * vy
    wy = uz * vx - ux * vz
    wz = ux * vy - uy * vx
    lw = math.sqrt(wx * wx + wy * wy + wz * wz)
    phi = math.atan2(lw, ux * vx + uy * vy + uz * vz)
    if min(lu, lv) <= SINGULAR_LENGTH * max(lu, lv):
        return phi - alpha, COINCIDENT
    if lw / (lu * lv) < SINGULAR_SIN:
        return phi - alpha, COLLINEAR_ANGLE
    nx, ny, nz = wx / lw, wy / lw, wz / lw
    fu = 1.0 / (lu * lu)
    fv = 1.0 / (lv * lv)
    # g_a = (u x n)/|u|^2, g_c = (n x v)/|v|^2
    gax = (uy * nz - uz * ny) * fu
    gay = (uz * nx - ux * nz) * fu
    gaz = (ux * ny - uy * nx) * fu
    gcx = (ny * vz - nz * vy) * fv
    gcy = (nz * vx - nx * vz) * fv
    gcz = (nx * vy - ny * vx) * fv
    grad[0, 0] = gax
    grad[0, 1] = gay
    grad[0, 2] = gaz
    grad[1, 0] = -gax - gcx
    grad[1, 1] = -gay - gcy
    grad[1, 2] = -gaz - gcz
    grad[2, 0] = gcx
    grad[2, 1] = gcy
    grad[2, 2] = gcz
    return phi - alpha, REGULAR


@njit(cache=True, inline="always")
def _torsion(x, a, b, c, d, beta, grad):
    b1x = x[b, 0] - x[a, 0]
    b1y = x[b, 1] - x[a, 1]
    b1z = x[b, 2] - x[a, 2]
    b2x = x[c, 0] - x[b, 0]
    b2y = x[c, 1] - x[b, 1]
    b2z = x[c, 2] - x[b, 2]
    b3x = x[d, 0] - x[c, 0]
    b3y = x[d, 1] - x[c, 1]
    b3z = x[d, 2] - x[c, 2]
    l1 = math.sqrt(b1x * b1x + b1y * b1y + b1z * b1z)
    l2 = math.sqrt(b2x * b2x + b2y * b2y + b2z * b2z)
    l3 = math.sqrt(b3x * b3x + b3y * b3y + b3z * b3z)
    # n1 = b1 x b2, n2 = b2 x b3
    n1x = b1y * b2z - b1z * b2y
    n1y = b1z * b2x - b1x * b2z
    n1z = b1x * b2y - b1y * b2x
    n2x = b2y * b3z - b2z * b3y
    n2y = b2z * b3x - b2x * b3z
    n2z = b2x * b3y - b2y * b3x
    n1sq = n1x * n1x + n1y * n1y + n1z * n1z
    n2sq = n2x * n2x + n2y * n2y + n2z * n2z
    tau = math.atan2(
        l2 * (b1x * n2x + b1y * n2y + b1z * n2z), n1x * n2x + n1y * n2y + n1z * n2z
    )
    sigma = _wrap(tau - beta)
    if min(min(l1, l2), l3) <= SINGULAR_LENGTH * max(max(l1, l2), l3):
        return sigma, COINCIDENT
    if math.sqrt(n1sq) / (l1 * l2) < SINGULAR_SIN:
        return sigma, COLLINEAR_TORSION_B
    if math.sqrt(n2sq) / (l2 * l3) < SINGULAR_SIN:
        return sigma, COLLINEAR_TORSION_C
    fa = -l2 / n1sq
    fd = l2 / n2sq
    gax, gay, gaz = fa * n1x, fa * n1y, fa * n1z
    gdx, gdy, gdz = fd * n2x, fd * n2y, fd * n2z
    l2sq = l2 * l2
    p = (b1x * b2x + b1y * b2y + b1z * b2z) / l2sq
    q = (b3x * b2x + b3y * b2y + b3z * b2z) / l2sq
    grad[0, 0] = gax
    grad[0, 1] = gay
    grad[0, 2] = gaz
    grad[1, 0] = -(1.0 + p) * gax + q * gdx
    grad[1, 1] = -(1.0 + p) * gay + q * gdy
    grad[1, 2] = -(1.0 + p) * gaz + q * gdz
    grad[2, 0] = p * gax - (1.0 + q) * gdx
    grad[2, 1] = p * gay - (1.0 + q) * gdy
    grad[2, 2] = p * gaz - (1.0 + q) * gdz
    grad[3, 0] = gdx
    grad[3, 1] = gdy
    grad[3, 2] = gdz
    return sigma, REGULAR


@njit(cache=True, inline="always")
def _evaluate_one(x, kind, idx, target, grad):
    """σ and singularity code of one constraint; ∇σ into ``grad`` (4, 3).

    ``grad`` is zeroed first; for a singular constraint its used slots are
    NaN on return.
    """
    for s in range(4):
        for c in range(3):
            grad[s, c] = 0.0
    n_slots = 2 if kind == DISTANCE else (3 if kind == ANGLE else 4)
    for s in range(n_slots):
        p = idx[s]
        if not (
            math.isfinite(x[p, 0]) and math.isfinite(x[p, 1]) and math.isfinite(x[p, 2])
        ):
            for t in range(n_slots):
                for c in range(3):
                    grad[t, c] = np.nan
            return np.nan, NONFINITE
    if kind == DISTANCE:
        sigma, code = _distance(x, idx[0], idx[1], target, grad)
    elif kind == ANGLE:
        sigma, code = _angle(x, idx[0], idx[1], idx[2], target, grad)
    else:
        sigma, code = _torsion(x, idx[0], idx[1], idx[2], idx[3], target, grad)
    if code != REGULAR:
        for t in range(n_slots):
            for c in range(3):
                grad[t, c] = np.nan
    return sigma, code


@njit(cache=True)
def _evaluate_all(x, kinds, indices, targets, sigma, grad, code):
    for k in range(kinds.shape[0]):
        s, c = _evaluate_one(x, kinds[k], indices[k], targets[k], grad[k])
        sigma[k] = s
        code[k] = c


def _arrays(x, kinds, indices, targets):
    return (
        np.ascontiguousarray(x, dtype=np.float64),
        np.ascontiguousarray(kinds, dtype=np.int64),
        np.ascontiguousarray(indices, dtype=np.int64),
        np.ascontiguousarray(targets, dtype=np.float64),
    )


def _evaluate(x, kinds, indices, targets):
    x, kinds, indices, targets = _arrays(x, kinds, indices, targets)
    n_con = kinds.shape[0]
    sigma = np.empty(n_con)
    grad = np.empty((n_con, 4, 3))
    code = np.empty(n_con, dtype=np.int64)
    _evaluate_all(x, kinds, indices, targets, sigma, grad, code)
    return sigma, grad, code


def constraint_values(x, kinds, indices, targets):
    """σ_k for every constraint, shape (l,) (Eqs. 40, 43, 46)."""
    return _evaluate(x, kinds, indices, targets)[0]


def constraint_gradients(x, kinds, indices, targets):
    """∇_{slot s} σ_k, shape (l, 4, 3); padded slots are zero, singular rows NaN."""
    return _evaluate(x, kinds, indices, targets)[1]


def constraint_singularities(x, kinds, indices, targets):
    """Singularity code per constraint, shape (l,) int64 (0 = regular)."""
    return _evaluate(x, kinds, indices, targets)[2]


@njit(cache=True)
def _sweep(x, kinds, indices, targets, g, tol, gamma):
    grad = np.empty((4, 3))
    n_out = 0
    for k in range(kinds.shape[0]):
        sigma, code = _evaluate_one(x, kinds[k], indices[k], targets[k], grad)
        if code != REGULAR or not math.isfinite(sigma):
            return -(k + 1)
        if abs(sigma) < tol[k]:
            gamma[k] = 0.0
            continue
        n_slots = 2 if kinds[k] == DISTANCE else (3 if kinds[k] == ANGLE else 4)
        den = 0.0
        for s in range(n_slots):
            for c in range(3):
                den += grad[s, c] * g[k, s, c]
        if den == 0.0 or not math.isfinite(den):
            return -(k + 1)
        step = -sigma / den
        for s in range(n_slots):
            p = indices[k, s]
            for c in range(3):
                x[p, c] += step * g[k, s, c]
        gamma[k] = step
        n_out += 1
    return n_out


@njit(cache=True)
def _sweep_distances(x, indices, targets, g, tol, gamma):
    """:func:`_sweep` for a set of distance constraints only (Eq. 40), branch-free."""
    n_out = 0
    for k in range(indices.shape[0]):
        i, j = indices[k, 0], indices[k, 1]
        d = targets[k]
        rx = x[i, 0] - x[j, 0]
        ry = x[i, 1] - x[j, 1]
        rz = x[i, 2] - x[j, 2]
        r2 = rx * rx + ry * ry + rz * rz
        if not math.isfinite(r2) or r2 <= (SINGULAR_LENGTH * d) ** 2:
            return -(k + 1)
        sigma = r2 - d * d
        if abs(sigma) < tol[k]:
            gamma[k] = 0.0
            continue
        den = 2.0 * (rx * (g[k, 0, 0] - g[k, 1, 0]) + ry * (g[k, 0, 1] - g[k, 1, 1])
                     + rz * (g[k, 0, 2] - g[k, 1, 2]))
        if den == 0.0 or not math.isfinite(den):
            return -(k + 1)
        step = -sigma / den
        for c in range(3):
            x[i, c] += step * g[k, 0, c]
            x[j, c] += step * g[k, 1, c]
        gamma[k] = step
        n_out += 1
    return n_out


def _require_in_place(**arrays):
    """Kernels update these arrays in place: they must be writeable C-contiguous float64."""
    for name, arr in arrays.items():
        if not (isinstance(arr, np.ndarray) and arr.dtype == np.float64
                and arr.flags.c_contiguous and arr.flags.writeable):
            raise TypeError(f"{name} must be a writeable C-contiguous float64 array")


def stage_one_sweep(x, kinds, indices, targets, g, tol, gamma):
    """One Gauss–Seidel sweep of HSHAKE stage I, in place (Eqs. 26, 29).

    Same contract as the reference kernel.  ``x`` and ``gamma`` are updated
    in place, so they must be C-contiguous float64 arrays (checked); the
    other arguments are converted if needed.

    Returns
    -------
    int
        Number of constraints out of tolerance, or -(k+1) if constraint k is
        singular (or its denominator is zero or not finite).
    """
    _require_in_place(x=x, gamma=gamma)
    kinds = np.ascontiguousarray(kinds, dtype=np.int64)
    indices = np.ascontiguousarray(indices, dtype=np.int64)
    targets = np.ascontiguousarray(targets, dtype=np.float64)
    g = np.ascontiguousarray(g, dtype=np.float64)
    tol = np.ascontiguousarray(tol, dtype=np.float64)
    if kinds.size and not kinds.any():  # distances only: the distance-only kernel
        return int(_sweep_distances(x, indices, targets, g, tol, gamma))
    return int(_sweep(x, kinds, indices, targets, g, tol, gamma))



@njit(cache=True)
def _dense_iterations(x, kinds, indices, targets, g, tol, g_far, constrained, max_iterations,
                      weight, bound, total):
    l = kinds.shape[0]
    m = constrained.shape[0]
    stage_two = g_far.shape[0] > 0
    gamma = np.zeros(l)
    grad = np.empty((4, 3))
    far = np.empty(g_far.shape[0])
    distance_only = True
    for k in range(l):
        if kinds[k] != DISTANCE:
            distance_only = False
    for nit in range(1, max_iterations + 1):
        # Stage I, Eqs. (26) and (29)
        if distance_only:
            n_out = _sweep_distances(x, indices, targets, g, tol, gamma)
        else:
            n_out = _sweep(x, kinds, indices, targets, g, tol, gamma)
        if n_out < 0:
            return nit, 2, -n_out - 1
        if n_out == 0:
            return nit, 0, -1
        for k in range(l):
            total[k] += gamma[k]
        if not stage_two and nit % 8 != 0:
            continue
        if stage_two:
            # Stage II, Eqs. (30)/(49): x_c += g_far γ, the far-field part on P_c
            for r in range(far.shape[0]):
                acc = 0.0
                for k in range(l):
                    acc += g_far[r, k] * gamma[k]
                far[r] = acc
            for q in range(m):
                p = constrained[q]
                for c in range(3):
                    x[p, c] += far[3 * q + c]
        # convergence, and the divergence guard of the Python loop
        worst = 0.0
        converged = True
        for k in range(l):
            sigma, _ = _evaluate_one(x, kinds[k], indices[k], targets[k], grad)
            if not math.isfinite(sigma):
                return nit, 5, k
            w = abs(sigma) * weight[k]
            if w > worst:
                worst = w
            if not abs(sigma) < tol[k]:
                converged = False
        if not worst <= bound:
            return nit, 5, -1
        if stage_two and converged:
            return nit, 0, -1
    return max_iterations, 1, -1


def hshake_dense_iterations(x, kinds, indices, targets, g, tol, g_far, constrained,
                            max_iterations, weight, bound, total):
    """The whole HSHAKE iteration (stages I and II) in one compiled loop.

    Optional kernel (see :mod:`openmm_hshake.platforms.protocol`): the same
    iteration as the Python loop of the ``hshake`` solver (:mod:`openmm_hshake.constraints.solvers.gauss_seidel`) with a
    dense stage II, ``x[constrained] += (g_far @ γ)``; ``g_far`` with zero
    rows means no stage II (SHAKE*).  ``x`` and ``total`` (the accumulated
    γ) are updated in place.

    Returns
    -------
    nit : int
    status : int
        0 converged, 1 iteration limit, 2 constraint ``k`` singular in the
        sweep, 5 diverged (residual above ``bound`` or not finite).
    k : int
        The singular constraint for status 2, else -1 (or the non-finite one).
    """
    kinds, indices, targets = _arrays(x, kinds, indices, targets)[1:]
    _require_in_place(x=x, total=total)
    nit, status, k = _dense_iterations(
        x, kinds, indices, targets, np.ascontiguousarray(g, dtype=np.float64),
        np.ascontiguousarray(tol, dtype=np.float64),
        np.ascontiguousarray(g_far, dtype=np.float64).reshape(-1, len(kinds)),
        np.ascontiguousarray(constrained, dtype=np.int64),
        int(max_iterations), np.ascontiguousarray(weight, dtype=np.float64), float(bound),
        total)
    return int(nit), int(status), int(k)
