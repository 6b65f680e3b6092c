"""Exact resistance functions of one sphere above a plane no-slip wall.

A sphere of radius a has its centre at height h above a rigid plane wall at
z = 0; the fluid fills z > 0 and δ = h/a − 1 is the gap in radii.  By symmetry
its 6×6 resistance needs six dimensionless functions of δ:

=========  =================================================  ===============
name       meaning                                            unit
=========  =================================================  ===============
f_perp     force, translation normal to the wall              6πηaU
f_tt       force, translation parallel to the wall            6πηaU
f_tr       force, rotation about an axis parallel to the wall 6πηa²Ω
t_tt       torque, translation parallel to the wall           8πηa²U
t_rr       torque, rotation about an axis parallel to it      8πηa³Ω
t_perp     torque, rotation about the wall normal             8πηa³Ω
=========  =================================================  ===============

All six are positive and tend to the Stokes values (1, 1, 0, 0, 1, 1) far
from the wall.  They come from the classical solutions in bispherical
coordinates (cosh α = h/a): Brenner's series for f_perp, Jeffery's for
t_perp, and the infinite three-term recurrences of O'Neill (translation) and
Dean & O'Neill (rotation) for the four coupled parallel functions, which are
truncated and solved here.  :func:`wall_resistance_series` evaluates these
directly; :func:`wall_resistance_functions`, the one to call every time step,
interpolates a table of them built once, lazily, on first use.

Conventions
-----------
Rotation is right-handed.  A sphere translating along +x next to the wall
feels a hydrodynamic torque along +y (the sense of rolling on the wall) of
magnitude 8πηa²U t_tt; a sphere spinning with Ω_y > 0 feels a force along +x
of magnitude 6πηa²Ω f_tr.  The reciprocal theorem makes both couplings one
element of the symmetric resistance, so f_tr = (4/3) t_tt exactly.

Examples
--------
>>> from openmm_hshake.hydro.sphere_wall import wall_resistance_functions
>>> r = wall_resistance_functions([1e-3, 1.0, 10.0])
>>> [round(float(v), 4) for v in r.f_tt]
[4.64, 1.3828, 1.0538]
"""

from __future__ import annotations

import decimal
import functools
import math
import threading
from typing import NamedTuple

import numpy as np
from scipy.interpolate import CubicSpline
from scipy.linalg import solve_banded

try:  # the compiled table lookup; numpy is the fallback (numba is optional)
    from numba import njit as _njit
except ImportError:  # pragma: no cover - exercised only without numba
    _njit = None

__all__ = [
    "WallResistance",
    "wall_resistance_functions",
    "wall_resistance_matrix",
    "wall_resistance_series",
    "near_contact_forms",
    "far_field_forms",
    "DELTA_NEAR",
    "DELTA_FAR",
]

#: Below this gap (in radii) the near-contact asymptotic forms are used.
DELTA_NEAR = 1e-5
#: Above this gap (in radii) the far-field (method of reflections) forms are used.
DELTA_FAR = 1e4

_SQRT2 = math.sqrt(2.0)
_ZETA3 = 1.2020569031595942853997

# Grid of the table: uniform in u = ln δ over [ln DELTA_NEAR, ln DELTA_FAR].
_DU = 0.1
# Bispherical parameter above which the coupled parallel problems are solved
# in decimal arithmetic (float64 cancels there: t_tt ~ (a/h)^4 comes out of
# sums of O(e^{-2α}) terms).
_ALPHA_DECIMAL = 2.5


class WallResistance(NamedTuple):
    """The six dimensionless sphere–wall resistance functions.

    Each field is an ndarray of the shape of the δ given (0-d for a scalar).

    Attributes
    ----------
    f_perp : ndarray
        Force for translation normal to the wall, in units of 6πηaU.
    f_tt : ndarray
        Force for translation parallel to the wall, in units of 6πηaU.
    f_tr : ndarray
        Force for rotation about an axis parallel to the wall, in units of
        6πηa²Ω.
    t_tt : ndarray
        Torque for translation parallel to the wall, in units of 8πηa²U.
    t_rr : ndarray
        Torque for rotation about an axis parallel to the wall, in units of
        8πηa³Ω.
    t_perp : ndarray
        Torque for rotation about the wall normal, in units of 8πηa³Ω.
    """

    f_perp: np.ndarray
    f_tt: np.ndarray
    f_tr: np.ndarray
    t_tt: np.ndarray
    t_rr: np.ndarray
    t_perp: np.ndarray


