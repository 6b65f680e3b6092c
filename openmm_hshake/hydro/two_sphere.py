"""Exact resistance of two equal spheres and the pair lubrication correction.

Two rigid spheres of radius a in unbounded Stokes flow, centres x1 and x2,
separation vector r = x2 − x1, unit vector e = r/|r|, dimensionless centre
distance s = |r|/a.  At the force–torque level their resistance is the
12×12 matrix R in

    [F1; F2; T1; T2] = R [U1; U2; Ω1; Ω2],

translations of both spheres first, then rotations: the layout of the
package's grand mobility ``RPY(a, eta).matrix(positions, rotation=True)``.
F and T are what the spheres exert on the fluid (minus the hydrodynamic
force and torque on them).

R is built from ten scalar functions of s in the notation of Jeffrey &
Onishi (1984), equal spheres (λ = 1):

* A_ab = X^A_ab e e + Y^A_ab (I − e e), scaled by 6πηa (force from velocity);
* B_ab = Y^B_ab ε·e, i.e. (B_ab)_ij = Y^B_ab ε_ijk e_k, scaled by 4πηa²
  (torque on a from the velocity of b);
* C_ab = X^C_ab e e + Y^C_ab (I − e e), scaled by 8πηa³.

Swapping the sphere labels turns e into −e, so for equal spheres
A_22 = A_11, A_21 = A_12, C_22 = C_11, C_21 = C_12, while the odd
coupling changes sign: Y^B_22 = −Y^B_11, Y^B_21 = −Y^B_12.  Reciprocity puts
the transposed torque coupling into the force rows,
F_a = A_ab U_b + (B_ba)^T Ω_b, so R is symmetric.

Where the scalars come from
---------------------------
* 2.025 ≤ s ≤ 4.5: the rows of the shipped table
  (``data/two_sphere_resistance/equal_spheres.txt``, Townsend's
  computation with Wilson's reflection code, ~1e-8);
* s → 2: the near-field asymptotic forms of Jeffrey & Onishi (1984) and
  Jeffrey (1992) as corrected by Townsend (2023); their O(1) constants are
  computed here from the Jeffrey–Onishi series coefficients;
* s > 4.5: the Jeffrey–Onishi far-field series (48 terms, computed here by
  the Jeffrey–Onishi recurrences) and, for X^C, Jeffery's (1915)
  bispherical series.

Between contact and 4.5 each function is written as its singular part (the
resummed near-field terms, in closed form) plus a smooth remainder; the
remainder is a cubic spline in x = 2/s through the exact table rows and the
contact value.  The table's rows with s ≤ 2.02 are not used as knots: they
*are* the near-field forms (they agree with :func:`near_field_resistance_scalars`
to 4e-9), which are off by O(s − 2) there (up to 1 % for Y^B_11 at s = 2.02);
see :func:`pair_resistance_scalars`.

The pair lubrication correction R_exact − R_ff subtracts the inverse of the
package's RPY grand mobility of the isolated pair; added to a global
far-field resistance it gives the usual pairwise lubrication approximation.
It is symmetric and, at every separation tested, positive definite, and it
vanishes like s⁻⁴ far apart.

Range: every s > 2 is accepted (no cut-off at the table's 4.5).  Touching or
overlapping pairs (s ≤ 2), where the scalars diverge, raise ValueError unless
the matrix functions get ``min_gap=g``, which evaluates such pairs at
s = 2 + g along their own direction.

References
----------
.. [1] D. J. Jeffrey and Y. Onishi, "Calculation of the resistance and
   mobility functions for two unequal rigid spheres in low-Reynolds-number
   flow", J. Fluid Mech. 139, 261–290 (1984).
.. [2] D. J. Jeffrey, "The calculation of the low Reynolds number resistance
   functions for two unequal spheres", Phys. Fluids A 4, 16–29 (1992).
.. [3] A. K. Townsend, "Generating, from scratch, the near-field asymptotic
   forms of scalar resistance functions for two unequal rigid spheres in
   low-Reynolds-number flow", Phys. Fluids 35, 127126 (2023).
.. [4] H. J. Wilson, "Stokes flow past three spheres", J. Comput. Phys. 245
   (2013); her reflection code produced the table's exact rows.
.. [5] G. B. Jeffery, "On the steady rotation of a solid of revolution in a
   viscous fluid", Proc. London Math. Soc. s2-14, 327–338 (1915).
.. [6] M. Stimson and G. B. Jeffery, "The motion of two spheres in a viscous
   fluid", Proc. R. Soc. Lond. A 111, 110–116 (1926).
"""

from __future__ import annotations

import math
from functools import lru_cache
from importlib import resources

import numpy as np
from scipy.interpolate import CubicSpline
from scipy.special import zeta

from .. import units
from .blocks import cross_matrix, free_rpy_blocks

__all__ = [
    "SCALAR_NAMES",
    "TABLE_RANGE",
    "pair_resistance_scalars",
    "near_field_resistance_scalars",
    "far_field_resistance_scalars",
    "pair_resistance",
    "pair_far_field_resistance",
    "pair_lubrication_correction",
]

#: The ten force–torque resistance scalars, in the order of the returned dicts.
SCALAR_NAMES = ("XA11", "XA12", "YA11", "YA12", "YB11", "YB12",
                "XC11", "XC12", "YC11", "YC12")

#: Centre distances s = |r|/a covered by the shipped table.
TABLE_RANGE = (2.00001, 4.5)

# Table rows with s below this were generated from the near-field forms, not
# from the exact solution (checked: they agree with the forms to 4e-9 and
# miss Stimson & Jeffery's drag by up to 1.6e-3 at s = 2.02).
_FIRST_EXACT_ROW = 2.0249

