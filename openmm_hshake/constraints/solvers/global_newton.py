"""The global solvers: all γ at once, ``coupled`` (Sec. III A) and ``newton`` (beyond the paper).

The constrained positions are r_c(γ) = r'_c + g_c γ (Eq. 12 on P_c), and each
iteration solves the l×l linear system A Δγ = −σ(r(γ)).  ``coupled`` takes
A at r' and factors it once (Eqs. 20–23: the quadratic terms are carried by
re-evaluating σ); ``newton`` re-evaluates A at the current positions and
converges quadratically, a few iterations whatever the chain length.  Up to
:data:`~openmm_hshake.constraints.solvers.base.GLOBAL_DENSE_LIMIT`
constrained particles A is assembled from the 3×3 blocks; above it
``newton`` applies it matrix-free inside GMRES, preconditioned by the local
blocks.
"""

from __future__ import annotations

import numpy as np

from ..._linalg import serial_blas
from ...errors import ConstraintGeometryError
from ...results import SolveStatus
from . import base
from .base import LocalCorrection, SolveOutcome, jacobian_dense, jacobian_on

__all__ = ["run_coupled", "run_newton"]


class _GlobalSystem:
    """The l×l system of the coupled and Newton solvers.

    The constrained positions are r_c(γ) = r'_c + g_c γ with
    g_c = −δt μ_cc(t0) ∇σ(t0)ᵀ (Eq. 12 restricted to P_c), and the
    linearised system is A Δγ = −σ(r(γ)) with A = ∇σ(ξ) g_c
    (A(ξ, t0) of Eq. 20).  With ``dense`` the 3×3 blocks of μ_cc are
    assembled once; otherwise every product with g_c is one matrix-free
    mobility product, and A is applied inside a Krylov solver,
    preconditioned by the local blocks (the part of A stage I sees).
    """

    def __init__(self, x_pred, corr, dense):
        self.corr = corr
        cs = corr.constraints
        self.n = len(x_pred)
        self.c = cs.constrained_particles
        self.x_pred_c = x_pred[self.c].copy()
        self.dense = dense
        self.products = 0
        self.krylov_iterations = 0
        if dense:
            if not corr.dense:
                corr = self.corr = LocalCorrection(corr.x0, cs, corr.mobility, corr.dt,
                                                   dense=True)
            self.g_c = corr.g_c

    def displacement(self, gamma):
        """g_c γ as (|P_c|, 3) displacements of the constrained particles."""
        if self.dense:
            return (self.g_c @ gamma).reshape(-1, 3)
        self.products += 1
        return self.corr.full_displacement(gamma)[self.c]

    def positions(self, x, gamma):
        x[self.c] = self.x_pred_c + self.displacement(gamma)
        return x

    def jacobian_at(self, x):
        jacobian = jacobian_dense if self.dense else jacobian_on
        return jacobian(self.corr.constraints, self.corr.constraints.gradients(x), self.c,
                        self.n)

    def factor(self, x, solver):
        """Factor (dense) or prepare (matrix-free) A(x, t0)."""
        jac = self.jacobian_at(x)
        if self.dense:
            with serial_blas():
                a = jac @ self.g_c
            try:
                return ("lu", _lu_factor(a))
            except (np.linalg.LinAlgError, ValueError) as exc:
                raise ConstraintGeometryError(
                    f"{solver}: the constraint matrix A = ∇σ·μ·∇σ is singular ({exc}); the "
                    "constraint set is redundant or its geometry degenerate") from exc
        return ("krylov", jac, self._local_preconditioner(jac))

    def _local_preconditioner(self, jac):
        """Sparse LU of A restricted to the local blocks μ_ij, i, j ∈ n_k."""
        import scipy.sparse
        import scipy.sparse.linalg

        corr = self.corr
        cs = corr.constraints
        pos = -np.ones(self.n, dtype=np.int64)
        pos[self.c] = np.arange(len(self.c))
        idx = cs.indices
        rows, cols, vals = [], [], []
        for s in range(4):
            p = idx[:, s]
            ok = np.flatnonzero(p >= 0)
            for d in range(3):
                rows.append(3 * pos[p[ok]] + d)
                cols.append(ok)
                vals.append(corr.g_local[ok, s, d])
        g_local = scipy.sparse.csr_matrix(
            (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
            shape=(3 * len(self.c), len(cs)))
        a_local = (jac @ g_local).tocsc()
        try:
            return scipy.sparse.linalg.splu(a_local)
        except RuntimeError as exc:
            raise ConstraintGeometryError(
                f"newton: the local constraint matrix is singular ({exc}); the constraint set "
                "is redundant or its geometry degenerate") from exc

    def solve(self, factored, rhs, tol):
        if factored[0] == "lu":
            return _lu_solve(factored[1], rhs)
        import scipy.sparse.linalg

        _, jac, pre = factored
        l = len(rhs)

        def matvec(v):
            return jac @ self.displacement(v).reshape(-1)

        op = scipy.sparse.linalg.LinearOperator((l, l), matvec=matvec, dtype=float)
        prec = scipy.sparse.linalg.LinearOperator((l, l), matvec=pre.solve, dtype=float)
        counter = {"n": 0}

        def count(_):
            counter["n"] += 1

        sol, info = scipy.sparse.linalg.gmres(op, rhs, M=prec, rtol=tol, atol=0.0,
                                              restart=60, maxiter=20, callback=count,
                                              callback_type="pr_norm")
        self.krylov_iterations += counter["n"]
        return sol


def _global_solve(problem, newton):
    """All γ at once: the coupled technique (Sec. III A) or Newton.

    ``coupled``: A is taken at r' and factored once; the iteration
    γ ← γ − A⁻¹σ(r(γ)) carries the quadratic terms Q(γ) of Eq. (20) by
    re-evaluating σ at the corrected positions.  ``newton``: A is
    re-evaluated at the current positions at every iteration.
    """
    x, corr, tol, guard, solver = problem.x, problem.corr, problem.tol, problem.guard, \
        problem.solver
    max_iterations = problem.max_iterations
    cs = corr.constraints
    dense = (not newton) or len(cs.constrained_particles) <= base.GLOBAL_DENSE_LIMIT
    system = _GlobalSystem(x, corr, dense)
    gamma = np.zeros(len(cs))
    factored = system.factor(x, solver)
    scale = np.maximum(tol, 1e-300)
    for nit in range(1, max_iterations + 1):
        sigma = cs.values(x)
        if np.all(np.abs(sigma) < tol):
            return _outcome(x, gamma, nit - 1, system, corr, SolveStatus.CONVERGED)
        if newton and nit > 1:
            factored = system.factor(x, solver)
        # Krylov accuracy: well below the tolerance relative to the residual
        krylov_tol = min(1e-3, 0.1 * float(np.min(scale / np.maximum(np.abs(sigma), 1e-300))))
        gamma -= system.solve(factored, sigma, krylov_tol)
        system.positions(x, gamma)
        guard.check(x, nit, gamma, system.products, system.krylov_iterations)
    sigma = cs.values(x)
    status = SolveStatus.CONVERGED if np.all(np.abs(sigma) < tol) else SolveStatus.NOT_CONVERGED
    return _outcome(x, gamma, max_iterations, system, corr, status)


def _lu_factor(a):
    import warnings

    import scipy.linalg

    # scipy only warns about an exactly singular matrix: make it the LinAlgError
    # the callers turn into a ConstraintGeometryError
    with warnings.catch_warnings(), serial_blas():
        warnings.simplefilter("error", scipy.linalg.LinAlgWarning)
        try:
            return scipy.linalg.lu_factor(a, check_finite=True)
        except scipy.linalg.LinAlgWarning as exc:
            raise np.linalg.LinAlgError(str(exc)) from None


def _lu_solve(lu, b):
    import scipy.linalg

    with serial_blas():
        return scipy.linalg.lu_solve(lu, b)


def _outcome(x, gamma, nit, system, corr, status):
    # a dense μ_cc assembled on top of the shared block evaluation counts once more
    return SolveOutcome(x, gamma, nit, system.products, status, krylov=system.krylov_iterations,
                        extra_blocks=int(system.corr is not corr))


def run_coupled(problem):
    """The coupled technique (Sec. III A, Eqs. 20–23): A factored once at r'."""
    return _global_solve(problem, newton=False)


def run_newton(problem):
    """Newton's method on Eq. 12 with σ(r) = 0: A re-evaluated at every iteration."""
    return _global_solve(problem, newton=True)