# ---------------------------------------------------------------------------
# arithmetic back ends for the recurrences: float64 arrays, or object arrays
# of decimal.Decimal at a working precision (for large α)
# ---------------------------------------------------------------------------
class _Float64:
    """Vectorised float64 arithmetic at one α, with cancellation-free helpers.

    ``eh(j)`` is e^{−jα/2} and ``om(j)`` is 1 − e^{−jα/2} for integer
    arrays j; ``k(n)`` is k_n of the recurrences.
    """

    def __init__(self, alpha):
        self.alpha = float(alpha)
        self.sqrt2 = _SQRT2

    def scalar(self, x):
        return float(x)

    def integers(self, n):
        return np.arange(n, dtype=float)

    def eh(self, j):
        return np.exp(-0.5 * self.alpha * np.asarray(j, dtype=float))

    def om(self, j):
        return -np.expm1(-0.5 * self.alpha * np.asarray(j, dtype=float))

    def k(self, n):
        """k_n = (n+½) coth (n+½)α − coth α, free of the cancellation at small α."""
        a = self.alpha
        return (_ycothy_m1(np.asarray((n + 0.5) * a, dtype=float))
                - _ycothy_m1(np.array([a]))[0]) / a

    def to_float(self, x):
        return float(x)

    def total(self, x):
        return math.fsum(x)

    def solve(self, sub, diag, sup, rhs):
        n = len(diag)
        ab = np.zeros((3, n))
        ab[0, 1:] = sup[:-1]
        ab[1] = diag
        ab[2, :-1] = sub[1:]
        return solve_banded((1, 1), ab, rhs, check_finite=False)


def _ycothy_m1(y):
    """y coth y − 1 for y > 0, without cancellation for small y."""
    out = np.empty_like(y)
    small = y < 1.0
    if small.any():
        z = y[small]
        z2 = z * z
        # y cosh y − sinh y = Σ_{k≥1} 2k y^{2k+1}/(2k+1)!  (all terms positive)
        term = z * z2 / 3.0
        acc = term.copy()
        for k in range(2, 12):
            term = term * z2 * k / ((k - 1) * (2 * k) * (2 * k + 1))
            acc += term
        out[small] = acc / np.sinh(z)
    big = ~small
    out[big] = y[big] / np.tanh(y[big]) - 1.0
    return out


class _Decimal:
    """Elementwise arithmetic on object arrays of :class:`decimal.Decimal`.

    Construct and use inside ``decimal.localcontext`` with the working
    precision set.  Same interface as :class:`_Float64`.
    """

    def __init__(self, alpha, jmax):
        self.alpha = decimal.Decimal(repr(float(alpha)))
        self.sqrt2 = decimal.Decimal(2).sqrt()
        q = (-self.alpha / 2).exp()
        powers = [decimal.Decimal(1)]
        for _ in range(jmax):
            powers.append(powers[-1] * q)
        self._powers = powers

    def scalar(self, x):
        return decimal.Decimal(x)

    def integers(self, n):
        return np.array([decimal.Decimal(i) for i in range(n)], dtype=object)

    def _power(self, j):
        j = int(j)
        return self._powers[j] if j >= 0 else 1 / self._powers[-j]

    def eh(self, j):
        if np.ndim(j) == 0:
            return self._power(j)
        return np.array([self._power(v) for v in j], dtype=object)

    def om(self, j):
        return 1 - self.eh(j)

    def k(self, n):
        a = self.alpha
        om = self.om(4 * n + 2)
        x = (2 * n + 1) * a / 2
        om_a = self.om(4)
        return (x * (2 - om) / om - a * (2 - om_a) / om_a) / a

    def to_float(self, x):
        return float(x)

    def total(self, x):
        return sum(x, decimal.Decimal(0))

    def solve(self, sub, diag, sup, rhs):
        """Thomas algorithm (no pivoting; agrees with the pivoted float64 solve)."""
        n = len(diag)
        c = [None] * n
        d = [None] * n
        c[0] = sup[0] / diag[0]
        d[0] = rhs[0] / diag[0]
        for i in range(1, n):
            m = diag[i] - sub[i] * c[i - 1]
            c[i] = sup[i] / m
            d[i] = (rhs[i] - sub[i] * d[i - 1]) / m
        x = [None] * n
        x[-1] = d[-1]
        for i in range(n - 2, -1, -1):
            x[i] = d[i] - c[i] * x[i + 1]
        return np.array(x, dtype=object)


