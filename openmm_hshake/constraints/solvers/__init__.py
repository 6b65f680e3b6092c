"""Constraint solvers in the mobility metric: HSHAKE and its relatives, and their registry.

All solvers solve the undetermined-parameters correction of Kutteh (2004),
Eq. (12)::

    r_i = r'_i − δt Σ_k γ_k Σ_{j∈n_k} μ_ij(t0) · ∇_j σ_k(t0)      (all i)

with the γ_k chosen so that σ_k(r) = 0 for every constraint.  Write
g_ik = −δt Σ_j μ_ij(t0) ∇_jσ_k(t0), the displacement of particle i per unit
γ_k; hydrodynamic interactions make g_ik non-zero for every particle.

Solvers (``solver=``), each a :class:`Solver` in :data:`REGISTRY` with a
stable serialisation code, implemented by one module per family
(:mod:`.gauss_seidel`, :mod:`.global_newton`, :mod:`.particle_newton`,
:mod:`.direct`; shared machinery in :mod:`.base`):

``"hshake"``
    The decoupled scheme (Sec. III B, D): stage I is a Gauss–Seidel sweep over
    the constraints moving only each constraint's own particles (Eqs. 26, 29);
    stage II gives every constrained particle the far-field part of that
    iteration's corrections in one mobility product (Eqs. 30, 49); the second
    part moves the unconstrained particles once, after convergence
    (Eqs. 23, 51).
``"shake_star"``
    SHAKE* (Sec. III C): stage I only; unconstrained particles untouched.
    Deliberately wrong — it drops hydrodynamic coupling between constraints —
    and kept to show the error HSHAKE avoids.
``"coupled"``
    The coupled technique (Sec. III A, Eqs. 20–23): all γ at once, iterating
    the l×l linear system A(r', t0) Δγ = −σ with the quadratic terms carried
    by re-evaluating σ at the corrected positions.
``"newton"``
    Beyond the paper: Newton's method on the same equations (Eq. 12 with
    σ(r) = 0), A = ∇σ(r)·g re-evaluated at the current positions, so the
    iteration converges quadratically (a few iterations whatever the chain
    length).  A is assembled from the 3×3 blocks up to
    :data:`~.base.GLOBAL_DENSE_LIMIT` constrained particles, and applied matrix-free with
    GMRES, preconditioned by the local blocks, above.
``"direct"``
    The direct method (Sec. II, Eqs. 5–6) applies no position correction:
    the constraint forces enter the velocities (:func:`~.direct.projected_velocities`)
    and the constraints drift.
``"direct_correction"``
    The direct method followed by the drift correction of the Appendix: the
    HSHAKE iteration applied to the direct-method positions.
``"particle_newton"``
    Beyond the paper: HSHAKE's decoupling one level up.  Stage I solves the
    constraints of each particle (a connected set of constrained beads: a
    rigid body, a chain) exactly, by Newton's method with that particle's
    own mobility blocks; stage II gives every constrained bead the
    hydrodynamic field of the *other* particles' corrections, one mobility
    product per outer iteration.  For rigid bodies far apart the outer
    iteration needs a few cycles, where HSHAKE's constraint-by-constraint
    sweep needs tens; with a single particle it is Newton.  Particles of
    equal size are solved together (batched linear algebra).

A new solver is a function ``run(problem) -> SolveOutcome`` (see
:class:`SolveProblem`) and one :func:`register_solver` call with an unused
code; ``docs/extending.md`` has the recipe.
"""

from __future__ import annotations

import dataclasses
from typing import Callable

import numpy as np

from ...errors import ConvergenceError, NonFinitePositionError
from ...registry import Registry
from ...results import ConstraintSolveResult, SolveStatus
from ..model import constraint_kernels
from . import base, gauss_seidel, global_newton, particle_newton
from .base import (DIVERGENCE_FACTOR, DivergenceGuard, LocalCorrection, SolveOutcome,
                   scatter_to_particles, singularity_note)
from .base import worst as worst_residual
from .direct import projected_velocities

__all__ = ["Solver", "SolveProblem", "SolveOutcome", "REGISTRY", "SOLVERS", "register_solver",
           "get_solver", "solver_by_code", "solve", "projected_velocities", "LocalCorrection",
           "scatter_to_particles", "DIVERGENCE_FACTOR", "SolveStatus"]