# Terms kept in the far-field series; at s = 4.5 the first neglected term is
# below 1e-17.
_FAR_TERMS = 48

_TABLE_COLUMNS = {"XA": 3, "YA": 4, "YB": 5, "XC": 6, "YC": 7}

# Singular structure of each function at λ = 1.  With x = 2/s,
#     sign·f(s) = [k = 0 term] + Σ_{k ∈ parity} c_k x^k,
# where c_k (from the series family) tends to g1 + 2 g2/k − 4 g3/(k(k+2)) for
# large k, so that near contact
#     f ≈ sign·(g1/ξ + g2 ln(1/ξ) + g3 ξ ln(1/ξ)) + constant,   ξ = s − 2.
# g1, g2, g3 at λ = 1 from Jeffrey & Onishi (1984) §3 (XA) and eqs. 4.16 (YA),
# 5.6 (YB), 7.10 (YC), and the X^C forms of Townsend (2023); parity 0 = even.
_SPEC = {
    #        family sign parity  g1     g2       g3
    "XA11": ("XA", +1, 0, 1 / 4, 9 / 40, 3 / 112),
    "XA12": ("XA", -1, 1, 1 / 4, 9 / 40, 3 / 112),
    "YA11": ("YA", +1, 0, 0.0, 1 / 6, 0.0),
    "YA12": ("YA", -1, 1, 0.0, 1 / 6, 0.0),
    "YB11": ("YB", +1, 1, 0.0, -1 / 4, -1 / 8),
    "YB12": ("YB", -1, 0, 0.0, -1 / 4, -1 / 8),
    "XC11": ("XC", +1, 0, 0.0, 0.0, -1 / 8),
    "XC12": ("XC", +1, 1, 0.0, 0.0, 1 / 8),
    "YC11": ("YC", +1, 0, 0.0, 1 / 5, 47 / 250),
    "YC12": ("YC", +1, 1, 0.0, 1 / 20, 31 / 500),
}

# O(1) terms of the near-field forms, f − sign·(g1/ξ + g2 ln(1/ξ) + g3 ξ ln(1/ξ))
# at ξ → 0.  Computed by ``_near_field_constants(_jeffrey_onishi_coefficients(100))``,
# i.e. with the series truncated at 100 terms as in the table's near-field rows
# (the full sums differ by about 1e-4: see ``_near_field_constants``).
_NEAR_CONSTANTS = {
    "XA11": 0.9954191659548554,
    "XA12": -0.35015349115858346,
    "YA11": 0.9983171130002071,
    "YA12": -0.27365201265678574,
    "YB11": 0.2389195743537615,
    "YB12": -0.0016226816604061334,
    "XC11": 7.0 * float(zeta(3.0)) / 8.0,
    "XC12": -float(zeta(3.0)) / 8.0,
    "YC11": 0.7028342175950664,
    "YC12": -0.027463966276946996,
}

