"""How far the RPY-level mobilities are from exact Stokes-flow results and from the paper.

Run ``python benchmarks/validate_mobility.py`` (a few seconds).  It prints
eight tables, each followed by one line ``JSON {...}`` with the same numbers,
and writes three figures into ``docs/figures/``:

1. ``wall_perpendicular`` -- one sphere translating normal to a no-slip wall:
   Rotne–Prager–Blake (RPB, :class:`~openmm_hshake.RPYWall`) against
   Brenner's (1961) exact bispherical series, summed to convergence.
2. ``wall_parallel`` -- translation parallel to the wall: RPB against
   Faxén's method-of-reflections series (h >= 2a) and the Goldman–Cox–Brenner
   (1967) near-contact asymptote (gap <= 0.1a).  No exact value is used in
   between.
3. ``wall_rotation`` -- rotation about the wall normal: RPB against Jeffery's
   (1915) exact series; rotation about an axis parallel to the wall is listed
   for RPB only (no exact reference is included here).
4. ``two_sphere_checks`` -- the exact two-sphere resistance table checked
   against Stimson & Jeffery (1926) and Jeffery (1915), and its large-s'
   behaviour against the RPY two-body limit.
5. ``two_sphere_mobility`` -- the exact torque-free translational mobility
   functions x11a, x12a, y11a, y12a of two equal spheres, obtained by
   inverting the full 12×12 grand resistance built from the table, against
   the UF block of :class:`~openmm_hshake.RPY`.
6. ``paper_tables_ocr`` -- Kutteh's Tables V and IV as read from the OCR
   text of the paper.
7. ``chain_table_v`` -- friction coefficient C of a straight chain (Eq. 62)
   at H = 10 L, RPY and RPB, against Kutteh's Table V.
8. ``chain_table_iv`` -- the same chain at H = (0.5 + 1e-6) D with RPB
   against Table IV (Eqs. 62 and 58).

Lengths are in units of the sphere radius a unless stated (s' = r/a,
h = z/a, δ = h − 1 the gap over a).  Mobilities are normalised by the Stokes
values 1/(6πηa) (translation) and 1/(8πηa³) (rotation); "err %" is
100 (RPY-level − reference) / reference.

The two-sphere table (``equal_spheres.txt``, Pecnut/stokesian-dynamics, MIT,
with provenance in its README) is looked for in ``--table``, then
``$OPENMM_HSHAKE_TWO_SPHERE_TABLE``, then the package copy
``openmm_hshake/hydro/data/two_sphere_resistance/`` (via ``importlib.resources``),
``shared/data/two_sphere_resistance/`` and ``../shared/data/...``.

References
----------
H. Brenner, Chem. Eng. Sci. 16, 242 (1961).
H. Faxén (1921), dissertation, Uppsala; the series as given by Happel &
Brenner, Low Reynolds Number Hydrodynamics (1965).
A. J. Goldman, R. G. Cox & H. Brenner, Chem. Eng. Sci. 22, 637 (1967).
R. G. Cox & H. Brenner, Chem. Eng. Sci. 22, 1753 (1967).
G. B. Jeffery, Proc. London Math. Soc. 14, 327 (1915).
M. Stimson & G. B. Jeffery, Proc. R. Soc. A 111, 110 (1926).
D. J. Jeffrey & Y. Onishi, J. Fluid Mech. 139, 261 (1984).
R. Kutteh, Phys. Rev. E 69, 011406 (2004), Tables IV and V.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from importlib import resources
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from openmm_hshake import RPY, RPYWall  # noqa: E402
from openmm_hshake.analysis import friction_eq58, friction_eq62  # noqa: E402
from openmm_hshake.studies.paper import data as paper_data  # noqa: E402

TABLE_NAME = "equal_spheres.txt"
TABLE_CANDIDATES = (
    Path(str(resources.files("openmm_hshake.hydro")
             / "data" / "two_sphere_resistance" / TABLE_NAME)),
    ROOT / "shared" / "data" / "two_sphere_resistance" / TABLE_NAME,
    ROOT.parent / "shared" / "data" / "two_sphere_resistance" / TABLE_NAME,
)

#: Gaps δ = h/a − 1 of the single-sphere tables.
WALL_GAPS = (1e-3, 2e-3, 5e-3, 1e-2, 2e-2, 5e-2, 0.1, 0.2, 0.5, 1.0, 1.5, 2.0, 3.0, 5.0, 9.0)

#: Largest gap over a for which the Goldman–Cox–Brenner asymptote is used.
GCB_MAX_GAP = 0.1
#: Smallest h/a for which Faxén's reflection series is used.
FAXEN_MIN_H = 2.0


# ===========================================================================
# exact and asymptotic references
# ===========================================================================
def brenner_perpendicular(h, rtol=1e-16, nmax=200_000):
    """Brenner's exact drag factor λ = F/(6πηaU) for motion normal to a wall.

    λ = (4/3) sinh α Σ_{n≥1} n(n+1)/((2n−1)(2n+3)) [t_n − 1],
    t_n = (2 sinh((2n+1)α) + (2n+1) sinh 2α) / (4 sinh²((n+½)α) − (2n+1)² sinh² α),
    cosh α = h.  Each term is evaluated after dividing numerator and
    denominator by e^{(2n+1)α}, so nothing overflows and t_n − 1 keeps its
    digits; terms are added until they drop below ``rtol`` of the sum.

    Returns
    -------
    (lam, n_terms)
    """
    alpha = math.acosh(h)
    sa, s2a = math.sinh(alpha), math.sinh(2.0 * alpha)
    total = 0.0
    for n in range(1, nmax):
        m = 2 * n + 1
        q = math.exp(-m * alpha)
        # numerator and denominator over e^{mα}
        num = 1.0 - q * q + m * s2a * q
        den = math.expm1(-m * alpha) ** 2 - m * m * sa * sa * q
        term = n * (n + 1) / ((2 * n - 1) * (2 * n + 3)) * (num - den) / den
        total += term
        if n > 3 and abs(term) < rtol * abs(total):
            return 4.0 / 3.0 * sa * total, n
    raise RuntimeError(f"Brenner series did not converge at h = {h}")


def cox_brenner_perpendicular(gap):
    """Near-contact expansion of Brenner's λ: 1/δ + (1/5) ln(1/δ) + 0.971 (Cox & Brenner 1967)."""
    return 1.0 / gap + 0.2 * math.log(1.0 / gap) + 0.971