@dataclasses.dataclass(frozen=True)
class SolveProblem:
    """What :func:`solve` hands a solver's ``run``: one correction to compute.

    Attributes
    ----------
    x : (n, 3) ndarray
        Predicted positions r'(t0 + δt), a private copy the solver corrects
        in place (and returns in its :class:`SolveOutcome`).
    corr : LocalCorrection
        Gradients and mobility blocks at t0 (and the dense plan, when chosen).
    tol : (l,) ndarray
        Absolute tolerance on each σ_k: χ · scale_k.
    max_iterations : int
    kernels : module
        The platform's constraint kernels (``stage_one_sweep`` …).
    coupled : bool
        Whether the far field couples the corrections (stage II and the second
        part): false without hydrodynamic interactions, or for a solver whose
        :attr:`Solver.hydrodynamic_coupling` is false.
    solver : str
        The solver's name, for messages.
    guard : DivergenceGuard
        ``guard.check(x, nit, gamma, products)`` returns σ(x) and raises once
        the iteration has diverged.
    """

    x: np.ndarray
    corr: LocalCorrection
    tol: np.ndarray
    max_iterations: int
    kernels: object
    coupled: bool
    solver: str
    guard: DivergenceGuard


def _stage_two_limit():
    return base.STAGE_TWO_DENSE_LIMIT


def _global_limit():
    return base.GLOBAL_DENSE_LIMIT


@dataclasses.dataclass(frozen=True)
class Solver:
    """A registered constraint solver: what dispatch and the integrator need to know.

    Attributes
    ----------
    name : str
        The ``solver=`` value.
    code : int
        Stable serialisation code (stored by :class:`~openmm_hshake.HSHAKEIntegrator`
        in XML, checkpoints and States): never reused, never renumbered.
    run : callable or None
        ``run(problem: SolveProblem) -> SolveOutcome``; ``None`` only for a
        solver that does not correct positions.
    summary : str
        One line for listings.
    corrects_positions : bool
        False for ``direct``: the positions are returned as predicted.
    projected_predictor : bool
        The predictor uses the direct method's projected velocities at every
        stage (:func:`~.direct.projected_velocities`).
    hydrodynamic_coupling : bool
        False for SHAKE*: no stage II and no second part.
    uses_stage_one : bool
        The solve runs HSHAKE's stage I sweeps (``stage_one_sweep``); its
        iterations are counted as sweeps in the step report.
    dense_limit : callable
        ``dense_limit() -> int``: constrained particles up to which the step
        plan assembles the dense μ on P_c.
    """

    name: str
    code: int
    run: Callable | None
    summary: str
    corrects_positions: bool = True
    projected_predictor: bool = False
    hydrodynamic_coupling: bool = True
    uses_stage_one: bool = False
    dense_limit: Callable[[], int] = _stage_two_limit


def _check_solver(spec):
    if spec.run is None and spec.corrects_positions:
        raise ValueError(f"solver {spec.name!r} corrects positions but has no run function")


#: name -> Solver, in code order.
REGISTRY = Registry("solver", Solver, check=_check_solver)
#: ``register_solver(spec)``: add a :class:`Solver` (new name, never-used code); returns it.
register_solver = REGISTRY.register
#: ``unregister_solver(name)``: remove one (for tests that register their own).
unregister_solver = REGISTRY.unregister
#: ``get_solver(name)``: the :class:`Solver` of that name (a Solver passes through).
get_solver = REGISTRY.lookup
#: ``solver_by_code(code)``: the :class:`Solver` stored as ``code``.
solver_by_code = REGISTRY.by_code


def constrained_particle_groups(constraints):
    """Release 0.1.0's name of :attr:`ConstraintSet.particle_groups`."""
    return constraints.particle_groups


def __getattr__(name):
    if name == "SOLVERS":  # the registered names in code order (the CLI's choices)
        return REGISTRY.names
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


# The codes are those of release 0.1.0 (positions in its SOLVERS tuple); never renumber.
for _spec in (
    Solver("hshake", 0, gauss_seidel.run, "HSHAKE: stage I Gauss–Seidel + stage II far field",
           uses_stage_one=True),
    Solver("shake_star", 1, gauss_seidel.run, "SHAKE*: stage I only, no hydrodynamic coupling",
           hydrodynamic_coupling=False, uses_stage_one=True),
    Solver("coupled", 2, global_newton.run_coupled, "coupled technique: A factored once",
           dense_limit=_global_limit),
    Solver("newton", 3, global_newton.run_newton, "Newton on all γ (dense or GMRES)",
           dense_limit=_global_limit),
    Solver("direct", 4, None, "direct method: projected velocities, no correction",
           corrects_positions=False, projected_predictor=True),
    Solver("direct_correction", 5, gauss_seidel.run,
           "direct method + HSHAKE drift correction", projected_predictor=True,
           uses_stage_one=True),
    Solver("particle_newton", 6, particle_newton.run,
           "per-particle Newton (stage I) + far field between particles (stage II)"),
):
    register_solver(_spec)
del _spec