def _parallel_core(nterms, ops):
    """(f_tt, t_tt, f_tr, t_rr) from the O'Neill / Dean–O'Neill recurrences.

    Both problems reduce to one three-term recurrence for coefficients A_n
    (n ≥ 1), with the same matrix and different right-hand sides; the other
    coefficients (B_n, C_n, D_n, E_n) follow from A_{n−1}, A_n, A_{n+1}, and
    the force and torque are sums over all of them (see the Notes of
    :func:`wall_resistance_series`).  ``nterms`` unknowns are kept
    (A_n = 0 beyond).  Every exponential is written as e^{−jα/2} with j ≥ 0,
    so nothing overflows at large α (j = −1 occurs once).
    """
    s2 = ops.sqrt2
    ema = ops.eh(2)
    ea = 1 / ema
    sinh_a = ops.om(4) / (2 * ema)
    coth_a = (2 - ops.om(4)) / ops.om(4)

    n = ops.integers(nterms + 2)              # 0 .. N+1
    k = ops.k(n)                              # (n+½) coth (n+½)α − coth α
    om_x = ops.om(4 * n + 2)                  # 1 − e^{−2x}, x = (n+½)α
    e2x = ops.eh(4 * n + 2)                   # e^{−2x}
    emx = ops.eh(2 * n + 1)                   # e^{−x}

    # -- the tridiagonal system, rows i = 1..N -----------------------------
    i = n[1:nterms + 1]
    ki_m, ki, ki_p = k[0:nterms], k[1:nterms + 1], k[2:nterms + 2]
    ca = (2 * i - 1) * ki_m - (2 * i - 3) * ki
    cb = (2 * i + 5) * ki - (2 * i + 3) * ki_p
    sub = ca * (i - 1) / (2 * i - 1)
    diag = -(ca * i + cb * (i + 1)) / (2 * i + 1)
    sup = cb * (i + 2) / (2 * i + 3)

    om_xi = om_x[1:nterms + 1]
    om_lo = ops.om(4 * i - 2)                 # 1 − e^{−2(x−α)}
    om_hi = ops.om(4 * i + 6)                 # 1 − e^{−2(x+α)}
    # translation: √2 [2 coth x − coth(x − α) − coth(x + α)]
    #   = −2√2 sinh²α coth x / (sinh(x+α) sinh(x−α))
    coth_xi = (2 - om_xi) / om_xi
    rhs_t = -2 * s2 * coth_xi * ops.eh(4 * i - 2) * ops.om(4) ** 2 / (om_hi * om_lo)
    # rotation (Dean & O'Neill), with e^{−x} factored out of each 1/sinh
    bracket = ((2 * i + 1) ** 2 * (ea / (2 * i - 1) + ema / (2 * i + 3)) / om_xi
               - (2 * i - 1) * ea / om_lo - (2 * i + 3) * ema / om_hi)
    rhs_r = -2 * s2 * e2x[1:nterms + 1] / ((2 * i + 1) * sinh_a) * bracket

    zero = ops.scalar(0)
    m = n[:nterms + 1]                        # 0 .. N
    mm1 = m * (m + 1)
    km, om_m, e2m, emx_m = k[:nterms + 1], om_x[:nterms + 1], e2x[:nterms + 1], emx[:nterms + 1]
    results = []
    for rhs, rotation in ((rhs_t, False), (rhs_r, True)):
        sol = ops.solve(sub, diag, sup, rhs)
        A = np.empty(nterms + 3, dtype=sol.dtype)
        A[:] = zero
        A[1:nterms + 1] = sol
        Am, A0, Ap = np.concatenate(([zero], A[0:nterms])), A[0:nterms + 1], A[1:nterms + 2]
        E = km * ((m - 1) * m / (2 * m - 1) * Am - (m + 1) * (m + 2) / (2 * m + 3) * Ap)
        C = -2 * km * ((m - 1) / (2 * m - 1) * Am - A0 + (m + 2) / (2 * m + 3) * Ap)
        C[0] = zero
        B = (m - 1) * Am - (2 * m + 1) * A0 + (m + 2) * Ap
        B[0] = zero
        D = (-(m - 1) * m * Am + (m + 1) * (m + 2) * Ap) / 2
        if rotation:
            L = -(ops.eh(2 * m - 1) / (2 * m - 1) - ops.eh(2 * m + 3) / (2 * m + 3)) / s2
            E = E + 2 * emx_m / om_m * (s2 * (2 * m + 1) * emx_m - L / sinh_a)
            Cl = 8 * L * emx_m / (sinh_a * om_m)
            Cl[0] = zero
            C = C + Cl
        else:
            E = E + 4 * s2 * e2m / om_m
        force = ops.total(E + mm1 * C)
        torque = ops.total((2 + e2m) * (mm1 * (2 * A0 + C * coth_a) - (2 * m + 1 - coth_a) * E)
                           + (2 - e2m) * (mm1 * B * coth_a - (2 * m + 1 - coth_a) * D))
        if rotation:
            f = -s2 / 6 * sinh_a ** 2 * force
            t = (1 - torque * sinh_a ** 3 / (4 * s2)) / 3
        else:
            f = s2 / 6 * sinh_a * force
            t = torque * sinh_a ** 2 / (12 * s2)
        results.append((f, t))
    (f_tt, t_tt), (f_tr, t_rr) = results
    return tuple(ops.to_float(v) for v in (f_tt, t_tt, f_tr, t_rr))


def _parallel_float(alpha):
    # A_n and the terms decay like e^{-2nα}: 1e-18 of the first by n ≈ 21/α.
    nterms = int(math.ceil(21.0 / alpha)) + 8
    return _parallel_core(nterms, _Float64(alpha))


def _parallel_decimal(alpha):
    # The answer t_tt ~ 16 e^{-4α}·3/32 is left after cancelling O(e^{-2α})
    # terms: carry 30 digits beyond that, and enough terms to reach it.
    digits = 34 + int(math.ceil(6.0 * alpha / math.log(10.0)))
    nterms = int(math.ceil((digits * math.log(10.0) + 4.0 * alpha) / (2.0 * alpha))) + 4
    with decimal.localcontext() as ctx:
        ctx.prec = digits
        return _parallel_core(nterms, _Decimal(alpha, 4 * nterms + 12))