def faxen_parallel(h):
    """Faxén's reflection series for the parallel mobility, μ∥/μ0, truncated at h⁻⁵."""
    return 1.0 - 9.0 / (16.0 * h) + 1.0 / (8.0 * h**3) - 45.0 / (256.0 * h**4) - 1.0 / (16.0 * h**5)


def gcb_parallel_friction(gap):
    """Goldman–Cox–Brenner near-contact friction of a non-rotating sphere, F∥* = −(8/15) ln δ + 0.9588."""
    return -8.0 / 15.0 * math.log(gap) + 0.9588


def jeffery_normal_rotation(h, rtol=1e-16):
    """Jeffery's exact torque factor for rotation about the wall normal.

    T = 8πηa³Ω Σ_{n≥1} [sinh α / sinh(nα)]³, cosh α = h.  The same flow
    (purely azimuthal) solves two equal spheres counter-rotating about their
    line of centres, so the sum equals X11C − X12C at s' = 2h.

    Returns
    -------
    (factor, n_terms)
    """
    alpha = math.acosh(h)
    total = 0.0
    for n in range(1, 1_000_000):
        if n * alpha > 700.0:
            return total, n
        term = (math.sinh(alpha) / math.sinh(n * alpha)) ** 3
        total += term
        if abs(term) < rtol * total:
            return total, n
    raise RuntimeError(f"Jeffery series did not converge at h = {h}")


def stimson_jeffery(sp, rtol=1e-16, nmax=1_000_000):
    """Stimson & Jeffery's drag factor λ = F/(6πηaU) of two equal spheres moving along their line of centres.

    λ = (4/3) sinh α Σ_{n≥1} n(n+1)/((2n−1)(2n+3))
          [1 − (4 sinh²((n+½)α) − (2n+1)² sinh² α) / (2 sinh((2n+1)α) + (2n+1) sinh 2α)],
    cosh α = s'/2.  (With cosh² in place of sinh² the series still tends to
    1 − 3/(2s') far apart but is wrong at finite s'; the table selects sinh².)
    In the table's notation λ = X11A + X12A.
    """
    alpha = math.acosh(0.5 * sp)
    sa, s2a = math.sinh(alpha), math.sinh(2.0 * alpha)
    total = 0.0
    for n in range(1, nmax):
        m = 2 * n + 1
        q = math.exp(-m * alpha)
        num = math.expm1(-m * alpha) ** 2 - m * m * sa * sa * q  # 4 sinh²(mα/2) − m² sinh²α, over e^{mα}
        den = 1.0 - q * q + m * s2a * q                        # 2 sinh(mα) + m sinh 2α, over e^{mα}
        term = n * (n + 1) / ((2 * n - 1) * (2 * n + 3)) * (den - num) / den
        total += term
        if n > 3 and abs(term) < rtol * abs(total):
            return 4.0 / 3.0 * sa * total
    raise RuntimeError(f"Stimson–Jeffery series did not converge at s' = {sp}")


# ===========================================================================
# the exact two-sphere table
# ===========================================================================
def find_table(path=None):
    candidates = []
    if path:
        candidates.append(Path(path))
    env = os.environ.get("OPENMM_HSHAKE_TWO_SPHERE_TABLE")
    if env:
        candidates.append(Path(env))
    candidates.extend(TABLE_CANDIDATES)
    for c in candidates:
        if c.is_file():
            return c
    raise FileNotFoundError(
        "two-sphere resistance table not found; looked in:\n  "
        + "\n  ".join(str(c) for c in candidates) + "\n(pass --table PATH)")


def load_table(path):
    """Self (γ = 0) and pair (γ = 1) resistance functions of equal spheres, keyed by name.

    Returns
    -------
    s : (m,) ndarray
        s' = r/a, ascending.
    self_fn, pair_fn : dict of str -> (m,) ndarray
        XA, YA, YB, XC, YC (Jeffrey–Onishi, scaled by 6πηa, 4πηa², 8πηa³).
    """
    data = np.loadtxt(path, skiprows=1)
    if not np.all(data[:, 1] == 1.0):
        raise ValueError("expected equal spheres (λ = 1) only")
    names = ("XA", "YA", "YB", "XC", "YC")
    own = data[data[:, 2] == 0.0]
    pair = data[data[:, 2] == 1.0]
    own = own[np.argsort(own[:, 0])]
    pair = pair[np.argsort(pair[:, 0])]
    if not np.array_equal(own[:, 0], pair[:, 0]):
        raise ValueError("self and pair rows do not share the same s' values")
    self_fn = {k: own[:, 3 + i] for i, k in enumerate(names)}
    pair_fn = {k: pair[:, 3 + i] for i, k in enumerate(names)}
    return own[:, 0], self_fn, pair_fn


