"""Lubrication-corrected mobilities: Stokesian dynamics at force–torque level.

The far-field grand mobility M_ff (RPY in unbounded fluid, Rotne–Prager–Blake
above a wall) misses two things: the near-field lubrication between close
beads and between a bead and the wall, and the beads' stresslets (rigid
spheres resist being strained by their neighbours' flow).  The lubricated
models add both in the resistance formulation of Durlofsky, Brady & Bossis
(1987),

    R = M_ff⁻¹ + ΔR_S + Σ_pairs [R²ᴮ_exact − R²ᴮ_ff] + Σ_beads [Rʷ_exact(h) − Rʷ_ff(h)],
    M = R⁻¹,

* ΔR_S = [M∞_FTS⁻¹]_FT,FT − (M∞_FT)⁻¹, in unbounded fluid: the stresslet
  part of the many-body far field (:mod:`openmm_hshake.hydro.stresslet`);
  positive semi-definite (a block of an inverse exceeds the inverse of the
  block).  Without a wall M_ff⁻¹ + ΔR_S is simply [M∞_FTS⁻¹]_FT,FT.  With a
  wall it is screened near the wall (:data:`WALL_SCREENING_LENGTH`, an
  empirical weight chosen by measurement).
* R²ᴮ_exact is the exact two-sphere resistance (:mod:`openmm_hshake.hydro.two_sphere`)
  and R²ᴮ_ff the same far field (FTS) for the isolated pair, so the pair
  term is what the far field misses for that pair alone;
* Rʷ_exact is the exact one-sphere–wall resistance
  (:mod:`openmm_hshake.hydro.sphere_wall`) and Rʷ_ff the inverse of the bead's
  Rotne–Prager–Blake 6×6 self block (tr coupling included).

An isolated pair and a single sphere at a wall are exact by construction.
Pair terms are added for pairs closer than ``pair_cutoff`` (centre distance
in radii, default 3): measured against the exact multi-sphere solutions of
chains (``docs/validation.md``), nearest neighbours are what matters, and
pairwise terms do not superpose.  ``stresslets=False`` drops ΔR_S and uses
the FT-level RPY pair as R²ᴮ_ff (cheaper, but pairwise corrections at
moderate gaps then overshoot a chain's friction by up to 26 %).

The torque-free translational mobility (what HSHAKE uses) is the UF block of
the 6N×6N M, i.e. the inverse of the Schur complement of R.  Up to
``DENSE_BEAD_LIMIT`` beads M is formed densely (cached per configuration);
without stresslets and above that limit, :meth:`apply` solves
(I + M_ff ΔR) u = M_ff f by GMRES with matrix-free far-field products,
preconditioned by the sparse LU of I + M_loc ΔR (M_loc: the far-field blocks
on ΔR's sparsity pattern).  The stresslet term is dense: with stresslets
there is no matrix-free path yet, and more than ``DENSE_BEAD_LIMIT`` beads raise.
"""

from __future__ import annotations

import math

import numpy as np
import scipy.linalg
import scipy.sparse
import scipy.sparse.linalg

from . import sphere_wall, stresslet, two_sphere
from .._linalg import serial_blas
from ..errors import ConvergenceError, OverlapError
from .base import MobilityModel, WallModel
from .blocks import grand_blocks

__all__ = ["LubricatedRPY", "LubricatedRPYWall", "DEFAULT_PAIR_CUTOFF"]

#: Default pair cut-off, centre distance in radii (chosen by measurement, see
#: ``docs/validation.md``: nearest neighbours of the paper's chains, s' = 2.2,
#: are inside; next-nearest, s' ≥ 4, outside).
DEFAULT_PAIR_CUTOFF = 3.0

