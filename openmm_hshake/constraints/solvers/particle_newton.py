"""``particle_newton``: HSHAKE's decoupling one level up (beyond the paper).

Stage I solves the constraints of each particle (a connected set of
constrained beads: a rigid body, a chain) exactly, by Newton's method with
that particle's own mobility blocks; stage II gives every constrained bead the
hydrodynamic field of the *other* particles' corrections, one mobility
product (or one dense product of the step plan) per outer iteration.
Particles of equal size are solved together (batched linear algebra).
"""

from __future__ import annotations

import numpy as np

from ..._linalg import serial_blas
from ...errors import ConstraintGeometryError
from ...results import SolveStatus
from .base import SolveOutcome

__all__ = ["run", "PARTICLE_NEWTON_ITERATIONS"]

#: Newton iterations per particle and outer cycle of ``"particle_newton"``.
PARTICLE_NEWTON_ITERATIONS = 20


class _ParticleBlocks:
    """Per-particle linear algebra of ``"particle_newton"`` for one size group.

    ``g`` (B, 3n_b, l_b) is −δt μ_bb(t0) ∇σ_b(t0)ᵀ: the displacement of a
    particle's own beads per unit γ of its own constraints (Eq. 12 restricted
    to the particle).
    """

    def __init__(self, corr, beads, cons):
        self.beads, self.cons = beads, cons
        n_p, n_b = beads.shape
        cs = corr.constraints
        # local slot of every bead of every constraint of the group
        local = np.full(len(corr.x0), -1, dtype=np.int64)
        local[beads.ravel()] = np.tile(np.arange(n_b), n_p)
        idx = cs.indices[cons]  # (B, l_b, 4)
        self.ok = idx >= 0
        self.cols = 3 * np.where(self.ok, local[np.maximum(idx, 0)], 0)[..., None] + np.arange(3)
        if corr.dense:
            pos = -np.ones(len(corr.x0), dtype=np.int64)
            pos[cs.constrained_particles] = np.arange(len(cs.constrained_particles))
            rows = 3 * pos[beads][:, :, None] + np.arange(3)  # (B, n_b, 3)
            self.g = corr.g_c[rows.reshape(n_p, -1)[:, :, None], cons[:, None, :]]
        else:
            i = np.repeat(beads, n_b, axis=1).ravel()
            j = np.tile(beads, (1, n_b)).ravel()
            mu = corr.mobility.pair_blocks(corr.x0, np.stack([i, j], axis=-1))
            mu = mu.reshape(n_p, n_b, n_b, 3, 3).transpose(0, 1, 3, 2, 4).reshape(
                n_p, 3 * n_b, 3 * n_b)
            with serial_blas():
                self.g = -corr.dt * (mu @ np.swapaxes(self.jacobian(corr.grad0), 1, 2))

    def jacobian(self, grad):
        """∇σ of the group's constraints on the particles' own beads, (B, l_b, 3n_b)."""
        n_p, l_b = self.cons.shape
        jac = np.zeros((n_p, l_b, 3 * self.beads.shape[1]))
        gb = grad[self.cons]  # (B, l_b, 4, 3)
        bb, kk, ss = np.nonzero(self.ok)
        jac[bb[:, None], kk[:, None], self.cols[bb, kk, ss]] = gb[bb, kk, ss]
        return jac

    def local_displacement(self, gamma):
        """(B, n_b, 3): each particle's own beads moved by its own γ."""
        return (self.g @ gamma[self.cons][:, :, None]).reshape(len(self.beads), -1, 3)


def run(problem):
    """Stage I per particle (Newton), stage II between particles: a :class:`SolveOutcome`."""
    return _iterate(problem.x, problem.corr, problem.tol, problem.max_iterations,
                    problem.coupled, problem.solver, problem.guard)


def _iterate(x, corr, tol, max_iterations, stage_two, solver, guard):
    """The iteration of :func:`run`."""
    cs = corr.constraints
    l = len(cs)
    total = np.zeros(l)
    blocks = [_ParticleBlocks(corr, beads, cons) for beads, cons in
              cs.particle_groups]
    constrained = cs.constrained_particles
    pos = -np.ones(len(x), dtype=np.int64)  # a bead's row in P_c
    pos[constrained] = np.arange(len(constrained))
    products = 0
    sigma = None  # σ at the current positions, when already known
    for nit in range(1, max_iterations + 1):
        gamma = np.zeros(l)
        for _ in range(PARTICLE_NEWTON_ITERATIONS):
            if sigma is None:
                sigma = cs.values(x)
            if np.all(np.abs(sigma) < tol):
                break
            grad = cs.gradients(x)
            for blk in blocks:
                with serial_blas():
                    a = blk.jacobian(grad) @ blk.g
                    try:
                        step = -np.linalg.solve(a, sigma[blk.cons][:, :, None])[:, :, 0]
                    except np.linalg.LinAlgError as exc:
                        raise ConstraintGeometryError(
                            f"{solver}: a particle's constraint matrix ∇σ·μ·∇σ is singular "
                            f"({exc}); its constraint set is redundant or its geometry "
                            "degenerate") from exc
                gamma[blk.cons] += step
                x[blk.beads] += (blk.g @ step[:, :, None]).reshape(len(blk.beads), -1, 3)
            sigma = None
        else:
            guard.check(x, nit, total + gamma, products)
        if not gamma.any():
            return SolveOutcome(x, total, nit, products, SolveStatus.CONVERGED)
        total += gamma
        if not stage_two:
            continue
        # Stage II: the field of the other particles' corrections on every constrained bead
        if corr.dense:
            field = (corr.g_c @ gamma).reshape(-1, 3)
        else:
            field = corr.full_displacement(gamma)[constrained]
            products += 1
        for blk in blocks:
            field[pos[blk.beads]] -= blk.local_displacement(gamma)
        x[constrained] += field
        sigma = guard.check(x, nit, total, products)
        if np.all(np.abs(sigma) < tol):
            return SolveOutcome(x, total, nit, products, SolveStatus.CONVERGED)
    return SolveOutcome(x, total, max_iterations, products, SolveStatus.NOT_CONVERGED)