_EPS = np.zeros((3, 3, 3))
_EPS[0, 1, 2] = _EPS[1, 2, 0] = _EPS[2, 0, 1] = 1.0
_EPS[0, 2, 1] = _EPS[2, 1, 0] = _EPS[1, 0, 2] = -1.0


def grand_resistance(fn11, fn12, d):
    """12×12 grand resistance of two equal spheres (a = η = 1), order (U1, U2, Ω1, Ω2).

    (F, T) = R (U, Ω), with F, T the force and torque the spheres exert on the
    fluid (Jeffrey & Onishi 1984):

    * A^{αβ} = 6π [X^A_αβ dd + Y^A_αβ (I − dd)],
    * B^{αβ}_ij = 4π Y^B_αβ ε_ijk d_k  (torque from translation),
    * C^{αβ} = 8π [X^C_αβ dd + Y^C_αβ (I − dd)],
    * R = [[A, B̃], [B, C]] with B̃^{αβ} = (B^{βα})ᵀ, so R = Rᵀ.

    d is the unit vector from sphere 1 to sphere 2.  For equal spheres
    X_22 = X_11, X_21 = X_12 (A, C) and Y^B_22 = −Y^B_11, Y^B_21 = −Y^B_12.
    """
    d = np.asarray(d, dtype=float)
    dd = np.outer(d, d)
    perp = np.eye(3) - dd
    eps_d = np.einsum("ijk,k->ij", _EPS, d)

    def sym(name, al, be):
        return fn11[name] if al == be else fn12[name]

    def yb(al, be):
        sign = 1.0 if al == 0 else -1.0
        return sign * (fn11["YB"] if al == be else fn12["YB"])

    r = np.zeros((12, 12))
    for al in range(2):
        for be in range(2):
            t_a, t_b = slice(3 * al, 3 * al + 3), slice(3 * be, 3 * be + 3)
            r_a, r_b = slice(6 + 3 * al, 9 + 3 * al), slice(6 + 3 * be, 9 + 3 * be)
            r[t_a, t_b] = 6.0 * math.pi * (sym("XA", al, be) * dd + sym("YA", al, be) * perp)
            b = 4.0 * math.pi * yb(al, be) * eps_d
            r[r_a, t_b] = b
            r[t_b, r_a] = b.T
            r[r_a, r_b] = 8.0 * math.pi * (sym("XC", al, be) * dd + sym("YC", al, be) * perp)
    return r


def exact_mobility_functions(s, self_fn, pair_fn):
    """x11a, x12a, y11a, y12a of the torque-free translational mobility, normalised by 1/(6πηa).

    The 12×12 grand resistance is inverted in full; the torque-free
    translational mobility is the (U, F) block of that inverse, which couples
    Y^A with Y^B and Y^C.  Also returns the smallest eigenvalue of each R.
    """
    d = np.array([0.0, 0.0, 1.0])
    ex = np.array([1.0, 0.0, 0.0])
    out = {k: np.empty(len(s)) for k in ("x11a", "x12a", "y11a", "y12a", "min_eig")}
    for k in range(len(s)):
        fn11 = {name: v[k] for name, v in self_fn.items()}
        fn12 = {name: v[k] for name, v in pair_fn.items()}
        r = grand_resistance(fn11, fn12, d)
        m = np.linalg.inv(r)
        uf = 6.0 * math.pi * m[:6, :6]
        out["x11a"][k] = d @ uf[:3, :3] @ d
        out["x12a"][k] = d @ uf[:3, 3:] @ d
        out["y11a"][k] = ex @ uf[:3, :3] @ ex
        out["y12a"][k] = ex @ uf[:3, 3:] @ ex
        out["min_eig"][k] = np.linalg.eigvalsh(r).min()
    return out


def rpy_mobility_functions(s, platform):
    """The same four functions from RPY's UF block (a = η = 1)."""
    model = RPY(1.0, 1.0, platform=platform)
    d = np.array([0.0, 0.0, 1.0])
    ex = np.array([1.0, 0.0, 0.0])
    out = {k: np.empty(len(s)) for k in ("x11a", "x12a", "y11a", "y12a")}
    for k, sp in enumerate(s):
        uf = 6.0 * math.pi * model.matrix(np.array([[0.0, 0.0, 0.0], [0.0, 0.0, sp]]))
        out["x11a"][k] = d @ uf[:3, :3] @ d
        out["x12a"][k] = d @ uf[:3, 3:] @ d
        out["y11a"][k] = ex @ uf[:3, :3] @ ex
        out["y12a"][k] = ex @ uf[:3, 3:] @ ex
    return out


# ===========================================================================
# printing
# ===========================================================================
class Quoted(str):
    """A number quoted from the paper: printed exactly as read, written to JSON as a float."""


def _fmt(v):
    if isinstance(v, str):
        return v
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "-"
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    a = abs(v)
    if a != 0.0 and (a < 1e-3 or a >= 1e5):
        return f"{v:.4e}"
    return f"{v:.6g}"


def _jsonable(v):
    if isinstance(v, Quoted):
        return float(v)
    if isinstance(v, (np.floating, float)):
        v = float(v)
        return v if math.isfinite(v) else None
    if isinstance(v, np.integer):
        return int(v)
    return v


def emit(name, title, columns, rows, notes=()):
    """Print a table, its notes, and one ``JSON`` line."""
    cells = [[_fmt(v) for v in row] for row in rows]
    widths = [max(len(c), *(len(r[i]) for r in cells)) if cells else len(c)
              for i, c in enumerate(columns)]
    print()
    print(f"== {name}: {title}")
    print("  ".join(c.rjust(w) for c, w in zip(columns, widths)))
    for r in cells:
        print("  ".join(c.rjust(w) for c, w in zip(r, widths)))
    for note in notes:
        print(f"   {note}")
    print("JSON " + json.dumps({"table": name, "title": title, "columns": list(columns),
                                "rows": [[_jsonable(v) for v in row] for row in rows],
                                "notes": list(notes)}))