# c_k = 2^-k Σ_q P_{1,k−q,q} (XA, YA), 2·2^-k Σ_q Q_{1,k−q,q} (YB) and
# 2^-k Σ_q Q_{1,k−q,q} (YC) at λ = 1, k = 0 … 48: the Jeffrey–Onishi (1984)
# far-field coefficients, i.e. f_k(1)/4^k.  Generated by
# ``_jeffrey_onishi_coefficients(48)`` (checked by the tests).
_FAR_COEFFICIENTS = {
    "XA": (
        1.0, 0.75, 0.5625,
        0.296875, 0.36328125, 0.3779296875,
        0.292236328125, 0.32537841796875, 0.3024444580078125,
        0.2903556823730469, 0.3053407669067383, 0.28096461296081543,
        0.2931469082832336, 0.28201417624950403, 0.2806736715137958,
        0.2822933970019221, 0.2740568921435624, 0.279491071763914,
        0.27186086653091474, 0.2752860116997908, 0.27128350913426397,
        0.2714006859066557, 0.27070491120213086, 0.2685411588475261,
        0.2696629048511347, 0.26669441994279713, 0.26824559639906487,
        0.2655723459273577, 0.2666828390659065, 0.26486069524587946,
        0.265178925137734, 0.2643139205378975, 0.26386606871313234,
        0.26377799432159915, 0.26280200643338275, 0.263182858404777,
        0.26198409495162484, 0.26252092750225586, 0.26137043177645375,
        0.26182108726983905, 0.2609017406865181, 0.2611253383569216,
        0.26051911952792284, 0.2604722495335432, 0.260175203006774,
        0.2598881487263193, 0.2598387767504363, 0.2593847495671882,
        0.2594944092069623,
    ),
    "YA": (
        1.0, 0.375, 0.140625,
        0.115234375, 0.113525390625, 0.068939208984375,
        0.056247711181640625, 0.042745113372802734, 0.03397566080093384,
        0.033165477216243744, 0.03136585000902414, 0.031066927476786077,
        0.029607495074742474, 0.027894021337488084, 0.02562383674217017,
        0.02361059510616883, 0.02150516053775746, 0.01984142405064366,
        0.01834776439816231, 0.017094432209285023, 0.016129249699969175,
        0.01521553929565737, 0.014589377654416282, 0.013945683173005678,
        0.013507115182332748, 0.01305020588888953, 0.012694893645521795,
        0.012336442294769665, 0.012002550195741686, 0.011676552490464885,
        0.0113386726696239, 0.011013576267252804, 0.010671063813343267,
        0.010343310814822397, 0.010007458081250595, 0.009688083748386343,
        0.009372553229005529, 0.009075600717724962, 0.008790973813733479,
        0.008526654877359608, 0.008278245955964785, 0.008050529795417104,
        0.007838412740179938, 0.0076455901125177805, 0.007465895126272076,
        0.00730255663383611, 0.0071492309594692275, 0.007008461236229074,
        0.006874902494604183,
    ),
    "YB": (
        0.0, 0.0, -0.375,
        -0.140625, -0.052734375, -0.066650390625,
        -0.051361083984375, -0.06723403930664062, -0.061513423919677734,
        -0.06066709756851196, -0.05280306190252304, -0.04421738628298044,
        -0.039187635644339025, -0.03280549753981177, -0.031031075142891492,
        -0.02807808705097159, -0.027503278845637167, -0.026219256191783558,
        -0.02565542618366257, -0.024865339655877748, -0.024100502224139807,
        -0.023386402405386017, -0.022486038296662323, -0.021734089964791283,
        -0.020771452729994436, -0.01998266055769955, -0.019032188166037405,
        -0.0182611454650911, -0.017397949790753, -0.016704541365168333,
        -0.01598008378266815, -0.01539826287188868, -0.01482705024501599,
        -0.014359457020220736, -0.01392472825456357, -0.013552475983475537,
        -0.013220504230075278, -0.012915867463041951, -0.0126495951610311,
        -0.012385765150575429, -0.01215393306469059, -0.011910518804853333,
        -0.011691823008030029, -0.011456605678469371, -0.01123992490207714,
        -0.011008019068023253, -0.010790286125256555, -0.01056198603255158,
        -0.010345195397313467,
    ),
    "YC": (
        1.0, 0.0, 0.0,
        0.0625, 0.046875, 0.017578125,
        0.069091796875, 0.011260986328125, 0.045604705810546875,
        0.002834796905517578, 0.03050297498703003, 0.0033440664410591112,
        0.026816400699317455, 0.006345079396851362, 0.02542844407435041,
        0.007316618257391385, 0.02321913608898285, 0.006579361268433105,
        0.020664886423690375, 0.005400332306348775, 0.018382408017487414,
        0.00437988376013358, 0.01652900317520639, 0.003659567259064097,
        0.015087155943042415, 0.003234133072713361, 0.013995847447684173,
        0.0030380245506525616, 0.013162858449275646, 0.002974176489583422,
        0.012485711235061253, 0.0029507261069018267, 0.011881779745594016,
        0.002906973041539695, 0.011302814592048672, 0.002818029396963146,
        0.010732054099414362, 0.002685929856836372, 0.010173318726271722,
        0.0025271179425757112, 0.009639547083969274, 0.002361764479169881,
        0.00914416147009693, 0.002206821708042589, 0.008696153299504935,
        0.0020728591093471765, 0.00829847408893438, 0.0019638048880946894,
        0.007948691633694688,
    ),
}


# ---------------------------------------------------------------------------
# input handling
# ---------------------------------------------------------------------------
def _centre_distances(s):
    s = np.asarray(s, dtype=float)
    if not np.all(np.isfinite(s)):
        raise ValueError("centre distances s must be finite")
    if np.any(s <= 2.0):
        bad = np.flatnonzero(s.ravel() <= 2.0)
        raise ValueError(
            f"centre distance s = |r|/a must exceed 2 (touching or overlapping spheres): "
            f"s = {s.ravel()[bad[:5]].tolist()} at flat indices {bad[:5].tolist()}; "
            f"the matrix functions take min_gap= to clip such pairs"
        )
    return s


