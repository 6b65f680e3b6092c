"""HSHAKE's Gauss–Seidel iteration (Kutteh 2004, Sec. III B–D): ``hshake``, ``shake_star``.

Stage I is a Gauss–Seidel sweep over the constraints moving only each
constraint's own particles (Eqs. 26, 29), on the platform's
``stage_one_sweep`` kernel; stage II gives every constrained particle the
far-field part of that iteration's corrections (Eqs. 30, 49), one mobility
product per iteration, or the dense ``g_far @ γ`` of the step plan, in which
case the whole iteration runs in the platform's compiled loop where it has
one (``hshake_dense_iterations``).  SHAKE* (Sec. III C) is stage I alone.
The ``direct_correction`` solver runs the same iteration after the direct
method's projected predictor.
"""

from __future__ import annotations

import numpy as np

from ...results import SolveStatus
from .base import SolveOutcome, raise_singular

__all__ = ["run"]


def run(problem):
    """Stages I and II iterated to convergence (Eqs. 26, 29, 30, 49): a :class:`SolveOutcome`."""
    return _iterate(problem.x, problem.corr, problem.tol, problem.max_iterations,
                    problem.kernels, problem.coupled, problem.guard)


def _iterate(x, corr, tol, max_iterations, kernels, stage_two, guard):
    """The iteration of :func:`run`.

    Stage II is the dense ``corr.g_far @ γ`` when ``corr.dense`` (no mobility
    product; the whole iteration then runs in the platform's compiled loop
    where it has one), else one matrix-free mobility product per iteration.
    """
    cs = corr.constraints
    l = len(cs)
    total = np.zeros(l)
    constrained = cs.constrained_particles
    dense = stage_two and corr.dense
    compiled = getattr(kernels, "hshake_dense_iterations", None)
    if (dense or not stage_two) and compiled is not None:
        g_far = corr.g_far if dense else np.zeros((0, l))
        nit, status, k = compiled(x, cs.kinds, cs.indices, cs.targets, corr.g_local, tol,
                                  g_far, constrained, max_iterations, guard.weight,
                                  guard.bound, total)
        # singular in the sweep, or a run-away iteration overflowed there
        if status == SolveStatus.SINGULAR:
            guard.check(x, nit, total, 0)
            raise_singular(cs, k, x)
        if status == SolveStatus.DIVERGED:
            guard.check(x, nit, total, 0)  # raises with the diagnostics
        return SolveOutcome(x, total, nit, 0, SolveStatus(status))
    products = 0
    for nit in range(1, max_iterations + 1):
        gamma = np.zeros(l)
        # Stage I, Eqs. (26) and (29): Gauss–Seidel over constraints, own particles only
        n_out = kernels.stage_one_sweep(x, cs.kinds, cs.indices, cs.targets,
                                        corr.g_local, tol, gamma)
        if n_out < 0:
            # a run-away iteration overflows here: report the divergence, not a
            # singular geometry
            guard.check(x, nit, total + gamma, products)
            raise_singular(cs, -n_out - 1, x)
        if n_out == 0:
            return SolveOutcome(x, total, nit, products, SolveStatus.CONVERGED)
        total += gamma
        if stage_two:
            # Stage II, Eqs. (30)/(49): far-field part Σ_{k∉C_i} γ_k(q) g_ik for i ∈ P_c
            if dense:
                x[constrained] += (corr.g_far @ gamma).reshape(-1, 3)
            else:
                far = corr.full_displacement(gamma) - corr.local_displacement(gamma)
                products += 1
                x[constrained] += far[constrained]
            sigma = guard.check(x, nit, total, products)
            if np.all(np.abs(sigma) < tol):
                return SolveOutcome(x, total, nit, products, SolveStatus.CONVERGED)
        elif nit % 8 == 0:
            # without stage II a sweep costs no more than the check: check now and then
            guard.check(x, nit, total, products)
    return SolveOutcome(x, total, max_iterations, products, SolveStatus.NOT_CONVERGED)