def _brenner(alpha):
    """f_perp from Brenner's (1961) series, summed without cancellation."""
    nterms = int(math.ceil(20.0 / alpha)) + 8
    n = np.arange(1, nterms + 1, dtype=float)
    m = 2.0 * n + 1.0
    y = m * alpha
    sa = math.sinh(alpha)
    # numerator − denominator = 2(1 − e^{−y}) + m sinh 2α + m² sinh²α  (> 0)
    # denominator = 4 sinh²(y/2) − m² sinh²α, positive for m ≥ 3
    small = y < 4.0
    ratio = np.empty_like(n)
    if small.any():
        ys, ms = y[small], m[small]
        # 4 sinh²(y/2) − m² sinh²α = (mα)² (S(y/2)² − S(α)²), S(z) = sinh z / z,
        # S(y/2) − S(α) = Σ_k α^{2k} ((m/2)^{2k} − 1)/(2k+1)!  (no cancellation)
        diff = np.zeros_like(ys)
        fact = 1.0
        for kk in range(1, 18):
            fact *= (2 * kk) * (2 * kk + 1)
            diff += alpha ** (2 * kk) * ((ms / 2.0) ** (2 * kk) - 1.0) / fact
        s_half = np.sinh(ys / 2.0) / (ys / 2.0)
        s_a = sa / alpha
        den = ys * ys * diff * (s_half + s_a)
        num = -2.0 * np.expm1(-ys) + ms * math.sinh(2.0 * alpha) + ms * ms * sa * sa
        ratio[small] = num / den
    big = ~small
    if big.any():
        yb, mb = y[big], m[big]
        q = np.exp(-yb)
        den = (-np.expm1(-yb)) ** 2 - mb * mb * sa * sa * q
        num = (-2.0 * np.expm1(-yb) + mb * math.sinh(2.0 * alpha) + mb * mb * sa * sa) * q
        ratio[big] = num / den
    terms = n * (n + 1.0) / ((2.0 * n - 1.0) * (2.0 * n + 3.0)) * ratio
    return 4.0 / 3.0 * sa * math.fsum(terms[::-1])


def _jeffery(alpha):
    """t_perp = Σ_{n≥1} (sinh α / sinh nα)³, Jeffery (1915)."""
    nterms = int(math.ceil(14.0 / alpha)) + 4
    n = np.arange(1, nterms + 1, dtype=float)
    # sinh α / sinh nα = e^{−(n−1)α} (1 − e^{−2α}) / (1 − e^{−2nα})
    r = np.exp(-(n - 1.0) * alpha) * np.expm1(-2.0 * alpha) / np.expm1(-2.0 * n * alpha)
    return math.fsum((r ** 3)[::-1])


def _series_one(delta):
    alpha = math.acosh(1.0 + delta) if delta > 1e-3 else \
        2.0 * math.asinh(math.sqrt(delta / 2.0))  # acosh(1+δ) without cancellation
    if alpha < _ALPHA_DECIMAL:
        f_tt, t_tt, f_tr, t_rr = _parallel_float(alpha)
    else:
        f_tt, t_tt, f_tr, t_rr = _parallel_decimal(alpha)
    return (_brenner(alpha), f_tt, f_tr, t_tt, t_rr, _jeffery(alpha))


def _check_delta(delta):
    d = np.asarray(delta, dtype=float)
    if d.size and not np.all(np.isfinite(d)):
        raise ValueError("delta must be finite")
    if d.size and not np.all(d > 0.0):
        raise ValueError(f"delta must be > 0 (the sphere must not touch the wall); "
                         f"got min {d.min()!r}")
    return d


def wall_resistance_series(delta):
    """Direct evaluation of the six resistance functions from the exact series.

    Slow (milliseconds per gap, more for small gaps): use it for reference
    values; :func:`wall_resistance_functions` is the fast, tabulated version.

    Parameters
    ----------
    delta : array_like
        Gap δ = h/a − 1 > 0 in radii; 1e-9 ≤ δ (the truncation grows like
        δ^{-1/2}).

    Returns
    -------
    WallResistance
        Six float64 arrays of the shape of ``delta``.

    Raises
    ------
    ValueError
        For δ ≤ 0, δ < 1e-9, or non-finite δ.

    Notes
    -----
    With cosh α = h/a:

    * f_perp is Brenner's (1961) sum
      (4/3) sinh α Σ n(n+1)/((2n−1)(2n+3)) [(2 sinh(2n+1)α + (2n+1) sinh 2α) /
      (4 sinh²(n+½)α − (2n+1)² sinh²α) − 1], summed in a form free of
      cancellation at small α;
    * t_perp is Jeffery's (1915) sinh³α Σ_{n≥1} csch³ nα;
    * the parallel functions solve the recurrences of O'Neill (1964)
      (translation) and Dean & O'Neill (1963) (rotation), reduced to one
      three-term recurrence for a single coefficient sequence: with
      k_n = (n+½) coth(n+½)α − coth α, the coefficients A_n (n ≥ 1) satisfy
      a_n (n−1)/(2n−1) A_{n−1} − [a_n n + b_n (n+1)]/(2n+1) A_n +
      b_n (n+2)/(2n+3) A_{n+1} = r_n, a_n = (2n−1)k_{n−1} − (2n−3)k_n,
      b_n = (2n+5)k_n − (2n+3)k_{n+1}, where r_n is
      √2 [2 coth(n+½)α − coth(n−½)α − coth(n+3/2)α] for translation and the
      corresponding Dean–O'Neill forcing for rotation.  B_n, C_n, D_n, E_n
      follow from A_{n−1}, A_n, A_{n+1}; the force is proportional to
      Σ (E_n + n(n+1)C_n) and the torque to a weighted sum of all five.  The
      system is truncated at n ≈ 21/α unknowns (terms decay like e^{−2nα}),
      about 1.5·10⁴ at δ = 10⁻⁶, and solved as a banded system.  The
      small-α cancellations in k_n and in the translational forcing are
      removed analytically.  For α ≥ 2.5 (h > 6.1a) the solve runs in decimal
      arithmetic with 34 + 2.6α digits, because t_tt ~ (a/h)⁴ is what is
      left of sums of terms of order e^{−2α} (float64 loses about
      e^{4α}·10⁻¹⁶ there).

    Checks of the arithmetic: the float64 solve agrees with a 32-digit
    decimal one to 5·10⁻¹³ at δ = 10⁻⁶ and to 10⁻¹² for α ≤ 2; Brenner's and
    Jeffery's sums agree with 40-digit mpmath sums to 10⁻¹⁵; and the two
    couplings, which come from different problems, satisfy the reciprocal
    relation f_tr = (4/3) t_tt to 4·10⁻¹² over 10⁻⁶ ≤ δ ≤ 10⁴.

    References
    ----------
    H. Brenner, Chem. Eng. Sci. 16, 242 (1961).
    G. B. Jeffery, Proc. London Math. Soc. (2) 14, 327 (1915).
    W. R. Dean & M. E. O'Neill, Mathematika 10, 13 (1963).
    M. E. O'Neill, Mathematika 11, 67 (1964).
    A. J. Goldman, R. G. Cox & H. Brenner, Chem. Eng. Sci. 22, 637 (1967).
    M. E. O'Neill & K. Stewartson, J. Fluid Mech. 27, 705 (1967).
    """
    d = _check_delta(delta)
    if d.size and d.min() < 1e-9:
        raise ValueError("wall_resistance_series needs delta >= 1e-9; use "
                         "wall_resistance_functions (near-contact forms) below")
    out = np.empty((6,) + d.shape)
    flat = out.reshape(6, -1)
    for j, dj in enumerate(d.ravel()):
        flat[:, j] = _series_one(float(dj))
    return WallResistance(*out)