def pct(model, ref):
    return 100.0 * (model - ref) / ref


# ===========================================================================
# 1. single sphere at a wall
# ===========================================================================
def single_sphere_wall(platform):
    wall = RPYWall(1.0, 1.0, platform=platform)
    mu_t = 1.0 / (6.0 * math.pi)
    mu_r = 1.0 / (8.0 * math.pi)
    res = []
    for gap in WALL_GAPS:
        h = 1.0 + gap
        m6 = wall.matrix(np.array([[0.0, 0.0, h]]), rotation=True)
        r6 = np.linalg.inv(m6)
        res.append({
            "h": h, "gap": gap,
            "rpb_perp": m6[2, 2] / mu_t,
            "rpb_par_free": m6[0, 0] / mu_t,               # torque-free
            "rpb_par_fixed": 1.0 / (r6[0, 0] * mu_t),      # non-rotating: 1/(R_tt,xx)
            "rpb_rot_perp": m6[5, 5] / mu_r,
            "rpb_rot_par": m6[3, 3] / mu_r,
        })

    # -- perpendicular translation
    rows = []
    for r in res:
        lam, nt = brenner_perpendicular(r["h"])
        r["exact_perp"] = 1.0 / lam
        cb = cox_brenner_perpendicular(r["gap"]) if r["gap"] <= GCB_MAX_GAP else float("nan")
        rows.append([r["h"], r["gap"], lam, nt, cb, r["exact_perp"], r["rpb_perp"],
                     pct(r["rpb_perp"], r["exact_perp"])])
    emit("wall_perpendicular",
         "sphere translating normal to a wall: RPB vs Brenner (1961), mobility / (1/(6πηa))",
         ["h/a", "gap/a", "Brenner λ", "terms", "Cox-Brenner λ", "exact μ⊥", "RPB μ⊥", "err %"],
         rows,
         ["reference: Brenner's exact series for every row, summed until a term is < 1e-16 of the sum",
          "Cox-Brenner λ = 1/δ + (1/5)ln(1/δ) + 0.971 is printed only as a check of the series near contact"])

    # -- parallel translation
    rows = []
    for r in res:
        h, gap = r["h"], r["gap"]
        fax = faxen_parallel(h)
        gcb = 1.0 / gcb_parallel_friction(gap) if gap <= 2 * GCB_MAX_GAP else float("nan")
        if h >= FAXEN_MIN_H:
            ref, label = fax, "Faxen"
        elif gap <= GCB_MAX_GAP:
            ref, label = gcb, "GCB"
        else:
            ref, label = float("nan"), "none"
        r["ref_par"], r["ref_par_label"] = ref, label
        rows.append([h, gap, label, fax, gcb, r["rpb_par_fixed"], r["rpb_par_free"],
                     pct(r["rpb_par_fixed"], ref) if label != "none" else float("nan")])
    gap_diff = max(abs(r["rpb_par_free"] / r["rpb_par_fixed"] - 1.0) for r in res if r["h"] >= FAXEN_MIN_H)
    emit("wall_parallel",
         "sphere translating parallel to a wall: RPB vs Faxén / Goldman-Cox-Brenner, mobility / (1/(6πηa))",
         ["h/a", "gap/a", "ref", "Faxen μ∥", "GCB 1/F*", "RPB μ∥ (Ω=0)", "RPB μ∥ (T=0)", "err %"],
         rows,
         ["compared quantity: the translational mobility of a non-rotating sphere, 1/F*, F* = F/(6πηaU) at Ω = 0;",
          "  RPB's is 1/[(grand mobility)^-1]_xx.  RPB μ∥ (T=0) is the torque-free value (the UF block).",
          "ref = Faxen: 1 - 9/(16h) + 1/(8h^3) - 45/(256h^4) - 1/(16h^5), truncated reflection series, error O(h^-6);",
          "  used for h/a >= 2.  Torque-free and non-rotating differ by O(h^-8): at most "
          f"{100 * gap_diff:.2g} % in RPB for h/a >= 2.",
          "ref = GCB: F* = -(8/15) ln δ + 0.9588, leading near-contact asymptote, error O(δ ln δ); used for δ <= 0.1.",
          "ref = none: 0.1 < δ < 1 has no exact value here; Faxén and GCB (δ <= 0.2) are shown for orientation only."])

    # -- rotation
    rows = []
    for r in res:
        fac, nt = jeffery_normal_rotation(r["h"])
        r["exact_rot_perp"] = 1.0 / fac
        rows.append([r["h"], r["gap"], fac, nt, r["exact_rot_perp"], r["rpb_rot_perp"],
                     pct(r["rpb_rot_perp"], r["exact_rot_perp"]), r["rpb_rot_par"]])
    emit("wall_rotation",
         "sphere rotating near a wall: RPB vs Jeffery (1915) about the normal, mobility / (1/(8πηa³))",
         ["h/a", "gap/a", "Jeffery T*", "terms", "exact μr⊥", "RPB μr⊥", "err %", "RPB μr∥"],
         rows,
         ["rotation about the normal: Jeffery's exact series T* = Σ_{n>=1} (sinh α / sinh nα)^3, cosh α = h/a",
          "  (checked against the two-sphere table, table two_sphere_checks); exact for every row",
          "rotation about an axis parallel to the wall (RPB μr∥ = 1 - 5/(16h^3)): RPB only, no exact reference included"])
    return res