# ---------------------------------------------------------------------------
# the Jeffrey–Onishi recurrences
# ---------------------------------------------------------------------------
def _jeffrey_onishi_coefficients(kmax):
    """Far-field series coefficients c_k = f_k(1)/4^k, k = 0 … kmax.

    Evaluates the recurrences of Jeffrey & Onishi (1984) for the
    coefficients P_npq, V_npq of the axisymmetric problem (their §3) and
    P_npq, V_npq, Q_npq of the transverse ones (§§4, 5 and 7; eqs. 4.6–4.11,
    7.3–7.5), as restated by Townsend (2023), at size ratio λ = 1, where the sum over q in f_k(λ) = 2^k Σ_q P_{1,k−q,q} λ^q
    just adds the coefficients.  Values with a negative index vanish.

    Parameters
    ----------
    kmax : int
        Highest power of 1/s.

    Returns
    -------
    dict of list of float
        ``"XA"``, ``"YA"``, ``"YB"``, ``"YC"``: c_0 … c_kmax.

    Notes
    -----
    The coefficients are pure numbers; the cost grows like kmax⁴ (about 1 s
    for kmax = 48, 40 s for 100).  The module's tabulated far-field
    coefficients and near-field constants were generated with this function.
    """
    top = kmax + 1
    choose = [[float(math.comb(i, j)) for j in range(i + 1)] for i in range(2 * top + 1)]

    def axial():
        P, V = {(1, 0, 0): 1.0}, {(1, 0, 0): 1.0}
        gp, gv = P.get, V.get
        for total in range(2, top + 1):
            for n in range(1, total + 1):
                k1 = n * (2 * n - 1) / (2 * (n + 1))
                k2 = n * (4 * n * n - 1) / (2 * (n + 1))
                kv = 2 * n / ((n + 1) * (2 * n + 3))
                for q in range(1, total - n + 1):
                    p = total - n - q
                    hi, lo = p - n + 1, p - n - 1
                    acc = acc_v = 0.0
                    for s in range(1, q + 1):
                        w = choose[n + s][n]
                        term = 0.0
                        if hi >= 0:
                            term += (n * (2 * n + 1) * (2 * n * s - n - s + 2)
                                     / (2 * (n + 1) * (2 * s - 1) * (n + s))
                                     * gp((s, q - s, hi), 0.0)
                                     - k2 / (2 * s + 1) * gv((s, q - s - 2, hi), 0.0))
                        if lo >= 0:
                            plo = gp((s, q - s, lo), 0.0)
                            term -= k1 * plo
                            acc_v += w * plo
                        acc += w * term
                    if acc:
                        P[(n, p, q)] = acc
                    v = acc - kv * acc_v
                    if v:
                        V[(n, p, q)] = v
        return P

    def transverse(rotation):
        if rotation:
            P, V, Q = {}, {}, {(1, 0, 0): 1.0}
        else:
            P, V, Q = {(1, 0, 0): 1.0}, {(1, 0, 0): 1.0}, {}
        gp, gv, gq = P.get, V.get, Q.get
        for total in range(2, top + 1):
            for n in range(1, total + 1):
                k0 = (2 * n + 1) / (2 * (n + 1))
                k1 = n * (2 * n - 1) / (2 * (n + 1))
                k2 = n * (4 * n * n - 1) / (2 * (n + 1))
                k3 = 2 * (4 * n * n - 1) / (3 * (n + 1))
                kv = 2 * n / ((n + 1) * (2 * n + 3))
                for q in range(1, total - n + 1):
                    p = total - n - q
                    hi, mid, lo = p - n + 1, p - n, p - n - 1
                    acc = acc_v = acc_q = 0.0
                    for s in range(1, q + 1):
                        w = choose[n + s][n + 1]
                        term = 0.0
                        if hi >= 0:
                            term += (k0 * (3 * (n + s) - (n * s + 1) * (2 * n * s - s - n + 2))
                                     / (s * (n + s) * (2 * s - 1)) * gp((s, q - s, hi), 0.0)
                                     + k2 / (2 * s + 1) * gv((s, q - s - 2, hi), 0.0)
                                     - k3 * gq((s, q - s - 1, hi), 0.0))
                        if lo >= 0:
                            plo = gp((s, q - s, lo), 0.0)
                            term += k1 * plo
                            acc_v += w * plo
                        acc += w * term
                        if mid >= 0:
                            acc_q += w * (s / (n + 1) * gq((s, q - s - 1, mid), 0.0)
                                          - 1.5 / (n * s * (n + 1)) * gp((s, q - s, mid), 0.0))
                    if acc:
                        P[(n, p, q)] = acc
                    v = acc + kv * acc_v
                    if v:
                        V[(n, p, q)] = v
                    if acc_q:
                        Q[(n, p, q)] = acc_q
        return P, Q

    def series(table, factor=1.0):
        return [factor * math.fsum(table.get((1, k - q, q), 0.0) for q in range(k + 1)) / 2.0**k
                for k in range(kmax + 1)]

    p_ax = axial()
    p_tr, q_tr = transverse(rotation=False)
    _, q_rot = transverse(rotation=True)
    return {"XA": series(p_ax), "YA": series(p_tr), "YB": series(q_tr, 2.0),
            "YC": series(q_rot)}


def _singular_constant(parity, g1, g2, g3):
    """O(1) term at ξ → 0 of the resummed singular part (see ``_singular_part``)."""
    if parity == 0:
        return -g1 / 4.0 - g3
    return g1 / 4.0 + 2.0 * g2 * math.log(2.0) - 2.0 * g3


def _near_field_constants(coefficients, terms=100, match_table_truncation=True):
    """O(1) terms of the near-field forms from the series coefficients.

    Sums c_k − g1 − 2 g2/k + 4 g3/(k(k+2)) over the function's parity up to
    k = ``terms`` (Jeffrey & Onishi 1984, eqs. 3.22–3.23 and their
    analogues; Townsend 2023).

    Parameters
    ----------
    coefficients : dict
        Output of :func:`_jeffrey_onishi_coefficients` with kmax ≥ terms.
    terms : int
        Truncation of the sums.  The shipped table used 100.
    match_table_truncation : bool
        Subtract 4 g3/(M(M+2)) (M(M+2) → (M−1)(M+1) for Y^A_12) from the
        X^A_11, Y^A_11, Y^A_12 sums, which makes the truncated sum equal to
        the truncated form in which Jeffrey & Onishi wrote it: the table's
        rows were made that way.  At λ = 1 this changes X^A_11 by 1.05e-5
        only (g3 of Y^A vanishes).

    Returns
    -------
    dict of float
        The eight A, B and Y^C constants (X^C ones are closed-form).

    Notes
    -----
    The sums converge slowly (terms fall off roughly like k⁻³ and
    oscillate): truncating at 100 leaves about
    1e-4 in the constants, e.g. X^A_11 + X^A_12 at contact is 1.9e-4 above
    Stimson & Jeffery's value.  The table and this module share that
    truncation, so they agree at the first table rows.
    """
    out = {}
    for name, (family, sign, parity, g1, g2, g3) in _SPEC.items():
        if family == "XC":
            continue
        c = coefficients[family]
        ks = range(2, terms + 1, 2) if parity == 0 else range(1, terms, 2)
        total = math.fsum(c[k] - g1 - 2.0 * g2 / k + 4.0 * g3 / (k * (k + 2)) for k in ks)
        if match_table_truncation and name in ("XA11", "YA11", "YA12"):
            m = terms if parity == 0 else terms - 1
            total -= 4.0 * g3 / (m * (m + 2))
        lead = c[0] if parity == 0 else 0.0
        out[name] = sign * (lead + _singular_constant(parity, g1, g2, g3) + total)
    return out