#: Screening of the unbounded stresslet term by the wall, in radii: bead i's
#: rows and columns of ΔR_S are weighted by √(h_i²/(h_i² + ℓ²)), h_i its height.
#: The stresslet reflections are computed in unbounded fluid; a no-slip wall
#: screens the disturbance flows beyond distances of order h, so near the wall
#: the term is switched off.  ℓ = 4a is chosen by measurement against Tables IV
#: and V (``docs/validation.md``): an empirical choice, not a derived one.
WALL_SCREENING_LENGTH = 4.0

#: Beads up to which the grand mobility is formed densely (not the constraint
#: solvers' :data:`~openmm_hshake.constraints.solvers.base.GLOBAL_DENSE_LIMIT`).
DENSE_BEAD_LIMIT = 400


def _pair_list(x, cutoff):
    """Pairs (i < j) with centre distance below ``cutoff`` (absolute units)."""
    n = len(x)
    if n < 2 or cutoff <= 0.0:
        return np.zeros((0, 2), dtype=np.int64)
    if n <= 64:
        i, j = np.triu_indices(n, 1)
        d = np.linalg.norm(x[i] - x[j], axis=1)
        keep = d < cutoff
        return np.stack([i[keep], j[keep]], axis=1).astype(np.int64)
    from scipy.spatial import cKDTree

    pairs = cKDTree(x).query_pairs(cutoff, output_type="ndarray")
    return np.asarray(pairs, dtype=np.int64).reshape(-1, 2)


def _grand_index(beads, n):
    """Row indices of the 6 degrees of freedom of ``beads`` in the [U; W] layout."""
    beads = np.asarray(beads, dtype=np.int64)
    t = 3 * beads[:, None] + np.arange(3)
    return np.concatenate([t, 3 * n + t], axis=1)  # (m, 6): Ux Uy Uz Wx Wy Wz


def _far_field_6x6(x, i, j, a, eta, model):
    """(m, 6, 6) far-field grand-mobility blocks [[UF, UT], [WF, WT]] of pairs (i, j)."""
    uf, wf, wt = grand_blocks(x, i, j, a, eta, model)
    _, wf_ji, _ = grand_blocks(x, j, i, a, eta, model)
    ut = np.swapaxes(wf_ji, 1, 2)  # M_UT,ij = (M_WF,ji)^T
    return np.concatenate([np.concatenate([uf, ut], axis=2),
                           np.concatenate([wf, wt], axis=2)], axis=1)


def _sparse_blocks(blocks, index):
    """Square blocks (m, k, k) placed at the rows and columns ``index`` (m, k): COO triplets."""
    k = index.shape[1]
    return (np.repeat(index, k, axis=1).ravel(), np.tile(index, (1, k)).ravel(),
            blocks.ravel())


def _spd_inverse(a, what):
    """Inverse of a symmetric positive definite matrix (LAPACK potrf + potri)."""
    a = 0.5 * (a + a.T)
    with serial_blas():
        c, info = scipy.linalg.lapack.dpotrf(a, lower=False, clean=False)
        if info == 0:
            inv, info = scipy.linalg.lapack.dpotri(c, lower=False)
    if info != 0 or not np.isfinite(inv).all():
        raise np.linalg.LinAlgError(f"{what} is not positive definite (LAPACK info {info})")
    inv = np.triu(inv) + np.triu(inv, 1).T
    return inv