# ===========================================================================
# 2. two spheres
# ===========================================================================
def two_spheres(table_path, platform):
    s, self_fn, pair_fn = load_table(table_path)
    exact = exact_mobility_functions(s, self_fn, pair_fn)
    rpy = rpy_mobility_functions(s, platform)

    # -- checks of the table
    sj = np.array([stimson_jeffery(v) for v in s])
    tab = self_fn["XA"] + pair_fn["XA"]
    rel_sj = tab / sj - 1.0
    jef = np.array([jeffery_normal_rotation(0.5 * v)[0] for v in s])
    rel_jef = (self_fn["XC"] - pair_fn["XC"]) / jef - 1.0

    far = s >= 3.0
    # far-field behaviour: (exact − RPY) s'^p → c; fit c0 + c1 s'^-2 + c2 s'^-4 over s' in [3, 4.5]
    far_field = (("x11a", 4, -15.0 / 4.0), ("y11a", 6, -17.0 / 16.0), ("x12a", 7, 75.0 / 4.0))
    fits = {}
    for name, p, known in far_field:
        y = (exact[name][far] - rpy[name][far]) * s[far] ** p
        t = s[far] ** -2.0
        c = np.polyfit(t, y, 2)
        fits[name] = (p, y[-1], c[-1], known)

    near = s <= 2.02 + 1e-12
    rows = [
        ["X11A+X12A vs Stimson-Jeffery", "s' >= 2.025", float(np.max(np.abs(rel_sj[~near]))) * 100],
        ["X11A+X12A vs Stimson-Jeffery", "s' <= 2.02", float(np.max(np.abs(rel_sj[near]))) * 100],
        ["X11C-X12C vs Jeffery (wall, h = s'/2)", "s' >= 2.025", float(np.max(np.abs(rel_jef[~near]))) * 100],
        ["X11C-X12C vs Jeffery (wall, h = s'/2)", "s' <= 2.02", float(np.max(np.abs(rel_jef[near]))) * 100],
    ]
    for name in ("x11a", "x12a", "y11a", "y12a"):
        rows.append([f"{name}: RPY err % (signed) at s' = {s[-1]:g}", "", pct(rpy[name][-1], exact[name][-1])])
    flat = (s >= 2.0005 - 1e-12) & near
    notes = [f"Stimson-Jeffery λ at s' = {s[0]:g}: {sj[0]:.6f}, table X11A+X12A: {tab[0]:.6f}",
             f"rows s' <= 2.02: table X11A+X12A stays within {tab[flat].min():.7f}..{tab[flat].max():.7f} for "
             f"s' = 2.0005..2.02 while Stimson-Jeffery rises from {sj[flat][0]:.6f} to {sj[flat][-1]:.6f};",
             "  these rows behave like near-field asymptotic forms that drop the terms vanishing with ξ = s' - 2",
             "  (the README places the switch to the Lamb-solution code at s' = 2.01)"]
    for name, (p, last, c0, known) in fits.items():
        notes.append(f"(exact - RPY) s'^{p} for {name}: {last:.4f} at s' = {s[-1]:g}, extrapolated to s' -> inf "
                     f"(quadratic fit in s'^-2, s' in [3, 4.5]): {c0:.4f}; far-field coefficient {known:.4f}")
    notes.append(f"smallest eigenvalue of the 12x12 grand resistance over the table: {exact['min_eig'].min():.4g} > 0")
    emit("two_sphere_checks", "checks of the exact two-sphere resistance table", ["check", "range", "max |rel diff| %"],
         rows, notes)

    # -- mobility functions
    rows = []
    for k, sp in enumerate(s):
        sq_e = exact["x11a"][k] - exact["x12a"][k]
        sq_r = rpy["x11a"][k] - rpy["x12a"][k]
        sh_e = exact["y11a"][k] - exact["y12a"][k]
        sh_r = rpy["y11a"][k] - rpy["y12a"][k]
        rows.append([sp,
                     exact["x11a"][k], pct(rpy["x11a"][k], exact["x11a"][k]),
                     exact["x12a"][k], rpy["x12a"][k], pct(rpy["x12a"][k], exact["x12a"][k]),
                     exact["y11a"][k], pct(rpy["y11a"][k], exact["y11a"][k]),
                     exact["y12a"][k], rpy["y12a"][k], pct(rpy["y12a"][k], exact["y12a"][k]),
                     sq_e, pct(sq_r, sq_e), sh_e, pct(sh_r, sh_e)])
    emit("two_sphere_mobility",
         "two equal spheres, torque-free translational mobility / (1/(6πηa)): exact (table inverted) vs RPY",
         ["s'", "x11a", "RPY err %", "x12a", "RPY x12a", "err %", "y11a", "RPY err %",
          "y12a", "RPY y12a", "err %", "x11a-x12a", "RPY err %", "y11a-y12a", "RPY err %"],
         rows,
         ["RPY self terms are x11a = y11a = 1; pair terms x12a = 3/(2s') - 1/s'^3, y12a = 3/(4s') + 1/(2s'^3)",
          "x11a-x12a is the relative mobility along the line of centres (lubrication makes it -> 0 at contact);",
          "  y11a-y12a the relative mobility across it",
          "exact = (U,F) block of the inverse of the full 12x12 grand resistance built from XA, YA, YB, XC, YC"])
    return s, exact, rpy, rel_sj, rel_jef