# ---------------------------------------------------------------------------
# asymptotic forms
# ---------------------------------------------------------------------------
# Near contact: f = c_log ln δ + c0 + δ (c1 ln δ + c2)   [+ 1/δ for f_perp].
# c_log are the lubrication values (Cox & Brenner 1967; O'Neill & Stewartson
# 1967; Goldman, Cox & Brenner 1967a) and 0 for t_perp (→ ζ(3)).  c1: the
# least-squares fit to the series converges to −64/375, −43/250, −66/125
# (f_tt, t_tt, t_rr; to 2e-5) and these fractions are used, with
# −86/375 = (4/3)(−43/250) for f_tr by reciprocity; 1/2 for t_perp from the
# small-α expansion of Jeffery's sum; −1/21 for f_perp (fit: −0.049 ± 0.002;
# it changes f_perp by O(δ² ln δ) relative only).  c0 and c2 are fitted to
# wall_resistance_series on 1e-8 ≤ δ ≤ 1e-4 (with O(δ²) terms in the fit).
_NEAR = {
    "f_perp": (-1.0 / 5.0, 0.971279931, -1.0 / 21.0, 0.167015),
    "f_tt": (-8.0 / 15.0, 0.954293725, -64.0 / 375.0, 0.429453),
    "f_tr": (-2.0 / 15.0, -0.257270328, -86.0 / 375.0, 0.134104),
    "t_tt": (-1.0 / 10.0, -0.192952746, -43.0 / 250.0, 0.100580),
    "t_rr": (-2.0 / 5.0, 0.370892566, -66.0 / 125.0, 0.340088),
    "t_perp": (0.0, _ZETA3, 1.0 / 2.0, 0.444934),
}


