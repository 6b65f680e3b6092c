"""What every constraint solver shares: the correction at t0, the divergence guard, the plan.

The correction of Kutteh (2004), Eq. (12), moves particle i by
Σ_k γ_k g_ik with g_ik = −δt Σ_j μ_ij(t0) ∇_jσ_k(t0).
:class:`LocalCorrection` holds everything it needs at t0; the solver
families (one module each in this package) choose the γ_k.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ..._linalg import serial_blas
from ...errors import ConstraintGeometryError, ConvergenceError
from ...results import ConstraintSolveResult, SolveStatus
from ..geometry import bond_angle
from ..model import ANGLE, DISTANCE, TORSION

__all__ = ["LocalCorrection", "DivergenceGuard", "SolveOutcome", "scatter_to_particles",
           "DIVERGENCE_FACTOR", "GLOBAL_DENSE_LIMIT", "STAGE_TWO_DENSE_LIMIT"]

#: An iterative solve has diverged once the largest relative residual of its
#: distance constraints, |σ_k|/d_k², exceeds this factor times max(1, its value
#: at the predicted positions), or once a constraint value or a constrained
#: position stops being finite.  It then stops at once with a
#: :class:`~openmm_hshake.errors.ConvergenceError` (status 5) instead of
#: iterating on to an overflow.  (A relative residual of 1e6 is a bond
#: stretched a thousand times; angles and torsions are bounded and only enter
#: the finiteness test.)
DIVERGENCE_FACTOR = 1e6


#: Constrained particles up to which the global solvers ("coupled", "newton")
#: assemble the l×l system from the dense μ on P_c; above it "newton" applies
#: it matrix-free inside GMRES (Krylov).  (Not the lubricated models' limit,
#: :data:`openmm_hshake.hydro.lubricated.DENSE_BEAD_LIMIT`.)
GLOBAL_DENSE_LIMIT = 400

#: Constrained particles up to which HSHAKE's stage II uses the dense μ on P_c
#: (assembled once per step) instead of one matrix-free product per iteration.
#: Measured on the cpu platform: the dense μ on m beads costs about as much as
#: 2 (m = 32) to 20 (m ≥ 128) products over those beads, and its assembly grows
#: faster than a product, so above this the products are cheaper
#: (``benchmarks/bench_step.py``).
STAGE_TWO_DENSE_LIMIT = 128



@dataclasses.dataclass
class SolveOutcome:
    """What a solver family's ``run`` returns to :func:`openmm_hshake.constraints.solvers.solve`.

    Attributes
    ----------
    x : (n, 3) ndarray
        Corrected positions of the constrained particles (the others as
        predicted; the shared second part moves them).
    gamma : (l,) ndarray
        The multipliers γ_k.
    nit : int
    products : int
        Matrix-free mobility products made.
    status : SolveStatus
    krylov : int
        Krylov iterations, if any.
    extra_blocks : int
        Block evaluations beyond the shared one of :class:`LocalCorrection`.
    """

    x: np.ndarray
    gamma: np.ndarray
    nit: int
    products: int
    status: int
    krylov: int = 0
    extra_blocks: int = 0


def scatter_to_particles(per_slot, indices, n):
    """Sum per-constraint-slot vectors ``(l, 4, 3)`` onto particles ``(n, 3)``."""
    mask = indices >= 0
    idx = indices[mask]
    vals = per_slot[mask]
    out = np.empty((n, 3))
    for c in range(3):
        out[:, c] = np.bincount(idx, weights=vals[:, c], minlength=n)
    return out


class LocalCorrection:
    """Everything the correction needs at t0.

    Holds ∇σ_k(t0) for every constraint slot and the local displacements
    g_ik for i ∈ n_k (the constraint's own particles), built from the 3×3
    mobility blocks μ_ij(t0) of each constraint in one block evaluation.

    With ``dense`` it also holds g_c = −δt μ_cc(t0) ∇σ(t0)ᵀ, the displacement
    of every constrained particle per unit γ_k (3|P_c| × l), from the dense
    mobility on the constrained particles P_c (one block evaluation, and the
    local g_ik are read from it).  μ(t0) is fixed during the solve, so stage
    II's product μ(t0)·Σγ_k∇σ_k(t0) on P_c is then a small matrix–vector
    product, ``g_far @ γ``, instead of a matrix-free product over all n
    particles: the same numbers, at O(|P_c|·l) per iteration.

    Parameters
    ----------
    x0 : (n, 3) ndarray
        Positions at t0.
    constraints : ConstraintSet
    mobility : MobilityModel
    dt : float
        Time step δt.
    dense : bool
        Assemble g_c (and ``g_far``, g_c without the local entries).
    """

    def __init__(self, x0, constraints, mobility, dt, dense=False):
        self.x0 = x0
        self.dt = float(dt)
        self.constraints = constraints
        self.mobility = mobility
        self.grad0 = constraints.gradients(x0)  # (l, 4, 3)
        idx = constraints.indices
        l = len(idx)
        self.dense = bool(dense) and l > 0
        if self.dense:
            c = constraints.constrained_particles
            layout = constraints.dense_layout(len(x0))
            jac0 = layout.jacobian(self.grad0)  # ∇σ(t0) on P_c
            # g_c = −δt μ_cc ∇σ(t0)ᵀ   (Eq. 12 on P_c)
            with serial_blas():
                self.g_c = -self.dt * (block_matrix(mobility, x0, c) @ jac0.T)
            self._g_local = np.where(layout.ok[:, :, None],
                                     self.g_c[layout.rows, layout.cols], 0.0)
            far = self.g_c.copy()
            far[layout.rows_ok, layout.cols_ok] = 0.0
            self.g_far = far  # Σ_{k∉C_i} γ_k g_ik for i ∈ P_c, per unit γ   (Eq. 30)
            return
        self._g_local = None  # built on first use: "particle_newton" does not need it

    @property
    def g_local(self):
        """g_ik for i ∈ n_k, shape (l, 4, 3): the displacements stage I applies."""
        if self._g_local is None:
            idx = self.constraints.indices
            l = len(idx)
            s, t = np.meshgrid(np.arange(4), np.arange(4), indexing="ij")
            pi, pj = idx[:, s.ravel()], idx[:, t.ravel()]
            mask = (pi >= 0) & (pj >= 0)
            blocks = np.zeros((l, 16, 3, 3))
            blocks[mask] = self.mobility.pair_blocks(self.x0,
                                                     np.stack([pi[mask], pj[mask]], axis=-1))
            blocks = blocks.reshape(l, 4, 4, 3, 3)
            # g_ik = -δt Σ_{j∈n_k} μ_ij ∇_jσ_k, for i ∈ n_k   (Eq. 12)
            self._g_local = np.ascontiguousarray(
                -self.dt * np.einsum("kstab,ktb->ksa", blocks, self.grad0))
        return self._g_local

    def constraint_forces(self, gamma):
        """Σ_k γ_k ∇σ_k(t0) as per-particle vectors (n, 3)."""
        n = len(self.x0)
        return scatter_to_particles(gamma[:, None, None] * self.grad0,
                                    self.constraints.indices, n)

    def full_displacement(self, gamma):
        """Σ_k γ_k g_ik for every particle i: one mobility product."""
        return -self.dt * self.mobility.apply(self.x0, self.constraint_forces(gamma))

    def local_displacement(self, gamma):
        """Σ_{k∈C_i} γ_k g_ik: the part stage I already applied."""
        return scatter_to_particles(gamma[:, None, None] * self.g_local,
                                    self.constraints.indices, len(self.x0))


def worst(constraints, x):
    res = constraints.residuals(x)
    if len(res) == 0:
        return 0.0, -1, ()
    k = int(np.argmax(res))
    return float(res[k]), k, tuple(int(p) for p in constraints.indices[k] if p >= 0)


def raise_singular(constraints, k, x):
    particles = tuple(int(p) for p in constraints.indices[k] if p >= 0)
    constraints.check_geometry(x)  # raises with the precise reason when it can
    raise ConstraintGeometryError(
        f"constraint {k} ({constraints[k].kind} on particles {particles}) has a singular "
        "linearisation: its gradient is orthogonal to its own correction direction",
        constraint_index=k, particle_indices=particles)


def singularity_note(constraints, x):
    """A note naming the angle or torsion closest to its singular (straight) geometry.

    Empty unless some angle constraint, or a bond angle of a torsion, lies
    within 1° of 0 or 180° at ``x``: there the linearised correction fails for
    all but tiny steps, and the motion itself may drive the constraint onto
    the singularity, which no time step gets past.
    """
    cs = constraints
    idx = cs.indices
    margin = np.full(len(cs), np.inf)
    with np.errstate(all="ignore"):
        ang = np.flatnonzero(cs.kinds == ANGLE)
        if ang.size:
            phi = bond_angle(x, idx[ang, 0], idx[ang, 1], idx[ang, 2])
            margin[ang] = np.minimum(phi, np.pi - phi)
        tor = np.flatnonzero(cs.kinds == TORSION)
        if tor.size:
            at_b = bond_angle(x, idx[tor, 0], idx[tor, 1], idx[tor, 2])
            at_c = bond_angle(x, idx[tor, 1], idx[tor, 2], idx[tor, 3])
            margin[tor] = np.minimum(np.minimum(at_b, np.pi - at_b),
                                     np.minimum(at_c, np.pi - at_c))
    margin = np.where(np.isfinite(margin), margin, np.inf)
    if not len(cs) or margin.min() > np.radians(1.0):
        return ""
    k = int(np.argmin(margin))
    what = "angle" if cs.kinds[k] == ANGLE else "bond angle"
    return (f"; note: at the start of the step {cs.describe(k)} has its {what} "
            f"{np.degrees(margin[k]):.3g} degrees from straight (0 or 180 degrees), where its "
            "linearisation is singular: a shorter step helps only if the motion does not "
            "drive it there")


class DivergenceGuard:
    """Stops an iterative solve whose residual runs away (see :data:`DIVERGENCE_FACTOR`).

    Without it a diverging Gauss–Seidel or Newton iteration runs on until its
    positions overflow, and the overflow is then misreported as a singular
    linearisation (or as non-finite positions).  :meth:`check` returns the
    raw constraint values, so that the caller's convergence test needs no
    second evaluation.
    """

    def __init__(self, constraints, x_pred, solver, tolerance, x0=None):
        cs = self.cs = constraints
        self.x0 = x0
        self.solver = solver
        self.tolerance = tolerance
        # weight 1/d² on distances, 0 on angles and torsions
        self.weight = cs.distance_weights
        sigma = self.values(x_pred)
        with np.errstate(all="ignore"):
            self.start = float(np.max(np.abs(sigma) / cs.scales, initial=0.0))
            growth = float(np.max(np.abs(sigma) * self.weight, initial=0.0))
        self.bound = DIVERGENCE_FACTOR * max(1.0, growth) if np.isfinite(growth) else np.inf

    def values(self, x):
        cs = self.cs
        return cs.kernels.constraint_values(x, cs.kinds, cs.indices, cs.targets)

    def check(self, x, nit, gamma, products=0, krylov=0):
        """σ(x), unvalidated; raises ConvergenceError (status 5) if x has diverged."""
        sigma = self.values(x)
        with np.errstate(all="ignore"):
            worst = np.max(np.abs(sigma) * self.weight, initial=0.0)
        if worst <= self.bound:  # False for NaN
            return sigma
        cs = self.cs
        with np.errstate(all="ignore"):
            rel = np.abs(sigma) / cs.scales
        rel = np.where(np.isfinite(rel), rel, np.inf)
        k = int(np.argmax(np.where(cs.kinds == DISTANCE, rel, 0.0))) \
            if np.isfinite(rel).all() else int(np.argmax(rel))
        particles = tuple(int(p) for p in cs.indices[k] if p >= 0)
        residual = float(rel[k])
        result = ConstraintSolveResult.make(
            SolveStatus.DIVERGED, solver=self.solver, nit=nit, residual=residual,
            worst_constraint=k, worst_particles=particles, n_mobility_products=products,
            krylov_iterations=krylov, multipliers=np.array(gamma, dtype=float, copy=True))
        grown = "became non-finite" if not np.isfinite(residual) else f"grew to {residual:.3e}"
        raise ConvergenceError(
            f"{self.solver} diverged after {nit} iterations: the relative residual of "
            f"constraint {k} ({cs[k].kind} on particles {particles}) {grown}, from a largest "
            f"{self.start:.3e} at the predicted positions (tolerance {self.tolerance:g}); the "
            "time step is too long for the linearised correction: reduce it or enable step "
            "halving" + ("" if self.x0 is None else singularity_note(cs, self.x0)), result)


def jacobian_dense(constraints, grad, subset, n):
    """Dense Jacobian (l, 3|P_c|) of the constraints; ``subset`` must be P_c."""
    return constraints.dense_layout(n).jacobian(grad)


def jacobian_on(constraints, grad, subset, n):
    """Sparse Jacobian (l, 3|subset|) of the constraints with respect to ``subset``."""
    import scipy.sparse

    pos = -np.ones(n, dtype=np.int64)
    pos[subset] = np.arange(len(subset))
    idx = constraints.indices
    rows, cols, vals = [], [], []
    for s in range(4):
        p = idx[:, s]
        ok = np.flatnonzero(p >= 0)
        for d in range(3):
            rows.append(ok)
            cols.append(3 * pos[p[ok]] + d)
            vals.append(grad[ok, s, d])
    return scipy.sparse.csr_matrix(
        (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
        shape=(len(constraints), 3 * len(subset)))


def block_matrix(mobility, x, subset):
    """Dense translational mobility restricted to the particles ``subset``."""
    m = len(subset)
    if m == len(x):
        return mobility.matrix(x)
    i, j = np.meshgrid(subset, subset, indexing="ij")
    blocks = mobility.pair_blocks(x, np.stack([i.ravel(), j.ravel()], axis=-1))
    return blocks.reshape(m, m, 3, 3).transpose(0, 2, 1, 3).reshape(3 * m, 3 * m)
