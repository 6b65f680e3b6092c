"""One overdamped step: predictor (Euler or RK4) followed by the constraint solve.

The equation of motion is the Stokesian one with torque-free spheres,
dr/dt = μ(r)·F(r) (Kutteh 2004, Eq. 3 with T = 0).  A step is

1. the predictor r'(t0 + δt): Euler (Eq. 9) or the classic four-stage
   Runge–Kutta (Eqs. 10–11), re-evaluating μ and F at each stage.  With
   ``scheme="rk4_projected"`` (or the solvers ``"direct"`` and
   ``"direct_correction"``) each stage's velocity is the direct method's
   projected velocity U = (I − μG(GᵀμG)⁻¹Gᵀ)μF (Sec. II), with μ and G at
   that stage's positions;
2. the correction of Eq. (12), with μ and ∇σ at t0
   (:func:`openmm_hshake.constraints.solvers.solve`).

Warnings
--------
The correction uses the mobility and gradients at t0 only, so the paper's
RK4 + correction is only first order: measured in ``docs/accuracy.md``.
``scheme="rk4_projected"`` projects every RK4 stage on the constraint
tangent space and keeps fourth order; the final correction then only removes
the drift.
"""

from __future__ import annotations

import dataclasses
import time

import numpy as np

from . import units
from .constraints import solvers
from .errors import (ConstraintGeometryError, ConvergenceError, NonFiniteForceError,
                     WallPenetrationError)
from .registry import Registry
from .results import StepReport

__all__ = ["Scheme", "SCHEME_REGISTRY", "SCHEMES", "register_scheme", "get_scheme",
           "scheme_by_code", "step", "predict", "advance", "KernelCounter"]


@dataclasses.dataclass(frozen=True)
class Scheme:
    """An explicit Runge–Kutta predictor, registered with a stable serialisation code.

    Attributes
    ----------
    name : str
        The ``scheme=`` value.
    code : int
        Stable serialisation code (XML, checkpoints, States): never reused.
    stages : tuple of tuple of float
        Stage i > 0 is evaluated at x0 + Σ_j (a_ij δt) k_j with
        ``stages[i] = (a_i0, a_i1, …)``; ``stages[0]`` is ``()`` (k_1 at x0).
    weights : tuple of float
        b_i, the final x0 + (δt / ``denominator``) Σ_i b_i k_i.
    denominator : float
    projected : bool
        Every stage's velocity is projected on the constraint tangent space
        (the direct method's U, Sec. II), with μ and ∇σ at that stage.
    label : str
        The method's name in messages ("RK4 stage 2").
    order : int
        Formal order of the unconstrained predictor.
    step_order : int
        Order of the whole constrained step (predictor, then the correction
        with μ and ∇σ at t0), as measured in ``docs/accuracy.md``: 1 for the
        paper's RK4 + correction, 4 when every stage is projected.
    summary : str
    """

    name: str
    code: int
    stages: tuple
    weights: tuple
    denominator: float = 1.0
    projected: bool = False
    label: str = "Euler"
    order: int = 1
    step_order: int = 1
    summary: str = ""


_RK4 = dict(stages=((), (0.5,), (0.0, 0.5), (0.0, 0.0, 1.0)), weights=(1.0, 2.0, 2.0, 1.0),
            denominator=6.0, label="RK4", order=4)


def _check_scheme(scheme):
    if len(scheme.stages) != len(scheme.weights) or scheme.stages[:1] != ((),) or any(
            len(a) != i for i, a in enumerate(scheme.stages)):
        raise ValueError(f"scheme {scheme.name!r}: stages must be (), (a10,), (a20, a21), … "
                         "with one weight per stage")


#: name -> Scheme, in code order.
SCHEME_REGISTRY = Registry("scheme", Scheme, check=_check_scheme)
#: ``register_scheme(scheme)``: add a :class:`Scheme` (new name, never-used code).
register_scheme = SCHEME_REGISTRY.register
#: ``unregister_scheme(name)``: remove one (for tests that register their own).
unregister_scheme = SCHEME_REGISTRY.unregister
#: ``get_scheme(name)``: the :class:`Scheme` of that name (a Scheme passes through).
get_scheme = SCHEME_REGISTRY.lookup
#: ``scheme_by_code(code)``: the :class:`Scheme` stored as ``code``.
scheme_by_code = SCHEME_REGISTRY.by_code