# ---------------------------------------------------------------------------
# near field, singular parts, far field
# ---------------------------------------------------------------------------
def near_field_resistance_scalars(s):
    """Near-field asymptotic forms of the ten resistance scalars.

    f(s) = sign·(g1/ξ + g2 ln(1/ξ) + g3 ξ ln(1/ξ)) + A_f with ξ = s − 2:
    the forms of Jeffrey & Onishi (1984) for X^A, Y^A, Y^B, Y^C, with the
    X^C forms and corrections of Townsend (2023), at λ = 1.

    Parameters
    ----------
    s : array_like
        Centre distance over radius, s > 2.

    Returns
    -------
    dict of numpy.ndarray
        Keys :data:`SCALAR_NAMES`, arrays of the shape of ``s``.

    Raises
    ------
    ValueError
        If any s ≤ 2 or is not finite.

    Notes
    -----
    The error is O(ξ): these forms are what the table holds for
    s ≤ 2.02 (they agree with those rows to 4e-9), but at s = 2.02 they
    miss the exact X^A_11 + X^A_12 (Stimson & Jeffery) by 1.6e-3 and the
    exact Y^B_11 by about 1 %.  :func:`pair_resistance_scalars` adds the
    O(ξ) remainder fitted to the exact table rows.  The constants A_f carry
    the table's truncation of the series (see ``_near_field_constants``).
    """
    s = _centre_distances(s)
    xi = s - 2.0
    log_inv = -np.log(xi)
    out = {}
    for name, (_, sign, _, g1, g2, g3) in _SPEC.items():
        out[name] = sign * (g1 / xi + g2 * log_inv + g3 * xi * log_inv) + _NEAR_CONSTANTS[name]
    return out


def _singular_part(name, xi):
    """Σ_{k ∈ parity} (g1 + 2 g2/k − 4 g3/(k(k+2))) x^k in closed form, x = 2/(2+ξ).

    Written in ξ to avoid cancellation near contact; behaves as
    g1/ξ + g2 ln(1/ξ) + g3 ξ ln(1/ξ) + ``_singular_constant`` + O(ξ) and
    decays like x (odd) or x² (even) far away.
    """
    _, _, parity, g1, g2, g3 = _SPEC[name]
    s = 2.0 + xi
    one_minus_x2 = xi * (xi + 4.0) / s**2     # 1 − x²
    one_minus_inv_x2 = -xi * (xi + 4.0) / 4.0  # 1 − 1/x²
    x = 2.0 / s
    if parity == 0:
        lsum = -0.5 * np.log(one_minus_x2)                  # Σ_even x^k/k
        return (g1 * x * x / one_minus_x2 + 2.0 * g2 * lsum
                - 2.0 * g3 * (lsum * one_minus_inv_x2 + 0.5))
    lsum = 0.5 * np.log((xi + 4.0) / xi)                    # Σ_odd x^k/k = atanh x
    return (g1 * x / one_minus_x2 + 2.0 * g2 * lsum
            - 2.0 * g3 * (lsum * one_minus_inv_x2 + 1.0 / x))