class _LubricatedModel(MobilityModel):
    """Shared machinery of :class:`LubricatedRPY` and :class:`LubricatedRPYWall`."""

    far_field = None  # the platform kernel model of M_ff

    def __init__(self, radius, viscosity, pair_cutoff=DEFAULT_PAIR_CUTOFF, stresslets=True,
                 platform=None):
        super().__init__(radius, viscosity, platform=platform)
        cutoff = float(pair_cutoff)
        if not (math.isfinite(cutoff) and cutoff >= 2.0):
            raise ValueError(f"pair_cutoff is a centre distance in radii ≥ 2 (2 = no pair "
                             f"corrections), got {pair_cutoff!r}")
        self._cutoff = cutoff
        self._stresslets = bool(stresslets)
        self._cache = None

    @property
    def pair_cutoff(self):
        """Centre distance (in radii) below which pair lubrication is added."""
        return self._cutoff

    @property
    def stresslets(self):
        """Whether the far field includes the beads' stresslets (FTS level)."""
        return self._stresslets

    def serial_parameters(self):
        return {**super().serial_parameters(), "pair_cutoff": self._cutoff,
                "stresslets": float(self._stresslets)}

    @classmethod
    def serial_kwargs(cls, values):
        return {**super().serial_kwargs(values), "pair_cutoff": float(values["pair_cutoff"]),
                "stresslets": bool(values["stresslets"])}

    def __repr__(self):
        extra = f", wall_z={self._wall_z!r}" if self.has_wall else ""
        return (f"{type(self).__name__}(radius={self._a!r}, viscosity={self._eta!r}"
                f"{extra}, pair_cutoff={self._cutoff!r}, stresslets={self._stresslets!r}, "
                f"platform={self.platform!r})")

    def __getstate__(self):
        state = super().__getstate__()
        state["_cache"] = None
        return state

    # -- input checks -----------------------------------------------------
    def _prepare(self, positions):
        return self._check_pairs(super()._prepare(positions))

    def _check_pairs(self, x):
        pairs = _pair_list(x, 2.0 * self._a)
        if len(pairs):
            d = np.linalg.norm(x[pairs[:, 0]] - x[pairs[:, 1]], axis=1)
            k = int(np.argmin(d))
            i, j = (int(p) for p in pairs[k])
            raise OverlapError(
                f"beads {i} and {j} touch or overlap (centre distance {d[k]:.6g} = "
                f"{d[k] / self._a:.6g} a ≤ 2a): lubrication forces diverge at contact; "
                "reduce the time step or add a short-ranged repulsion"
                + (f" ({len(pairs) - 1} more overlapping pairs)" if len(pairs) > 1 else ""),
                (i, j), float(d[k]))
        return x

    # -- the resistance correction ----------------------------------------
    def _wall_correction(self, x):
        """(n, 6, 6) per-bead wall corrections, or None without a wall."""
        return None

    def lubricated_pairs(self, positions):
        """Index pairs (i < j) that receive a pair lubrication correction, shape (m, 2)."""
        return _pair_list(self._prepare(positions), self._cutoff * self._a)

    def resistance_correction(self, positions):
        """ΔR = Σ_pairs ΔR²ᴮ + Σ_beads ΔRʷ as a sparse (6n, 6n) matrix.

        In force/velocity units of the model, layout [U; W] as
        :meth:`matrix` with ``rotation=True``.  Symmetric.  The dense
        stresslet term ΔR_S is not included (:meth:`grand_resistance` has
        everything).
        """
        x = self._prepare(positions)
        return self._correction(x)

    def _correction(self, x):
        n = len(x)
        parts = []  # (rows, cols, values) of square blocks
        pairs = _pair_list(x, self._cutoff * self._a)
        if len(pairs):
            r = x[pairs[:, 1]] - x[pairs[:, 0]]
            if self._stresslets:
                dr = (two_sphere.pair_resistance(r, self._a, self._eta)
                      - stresslet.pair_ft_effective_resistance(r, self._a, self._eta))
            else:
                dr = two_sphere.pair_lubrication_correction(r, self._a, self._eta)
            # pair layout [U1 U2 W1 W2] -> global indices
            i6, j6 = _grand_index(pairs[:, 0], n), _grand_index(pairs[:, 1], n)
            idx = np.concatenate([i6[:, :3], j6[:, :3], i6[:, 3:], j6[:, 3:]], axis=1)
            parts.append(_sparse_blocks(dr.reshape(-1, 12, 12), idx))
        wall = self._wall_correction(x)
        if wall is not None:
            parts.append(_sparse_blocks(wall, _grand_index(np.arange(n), n)))
        if not parts:
            return scipy.sparse.csr_matrix((6 * n, 6 * n))
        rows, cols, vals = (np.concatenate(p) for p in zip(*parts))
        return scipy.sparse.csr_matrix((vals, (rows, cols)), shape=(6 * n, 6 * n))

    # -- the grand mobility --------------------------------------------------
    def _far_field_matrix(self, x):
        return self._platform.mobility_matrix(x, self._a, self._eta, self.far_field, True)

    def _resistance(self, x):
        """Dense R = M_ff⁻¹ + ΔR_S + ΔR (6n, 6n)."""
        if self._stresslets:
            r = stresslet.ft_effective_resistance(x, self._a, self._eta)
            if self.has_wall:  # RPB⁻¹ + W (ΔR_S) W, ΔR_S = [M∞_FTS⁻¹]_FT − (M∞_FT)⁻¹
                unbounded = self._platform.mobility_matrix(x, self._a, self._eta, "rpy", True)
                r -= _spd_inverse(unbounded, "the unbounded grand mobility")
                h2 = (x[:, 2] / self._a) ** 2
                w = np.sqrt(h2 / (h2 + WALL_SCREENING_LENGTH**2))
                w = np.concatenate([np.repeat(w, 3), np.repeat(w, 3)])
                r = w[:, None] * r * w[None, :]  # keeps ΔR_S positive semi-definite
                r += _spd_inverse(self._far_field_matrix(x), "the far-field grand mobility")
        else:
            r = _spd_inverse(self._far_field_matrix(x), "the far-field grand mobility")
        return r + self._correction(x).toarray()

    def _grand(self, x):
        """Dense 6n×6n lubricated grand mobility, cached for the last positions."""
        key = x.tobytes()
        if self._cache is not None and self._cache[0] == key:
            return self._cache[1]
        self._check_dense(len(x))
        try:
            m = _spd_inverse(self._resistance(x), "the lubricated resistance")
        except np.linalg.LinAlgError as exc:
            raise ConvergenceError(f"{type(self).__name__}: {exc}") from exc
        self._cache = (key, m)
        return m

    def _check_dense(self, n):
        if n > DENSE_BEAD_LIMIT:
            raise NotImplementedError(
                f"{type(self).__name__}: the dense lubricated mobility is limited to "
                f"{DENSE_BEAD_LIMIT} beads (got {n}); above it only apply() without stresslets "
                "(stresslets=False) is available")

    def grand_resistance(self, positions):
        """Dense (6n, 6n) lubricated resistance R = M_ff⁻¹ + ΔR_S + ΔR (layout [U; W])."""
        x = self._prepare(positions)
        self._check_dense(len(x))
        return self._resistance(x)

    def matrix(self, positions, rotation=False):
        """Dense lubricated mobility: (3n, 3n) torque-free UF block or (6n, 6n) grand."""
        x = self._prepare(positions)
        m = self._grand(x)
        n = len(x)
        return m.copy() if rotation else np.ascontiguousarray(m[:3 * n, :3 * n])

    def apply(self, positions, forces, torques=None):
        """Velocities (and angular velocities) from forces (and torques).

        Dense up to :data:`DENSE_BEAD_LIMIT` beads, GMRES above (see the module
        docstring).  Arguments and returns as
        :meth:`openmm_hshake.hydro.MobilityModel.apply`.
        """
        x = self._prepare(positions)
        n = len(x)
        f = self._vectors(forces, n, "forces").reshape(-1)
        t = np.zeros(3 * n) if torques is None else \
            np.ascontiguousarray(torques, dtype=np.float64).reshape(3 * n)
        rhs = np.concatenate([f, t])
        if self._cache is not None and self._cache[0] == x.tobytes():
            v = self._cache[1] @ rhs
        elif n <= DENSE_BEAD_LIMIT:
            v = self._solve_dense(x, rhs)
        elif self._stresslets:
            self._check_dense(n)
        else:
            v = self._solve_iteratively(x, rhs)
        u, w = v[:3 * n].reshape(n, 3), v[3 * n:].reshape(n, 3)
        return u if torques is None else (u, w)

    def pair_blocks(self, positions, pairs):
        """3×3 UF blocks of the lubricated torque-free mobility (from the dense M)."""
        x = self._prepare(positions)
        p = np.asarray(pairs, dtype=np.int64).reshape(-1, 2)
        if p.size and (p.min() < 0 or p.max() >= len(x)):
            raise IndexError(f"pair indices must lie in [0, {len(x)})")
        m = self._grand(x)
        rows = 3 * p[:, 0, None] + np.arange(3)
        cols = 3 * p[:, 1, None] + np.arange(3)
        return m[rows[:, :, None], cols[:, None, :]]

    def _solve_dense(self, x, rhs):
        """One velocity solve without forming M (a third of the cost or less)."""
        if self._stresslets:  # R v = rhs by Cholesky
            r = self._resistance(x)
            with serial_blas():
                try:
                    return scipy.linalg.cho_solve(scipy.linalg.cho_factor(0.5 * (r + r.T)), rhs)
                except (np.linalg.LinAlgError, ValueError) as exc:
                    raise ConvergenceError(f"{type(self).__name__}: the lubricated resistance "
                                           f"is not positive definite ({exc})") from exc
        # (I + M_ff ΔR) v = M_ff rhs by one LU
        m_ff = self._far_field_matrix(x)
        dr = self._correction(x)
        a = np.asarray((dr.T @ m_ff.T).T)  # M_ff ΔR
        a[np.diag_indices_from(a)] += 1.0
        with serial_blas():
            try:
                return scipy.linalg.solve(a, m_ff @ rhs, check_finite=True)
            except (np.linalg.LinAlgError, ValueError) as exc:
                raise ConvergenceError(
                    f"{type(self).__name__}: the lubricated system is singular ({exc})") from exc

    # -- large systems ---------------------------------------------------------
    def _local_far_field(self, x, correction):
        """M_ff restricted to the block sparsity pattern of ``correction`` (sparse)."""
        n = len(x)
        coo = correction.tocoo()
        bi, bj = coo.row % (3 * n) // 3, coo.col % (3 * n) // 3
        blocks = np.unique(np.stack([bi, bj], axis=1), axis=0)
        g = _far_field_6x6(x, blocks[:, 0], blocks[:, 1], self._a, self._eta, self.far_field)
        i6, j6 = _grand_index(blocks[:, 0], n), _grand_index(blocks[:, 1], n)
        rows = np.repeat(i6, 6, axis=1).ravel()
        cols = np.tile(j6, (1, 6)).ravel()
        return scipy.sparse.csr_matrix((g.ravel(), (rows, cols)), shape=(6 * n, 6 * n))

    def _far_field_product(self, x, v):
        n = len(x)
        u, w = self._platform.mobility_apply(x, self._a, self._eta, self.far_field,
                                             v[:3 * n].reshape(n, 3), v[3 * n:].reshape(n, 3))
        return np.concatenate([u.reshape(-1), w.reshape(-1)])

    def _solve_iteratively(self, x, rhs, rtol=1e-10):
        n = len(x)
        dr = self._correction(x)
        b = self._far_field_product(x, rhs)
        if dr.nnz == 0:
            return b
        eye = scipy.sparse.identity(6 * n, format="csc")
        pre = scipy.sparse.linalg.splu((eye + self._local_far_field(x, dr) @ dr).tocsc())

        def matvec(v):
            return v + self._far_field_product(x, dr @ v)

        op = scipy.sparse.linalg.LinearOperator((6 * n, 6 * n), matvec=matvec, dtype=float)
        prec = scipy.sparse.linalg.LinearOperator((6 * n, 6 * n), matvec=pre.solve,
                                                  dtype=float)
        sol, info = scipy.sparse.linalg.gmres(op, b, M=prec, rtol=rtol, atol=0.0,
                                              restart=80, maxiter=50)
        if info != 0:
            res = float(np.linalg.norm(matvec(sol) - b) / max(np.linalg.norm(b), 1e-300))
            raise ConvergenceError(
                f"{type(self).__name__}: GMRES did not converge for {n} beads (relative "
                f"residual {res:.3e}, tolerance {rtol:g})")
        return sol