def __getattr__(name):
    if name == "SCHEMES":  # the registered names in code order
        return SCHEME_REGISTRY.names
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


# The codes of release 0.1.0; never renumber.
register_scheme(Scheme("euler", 0, stages=((),), weights=(1.0,),
                       summary="explicit Euler (Eq. 9)"))
register_scheme(Scheme("rk4", 1, **_RK4, summary="classic RK4 (Eqs. 10–11), then the t0 "
                                                  "correction: first order overall"))
register_scheme(Scheme("rk4_projected", 2, **_RK4, projected=True, step_order=4,
                       summary="RK4 with every stage projected: fourth order"))


class KernelCounter:
    """Counts the mobility kernel calls of a step, proxying a mobility model.

    Every attribute is forwarded; ``apply``, ``pair_blocks`` and ``matrix``
    are counted in :attr:`calls`, so the step report shows what each step
    really evaluated (and what its plan skipped).
    """

    _COUNTED = ("apply", "pair_blocks", "matrix")

    def __init__(self, mobility):
        self._mobility = mobility
        self.calls = dict.fromkeys(self._COUNTED, 0)

    def __getattr__(self, name):
        target = getattr(self._mobility, name)
        if name in self._COUNTED:
            def counted(*args, **kwargs):
                self.calls[name] += 1
                return target(*args, **kwargs)
            return counted
        return target


def _check_forces(forces, where):
    forces = np.asarray(forces, dtype=np.float64)
    bad = ~np.isfinite(forces).all(axis=1)
    if bad.any():
        idx = np.flatnonzero(bad)
        raise NonFiniteForceError(
            f"non-finite force on particle(s) {idx[:10].tolist()} at {where}", idx)
    return forces


def _wall_heights(x, mobility):
    return x[:, 2] - mobility.wall_z.value_in_unit(units.LENGTH)


def _below_wall(x, mobility):
    """Indices of the beads the mobility cannot take: centres below its wall plane, or,
    for a lubricated wall, surfaces touching it (none without a wall)."""
    if not getattr(mobility, "has_wall", False):
        return np.zeros(0, dtype=np.int64)
    return mobility.beads_off_limits(_wall_heights(x, mobility))


def _check_wall(x, mobility):
    """Raise WallPenetrationError if the step put a bead where the mobility cannot go."""
    idx = _below_wall(x, mobility)
    if idx.size:
        shifted = x.copy()
        shifted[:, 2] = _wall_heights(x, mobility)
        raise mobility.wall_error(shifted, idx, step=True)


def predict(x0, force_fn, mobility, dt, scheme="euler", constraints=None, projected=False,
            forces0=None):
    """Unconstrained (or direct-method) predictor r'(t0 + δt).

    Parameters
    ----------
    x0 : (n, 3) ndarray
    force_fn : callable
        ``force_fn(x) -> (n, 3)`` forces at positions x.
    mobility : MobilityModel
    dt : float
    scheme : {"euler", "rk4", "rk4_projected"}
    constraints : ConstraintSet, optional
        Needed when ``projected`` is true.
    projected : bool
        Use the direct method's constrained velocities at every stage.
    forces0 : (n, 3) ndarray, optional
        Forces at x0, if already known.

    Returns
    -------
    x_pred : (n, 3) ndarray
    n_forces : int
        Force evaluations made (counting ``forces0`` as one).
    n_products : int
        Mobility products made.
    """
    counts = {"forces": 0, "products": 0}

    def velocity(x, f=None, where="t0"):
        if f is None:
            f = force_fn(x)
        counts["forces"] += 1
        f = _check_forces(f, where)
        if projected:
            u, p = solvers.projected_velocities(x, f, constraints, mobility)
        else:
            u, p = mobility.apply(x, f), 1
        counts["products"] += p
        return u

    spec = get_scheme(scheme)
    ks = [velocity(x0, forces0)]
    for i, a in enumerate(spec.stages[1:], start=2):
        # Eqs. (10)-(11) for RK4: μ and F re-evaluated at each stage
        x_stage = x0
        for a_ij, k in zip(a, ks):
            if a_ij:
                x_stage = x_stage + (a_ij * dt) * k
        ks.append(velocity(x_stage, where=f"{spec.label} stage {i}"))
    total = spec.weights[0] * ks[0]  # (b = 1 multiplies exactly)
    for b, k in zip(spec.weights[1:], ks[1:]):
        total = total + b * k
    x_pred = x0 + (dt / spec.denominator) * total  # Eq. (9) for Euler
    return x_pred, counts["forces"], counts["products"]


