"""Numba kernels of the ``cpu`` platform: RPY, Rotne–Prager–Blake, free draining.

The formulas are those of :mod:`openmm_hshake.platforms.reference.mobility`
(see its docstring and ``shared/reference/mobility.md``); this module only
reorganises the arithmetic for speed.  Conventions used throughout:

* Lengths are made dimensionless with the bead radius ``a`` once, per bead,
  before any pair loop (:func:`prepare`): x/a, y/a and the height h in units
  of a (for the wall model the shifted height max(z, a)/a).
* Blocks are computed dimensionless and multiplied by their prefactor
  afterwards: 1/(6πηa) for UF, 1/(8πηa²) for WF and UT, 1/(8πηa³) for WT.
* The wall damping M = B·M̃(z_eff)·B is applied by scaling the forces (and
  torques) by b_j before the pair sum and the result by b_i after it.

Kernels
-------
:func:`apply_pairs` is the one parallel (``prange``) kernel: the matrix-free
products, torque-free (the hot path of Brownian dynamics and HSHAKE) or with
torques.  Both use the pair symmetry of the mobility, M_ji = M_ij^T (true of
the free RPY blocks, of the whole wall block and of the 6n×6n grand matrix),
so each unordered pair is evaluated once and added to both beads.  The work
is split into a fixed number of chunks of balanced row pairs, each chunk
accumulating into its own output buffer; the buffers are summed afterwards,
so there are no write races and the result does not depend on thread timing.
Memory is O(n · chunks).

The torque-free rows (:func:`_row_rpy`, :func:`_row_wall`) are written for
the LLVM loop vectoriser: the inner loop over j reads contiguous slices of
one (9, n) array, carries no branch (the rare overlap r < 2a is a select
between two finite values), and uses one division per pair.

:func:`matrix` and :func:`pair_blocks` are serial loops over the generic 3×3
block formulas (:func:`_uf_block`, :func:`_rot_blocks`), which follow the
reference arithmetic closely.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

__all__ = ["MODEL_CODES", "prepare", "apply_pairs", "matrix", "pair_blocks"]

from ..protocol import KERNEL_MODELS as MODEL_CODES
_FREE_DRAINING, _WALL = 0, 2

# fastmath without nnan/ninf/afn: reassociation lets the j-reductions
# vectorise; IEEE semantics of inf/nan and exact sqrt/div are kept.
_FAST = {"nsz", "arcp", "contract", "reassoc"}
_JIT = dict(cache=True, error_model="numpy", nogil=True)
# Only the explicit prange loops run in parallel: no implicit parfors for
# np.zeros or array expressions (each would be one more gufunc to compile).
_PARALLEL = dict(prange=True, numpy=False, comprehension=False, reduction=False,
                 inplace_binop=False, setitem=False, stencil=False, fusion=False)
_TINY = 1e-300  # guards 1/s at coincident beads (where r r^T is exactly 0)


# ---------------------------------------------------------------------------
# Per-bead preparation (numpy, O(n))
# ---------------------------------------------------------------------------
def prepare(x, a, model_code):
    """Dimensionless SoA coordinates and damping factors.

    Returns ``pos`` of shape (3, n) holding x/a, y/a and h (heights in units
    of a, shifted to max(z, a) for the wall model), and ``b`` (n,), the wall
    damping factors clip(z/a, 0, 1) (ones without a wall).
    """
    x = np.asarray(x, dtype=np.float64)
    inv_a = 1.0 / a
    pos = np.empty((3, len(x)))
    pos[0] = x[:, 0] * inv_a
    pos[1] = x[:, 1] * inv_a
    if model_code == _WALL:
        zeff = np.maximum(x[:, 2], a)
        pos[2] = zeff * inv_a
        b = np.clip(x[:, 2] / a, 0.0, 1.0)
    else:
        pos[2] = x[:, 2] * inv_a
        b = np.ones(len(x))
    return pos, b


# ---------------------------------------------------------------------------
# Generic 3×3 blocks (matrix fill, pair blocks, torque products, self terms)
# ---------------------------------------------------------------------------
@njit(**_JIT)
def _uf_block(o, rx, ry, hi, hj, wall):
    """o ← dimensionless, undamped UF block of target i and source j.

    (rx, ry) is the in-plane separation r_i - r_j and hi, hj the heights,
    all in units of a.  UF_free = f I + g r r^T; with ``wall`` the
    Swan–Brady term A I + B ee^T + C e ẑ^T + D ẑ e^T + E ẑẑ^T is added, with
    e the unit image vector of R = r_i - r_j + 2 h_j ẑ and ĥ = h_j/R_z.
    """
    rz = hi - hj
    s = math.sqrt(rx * rx + ry * ry + rz * rz)
    if s >= 2.0:
        inv = 1.0 / s
        inv2 = inv * inv
        f = (0.75 + 0.5 * inv2) * inv
        g = (0.75 - 1.5 * inv2) * inv * inv2
    elif s > 0.0:
        f = 1.0 - 0.28125 * s
        g = 0.09375 / s
    else:  # self block (or coincident beads)
        f = 1.0
        g = 0.0
    o[0, 0] = f + g * rx * rx
    o[0, 1] = g * rx * ry
    o[0, 2] = g * rx * rz
    o[1, 0] = g * ry * rx
    o[1, 1] = f + g * ry * ry
    o[1, 2] = g * ry * rz
    o[2, 0] = g * rz * rx
    o[2, 1] = g * rz * ry
    o[2, 2] = f + g * rz * rz
    if not wall:
        return
    Rz = hi + hj
    r1 = 1.0 / math.sqrt(rx * rx + ry * ry + Rz * Rz)
    ex = rx * r1
    ey = ry * r1
    ez = Rz * r1
    hh = hj / Rz
    ez2 = ez * ez
    r3 = r1 * r1 * r1
    r5 = r3 * r1 * r1
    A = -0.25 * (3.0 * (1.0 + 2.0 * hh * (1.0 - hh) * ez2) * r1
                 + 2.0 * (1.0 - 3.0 * ez2) * r3 - 2.0 * (1.0 - 5.0 * ez2) * r5)
    B = -0.25 * (3.0 * (1.0 - 6.0 * hh * (1.0 - hh) * ez2) * r1
                 - 6.0 * (1.0 - 5.0 * ez2) * r3 + 10.0 * (1.0 - 7.0 * ez2) * r5)
    C = 0.5 * ez * (3.0 * hh * (1.0 - 6.0 * (1.0 - hh) * ez2) * r1
                    - 6.0 * (1.0 - 5.0 * ez2) * r3 + 10.0 * (2.0 - 7.0 * ez2) * r5)
    D = 0.5 * ez * (3.0 * hh * r1 - 10.0 * r5)
    E = -(3.0 * hh * hh * ez2 * r1 + 3.0 * ez2 * r3 + (2.0 - 15.0 * ez2) * r5)
    o[0, 0] += A + B * ex * ex
    o[0, 1] += B * ex * ey
    o[0, 2] += B * ex * ez + C * ex
    o[1, 0] += B * ey * ex
    o[1, 1] += A + B * ey * ey
    o[1, 2] += B * ey * ez + C * ey
    o[2, 0] += B * ez * ex + D * ex
    o[2, 1] += B * ez * ey + D * ey
    o[2, 2] += A + B * ez * ez + C * ez + D * ez + E


@njit(**_JIT)
def _wall_wf(ex, ey, ez, r1, hh):
    """Swan–Brady ΔWF (dimensionless, right-handed) as a row-major 9-tuple.

    ΔWF = f1 [e]× + f2 (e×ẑ) ẑ^T + f3 (e×ẑ) e^T + f4 [ẑ]×, e the unit image
    vector, r1 = 1/|R|, hh = ĥ (source height over R_z).
    """
    ez2 = ez * ez
    r2 = r1 * r1
    r4 = r2 * r2
    f1 = r2
    f2 = 2.0 * (6.0 * hh * ez2 * r2 + (1.0 - 10.0 * ez2) * r4)
    f3 = -2.0 * ez * (3.0 * hh * r2 - 5.0 * r4)
    f4 = -2.0 * ez * (hh * r2 - r4)
    # e × ẑ = (ey, -ex, 0)
    return (f3 * ey * ex, -f1 * ez + f3 * ey * ey - f4, f1 * ey + f2 * ey + f3 * ey * ez,
            f1 * ez - f3 * ex * ex + f4, -f3 * ex * ey, -f1 * ex - f2 * ex - f3 * ex * ez,
            -f1 * ey, f1 * ex, 0.0)


@njit(**_JIT)
def _rot_blocks(blk, rx, ry, hi, hj, wall):
    """blk[1] ← WF, blk[2] ← WT, blk[3] ← UT (dimensionless, undamped).

    Free: WT = f I + g r r^T, WF = -c [r]×, and UT_ij = WF_ji^T = WF_ij.
    Wall: ΔWF, ΔWT of Swan–Brady, and ΔUT_ij = ΔWF_ji^T, evaluated with the
    image vector r_j - r_i + 2 h_i ẑ and ĥ = h_i/R_z.
    """
    rz = hi - hj
    s = math.sqrt(rx * rx + ry * ry + rz * rz)
    if s >= 2.0:
        inv = 1.0 / s
        inv3 = inv * inv * inv
        f = -0.5 * inv3
        g = 1.5 * inv3 * inv * inv
        c = inv3
    elif s > 0.0:
        f = 1.0 - 0.84375 * s + 0.078125 * s * s * s
        g = 0.28125 / s - 0.046875 * s
        c = 0.5 - 0.1875 * s
    else:
        f = 1.0
        g = 0.0
        c = 0.0
    wf = blk[1]
    wt = blk[2]
    ut = blk[3]
    wt[0, 0] = f + g * rx * rx
    wt[0, 1] = g * rx * ry
    wt[0, 2] = g * rx * rz
    wt[1, 0] = g * ry * rx
    wt[1, 1] = f + g * ry * ry
    wt[1, 2] = g * ry * rz
    wt[2, 0] = g * rz * rx
    wt[2, 1] = g * rz * ry
    wt[2, 2] = f + g * rz * rz
    wf[0, 0] = 0.0
    wf[0, 1] = c * rz
    wf[0, 2] = -c * ry
    wf[1, 0] = -c * rz
    wf[1, 1] = 0.0
    wf[1, 2] = c * rx
    wf[2, 0] = c * ry
    wf[2, 1] = -c * rx
    wf[2, 2] = 0.0
    for p in range(3):
        for q in range(3):
            ut[p, q] = wf[p, q]
    if not wall:
        return
    Rz = hi + hj
    r1 = 1.0 / math.sqrt(rx * rx + ry * ry + Rz * Rz)
    ex = rx * r1
    ey = ry * r1
    ez = Rz * r1
    r3 = r1 * r1 * r1
    g1 = (1.0 - 6.0 * ez * ez) * 0.5 * r3
    g2 = -1.5 * r3
    g3 = 3.0 * ez * r3
    g4 = 3.0 * r3
    # ΔWT = g1 I + g2 ee^T + g3 ẑe^T + g4 (e×ẑ)(e×ẑ)^T
    wt[0, 0] += g1 + g2 * ex * ex + g4 * ey * ey
    wt[0, 1] += (g2 - g4) * ex * ey
    wt[0, 2] += g2 * ex * ez
    wt[1, 0] += (g2 - g4) * ey * ex
    wt[1, 1] += g1 + g2 * ey * ey + g4 * ex * ex
    wt[1, 2] += g2 * ey * ez
    wt[2, 0] += g2 * ez * ex + g3 * ex
    wt[2, 1] += g2 * ez * ey + g3 * ey
    wt[2, 2] += g1 + g2 * ez * ez + g3 * ez
    m = _wall_wf(ex, ey, ez, r1, hj / Rz)
    mt = _wall_wf(-ex, -ey, ez, r1, hi / Rz)
    for p in range(3):
        for q in range(3):
            wf[p, q] += m[3 * p + q]
            ut[p, q] += mt[3 * q + p]


# ---------------------------------------------------------------------------
# Dense matrix and pair blocks
# ---------------------------------------------------------------------------
@njit(**_JIT)
def matrix(pos, b, model, rot, puf, pwf, pwt):
    """Dense (3n, 3n) UF, or (6n, 6n) ``[[UF, UT], [WF, WT]]`` when ``rot``.

    Serial: the dense matrix is meant for small n (its factorisation costs
    O(n³) anyway), and a parallel fill would double the compile time.
    """
    n = pos.shape[1]
    dim = 6 * n if rot else 3 * n
    out = np.zeros((dim, dim))
    off = 3 * n
    if model == _FREE_DRAINING:
        for i in range(n):
            for p in range(3):
                out[3 * i + p, 3 * i + p] = puf
                if rot:
                    out[off + 3 * i + p, off + 3 * i + p] = pwt
        return out
    wall = model == _WALL
    blk = np.empty((4, 3, 3))
    for i in range(n):
        for j in range(n):
            rx = pos[0, i] - pos[0, j]
            ry = pos[1, i] - pos[1, j]
            bb = b[i] * b[j]
            _uf_block(blk[0], rx, ry, pos[2, i], pos[2, j], wall)
            cu = puf * bb
            for p in range(3):
                for q in range(3):
                    out[3 * i + p, 3 * j + q] = cu * blk[0, p, q]
            if rot:
                _rot_blocks(blk, rx, ry, pos[2, i], pos[2, j], wall)
                cw = pwf * bb
                ct = pwt * bb
                for p in range(3):
                    for q in range(3):
                        out[off + 3 * i + p, 3 * j + q] = cw * blk[1, p, q]
                        out[off + 3 * i + p, off + 3 * j + q] = ct * blk[2, p, q]
                        out[3 * i + p, off + 3 * j + q] = cw * blk[3, p, q]
    return out


@njit(**_JIT)
def pair_blocks(pos, b, model, puf, ii, jj):
    """(m, 3, 3) UF blocks μ_ij for the index arrays ``ii`` (targets), ``jj``."""
    m = ii.size
    out = np.zeros((m, 3, 3))
    wall = model == _WALL
    for k in range(m):
        i = ii[k]
        j = jj[k]
        o = out[k]
        if model == _FREE_DRAINING:
            if i == j:
                for p in range(3):
                    o[p, p] = puf
            continue
        _uf_block(o, pos[0, i] - pos[0, j], pos[1, i] - pos[1, j], pos[2, i], pos[2, j], wall)
        c = puf * b[i] * b[j]
        for p in range(3):
            for q in range(3):
                o[p, q] *= c
    return out


# ---------------------------------------------------------------------------
# Rows of the torque-free product U = M_UF · F  (the hot path)
# ---------------------------------------------------------------------------
@njit(fastmath=_FAST, **_JIT)
def _row_rpy(i, d, acc):
    """Free RPY: pairs (i, j > i); U_i and U_j both accumulate into ``acc``.

    ``d`` rows: x, y, h (units of a), Fx, Fy, Fz.  Free blocks are symmetric
    and even in r, so M_ji F_i = M_ij F_i.  The rows are sliced from j = i+1
    so that the loop index starts at 0 (no negative-index wraparound checks,
    unit-stride loads).  Both the far (r ≥ 2a) and the overlap forms are
    computed and one is selected, without a branch; 1/s is taken of
    max(s, 1e-300) so that coincident beads (r r^T = 0) stay finite.
    """
    n = d.shape[1]
    xi = d[0, i]
    yi = d[1, i]
    hi = d[2, i]
    fxi = d[3, i]
    fyi = d[4, i]
    fzi = d[5, i]
    px = d[0, i + 1:]
    py = d[1, i + 1:]
    ph = d[2, i + 1:]
    gx = d[3, i + 1:]
    gy = d[4, i + 1:]
    gz = d[5, i + 1:]
    ax = acc[0, i + 1:]
    ay = acc[1, i + 1:]
    az = acc[2, i + 1:]
    sx = 0.0
    sy = 0.0
    sz = 0.0
    for j in range(n - i - 1):
        dx = xi - px[j]
        dy = yi - py[j]
        dz = hi - ph[j]
        s = math.sqrt(dx * dx + dy * dy + dz * dz)
        inv_s = 1.0 / max(s, _TINY)
        inv_f = min(inv_s, 0.5)
        inv_f2 = inv_f * inv_f
        f_far = (0.75 + 0.5 * inv_f2) * inv_f
        g_far = (0.75 - 1.5 * inv_f2) * inv_f * inv_f2
        f_near = 1.0 - 0.28125 * s
        g_near = 0.09375 * inv_s
        far = s >= 2.0
        f = f_far if far else f_near
        g = g_far if far else g_near
        fxj = gx[j]
        fyj = gy[j]
        fzj = gz[j]
        qj = g * (dx * fxj + dy * fyj + dz * fzj)
        sx += f * fxj + dx * qj
        sy += f * fyj + dy * qj
        sz += f * fzj + dz * qj
        qi = g * (dx * fxi + dy * fyi + dz * fzi)
        ax[j] += f * fxi + dx * qi
        ay[j] += f * fyi + dy * qi
        az[j] += f * fzi + dz * qi
    acc[0, i] += sx + fxi  # self block: identity
    acc[1, i] += sy + fyi
    acc[2, i] += sz + fzi


@njit(fastmath=_FAST, **_JIT)
def _row_wall(i, d, acc):
    """Free RPY + Swan–Brady wall, pairs (i, j > i), as :func:`_row_rpy`.

    R = (dx, dy, h_i + h_j) is the image vector and u = 1/|R|.  With
    e_z = R_z u, the identities ĥ e_z = h_j u and (1 - ĥ) e_z = h_i u remove
    the division by R_z, and the Swan–Brady coefficients become polynomials
    in u², q = e_z² and H = h_i h_j.  The wall block
    A I + B ee^T + C e ẑ^T + D ẑ e^T + E ẑẑ^T is applied to unnormalised
    vectors, A F + R (B u² R·F + C u F_z) + ẑ (D u R·F + E F_z) (the
    variables ``B``, ``C``, ``D`` below include those powers of u), and its
    transpose (C and D swapped) gives the contribution to bead j.  One
    division serves both 1/s and u.  The self term is added by the caller.
    """
    n = d.shape[1]
    xi = d[0, i]
    yi = d[1, i]
    hi = d[2, i]
    fxi = d[3, i]
    fyi = d[4, i]
    fzi = d[5, i]
    px = d[0, i + 1:]
    py = d[1, i + 1:]
    ph = d[2, i + 1:]
    gx = d[3, i + 1:]
    gy = d[4, i + 1:]
    gz = d[5, i + 1:]
    ax = acc[0, i + 1:]
    ay = acc[1, i + 1:]
    az = acc[2, i + 1:]
    sx = 0.0
    sy = 0.0
    sz = 0.0
    for j in range(n - i - 1):
        dx = xi - px[j]
        dy = yi - py[j]
        hj = ph[j]
        dz = hi - hj
        rz = hi + hj
        rho2 = dx * dx + dy * dy
        s = math.sqrt(rho2 + dz * dz)
        rn = math.sqrt(rho2 + rz * rz)
        ss = max(s, _TINY)
        rec = 1.0 / (ss * rn)
        inv_s = rec * rn
        r1 = rec * ss
        # free RPY, far or overlapping
        inv_f = min(inv_s, 0.5)
        inv_f2 = inv_f * inv_f
        f_far = (0.75 + 0.5 * inv_f2) * inv_f
        g_far = (0.75 - 1.5 * inv_f2) * inv_f * inv_f2
        f_near = 1.0 - 0.28125 * s
        g_near = 0.09375 * inv_s
        far = s >= 2.0
        f = f_far if far else f_near
        g = g_far if far else g_near
        # wall (Swan–Brady C2): r1 = u = 1/|R|, q = e_z², H = h_i h_j
        u2 = r1 * r1
        u3 = u2 * r1
        q = rz * rz * u2
        qu2 = q * u2
        H = hi * hj
        K = -18.0 * H - 6.0 + 30.0 * q - 70.0 * qu2
        A = -0.25 * r1 * (3.0 + u2 * (6.0 * H + 2.0 - 6.0 * q - 2.0 * u2 + 10.0 * qu2))
        B = -0.25 * u3 * (3.0 + u2 * (K + 10.0 * u2))
        h3 = 3.0 * hj
        zu2 = rz * u2
        C = 0.5 * u3 * (h3 + zu2 * (K + 20.0 * u2))
        D = 0.5 * u3 * (h3 - 10.0 * zu2 * u2)
        E = -u3 * (3.0 * (hj * hj + q) + (2.0 - 15.0 * q) * u2)
        fa = f + A
        # U_i += M_ij F_j
        fxj = gx[j]
        fyj = gy[j]
        fzj = gz[j]
        t = dx * fxj + dy * fyj
        qf = g * (t + dz * fzj)
        pw = t + rz * fzj
        cw = B * pw + C * fzj
        cx = qf + cw
        sx += fa * fxj + dx * cx
        sy += fa * fyj + dy * cx
        sz += fa * fzj + dz * qf + rz * cw + D * pw + E * fzj
        # U_j += M_ij^T F_i
        t = dx * fxi + dy * fyi
        qf = g * (t + dz * fzi)
        pw = t + rz * fzi
        cw = B * pw + D * fzi
        cx = qf + cw
        ax[j] += fa * fxi + dx * cx
        ay[j] += fa * fyi + dy * cx
        az[j] += fa * fzi + dz * qf + rz * cw + C * pw + E * fzi
    acc[0, i] += sx
    acc[1, i] += sy
    acc[2, i] += sz


# ---------------------------------------------------------------------------
# The parallel driver (both products) and the grand-product rows
# ---------------------------------------------------------------------------
@njit(**_JIT)
def _row_grand(i, d, wall, puf, pwf, pwt, blk, acc):
    """Pairs (i, j ≥ i) of the 6n×6n product; acc rows: U (0..2), W (3..5).

    ``d`` rows: x, y, h, F, T.  The grand matrix is symmetric,
    G_ji = G_ij^T, so pair (i, j) adds UF F_j + UT T_j and WF F_j + WT T_j
    to bead i, and UF^T F_i + WF^T T_i and UT^T F_i + WT^T T_i to bead j.
    """
    n = d.shape[1]
    for j in range(i, n):
        rx = d[0, i] - d[0, j]
        ry = d[1, i] - d[1, j]
        _uf_block(blk[0], rx, ry, d[2, i], d[2, j], wall)
        _rot_blocks(blk, rx, ry, d[2, i], d[2, j], wall)
        for p in range(3):
            ui = 0.0
            wi = 0.0
            for q in range(3):
                ui += puf * blk[0, p, q] * d[3 + q, j] + pwf * blk[3, p, q] * d[6 + q, j]
                wi += pwf * blk[1, p, q] * d[3 + q, j] + pwt * blk[2, p, q] * d[6 + q, j]
            acc[p, i] += ui
            acc[3 + p, i] += wi
        if j == i:
            continue
        for p in range(3):
            uj = 0.0
            wj = 0.0
            for q in range(3):
                uj += puf * blk[0, q, p] * d[3 + q, i] + pwf * blk[1, q, p] * d[6 + q, i]
                wj += pwf * blk[3, q, p] * d[3 + q, i] + pwt * blk[2, q, p] * d[6 + q, i]
            acc[p, j] += uj
            acc[3 + p, j] += wj


@njit(parallel=_PARALLEL, **_JIT)
def apply_pairs(d, wall, rot, puf, pwf, pwt, acc):
    """acc[c] += partial pair sums of the rows of chunk c (parallel over c).

    ``d`` is (9, n): x, y, h in units of a, then the forces and the torques,
    already multiplied by b for the wall.  ``acc`` is a zeroed
    (nchunk, 6, n) array; the caller adds the chunks up and multiplies by b_i.

    ``rot=False``: torque-free product, rows 0..2 of acc get
    Σ_j M̃_ij F̃_j, dimensionless (the caller multiplies by 1/(6πηa)); the
    torques are not read.  ``rot=True``: the grand product, rows 0..2 get U
    and rows 3..5 get W, prefactors ``puf``, ``pwf``, ``pwt`` included.

    Chunk c takes the row pairs (t, n-1-t) for t in its share of
    0 … ⌈n/2⌉-1; each row pair costs n-1 pair evaluations, so the chunks are
    balanced, and each writes only its own acc[c]: no races, and a result
    independent of thread timing.
    """
    n = d.shape[1]
    nchunk = acc.shape[0]
    ntask = (n + 1) // 2
    for c in prange(nchunk):
        a = acc[c]
        blk = np.empty((4, 3, 3))
        for t in range(c * ntask // nchunk, (c + 1) * ntask // nchunk):
            i = t
            for _ in range(2 if n - 1 - t != t else 1):
                if rot:
                    _row_grand(i, d, wall, puf, pwf, pwt, blk, a)
                elif wall:
                    _row_wall(i, d, a)
                    # self block, from the generic formula: diagonal
                    _uf_block(blk[0], 0.0, 0.0, d[2, i], d[2, i], wall)
                    a[0, i] += blk[0, 0, 0] * d[3, i]
                    a[1, i] += blk[0, 1, 1] * d[4, i]
                    a[2, i] += blk[0, 2, 2] * d[5, i]
                else:
                    _row_rpy(i, d, a)
                i = n - 1 - t