def near_contact_forms(delta):
    """Near-contact (lubrication) asymptotic forms of the six functions.

    Parameters
    ----------
    delta : array_like
        Gap δ = h/a − 1 > 0 in radii; meant for δ ≲ 10⁻⁴.

    Returns
    -------
    WallResistance

    Notes
    -----
    Each function is c_log ln δ + c₀ + δ (c₁ ln δ + c₂), plus 1/δ for f_perp:

    ======  ======  ============  ========  ========
    name    c_log   c₀            c₁        c₂
    ======  ======  ============  ========  ========
    f_perp  −1/5    0.971279931   −1/21     0.167015
    f_tt    −8/15   0.954293725   −64/375   0.429453
    f_tr    −2/15   −0.257270328  −86/375   0.134104
    t_tt    −1/10   −0.192952746  −43/250   0.100580
    t_rr    −2/5    0.370892566   −66/125   0.340088
    t_perp  0       ζ(3)          1/2       0.444934
    ======  ======  ============  ========  ========

    The leading terms are the lubrication results: f_perp = 1/δ − (1/5) ln δ
    + 0.9713 (Cox & Brenner 1967; Cooley & O'Neill 1969), the parallel logs
    (O'Neill & Stewartson 1967; Goldman, Cox & Brenner 1967a) and t_perp →
    ζ(3) (Jeffery's series as α → 0).  c₀ and c₂ are least-squares fits to
    :func:`wall_resistance_series` on 10⁻⁸ ≤ δ ≤ 10⁻⁴; c₁ are the rational
    values the fit converges to (to 2·10⁻⁵ for the parallel functions).  At
    δ = 10⁻⁵ (where :func:`wall_resistance_functions` switches) the forms
    agree with the series to 5·10⁻¹⁰ relative; at 10⁻⁴ to 4·10⁻⁸, at 10⁻³ to
    3·10⁻⁶.

    The c₀ of f_tt, 0.95429, is the value usually attributed to O'Neill &
    Stewartson (0.9543).  The constants quoted by Goldman, Cox & Brenner
    (0.9588 for f_tt, and −0.1895, −0.2526, 0.3817 for t_tt, f_tr, t_rr)
    differ from these exact limits by 3·10⁻³ to 1.1·10⁻².  The forms of
    t_tt and f_tr vanish at δ ≈ 0.145 (the exact functions stay positive):
    use these forms for δ ≲ 10⁻³ only.

    References
    ----------
    R. G. Cox & H. Brenner, Chem. Eng. Sci. 22, 1753 (1967).
    M. D. A. Cooley & M. E. O'Neill, Mathematika 16, 37 (1969).
    M. E. O'Neill & K. Stewartson, J. Fluid Mech. 27, 705 (1967).
    A. J. Goldman, R. G. Cox & H. Brenner, Chem. Eng. Sci. 22, 637 (1967).
    """
    d = _check_delta(delta)
    ln = np.log(d)
    vals = []
    for name in WallResistance._fields:
        c_log, c0, c1, c2 = _NEAR[name]
        v = c_log * ln + c0 + d * (c1 * ln + c2)
        if name == "f_perp":
            v = v + 1.0 / d
        vals.append(v)
    return WallResistance(*vals)


def far_field_forms(delta):
    """Far-field (method of reflections) forms of the six functions.

    Parameters
    ----------
    delta : array_like
        Gap δ = h/a − 1 > 0 in radii; meant for h ≳ 10³ a.

    Returns
    -------
    WallResistance

    Notes
    -----
    With s = a/h: f_tt = 1/(1 − 9/16 s + 1/8 s³ − 45/256 s⁴ − 1/16 s⁵)
    (Faxén), f_perp = 1/(1 − 9/8 s + 1/2 s³) (Lorentz's 9/8 and the next
    reflection; Brenner's series gives −0.527 s⁴ as the next term),
    t_tt = (3/32) s⁴ (1 − 3/8 s), f_tr = (4/3) t_tt, t_rr = 1 + 5/16 s³,
    t_perp = 1 + 1/8 s³ (Goldman, Cox & Brenner 1967a; Jeffery 1915).  The
    neglected terms are O(s⁴) relative for f_perp, O(s²) for t_tt and f_tr,
    O(s⁶) for the others: below 10⁻⁸ for h ≥ 10⁴ a.
    """
    d = _check_delta(delta)
    return WallResistance(*_far_terms(1.0 / (1.0 + d)))


def _far_terms(s):
    """The far-field forms at s = a/h (pure arithmetic: arrays, floats, numba)."""
    s3 = s * s * s
    t_tt = 3.0 / 32.0 * s3 * s * (1.0 - 3.0 / 8.0 * s)
    return (1.0 / (1.0 - 9.0 / 8.0 * s + 0.5 * s3),
            1.0 / (1.0 - 9.0 / 16.0 * s + s3 / 8.0 - 45.0 / 256.0 * s3 * s - s3 * s * s / 16.0),
            4.0 / 3.0 * t_tt,
            t_tt,
            1.0 + 5.0 / 16.0 * s3,
            1.0 + s3 / 8.0)


def _envelopes(d):
    """Factors e_k(δ) with f_k = e_k g_k and g_k smooth, O(1), → 1 as δ → ∞.

    The far-field forms, except for f_perp: (1 + 1/δ)/(1 − s/8 − s²/8 +
    3s³/8), which is 1/(1 − 9/8 s + 1/2 s³) + O(s⁴) far away and ~ 1/δ at
    contact.  Splining the ratio g_k makes the interpolation error relative
    to the departure from the far field, so the small wall corrections far
    from the wall (what the lubrication correction R − R_RPB is made of) are
    resolved too.  Pure arithmetic, shared by numpy and the numba kernel.
    """
    s = 1.0 / (1.0 + d)
    far = _far_terms(s)
    e_perp = (1.0 + 1.0 / d) / (1.0 - s / 8.0 - s * s / 8.0 + 3.0 / 8.0 * s * s * s)
    return (e_perp,) + far[1:]


# ---------------------------------------------------------------------------
# the table
# ---------------------------------------------------------------------------
class _Table(NamedTuple):
    u0: float
    inv_du: float
    nseg: int
    coef: np.ndarray      # (nseg, 6, 4): g_k = Σ_p coef[seg, k, p] t^p, t ∈ [0, 1)


_TABLE_LOCK = threading.Lock()