def step(x0, force_fn, mobility, constraints, dt, scheme="euler", solver="hshake",
         tolerance=1e-6, max_iterations=1000, platform=None, forces0=None):
    """Advance positions by one time step.

    Parameters
    ----------
    x0 : (n, 3) ndarray
        Positions at t0 (float64; not modified).
    force_fn : callable
        ``force_fn(x) -> (n, 3)`` non-constraint forces.
    mobility : MobilityModel
    constraints : ConstraintSet
    dt : float
    scheme : {"euler", "rk4", "rk4_projected"}
    solver : str
        One of :data:`openmm_hshake.constraints.solvers.SOLVERS`.
    tolerance, max_iterations, platform
        Passed to :func:`openmm_hshake.constraints.solvers.solve`.
    forces0 : (n, 3) ndarray, optional
        Forces at x0 if already computed.

    Returns
    -------
    x : (n, 3) ndarray
        Positions at t0 + δt.
    report : StepReport

    Raises
    ------
    ConvergenceError, ConstraintGeometryError
        From the constraint solve (:func:`openmm_hshake.constraints.solvers.solve`).
    NonFiniteForceError
        If a force is NaN or infinite.
    WallPenetrationError
        If the mobility has a wall and a position (of x0, an RK4 stage or
        the result) lies below it, or touches it for a lubricated wall: a step
        never returns such positions.
    """
    start = time.perf_counter()
    x0 = np.asarray(x0, dtype=np.float64)
    counter = KernelCounter(mobility)
    spec = solvers.get_solver(solver)
    projected = (get_scheme(scheme).projected or spec.projected_predictor) \
        and len(constraints) > 0
    x_pred, n_forces, n_products = predict(x0, force_fn, counter, dt, scheme,
                                           constraints, projected, forces0)
    x, result = solvers.solve(x_pred, x0, constraints, counter, dt, solver=solver,
                             tolerance=tolerance, max_iterations=max_iterations,
                             platform=platform)
    _check_wall(x, mobility)
    calls = dict(counter.calls)
    calls["stage_one_sweep"] = result.nit if spec.uses_stage_one else 0
    report = StepReport(scheme=scheme, solve=result, n_force_evaluations=n_forces,
                        n_mobility_products=n_products + result.n_mobility_products,
                        wall_time=time.perf_counter() - start, kernel_calls=calls)
    return x, report


def advance(x0, force_fn, mobility, constraints, dt, max_halvings=0, forces0=None, **kw):
    """:func:`step`, retried as two half steps when the solver does not converge.

    With ``max_halvings = k`` a step that fails because it is too long — its
    constraint solve raises :class:`~openmm_hshake.errors.ConvergenceError`
    (no convergence, or divergence), or
    :class:`~openmm_hshake.errors.ConstraintGeometryError` because the step
    made the linearisation singular, or the step would put a bead below the
    wall (:class:`~openmm_hshake.errors.WallPenetrationError`, when ``x0``
    itself is above it) — is replaced by two steps of δt/2, recursively down
    to δt/2^k; the error is raised only when the smallest sub-step fails too.
    Off (k = 0) by default.

    Returns
    -------
    x : (n, 3) ndarray
    report : StepReport
        Of the last sub-step, with ``n_substeps`` and ``halvings`` set and the
        counts (iterations, products, force evaluations, wall time) summed
        over the sub-steps.
    """
    try:
        return step(x0, force_fn, mobility, constraints, dt, forces0=forces0, **kw)
    except (ConvergenceError, ConstraintGeometryError):
        if max_halvings <= 0:
            raise
    except WallPenetrationError:
        # a shorter step cannot help when the start is below the wall already
        if max_halvings <= 0 or _below_wall(np.asarray(x0, dtype=np.float64), mobility).size:
            raise
    start = time.perf_counter()
    x_half, first = advance(x0, force_fn, mobility, constraints, 0.5 * dt, max_halvings - 1,
                            forces0=forces0, **kw)
    x, second = advance(x_half, force_fn, mobility, constraints, 0.5 * dt, max_halvings - 1,
                        **kw)
    return x, second.merged(first, time.perf_counter() - start)