class LubricatedRPY(_LubricatedModel):
    """RPY mobility in unbounded fluid with exact two-sphere lubrication.

    Parameters
    ----------
    radius : openmm.unit.Quantity or float
        Bead radius a (bare floats nm, or any consistent unit).
    viscosity : openmm.unit.Quantity or float
        Viscosity, compatible with Pa·s (bare floats MD units).
    pair_cutoff : float
        Centre distance in radii below which the exact pair resistance
        replaces the far field (≥ 2; 2 switches pair lubrication off).
    stresslets : bool
        Include the beads' stresslets in the far field (FTS level, default)
        and use the FTS pair as the baseline of the pair terms.
    platform : {"reference", "cpu"} or None
        Kernel platform of the far-field mobility.

    Raises
    ------
    OverlapError
        (from every verb) if two beads touch or overlap: r ≤ 2a.

    References
    ----------
    Durlofsky, Brady & Bossis, JFM 180, 21 (1987); Jeffrey & Onishi, JFM 139,
    261 (1984); Townsend, Phys. Fluids 35, 127126 (2023).
    """

    model = "lubricated_rpy"
    far_field = "rpy"


class LubricatedRPYWall(WallModel, _LubricatedModel):
    """Rotne–Prager–Blake above a wall, with exact sphere–wall and pair lubrication.

    Parameters
    ----------
    radius, viscosity, pair_cutoff, stresslets, platform
        As :class:`LubricatedRPY`.
    wall_z : openmm.unit.Quantity or float
        Height of the wall plane (bare floats nm); the fluid fills z > wall_z.

    Raises
    ------
    WallPenetrationError
        If a bead touches or crosses the wall (h ≤ a): the sphere–wall
        lubrication diverges at contact.
    OverlapError
        If two beads touch or overlap.

    References
    ----------
    Brenner, Chem. Eng. Sci. 16, 242 (1961); O'Neill, Mathematika 11, 67
    (1964); Dean & O'Neill, Mathematika 10, 13 (1963); Goldman, Cox &
    Brenner, Chem. Eng. Sci. 22, 637 (1967); Swan & Brady, Phys. Fluids 19,
    113306 (2007).
    """

    model = "lubricated_rpy_wall"
    far_field = "rpy_wall"

    def __init__(self, radius, viscosity, wall_z=0.0, pair_cutoff=DEFAULT_PAIR_CUTOFF,
                 stresslets=True, platform=None):
        super().__init__(radius, viscosity, pair_cutoff=pair_cutoff, stresslets=stresslets,
                         platform=platform)
        self._init_wall(wall_z)

    @property
    def wall_contact_height(self):
        """Centre height above the wall (bare float, model units) at which a bead
        touches it: positions must stay strictly above (lubrication diverges there)."""
        return self._a

    def _prepare(self, positions):
        return self._check_pairs(self._shift_to_wall(MobilityModel._prepare(self, positions)))

    def _wall_correction(self, x):
        n = len(x)
        exact = sphere_wall.wall_resistance_matrix(x[:, 2], self._a, self._eta)
        i = np.arange(n)
        self6 = _far_field_6x6(x, i, i, self._a, self._eta, "rpy_wall")
        return exact - np.linalg.inv(0.5 * (self6 + np.swapaxes(self6, 1, 2)))