@functools.lru_cache(maxsize=1)
def _build_table():
    u_lo, u_hi = math.log(DELTA_NEAR), math.log(DELTA_FAR)
    nseg = int(math.ceil((u_hi - u_lo) / _DU))
    u = np.linspace(u_lo, u_hi, nseg + 1)
    du = (u_hi - u_lo) / nseg
    delta = np.exp(u)
    vals = np.array([_series_one(float(d)) for d in delta])      # (nodes, 6)
    env = _envelopes(delta)
    g = np.column_stack([vals[:, k] / env[k] for k in range(6)])
    spline = CubicSpline(u, g, axis=0, bc_type="not-a-knot")
    # PPoly coefficients c[p, seg, k] in powers of (u − u_seg)^{3−p}; rescale
    # to t = (u − u_seg)/du and order as t^0..t^3
    c = spline.c                                                  # (4, nseg, 6)
    coef = np.empty((nseg, 6, 4))
    for p in range(4):
        coef[:, :, 3 - p] = c[p] * du ** (3 - p)
    return _Table(u_lo, 1.0 / du, nseg, coef)


def _table():
    with _TABLE_LOCK:
        return _build_table()


def _from_table_numpy(d, tab):
    """(6, n) values for DELTA_NEAR ≤ d ≤ DELTA_FAR, numpy version."""
    pos = (np.log(d) - tab.u0) * tab.inv_du
    idx = pos.astype(np.intp)
    np.clip(idx, 0, tab.nseg - 1, out=idx)
    t = pos - idx
    c = tab.coef.transpose(2, 1, 0)[:, :, idx]                   # (4, 6, n)
    g = c[3] * t
    for p in (2, 1, 0):
        g += c[p]
        if p:
            g *= t
    g *= np.array(_envelopes(d))
    return g


def _table_kernel(d, u, u0, inv_du, nseg, coef, near, d_near, d_far, out):
    """Compiled (6, n) evaluation at δ = d, u = ln δ (numpy's SIMD log is faster).

    Table lookup for d_near ≤ δ ≤ d_far, the near-contact forms (coefficient
    rows of ``near``) below, the far-field forms above: one pass, no
    temporaries.
    """
    for j in range(d.shape[0]):
        dj = d[j]
        if dj < d_near:
            lj = u[j]
            for k in range(6):
                out[k, j] = near[k, 0] * lj + near[k, 1] + dj * (near[k, 2] * lj + near[k, 3])
            out[0, j] += 1.0 / dj
            continue
        if dj > d_far:
            far = _far_terms_nb(1.0 / (1.0 + dj))
            for k in range(6):
                out[k, j] = far[k]
            continue
        pos = (u[j] - u0) * inv_du
        i = int(pos)
        if i < 0:
            i = 0
        elif i > nseg - 1:
            i = nseg - 1
        t = pos - i
        env = _envelopes_nb(dj)
        for k in range(6):
            out[k, j] = (((coef[i, k, 3] * t + coef[i, k, 2]) * t + coef[i, k, 1]) * t
                         + coef[i, k, 0]) * env[k]


if _njit is not None:
    _far_terms_nb = _njit(cache=True, inline="always")(_far_terms)

    def _envelopes_nb(d):
        # _envelopes, with the compiled _far_terms
        s = 1.0 / (1.0 + d)
        e = _far_terms_nb(s)
        e_perp = (1.0 + 1.0 / d) / (1.0 - s / 8.0 - s * s / 8.0 + 3.0 / 8.0 * s * s * s)
        return (e_perp, e[1], e[2], e[3], e[4], e[5])

    _envelopes_nb = _njit(cache=True, inline="always")(_envelopes_nb)
    _table_kernel = _njit(cache=True, nogil=True)(_table_kernel)


_NEAR_ARRAY = np.array([_NEAR[name] for name in WallResistance._fields])


def _evaluate_numpy(d, tab):
    """(6, n) values at the gaps d (1-d), numpy version."""
    near = d < DELTA_NEAR
    far = d > DELTA_FAR
    if not (near.any() or far.any()):
        return _from_table_numpy(d, tab)
    g = np.empty((6, d.size))
    mid = ~(near | far)
    if mid.any():
        g[:, mid] = _from_table_numpy(d[mid], tab)
    if near.any():
        g[:, near] = near_contact_forms(d[near])
    if far.any():
        g[:, far] = far_field_forms(d[far])
    return g


def _evaluate(d, tab):
    """(6, n) values at the gaps d (1-d, validated)."""
    if _njit is None:
        return _evaluate_numpy(d, tab)
    out = np.empty((6, d.size))
    d = np.ascontiguousarray(d)
    _table_kernel(d, np.log(d), tab.u0, tab.inv_du, tab.nseg, tab.coef, _NEAR_ARRAY,
                  DELTA_NEAR, DELTA_FAR, out)
    return out