# ===========================================================================
# 3. chains, Kutteh (2004) Tables IV and V
# ===========================================================================
#: Kutteh's Tables V and IV, the digits as printed (from :mod:`openmm_hshake.studies.paper.data`,
#: where the paper's numbers live).
#: Table V (H = 10 L): N, C [Eq. 63], Eq. 62, Eq. 58, C*, U_x (D/s), iterations I (its
#: ⟨Ω_y⟩ column, printed "~0", is left out here).
PAPER_TABLE_V = tuple(tuple(Quoted(x) for k, x in enumerate(row.split()) if k != 5)
                      for row in paper_data.TABLE_V_TEXT.strip().splitlines())
#: Table IV (H = (0.5 + 1e-6) D): N, C [Eq. 63], Eq. 62, Eq. 58, C*, <Ω_y> (rad/s),
#: U_x (D/s), iterations I.
PAPER_TABLE_IV = tuple(tuple(Quoted(x) for x in row.split())
                       for row in paper_data.TABLE_IV_TEXT.strip().splitlines())
#: Sec. IV: D = 1 µm, η = 1e-3 Pa·s, sedimentation force F_s per sphere.
D_SI, ETA_SI, FS_SI = 1e-6, 1e-3, 5.1313e-15


def chain_positions(n, height, spacing=1.1):
    """N spheres along x with centre spacing ``spacing`` D, centres at z = height (lengths in D)."""
    x = np.zeros((n, 3))
    x[:, 0] = spacing * np.arange(n)
    x[:, 2] = height
    return x * D_SI


def implied_ux(n, c):
    """U_x = N F_s / (3πηD C), in D/s: the paper's U_x column follows from its C column."""
    return n * FS_SI / (3.0 * math.pi * ETA_SI * D_SI * c) / D_SI


def mean_spin(model, pos, c):
    """<Ω_y> (rad/s) of torque-free spheres moving rigidly at U_x = N F_s/(3πηDC) (the Eq. 62 motion)."""
    n = len(pos)
    ux = implied_ux(n, c) * D_SI
    m6 = model.matrix(pos, rotation=True)
    u = np.zeros(3 * n)
    u[0::3] = ux
    f = np.linalg.solve(m6[:3 * n, :3 * n], u)
    w = (m6[3 * n:, :3 * n] @ f).reshape(n, 3)
    return float(w[:, 1].mean())


def chains(platform):
    a = 0.5 * D_SI
    free = RPY(a, ETA_SI, platform=platform)
    wall = RPYWall(a, ETA_SI, platform=platform)
    out = {"V": [], "IV": []}

    rows = [["V", *r[:5], "~0", *r[5:]] for r in PAPER_TABLE_V] + [["IV", *r] for r in PAPER_TABLE_IV]
    emit("paper_tables_ocr", "Kutteh (2004) Tables V and IV as read from the OCR text",
         ["table", "N", "C (Eq.63)", "Eq.62", "Eq.58", "C*", "<Ω_y> rad/s", "U_x D/s", "I"], rows,
         ["read from shared/seed/*.txt; column order as in the paper's header: N, C, Eq. (62), Eq. (58), C*,",
          "  <Ω_y>, U_x, I; Table V prints <Ω_y> as ~0"])

    rows = []
    for row in PAPER_TABLE_V:
        n, (_, c62, c58, _, ux, _) = int(row[0]), row[1:]
        length = n + 0.1 * (n - 1)
        h = 10.0 * length
        c_free = friction_eq62(free, chain_positions(n, 0.0))
        c_wall = friction_eq62(wall, chain_positions(n, h))
        c58_wall = friction_eq58(wall, chain_positions(n, h))
        p62, p58 = float(c62), float(c58)
        out["V"].append((n, p62, c_free, c_wall, c58_wall))
        rows.append([n, length, c62, ux, implied_ux(n, p62), c_free, pct(c_free, p62),
                     c_wall, pct(c_wall, p62), pct(c_wall, c_free), c58_wall, pct(c58_wall, p58)])
    # N = 2 at the same spacing (s' = 2.2) is the Stimson–Jeffery problem: exact C = 2 (X11A + X12A)
    c2_exact = 2.0 * stimson_jeffery(2.2)
    c2_rpy = friction_eq62(free, chain_positions(2, 0.0))
    out["N2"] = (c2_exact, c2_rpy)
    emit("chain_table_v",
         "chain friction C (Eq. 62), spacing 1.1 D, H = 10 L: RPY / RPB vs Kutteh Table V",
         ["N", "L/D", "paper C", "paper U_x", "U_x from C", "RPY C", "diff %", "RPB C", "diff %",
          "RPB vs RPY %", "RPB C Eq.58", "diff % (vs paper Eq.58)"],
         rows,
         ["paper C: Table V, Eq. (62) column (equal to its Eq. (63) and Eq. (58) columns); OCR-read, see the doc",
          "U_x from C = N F_s / (3πηD C) with F_s = 5.1313e-15 N, η = 1e-3 Pa s, D = 1 µm: a check of the OCR reading",
          "RPY: unbounded fluid; RPB: Rotne-Prager-Blake with the chain axis at height H = 10 L above the wall",
          f"N = 2, same spacing (s' = 2.2), unbounded: exact C = 2 λ_SJ = {c2_exact:.6f}, RPY C = {c2_rpy:.6f}, "
          f"diff {pct(c2_rpy, c2_exact):.3f} %"])

    rows = []
    h = 0.5 + 1e-6
    for row in PAPER_TABLE_IV:
        n, (_, c62, c58, _, spin, ux, _) = int(row[0]), row[1:]
        pos = chain_positions(n, h)
        c_wall = friction_eq62(wall, pos)
        c58_wall = friction_eq58(wall, pos)
        w = mean_spin(wall, pos, c_wall)
        p62, p58 = float(c62), float(c58)
        out["IV"].append((n, p62, c_wall, p58, c58_wall))
        rows.append([n, c62, ux, implied_ux(n, p62), c_wall, pct(c_wall, p62), c58, c58_wall,
                     pct(c58_wall, p58), spin, abs(w), implied_ux(n, c_wall),
                     0.5 * float(spin) / float(ux), 0.5 * abs(w) / implied_ux(n, c_wall),
                     n * gcb_parallel_friction(2.0 * (h - 0.5))])
    emit("chain_table_iv",
         "chain friction C, spacing 1.1 D, H = (0.5 + 1e-6) D: RPB vs Kutteh Table IV",
         ["N", "paper C", "paper U_x", "U_x from C", "RPB C", "diff %", "paper Eq.58", "RPB Eq.58", "diff %",
          "paper |<Ω_y>|", "RPB |<Ω_y>|", "RPB U_x", "paper Ωa/U", "RPB Ωa/U", "N·F*_GCB"],
         rows,
         ["paper C: Table IV, Eq. (62) column (equal to its Eq. (63) column); OCR-read, see the doc",
          "gap to the wall 1e-6 D = 2e-6 a: lubrication dominates the paper's values; RPB has none",
          "RPB <Ω_y>, U_x: torque-free spheres translating rigidly along x with the Eq. 62 forces (rad/s, D/s);",
          "  magnitudes only, the paper's sign convention for Ω_y is not stated in the OCR text;",
          "  Ωa/U = |<Ω_y>| a / U_x compares the spin independently of the friction (a = D/2)",
          "N·F*_GCB: N times the Goldman-Cox-Brenner friction of one isolated non-rotating sphere at this gap",
          "  (no interaction between the spheres), for scale against the paper's Eq. 58 column"])
    return out