def solve(x_pred, x0, constraints, mobility, dt, solver="hshake", tolerance=1e-6,
          max_iterations=1000, platform=None, correction=None):
    """Correct predicted positions so that every constraint holds (Eq. 12).

    Parameters
    ----------
    x_pred : (n, 3) ndarray
        Unconstrained predicted positions r'(t0 + δt).  Not modified.
    x0 : (n, 3) ndarray
        Positions at t0, where the mobility and the gradients are taken.
    constraints : ConstraintSet
    mobility : MobilityModel
    dt : float
        Time step δt (same units as the mobility's).
    solver : str or Solver
        A name of :data:`SOLVERS` (or a registered :class:`Solver`).
    tolerance : float
        Relative tolerance χ: constraint k holds when |σ_k| < χ·scale_k
        (scale d² for distances, α for angles, max(|β|, 1 rad) for torsions).
    max_iterations : int
    platform : str or None
        Kernel platform for the stage I sweep; default: the constraint set's
        (the one that judges convergence).
    correction : LocalCorrection or None
        Reuse quantities already computed at t0.

    Returns
    -------
    x : (n, 3) ndarray
        Constrained positions.
    result : ConstraintSolveResult

    Raises
    ------
    ConvergenceError
        If the constraints are not satisfied after ``max_iterations``
        (``result.status`` :attr:`SolveStatus.NOT_CONVERGED`, 1), or as soon as the
        iteration diverges (:attr:`SolveStatus.DIVERGED`, 5, see
        :data:`~.base.DIVERGENCE_FACTOR`); its ``result`` holds the diagnostics.  ``x_pred`` is left untouched.
    ConstraintGeometryError
        If the geometry is singular.
    NonFinitePositionError
        If ``x_pred`` is not finite.
    """
    spec = get_solver(solver)
    solver = spec.name
    x = np.array(x_pred, dtype=np.float64, copy=True)
    cs = constraints
    l = len(cs)
    if not np.isfinite(x).all():
        bad = np.flatnonzero(~np.isfinite(x).all(axis=1))
        raise NonFinitePositionError(
            f"{solver}: the predicted positions of particle(s) {bad[:10].tolist()} are not "
            "finite (the predictor overflowed: the forces or the time step are far too large)",
            bad)
    if l == 0 or not spec.corrects_positions:
        residual, worst, particles = worst_residual(cs, x)
        status = SolveStatus.NOTHING_TO_SOLVE if l == 0 else (
            SolveStatus.CONVERGED if residual <= tolerance else SolveStatus.DRIFTED)
        result = ConstraintSolveResult.make(
            status, solver=solver, nit=0, residual=residual, worst_constraint=worst,
            worst_particles=particles, multipliers=np.zeros(l))
        return x, result
    tol = float(tolerance) * cs.scales
    # the sweep tests convergence with the same kernels that worst_residual reports with
    kernels = constraint_kernels(platform) if platform is not None else cs.kernels
    # the far field couples the corrections unless the model has no hydrodynamic
    # interactions or the solver drops them (SHAKE*)
    coupled = mobility.has_hydrodynamic_interactions and spec.hydrodynamic_coupling
    # the step plan: the dense μ on P_c (one block evaluation) when it is small enough
    dense = coupled and len(cs.constrained_particles) <= spec.dense_limit()
    corr = correction if correction is not None else LocalCorrection(x0, cs, mobility, dt,
                                                                      dense=dense)
    guard = DivergenceGuard(cs, x, solver, tolerance, x0=corr.x0)
    out = spec.run(SolveProblem(x, corr, tol, int(max_iterations), kernels, coupled, solver,
                                guard))
    x, gamma, nit, products, status = out.x, out.gamma, out.nit, out.products, out.status
    # Second part, Eqs. (23)/(51): unconstrained particles, once, without iteration
    free = cs.unconstrained_particles(len(x))
    if coupled and len(free) and status == SolveStatus.CONVERGED:
        x[free] = x_pred[free] + corr.full_displacement(gamma)[free]
        products += 1
        if not np.isfinite(x[free]).all():
            bad = free[~np.isfinite(x[free]).all(axis=1)]
            raise NonFinitePositionError(
                f"{solver}: the second part (Eq. 51) moved the unconstrained particle(s) "
                f"{bad[:10].tolist()} to non-finite positions", bad)
    residual, worst, particles = worst_residual(cs, x)
    if status == SolveStatus.CONVERGED and not residual <= tolerance:
        # success is judged by the residual reported, never by the sweep alone
        status = SolveStatus.NOT_CONVERGED
    result = ConstraintSolveResult.make(
        status, solver=solver, nit=nit, residual=residual, worst_constraint=worst,
        worst_particles=particles, n_mobility_products=products,
        n_block_evaluations=1 + out.extra_blocks, krylov_iterations=out.krylov,
        multipliers=gamma)
    if status != SolveStatus.CONVERGED:
        raise ConvergenceError(
            f"{solver} did not converge in {nit} iterations: constraint {worst} on particles "
            f"{particles} has relative residual {residual:.3e} (tolerance {tolerance:g})"
            + singularity_note(cs, corr.x0), result)
    return x, result