def wall_resistance_functions(delta):
    """The six sphere–wall resistance functions, fast and vectorised.

    Parameters
    ----------
    delta : array_like
        Gap δ = h/a − 1 > 0 in radii, any shape.

    Returns
    -------
    WallResistance
        Six float64 arrays of the shape of ``delta`` (f_perp, f_tt, f_tr,
        t_tt, t_rr, t_perp; units in :class:`WallResistance`).

    Raises
    ------
    ValueError
        If any δ ≤ 0 or is not finite.

    Notes
    -----
    For DELTA_NEAR ≤ δ ≤ DELTA_FAR (10⁻⁵ … 10⁴) the functions come from a
    not-a-knot cubic spline in ln δ through :func:`wall_resistance_series`
    at 209 nodes 0.1 apart, built once on first use (about half a second)
    and kept in memory.  What is splined is the ratio of each function to
    its far-field form (:func:`far_field_forms`; for f_perp
    (1 + 1/δ)/(1 − s/8 − s²/8 + 3s³/8), which also carries the 1/δ of
    contact): O(1), smooth in ln δ, and → 1 far away, so the error is
    relative to the wall correction itself.  Measured against the series at
    1500 random gaps in [10⁻⁶, 10⁴]: at most 3.3·10⁻⁸ relative (f_tr, t_tt;
    f_perp, f_tt 2.8·10⁻⁸, t_rr 1.8·10⁻⁸, t_perp 4.5·10⁻⁹).  Below
    DELTA_NEAR the near-contact forms of :func:`near_contact_forms` are used
    (5·10⁻¹⁰ from the series at the switch), above DELTA_FAR the far-field
    forms (2·10⁻⁹).  With numba the lookup is one compiled pass, about 2 ms
    for 10⁵ gaps on one core; without numba, a numpy version (about 5×
    slower).

    References
    ----------
    See :func:`wall_resistance_series`, :func:`near_contact_forms` and
    :func:`far_field_forms`.
    """
    d = _check_delta(delta)
    shape = d.shape
    d = d.reshape(-1)
    tab = _table()
    if d.size == 0:
        return WallResistance(*np.empty((6,) + shape))
    g = _evaluate(d, tab)
    return WallResistance(*(g[k].reshape(shape) for k in range(6)))


def wall_resistance_matrix(heights, radius, viscosity, series=False):
    """6×6 resistance matrices of spheres above a no-slip wall at z = 0.

    Parameters
    ----------
    heights : array_like, shape (n,)
        Heights h of the sphere centres above the wall, > radius.
    radius : float
        Sphere radius a, > 0.
    viscosity : float
        Fluid viscosity η, > 0, in the same consistent unit system.
    series : bool
        Use the direct (slow) series solve :func:`wall_resistance_series`
        instead of the table: for reference values.

    Returns
    -------
    ndarray, shape (n, 6, 6)
        R with [F; T] = R [U; Ω] for each sphere: F and T are the force and
        torque the sphere exerts on the fluid (the external force and torque
        that drive it), ordered (Ux, Uy, Uz, Ωx, Ωy, Ωz).  Symmetric
        positive definite.

    Raises
    ------
    ValueError
        If a height is ≤ radius or not finite, or radius or viscosity are
        not positive and finite.

    Notes
    -----
    With δ = h/a − 1 and the functions of :func:`wall_resistance_functions`,

    * R_xx = R_yy = 6πηa f_tt, R_zz = 6πηa f_perp,
    * R_ΩxΩx = R_ΩyΩy = 8πηa³ t_rr, R_ΩzΩz = 8πηa³ t_perp,
    * R_{x,Ωy} = R_{Ωy,x} = −c, R_{y,Ωx} = R_{Ωx,y} = +c, with
      c = 8πηa² t_tt = 6πηa² f_tr (the two agree by the reciprocal theorem;
      their mean is used so that R is exactly symmetric).

    The signs follow from a translating sphere feeling a torque in the
    rolling sense: the torque on the fluid for U = U x̂ is −8πηa² t_tt U ŷ.
    They agree with the convention of :class:`openmm_hshake.RPYWall`, whose
    inverted 6×6 self block tends to this R far from the wall: with s = a/h
    the two differ by about 0.18 s⁴ (parallel) and 0.53 s⁴ (normal) in
    translation, 0.1 s⁵ in the coupling and 0.06 s⁶ in rotation, in units of
    6πηa, √(48)πηa² and 8πηa³ (the RPB truncation: e.g. it lacks Faxén's
    −45/256 s⁴).  The lubrication correction R − (RPB self block)⁻¹ is
    positive semi-definite at every height checked, 10⁻⁶ ≤ δ ≤ 10³.
    """
    a = float(radius)
    eta = float(viscosity)
    if not (math.isfinite(a) and a > 0.0):
        raise ValueError(f"radius must be positive and finite, got {radius!r}")
    if not (math.isfinite(eta) and eta > 0.0):
        raise ValueError(f"viscosity must be positive and finite, got {viscosity!r}")
    h = np.asarray(heights, dtype=float).reshape(-1)
    if not np.all(np.isfinite(h)):
        raise ValueError("heights must be finite")
    delta = (h - a) / a
    if h.size and not np.all(delta > 0.0):
        raise ValueError(f"every height must exceed the radius {a!r}; got min {h.min()!r}")
    r = wall_resistance_series(delta) if series else wall_resistance_functions(delta)
    ft = 6.0 * math.pi * eta * a
    fr = 8.0 * math.pi * eta * a ** 3
    c = 0.5 * (6.0 * math.pi * eta * a * a * r.f_tr + 8.0 * math.pi * eta * a * a * r.t_tt)
    R = np.zeros((h.size, 6, 6))
    R[:, 0, 0] = R[:, 1, 1] = ft * r.f_tt
    R[:, 2, 2] = ft * r.f_perp
    R[:, 3, 3] = R[:, 4, 4] = fr * r.t_rr
    R[:, 5, 5] = fr * r.t_perp
    R[:, 0, 4] = R[:, 4, 0] = -c
    R[:, 1, 3] = R[:, 3, 1] = c
    return R