def _bispherical_xc(s):
    """X^C_11, X^C_12 from Jeffery's (1915) series, cosh α = s/2.

    Counter-rotation (X^C_11 − X^C_12) is the sphere–wall problem,
    Σ (sinh α / sinh nα)³; co-rotation (X^C_11 + X^C_12) the same sum with
    alternating signs (symmetry plane free of shear stress).  Terms fall off
    like e^{−3nα}, and like n⁻³ while nα ≪ 1, so 40/α terms, at most 2e5,
    leave < 1e-11.
    """
    s = np.asarray(s, dtype=float)
    flat = s.ravel()
    counter, co = np.empty(flat.shape), np.empty(flat.shape)
    alpha_all = np.arccosh(flat / 2.0)
    need = np.clip(np.ceil(40.0 / np.maximum(alpha_all, 1e-300)), 40, 200000).astype(np.int64)
    order = np.argsort(need, kind="stable")
    start = 0
    while start < flat.size:             # chunks of at most ~2e6 terms
        count = max(1, 2_000_000 // int(need[order[start]]))
        while count > 1 and count * int(need[order[min(start + count, flat.size) - 1]]) > 2_000_000:
            count //= 2
        idx = order[start:start + count]
        n_terms = int(need[idx].max())
        alpha = alpha_all[idx]
        n = np.arange(1, n_terms + 1, dtype=float)
        t = (np.sinh(alpha)[:, None] / np.sinh(np.minimum(np.outer(alpha, n), 700.0))) ** 3
        counter[idx] = t.sum(axis=1)
        co[idx] = t @ np.where(n % 2 == 1, 1.0, -1.0)
        start += idx.size
    x11, x12 = 0.5 * (counter + co), 0.5 * (co - counter)
    return x11.reshape(s.shape), x12.reshape(s.shape)


def far_field_resistance_scalars(s):
    """The ten scalars from their far-field series (exact for large s).

    X^A, Y^A, Y^B, Y^C: the Jeffrey–Onishi (1984) series in x = 2/s, 48
    terms (error < 1e-16 for s ≥ 4.5, about 1e-11 at s = 3.3, unusable near
    contact where they converge slowly).  X^C: Jeffery's (1915) bispherical
    series, exact for all s > 2.

    Parameters
    ----------
    s : array_like
        Centre distance over radius, s > 2.

    Returns
    -------
    dict of numpy.ndarray
        Keys :data:`SCALAR_NAMES`, arrays of the shape of ``s``.

    Notes
    -----
    Used by :func:`pair_resistance_scalars` for s > 4.5.  The coefficients
    were generated with the Jeffrey–Onishi recurrences
    (``_jeffrey_onishi_coefficients``).
    """
    s = _centre_distances(s)
    x = 2.0 / s
    powers = x[..., None] ** np.arange(_FAR_TERMS + 1)
    out = {}
    for name, (family, sign, parity, *_g) in _SPEC.items():
        if family == "XC":
            continue
        c = np.array(_FAR_COEFFICIENTS[family][: _FAR_TERMS + 1])
        c[np.arange(c.size) % 2 != parity] = 0.0
        out[name] = sign * (powers @ c)
    out["XC11"], out["XC12"] = _bispherical_xc(s)
    return {name: out[name] for name in SCALAR_NAMES}


# ---------------------------------------------------------------------------
# the table and its interpolant
# ---------------------------------------------------------------------------
def _table_path():
    return resources.files("openmm_hshake.hydro").joinpath(
        "data", "two_sphere_resistance", "equal_spheres.txt")


@lru_cache(maxsize=1)
def _table():
    """{name: values} and s of the shipped table (λ = 1 rows)."""
    with resources.as_file(_table_path()) as path:
        data = np.loadtxt(path, skiprows=1)
    if not np.all(data[:, 1] == 1.0):
        raise RuntimeError("two-sphere table: expected size ratio 1 only")
    own, pair = data[data[:, 2] == 0.0], data[data[:, 2] == 1.0]
    if own.shape != pair.shape or not np.array_equal(own[:, 0], pair[:, 0]):
        raise RuntimeError("two-sphere table: self and pair rows do not match")
    out = {}
    for family, col in _TABLE_COLUMNS.items():
        out[family + "11"] = own[:, col]
        out[family + "12"] = pair[:, col]
    return own[:, 0].copy(), out


def _fit_remainders(s_rows, rows):
    """Cubic splines in x = 2/s of sign·f − singular part.

    Knots: the contact value (x = 1, from the near-field constants) and the
    given exact rows ``s_rows`` (values ``rows[name]``).
    """
    s_rows = np.asarray(s_rows, dtype=float)
    x = np.concatenate([[1.0], 2.0 / s_rows])[::-1]
    splines = {}
    for name, (_, sign, parity, g1, g2, g3) in _SPEC.items():
        at_contact = sign * _NEAR_CONSTANTS[name] - _singular_constant(parity, g1, g2, g3)
        rest = sign * np.asarray(rows[name], dtype=float) - _singular_part(name, s_rows - 2.0)
        splines[name] = CubicSpline(x, np.concatenate([[at_contact], rest])[::-1])
    return splines


def _interpolate(splines, s):
    """The ten scalars at s (1-D, 2 < s ≤ 4.5) from fitted remainder splines."""
    return {name: _SPEC[name][1] * (_singular_part(name, s - 2.0) + splines[name](2.0 / s))
            for name in SCALAR_NAMES}


@lru_cache(maxsize=1)
def _remainder_splines():
    s_tab, values = _table()
    keep = s_tab >= _FIRST_EXACT_ROW
    return _fit_remainders(s_tab[keep], {name: v[keep] for name, v in values.items()})


def pair_resistance_scalars(s):
    """Exact force–torque resistance scalars of two equal spheres.

    Parameters
    ----------
    s : array_like
        Centre distance over radius, s = |x2 − x1|/a > 2.  Any shape.

    Returns
    -------
    dict of numpy.ndarray
        ``XA11, XA12, YA11, YA12, YB11, YB12, XC11, XC12, YC11, YC12``
        (Jeffrey & Onishi 1984 notation, λ = 1), each of the shape of ``s``;
        A scaled by 6πηa, B by 4πηa², C by 8πηa³.

    Raises
    ------
    ValueError
        If any s ≤ 2 (touching or overlapping spheres: the scalars diverge)
        or is not finite.

    Notes
    -----
    Each function is split as sign·f = S(ξ) + ρ(x), ξ = s − 2, x = 2/s, where
    S is the singular part of its Jeffrey–Onishi series summed in closed
    form (1/ξ, ln(1/ξ) and ξ ln(1/ξ) near contact, decaying far away) and ρ is
    smooth.

    * 2 < s ≤ 4.5: ρ is a cubic spline in x through the table rows
      2.025 ≤ s ≤ 4.5 (Wilson's code) and the contact value fixed by the
      near-field constants (:func:`near_field_resistance_scalars`).  So f
      passes through those rows, tends to the near-field forms as s → 2
      (for s < 2.00001 they differ by < 3e-6 relative) and is C² in s.
      Measured between the rows against exact series: X^A_11 + X^A_12
      within 1.5e-5 of Stimson & Jeffery for s ≥ 2.02 (1.9e-4 at contact:
      the series truncation in the near-field constants, which the table
      shares), X^C_11 − X^C_12 within 2e-6 and X^C_11 + X^C_12 within 1e-7 of
      Jeffery's series, all ten within 1e-7 of the far-field series for
      s ≥ 3.3.  Leave-one-out over the rows: < 1e-5 relative for s ≥ 2.3,
      up to 5.5e-5 (small pair functions) at 2.025–2.2, where the rows are
      0.025–0.1 apart and dropping one doubles the gap.
    * The table's rows at s ≤ 2.02 are the near-field forms themselves
      (not exact) and are bypassed; this function differs from them by up to
      8e-3 relative (Y^B_11 at s = 2.02), by being closer to the exact
      solution.
    * s > 4.5: :func:`far_field_resistance_scalars` (exact series; they
      meet the spline at 4.5 to 1e-8).  No error is raised there, so
      R_exact − R_ff stays defined and decays smoothly.

    References
    ----------
    See the module docstring: Jeffrey & Onishi (1984), Jeffrey (1992),
    Townsend (2023), Wilson (2013), Jeffery (1915).
    """
    s = _centre_distances(s)
    shape = s.shape
    flat = s.ravel()
    out = {name: np.empty(flat.shape) for name in SCALAR_NAMES}
    near = flat <= TABLE_RANGE[1]
    if np.any(near):
        inner = _interpolate(_remainder_splines(), flat[near])
        for name in SCALAR_NAMES:
            out[name][near] = inner[name]
    if np.any(~near):
        far = far_field_resistance_scalars(flat[~near])
        for name in SCALAR_NAMES:
            out[name][~near] = far[name]
    return {name: out[name].reshape(shape) for name in SCALAR_NAMES}


# ---------------------------------------------------------------------------
# 12×12 matrices
# ---------------------------------------------------------------------------
def _pairs(r_vec, radius, viscosity, min_gap):
    """Separation vectors -> (e, s, a, eta, one_pair)."""
    a = units.positive_scalar(radius, units.LENGTH, "radius")
    eta = units.positive_scalar(viscosity, units.VISCOSITY, "viscosity")
    r = np.asarray(units.to_md(r_vec, units.LENGTH, "r_vec"), dtype=float)
    one = r.ndim == 1
    r = np.atleast_2d(r)
    if r.ndim != 2 or r.shape[1] != 3:
        raise ValueError(f"r_vec must have shape (m, 3) or (3,), got {np.shape(r_vec)}")
    if not np.all(np.isfinite(r)):
        raise ValueError("r_vec must be finite")
    dist = np.linalg.norm(r, axis=1)
    if np.any(dist == 0.0):
        raise ValueError("coincident sphere centres (r = 0): the pair direction is undefined")
    s = dist / a
    if min_gap is None:
        if np.any(s <= 2.0):
            bad = np.flatnonzero(s <= 2.0)
            raise ValueError(
                f"pairs {bad[:5].tolist()} touch or overlap (s = |r|/a = "
                f"{s[bad[:5]].tolist()} ≤ 2); pass min_gap (e.g. 1e-5) to evaluate them "
                f"at s = 2 + min_gap"
            )
    else:
        min_gap = float(min_gap)
        if not math.isfinite(min_gap) or min_gap <= 0.0:
            raise ValueError(f"min_gap must be positive and finite, got {min_gap!r}")
        s = np.maximum(s, 2.0 + min_gap)
    return r / dist[:, None], s, a, eta, one


def _assemble(e, sc, a, eta):
    """(m, 12, 12) resistance from unit vectors e and the scalar dict sc."""
    m = e.shape[0]
    ee = e[:, :, None] * e[:, None, :]
    perp = np.eye(3) - ee
    ex = cross_matrix(e)

    def col(v):
        return v[:, None, None]

    a11 = col(sc["XA11"]) * ee + col(sc["YA11"]) * perp
    a12 = col(sc["XA12"]) * ee + col(sc["YA12"]) * perp
    c11 = col(sc["XC11"]) * ee + col(sc["YC11"]) * perp
    c12 = col(sc["XC12"]) * ee + col(sc["YC12"]) * perp
    # (ε·e)_ij = ε_ijk e_k = −[e]×_ij; Y^B_21 = −Y^B_12, Y^B_22 = −Y^B_11
    b11 = -col(sc["YB11"]) * ex
    b12 = -col(sc["YB12"]) * ex
    b21 = col(sc["YB12"]) * ex
    b22 = col(sc["YB11"]) * ex

    fa, fb, fc = 6.0 * np.pi * eta * a, 4.0 * np.pi * eta * a**2, 8.0 * np.pi * eta * a**3
    R = np.empty((m, 12, 12))
    R[:, 0:3, 0:3], R[:, 0:3, 3:6] = fa * a11, fa * a12
    R[:, 3:6, 0:3], R[:, 3:6, 3:6] = fa * a12, fa * a11
    R[:, 6:9, 0:3], R[:, 6:9, 3:6] = fb * b11, fb * b12
    R[:, 9:12, 0:3], R[:, 9:12, 3:6] = fb * b21, fb * b22
    R[:, 0:6, 6:12] = np.swapaxes(R[:, 6:12, 0:6], 1, 2)
    R[:, 6:9, 6:9], R[:, 6:9, 9:12] = fc * c11, fc * c12
    R[:, 9:12, 6:9], R[:, 9:12, 9:12] = fc * c12, fc * c11
    return R


def pair_resistance(r_vec, radius, viscosity, *, min_gap=None):
    """Exact 12×12 force–torque resistance of pairs of equal spheres.

    Parameters
    ----------
    r_vec : array_like or openmm.unit.Quantity, shape (m, 3) or (3,)
        Separation vectors r = x2 − x1 (bare floats: nm or any unit
        consistent with ``radius``).
    radius : float or openmm.unit.Quantity
        Sphere radius a.
    viscosity : float or openmm.unit.Quantity
        Fluid viscosity η (bare floats: MD units or consistent units).
    min_gap : float, optional
        None (default): a pair with |r| ≤ 2a raises ValueError.  A positive
        number g: pairs closer than s = 2 + g (in radii) are evaluated at
        s = 2 + g along their own direction, e.g. ``min_gap=1e-5`` is the
        table's first row.  Coincident centres always raise.

    Returns
    -------
    numpy.ndarray, shape (m, 12, 12) or (12, 12)
        R with [F1; F2; T1; T2] = R [U1; U2; Ω1; Ω2], translational
        components of both spheres first (x1, y1, z1, x2, …), then the
        rotational ones; symmetric positive definite.

    Raises
    ------
    ValueError
        For touching/overlapping pairs without ``min_gap``, coincident
        centres, bad shapes or non-finite input.

    Notes
    -----
    Blocks per the module docstring, scalars from
    :func:`pair_resistance_scalars`.  Plain floats are taken in one
    consistent unit system; Quantities are converted to MD units.
    """
    e, s, a, eta, one = _pairs(r_vec, radius, viscosity, min_gap)
    R = _assemble(e, pair_resistance_scalars(s), a, eta)
    return R[0] if one else R


def _rpy_pair_mobility(r, a, eta):
    """(m, 12, 12) RPY grand mobility of isolated pairs, package layout."""
    m = r.shape[0]
    zero = np.zeros_like(r)
    # blocks (i, j) with r_ij = x_i − x_j: (1,1), (1,2), (2,1), (2,2)
    uf, wf, wt = free_rpy_blocks(np.concatenate([zero, -r, r, zero]), a, eta)
    uf, wf, wt = (b.reshape(4, m, 3, 3) for b in (uf, wf, wt))
    M = np.empty((m, 12, 12))
    for k, (i, j) in enumerate(((0, 0), (0, 1), (1, 0), (1, 1))):
        M[:, 3 * i:3 * i + 3, 3 * j:3 * j + 3] = uf[k]
        M[:, 6 + 3 * i:9 + 3 * i, 3 * j:3 * j + 3] = wf[k]
        M[:, 6 + 3 * i:9 + 3 * i, 6 + 3 * j:9 + 3 * j] = wt[k]
    M[:, 0:6, 6:12] = np.swapaxes(M[:, 6:12, 0:6], 1, 2)
    return M


def pair_far_field_resistance(r_vec, radius, viscosity):
    """Inverse of the RPY 12×12 grand mobility of an isolated pair.

    Parameters
    ----------
    r_vec : array_like or openmm.unit.Quantity, shape (m, 3) or (3,)
        Separation vectors r = x2 − x1.
    radius, viscosity : float or openmm.unit.Quantity
        As in :func:`pair_resistance`.

    Returns
    -------
    numpy.ndarray, shape (m, 12, 12) or (12, 12)
        R_ff = M_RPY⁻¹, symmetrised, in the layout of :func:`pair_resistance`.

    Notes
    -----
    M_RPY is the package's free-space RPY mobility (the reference kernel
    ``free_rpy_blocks``, the same as ``RPY(a, eta).matrix(x, rotation=True)``
    for the two beads alone), including its regularised forms for overlap,
    so any r ≠ 0 is accepted.
    """
    a = units.positive_scalar(radius, units.LENGTH, "radius")
    eta = units.positive_scalar(viscosity, units.VISCOSITY, "viscosity")
    r = np.asarray(units.to_md(r_vec, units.LENGTH, "r_vec"), dtype=float)
    one = r.ndim == 1
    r = np.atleast_2d(r)
    if r.ndim != 2 or r.shape[1] != 3:
        raise ValueError(f"r_vec must have shape (m, 3) or (3,), got {np.shape(r_vec)}")
    if not np.all(np.isfinite(r)) or np.any(np.linalg.norm(r, axis=1) == 0.0):
        raise ValueError("r_vec must be finite and non-zero")
    R = np.linalg.inv(_rpy_pair_mobility(r, a, eta))
    R = 0.5 * (R + np.swapaxes(R, 1, 2))
    return R[0] if one else R


def pair_lubrication_correction(r_vec, radius, viscosity, *, min_gap=None):
    """Pair lubrication correction ΔR = R_exact − R_ff (12×12 per pair).

    Parameters
    ----------
    r_vec : array_like or openmm.unit.Quantity, shape (m, 3) or (3,)
        Separation vectors r = x2 − x1.
    radius, viscosity : float or openmm.unit.Quantity
        As in :func:`pair_resistance`.
    min_gap : float, optional
        As in :func:`pair_resistance`.  When it clips a pair, both terms are
        evaluated at the clipped separation (the correction of an
        overlapping pair is that of a pair at gap ``min_gap``).

    Returns
    -------
    numpy.ndarray, shape (m, 12, 12) or (12, 12)
        Symmetric.  Added for every pair to the inverse of a global
        far-field grand mobility it gives the pairwise lubrication
        approximation; it vanishes like s⁻⁴ far apart.

    Notes
    -----
    Positive definite at every separation sampled (2 + 1e-8 ≤ s ≤ 60):
    RPY over-estimates the mobility of every motion of the pair, so the exact
    resistance exceeds its inverse.  With each block divided by its Stokes
    factor (6πηa, 4πηa², 8πηa³, as a congruence) the lowest eigenvalue is
    6.9e-3 near contact, 2.2e-3 at s = 2.5, 1.9e-5 at s = 4.5 and falls off
    like 3 s⁻⁸ beyond; the largest grows like 1/(s − 2) near contact and
    decays like s⁻⁴ far apart.  There ΔR is a small difference of two O(1)
    matrices: its entries carry round-off of ~1e-16 of R, 1e-9 of ΔR's
    largest entry at s = 60.

    See :func:`pair_resistance` and :func:`pair_far_field_resistance`.
    """
    e, s, a, eta, one = _pairs(r_vec, radius, viscosity, min_gap)
    exact = _assemble(e, pair_resistance_scalars(s), a, eta)
    far = np.linalg.inv(_rpy_pair_mobility(e * (s * a)[:, None], a, eta))
    out = exact - 0.5 * (far + np.swapaxes(far, 1, 2))
    return out[0] if one else out