# ===========================================================================
# figures
# ===========================================================================
def figures(outdir, wall_res, s, exact, rpy, chain_res):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    outdir.mkdir(parents=True, exist_ok=True)
    meta = {"Software": None}
    paths = []

    # -- single sphere
    gaps = np.geomspace(1e-3, 9.0, 160)
    hs = 1.0 + gaps
    wall = RPYWall(1.0, 1.0, platform="reference")
    rpb = np.array([wall.matrix(np.array([[0.0, 0.0, h]]), rotation=True) for h in hs])
    rpb_inv = np.linalg.inv(rpb)
    mu_t, mu_r = 1.0 / (6.0 * math.pi), 1.0 / (8.0 * math.pi)
    brenner = np.array([1.0 / brenner_perpendicular(h)[0] for h in hs])
    jeff = np.array([1.0 / jeffery_normal_rotation(h)[0] for h in hs])
    fax_h = hs[hs >= FAXEN_MIN_H]
    gcb_g = gaps[gaps <= GCB_MAX_GAP]

    fig, axes = plt.subplots(2, 2, figsize=(10, 7.5))
    ax = axes[0, 0]
    ax.loglog(gaps, brenner, "k-", lw=2, label="Brenner (1961), exact")
    ax.loglog(gaps, rpb[:, 2, 2] / mu_t, "C0--", label="Rotne–Prager–Blake")
    ax.set_title("translation normal to the wall")
    ax.set_ylabel("μ⊥ · 6πηa")
    ax = axes[0, 1]
    ax.semilogx(fax_h - 1.0, [faxen_parallel(h) for h in fax_h], "k-", lw=2, label="Faxén series (h ≥ 2a)")
    ax.semilogx(gcb_g, [1.0 / gcb_parallel_friction(g) for g in gcb_g], "k:", lw=2,
                label="Goldman–Cox–Brenner (δ ≤ 0.1)")
    ax.semilogx(gaps, 1.0 / (rpb_inv[:, 0, 0] * mu_t), "C0--", label="RPB, non-rotating")
    ax.semilogx(gaps, rpb[:, 0, 0] / mu_t, "C1-.", label="RPB, torque-free")
    ax.set_title("translation parallel to the wall")
    ax.set_ylabel("μ∥ · 6πηa")
    ax = axes[1, 0]
    ax.semilogx(gaps, jeff, "k-", lw=2, label="Jeffery (1915), exact, about the normal")
    ax.semilogx(gaps, rpb[:, 5, 5] / mu_r, "C0--", label="RPB, about the normal")
    ax.semilogx(gaps, rpb[:, 3, 3] / mu_r, "C1-.", label="RPB, about a parallel axis (no reference)")
    ax.set_title("rotation")
    ax.set_ylabel("μr · 8πηa³")
    ax = axes[1, 1]
    ax.loglog(gaps, np.abs(rpb[:, 2, 2] / mu_t / brenner - 1) * 100, "C0-", label="normal translation")
    ax.loglog(fax_h - 1.0, np.abs(1.0 / (rpb_inv[hs >= FAXEN_MIN_H, 0, 0] * mu_t)
                                  / np.array([faxen_parallel(h) for h in fax_h]) - 1) * 100,
              "C1-", label="parallel translation vs Faxén")
    ax.loglog(gcb_g, np.abs(1.0 / (rpb_inv[gaps <= GCB_MAX_GAP, 0, 0] * mu_t)
                            * np.array([gcb_parallel_friction(g) for g in gcb_g]) - 1) * 100,
              "C1:", label="parallel translation vs GCB")
    ax.loglog(gaps, np.abs(rpb[:, 5, 5] / mu_r / jeff - 1) * 100, "C2-", label="rotation about the normal")
    ax.set_title("|RPB / reference − 1|")
    ax.set_ylabel("%")
    for ax in axes.ravel():
        ax.set_xlabel("gap / a = h/a − 1")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle("One sphere above a no-slip wall: Rotne–Prager–Blake vs exact results")
    fig.tight_layout()
    p = outdir / "wall_single_sphere.png"
    fig.savefig(p, dpi=110, metadata=meta)
    plt.close(fig)
    paths.append(p)

    # -- two spheres
    xi = s - 2.0
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.6))
    ax = axes[0]
    for name, col in (("x11a", "C0"), ("x12a", "C1"), ("y11a", "C2"), ("y12a", "C3")):
        ax.semilogx(xi, exact[name], "-", color=col, lw=2, label=f"{name} exact")
        ax.semilogx(xi, rpy[name], "--", color=col, label=f"{name} RPY")
    ax.text(0.03, 0.03, "RPY: x11a = y11a = 1 (dashed, on top of each other)", transform=ax.transAxes,
            va="bottom", fontsize=8)
    ax.set_ylabel("mobility · 6πηa")
    ax.set_title("torque-free translational mobility functions")
    ax.legend(fontsize=8, ncol=2, loc="lower right")
    ax = axes[1]
    for name, col in (("x11a", "C0"), ("x12a", "C1"), ("y11a", "C2"), ("y12a", "C3")):
        ax.semilogx(xi, 100 * (rpy[name] / exact[name] - 1), "-", color=col, label=name)
    ax.axhline(0.0, color="0.5", lw=0.8)
    ax.set_ylabel("RPY / exact − 1  (%)")
    ax.set_title("RPY error")
    ax.legend(fontsize=8)
    ax = axes[2]
    ax.loglog(xi, exact["x11a"] - exact["x12a"], "C0-", lw=2, label="x11a − x12a exact")
    ax.loglog(xi, rpy["x11a"] - rpy["x12a"], "C0--", label="x11a − x12a RPY")
    ax.loglog(xi, exact["y11a"] - exact["y12a"], "C2-", lw=2, label="y11a − y12a exact")
    ax.loglog(xi, rpy["y11a"] - rpy["y12a"], "C2--", label="y11a − y12a RPY")
    ax.set_ylabel("relative mobility · 6πηa")
    ax.set_title("relative motion (lubrication)")
    ax.legend(fontsize=8)
    for ax in axes:
        ax.set_xlabel("s' − 2 = (r − 2a)/a")
        ax.grid(True, which="both", alpha=0.3)
    fig.suptitle("Two equal spheres in unbounded fluid: RPY vs the exact two-sphere solution")
    fig.tight_layout()
    p = outdir / "two_sphere_mobility.png"
    fig.savefig(p, dpi=110, metadata=meta)
    plt.close(fig)
    paths.append(p)

    # -- chains
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.6))
    v = np.array(chain_res["V"], dtype=float)
    iv = np.array(chain_res["IV"], dtype=float)
    ax = axes[0]
    ax.plot(v[:, 0], v[:, 1], "ko", ms=7, label="Kutteh Table V (multipole)")
    ax.plot(v[:, 0], v[:, 2], "C0s--", label="RPY, unbounded")
    ax.plot(v[:, 0], v[:, 3], "C1^:", label="RPB, H = 10 L")
    ax.set_title("H = 10 L (wall far away)")
    ax.set_ylabel("C = F / (3πηD U)")
    ax = axes[1]
    ax.plot(v[:, 0], 100 * (v[:, 2] / v[:, 1] - 1), "C0s--", label="RPY vs Table V")
    ax.plot(v[:, 0], 100 * (v[:, 3] / v[:, 1] - 1), "C1^:", label="RPB (H = 10 L) vs Table V")
    ax.set_title("difference from the paper, H = 10 L")
    ax.set_ylabel("%")
    ax = axes[2]
    ax.plot(iv[:, 0], iv[:, 1], "ko", ms=7, label="Kutteh Table IV, Eq. 62")
    ax.plot(iv[:, 0], iv[:, 3], "kx", ms=7, label="Kutteh Table IV, Eq. 58")
    ax.plot(iv[:, 0], iv[:, 2], "C1^--", label="RPB, Eq. 62")
    ax.plot(iv[:, 0], iv[:, 4], "C2v:", label="RPB, Eq. 58")
    ax.set_yscale("log")
    ax.set_title("H = (0.5 + 1e-6) D (gap 1e-6 D)")
    ax.set_ylabel("C = F / (3πηD U)")
    for ax in axes:
        ax.set_xlabel("N (spheres, spacing 1.1 D)")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle("Friction of a straight chain moving along its axis, parallel to the wall (Eq. 62 unless noted)")
    fig.tight_layout()
    p = outdir / "chain_friction.png"
    fig.savefig(p, dpi=110, metadata=meta)
    plt.close(fig)
    paths.append(p)
    return paths


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--table", default=None, help="path to equal_spheres.txt")
    parser.add_argument("--platform", default="reference", help="mobility kernel platform (default reference)")
    parser.add_argument("--figures", default=str(ROOT / "docs" / "figures"),
                        help="folder for the PNG figures (default docs/figures)")
    parser.add_argument("--no-figures", action="store_true", help="print the tables only")
    args = parser.parse_args(argv)

    t0 = time.perf_counter()
    np.set_printoptions(linewidth=160)
    table = find_table(args.table)
    print(f"two-sphere table: {table}")
    print(f"mobility platform: {args.platform}")
    wall_res = single_sphere_wall(args.platform)
    s, exact, rpy, _, _ = two_spheres(table, args.platform)
    chain_res = chains(args.platform)
    if not args.no_figures:
        for p in figures(Path(args.figures), wall_res, s, exact, rpy, chain_res):
            print(f"wrote {p}")
    print(f"\ndone in {time.perf_counter() - t0:.1f} s")


if __name__ == "__main__":
    main()
