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
import math
import time
from typing import Callable, Optional

import numpy as np

from . import units
from .constraints import solvers
from .errors import (ConstraintGeometryError, ConvergenceError, DisplacementLimitError,
                     EnergyIncreaseError, HSHAKEError, InstabilityError, NonFiniteForceError,
                     WallPenetrationError)
from .registry import Registry
from .results import StableStepEstimate, StepReport

__all__ = ["Scheme", "SCHEME_REGISTRY", "SCHEMES", "register_scheme", "get_scheme",
           "scheme_by_code", "step", "predict", "advance", "KernelCounter", "StabilityCheck",
           "stability_limit", "estimate_stable_timestep", "adaptive_step", "constraint_slack",
           "first_adaptive_step", "PS_PER_S"]

#: Picoseconds per second (messages give time steps in both).
PS_PER_S = 1e12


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
    embedded : tuple of float
        b̂_i of an embedded lower-order solution (same ``denominator``), or
        ``()``.  The difference of the two solutions,
        (δt / ``denominator``) Σ_i (b_i − b̂_i) k_i, is the step's error
        estimate (:attr:`StepReport.error_estimate`), which
        :class:`~openmm_hshake.VariableHSHAKEIntegrator` controls.
    embedded_order : int
        Order of the embedded solution (the error estimate is O(δt^(q+1))).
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
    embedded: tuple = ()
    embedded_order: int = 0

    @property
    def adaptive(self):
        """Whether the scheme carries an embedded error estimate (``embedded`` weights)."""
        return bool(self.embedded)


_RK4 = dict(stages=((), (0.5,), (0.0, 0.5), (0.0, 0.0, 1.0)), weights=(1.0, 2.0, 2.0, 1.0),
            denominator=6.0, label="RK4", order=4)


def _check_scheme(scheme):
    if len(scheme.stages) != len(scheme.weights) or scheme.stages[:1] != ((),) or any(
            len(a) != i for i, a in enumerate(scheme.stages)):
        raise ValueError(f"scheme {scheme.name!r}: stages must be (), (a10,), (a20, a21), … "
                         "with one weight per stage")
    if scheme.embedded and len(scheme.embedded) != len(scheme.weights):
        raise ValueError(f"scheme {scheme.name!r}: embedded weights need one per stage")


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
# Embedded pairs for adaptive steps (every stage projected, so that the
# error estimate measures the motion on the constraint manifold).
register_scheme(Scheme("heun_euler", 3, stages=((), (1.0,)), weights=(1.0, 1.0),
                       denominator=2.0, projected=True, label="Heun", order=2, step_order=2,
                       embedded=(2.0, 0.0), embedded_order=1,
                       summary="Heun's method with embedded Euler: second order, adaptive"))
register_scheme(Scheme("bogacki_shampine", 4,
                       stages=((), (0.5,), (0.0, 0.75), (2.0 / 9.0, 1.0 / 3.0, 4.0 / 9.0)),
                       weights=(2.0 / 9.0, 1.0 / 3.0, 4.0 / 9.0, 0.0), projected=True,
                       label="Bogacki–Shampine", order=3, step_order=3,
                       embedded=(7.0 / 24.0, 0.25, 1.0 / 3.0, 0.125), embedded_order=2,
                       summary="Bogacki–Shampine 3(2): third order, adaptive"))


def stability_limit(scheme="euler"):
    """Length of the scheme's stability interval on the negative real axis.

    An explicit Runge–Kutta step of δt applied to dx/dt = −λx (λ > 0) stays
    bounded iff λδt ≤ this number: 2 for Euler and Heun, 2.51 for
    Bogacki–Shampine, 2.785 for RK4.  Computed from the tableau: the
    stability polynomial R(z) = 1 + z bᵀ(I − zA)⁻¹𝟙 is scanned for the first
    z < 0 with |R(z)| > 1.
    """
    spec = get_scheme(scheme)
    return _stability_limit(spec.stages, spec.weights, spec.denominator)


_LIMITS = {}


def _stability_limit(stages, weights, denominator):
    key = (stages, weights, denominator)
    if key not in _LIMITS:
        m = len(weights)
        a = np.zeros((m, m))
        for i, row in enumerate(stages):
            a[i, :len(row)] = row
        b = np.asarray(weights, dtype=float) / denominator
        one = np.ones(m)

        def growth(z):
            return abs(1.0 + z * b @ np.linalg.solve(np.eye(m) - z * a, one))

        z = np.linspace(0.0, -20.0, 200001)[1:]
        bad = next((k for k, zk in enumerate(z) if growth(zk) > 1.0 + 1e-12), len(z) - 1)
        lo, hi = (-z[bad - 1] if bad else 0.0), -z[bad]
        for _ in range(60):  # bisect the boundary
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if growth(-mid) <= 1.0 + 1e-12 else (lo, mid)
        _LIMITS[key] = lo
    return _LIMITS[key]


@dataclasses.dataclass(frozen=True)
class StabilityCheck:
    """What makes a step explicitly unstable (:func:`step`, :func:`advance`).

    A step fails the check — and :func:`advance` integrates it as sub-steps —
    when a bead moves further than ``displacement_limit`` bead radii, or
    moves towards the mobility's wall by more than that fraction of its
    centre's height above it, or when the potential energy rises.
    Overdamped motion under conservative forces only lowers the energy
    (dE/dt = −Fᵀ P μ F ≤ 0, P the constraint projection), so a rise means the
    explicit step overshot.

    Attributes
    ----------
    energy_fn : callable or None
        ``energy_fn(x) -> (forces, energy)`` at positions x: the forces and
        the potential energy of the forces that drive the motion.  ``None``:
        no energy check.
    energy_tolerance : float
        Rise allowed beyond rounding, in energy units (kJ/mol).
    roundoff : float
        Unit roundoff of the positions and arithmetic the energy is computed
        with (2⁻²⁴ when the force engine stores positions in single
        precision, 2⁻⁵³ in double).  The allowed rise is ``energy_tolerance``
        plus a bound on the rounding of the two energies and on what the
        constraint tolerance lets the beads move (:meth:`energy_allowance`).
    displacement_limit : float or None
        Largest displacement of a bead in one step, in bead radii; ``None``
        for no limit.
    radius : float or None
        The bead radius in the positions' unit (nm); ``None``: the mobility's.
    """

    energy_fn: Optional[Callable] = None
    energy_tolerance: float = 0.0
    roundoff: float = 2.0 ** -53
    displacement_limit: Optional[float] = 0.5
    radius: Optional[float] = None

    def energy_allowance(self, e0, e1, forces, x, constraints=(), tolerance=0.0):
        """The rise of the potential energy this check lets through (kJ/mol).

        ``energy_tolerance`` + 64·roundoff·(|E₀| + |E₁| + Σ_i |F_i|·|x_i|)
        (a bound on the rounding of the two energies) + what the constraint
        tolerance χ lets the beads move (:func:`constraint_slack`).
        """
        fn = np.sqrt(np.einsum("ij,ij->i", forces, forces))
        work = float(fn @ np.sqrt(np.einsum("ij,ij->i", x, x)))
        allowed = self.energy_tolerance + 64.0 * self.roundoff * (abs(e0) + abs(e1) + work)
        if len(constraints) and tolerance > 0.0:
            allowed += constraint_slack(x, forces, constraints, tolerance)
        return allowed


def constraint_slack(x, forces, constraints, tolerance):
    """The energy change the constraint tolerance χ allows in one step.

    A corrected position satisfies each constraint k only to |σ_k| ≤ χ s_k
    (s_k its scale: d² for a distance, α for an angle), so the beads may sit
    off the exact manifold at either end of the step, and the forces do work
    over that.  Closing a residual δσ along the constraint's gradient g_k
    moves the beads by g_k δσ/|g_k|², so 2χ Σ_k s_k |F·g_k| / |g_k|² bounds
    that work: only the force components that pull the constraint's beads
    against each other count (zero for a rigid body under gravity).
    """
    grad = constraints.gradients(x)  # (l, 4, 3), padded slots zero
    idx = constraints.indices
    f = forces[np.where(idx >= 0, idx, 0)]  # (l, 4, 3)
    pull = np.abs(np.einsum("ksj,ksj->k", f, grad))
    norm2 = np.einsum("ksj,ksj->k", grad, grad)
    return 2.0 * tolerance * float(np.sum(constraints.scales * pull / norm2))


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
    x_pred, n_forces, n_products, _ = _predict(x0, force_fn, mobility, dt, scheme, constraints,
                                               projected, forces0)
    return x_pred, n_forces, n_products


def _predict(x0, force_fn, mobility, dt, scheme, constraints, projected, forces0):
    """:func:`predict`, plus the embedded error estimate (None without one)."""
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
    error = None
    if spec.embedded:
        diff = sum((b - c) * k for b, c, k in zip(spec.weights, spec.embedded, ks) if b != c)
        error = (dt / spec.denominator) * diff
    return x_pred, counts["forces"], counts["products"], error


def step(x0, force_fn, mobility, constraints, dt, scheme="euler", solver="hshake",
         tolerance=1e-6, max_iterations=1000, platform=None, forces0=None, check=None,
         energy0=None):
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
    scheme : str
        One of :data:`SCHEMES`.
    solver : str
        One of :data:`openmm_hshake.constraints.solvers.SOLVERS`.
    tolerance, max_iterations, platform
        Passed to :func:`openmm_hshake.constraints.solvers.solve`.
    forces0 : (n, 3) ndarray, optional
        Forces at x0 if already computed.
    check : StabilityCheck, optional
        Refuse an explicitly unstable step (raise an :class:`InstabilityError`).
    energy0 : float, optional
        Potential energy at x0 for the check's energy test (computed with
        ``check.energy_fn`` when not given).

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
    DisplacementLimitError, EnergyIncreaseError
        If ``check`` finds the step unstable.
    """
    x, report, _ = _step(x0, force_fn, mobility, constraints, dt, scheme, solver, tolerance,
                         max_iterations, platform, forces0, check, energy0)
    return x, report


def _step(x0, force_fn, mobility, constraints, dt, scheme="euler", solver="hshake",
          tolerance=1e-6, max_iterations=1000, platform=None, forces0=None, check=None,
          energy0=None):
    """:func:`step`, also returning the forces at the result (None without an energy check).

    The energy check's force evaluation at the result is not counted in
    ``n_force_evaluations``: its forces are the next step's ``forces0``.
    """
    start = time.perf_counter()
    x0 = np.asarray(x0, dtype=np.float64)
    counter = KernelCounter(mobility)
    spec = solvers.get_solver(solver)
    energy_fn = None if check is None else check.energy_fn
    if energy_fn is not None and energy0 is None:
        forces0, energy0 = energy_fn(x0)
    projected = (get_scheme(scheme).projected or spec.projected_predictor) \
        and len(constraints) > 0
    x_pred, n_forces, n_products, error = _predict(x0, force_fn, counter, dt, scheme,
                                                   constraints, projected, forces0)
    x, result = solvers.solve(x_pred, x0, constraints, counter, dt, solver=solver,
                             tolerance=tolerance, max_iterations=max_iterations,
                             platform=platform)
    _check_wall(x, mobility)
    d = x - x0
    moved = np.sqrt(np.einsum("ij,ij->i", d, d))
    if check is not None and check.displacement_limit is not None:
        _check_displacement(x0, x, moved, mobility, check.displacement_limit, dt,
                            check.radius)
    energy, forces1 = math.nan, None
    if energy_fn is not None:
        forces1, energy = energy_fn(x)
        forces1 = np.asarray(forces1, dtype=np.float64)
        if not energy <= energy0:  # a rise (or NaN): is it beyond rounding and tolerance?
            # (the uncorrected direct method ends within no tolerance)
            chi = tolerance if spec.corrects_positions else 0.0
            allowed = check.energy_allowance(energy0, energy, forces1, x, constraints, chi)
            if not energy - energy0 <= allowed:  # NaN included
                raise EnergyIncreaseError(
                    f"a step of {_format_time(dt)} raised the potential energy from "
                    f"{energy0:.10g} to {energy:.10g} kJ/mol (by {energy - energy0:.3g}, "
                    f"allowed {allowed:.3g}): overdamped motion under conservative forces "
                    "only lowers it, so the step is too long for these forces", energy0,
                    energy)
    calls = dict(counter.calls)
    calls["stage_one_sweep"] = result.nit if spec.uses_stage_one else 0
    report = StepReport(scheme=get_scheme(scheme).name, solve=result,
                        n_force_evaluations=n_forces,
                        n_mobility_products=n_products + result.n_mobility_products,
                        wall_time=time.perf_counter() - start, kernel_calls=calls,
                        timestep=float(dt), energy=float(energy),
                        max_displacement=float(moved.max()) if moved.size else 0.0,
                        error_estimate=(math.nan if error is None else
                                        float(np.linalg.norm(error, axis=1).max(initial=0.0))))
    return x, report, forces1


def _format_time(dt):
    """A time step in ps and s, for messages."""
    return f"{dt:.4g} ps ({dt / PS_PER_S:.4g} s)"


def _check_displacement(x0, x, moved, mobility, limit, dt, a=None):
    """Raise DisplacementLimitError if a bead moved more than ``limit`` radii, or moved
    towards the mobility's wall by more than ``limit`` of its centre's height above it."""
    if a is None:
        a = mobility.radius.value_in_unit(units.LENGTH)
    too_far = ~(moved <= limit * a)
    if getattr(mobility, "has_wall", False):
        down = x0[:, 2] - x[:, 2]
        too_far |= ~(down <= limit * np.maximum(_wall_heights(x0, mobility), 0.0))
    if too_far.any():
        bad = np.flatnonzero(too_far)
        k = int(bad[np.argmax(moved[bad])])
        raise DisplacementLimitError(
            f"a step of {_format_time(dt)} moved bead {k} by "
            f"{units.format_length(moved[k])}: one explicit step may move a bead at most "
            f"{limit:g} bead radii ({units.format_length(limit * a)}), and towards the wall "
            f"at most {limit:g} of its height above it"
            + (f" (and {bad.size - 1} more beads moved too far)" if bad.size > 1 else ""),
            bad, float(moved[k]), float(limit * a))


_RETRIED = (ConvergenceError, ConstraintGeometryError, WallPenetrationError, InstabilityError)


def advance(x0, force_fn, mobility, constraints, dt, max_halvings=0, forces0=None, check=None,
            energy0=None, min_halvings=0, **kw):
    """:func:`step`, retried as two half steps when it fails because it is too long.

    With ``max_halvings = k`` a step that fails because it is too long — its
    constraint solve raises :class:`~openmm_hshake.errors.ConvergenceError`
    (no convergence, or divergence), or
    :class:`~openmm_hshake.errors.ConstraintGeometryError` because the step
    made the linearisation singular, or the step would put a bead below the
    wall (:class:`~openmm_hshake.errors.WallPenetrationError`, when ``x0``
    itself is above it), or ``check`` finds it unstable
    (:class:`~openmm_hshake.errors.InstabilityError`) — is replaced by two
    steps of δt/2, recursively down to δt/2^k; the error is raised only when
    the smallest sub-step fails too.  Off (k = 0) by default.

    Parameters
    ----------
    min_halvings : int
        Start with sub-steps of δt/2^m, m = ``min_halvings`` ≤ k, without
        trying the longer ones (the integrator passes what the previous step
        needed, less one).
    check, energy0
        As :func:`step`.

    Returns
    -------
    x : (n, 3) ndarray
    report : StepReport
        Of the last sub-step, with ``n_substeps`` and ``halvings`` set, the
        counts (iterations, products, force evaluations, wall time) summed
        over the sub-steps, and the errors that caused them in
        ``substep_reasons``.
    """
    x, report, _ = _advance(x0, force_fn, mobility, constraints, dt, max_halvings, forces0,
                            check, energy0, min_halvings, kw)
    return x, report


def _advance(x0, force_fn, mobility, constraints, dt, max_halvings, forces0, check, energy0,
             min_halvings, kw):
    reason = None
    if min_halvings <= 0:
        try:
            return _step(x0, force_fn, mobility, constraints, dt, forces0=forces0, check=check,
                         energy0=energy0, **kw)
        except WallPenetrationError as exc:
            # a shorter step cannot help when the start is below the wall already
            if max_halvings <= 0 or _below_wall(np.asarray(x0, dtype=np.float64),
                                                 mobility).size:
                raise
            reason = type(exc).__name__
        except _RETRIED as exc:
            if max_halvings <= 0:
                raise
            reason = type(exc).__name__
    start = time.perf_counter()
    x_half, first, f_half = _advance(x0, force_fn, mobility, constraints, 0.5 * dt,
                                     max_halvings - 1, forces0, check, energy0,
                                     min_halvings - 1, kw)
    e_half = first.energy if f_half is not None else None
    x, second, f_end = _advance(x_half, force_fn, mobility, constraints, 0.5 * dt,
                                max_halvings - 1, f_half, check, e_half, min_halvings - 1, kw)
    report = second.merged(first, time.perf_counter() - start)
    if reason is not None:
        report = dataclasses.replace(
            report, substep_reasons=tuple(sorted(set(report.substep_reasons) | {reason})))
    return x, report, f_end


# -- the stable step -----------------------------------------------------------

def estimate_stable_timestep(x0, force_fn, mobility, scheme="euler", max_iterations=20,
                             rtol=0.02, probe=1e-2, seed=0):
    """Largest stable explicit step at x0, from the stiffest force along the mobility.

    A few power iterations on J = μ(x0)·H, H = −∂F/∂x the force's stiffness,
    with Jv ≈ μ(x0)(F(x0 − h v) − F(x0 + h v))/2h (two force evaluations
    and one mobility product each; h = ``probe`` bead radii, a secant
    stiffness over ±h that also sees a force which switches on within h).  The explicit scheme
    is stable for a mode of J with eigenvalue λ > 0 iff λδt ≤
    :func:`stability_limit` (2 for Euler), so the estimate is that limit
    over the largest λ found.  Constraints are left out: they can only
    remove stiff modes, so the estimate errs on the safe side.  It describes
    the current positions: a wall or contact force that is not yet felt is
    not seen.

    Returns
    -------
    StableStepEstimate
        ``timestep`` in the time unit of the mobility (ps), ``inf`` when no
        force is stiff here.
    """
    x0 = np.asarray(x0, dtype=np.float64)
    limit = stability_limit(scheme)
    name = get_scheme(scheme).name
    a = mobility.radius.value_in_unit(units.LENGTH)
    h = probe * a
    rng = np.random.default_rng(seed)
    v = rng.standard_normal(x0.shape)
    v /= np.linalg.norm(v)
    lam, previous, converged, nit = 0.0, None, False, 0
    for nit in range(1, max_iterations + 1):
        try:
            f_minus = np.asarray(force_fn(x0 - h * v), dtype=np.float64)
            f_plus = np.asarray(force_fn(x0 + h * v), dtype=np.float64)
            w = mobility.apply(x0, (f_minus - f_plus) / (2.0 * h))
        except HSHAKEError:
            break
        if not np.isfinite(w).all():
            break
        norm = float(np.linalg.norm(w))
        lam = float(np.vdot(v, w))
        if norm == 0.0:
            lam, converged = 0.0, True
            break
        v = w / norm
        if previous is not None and abs(lam - previous) <= rtol * abs(lam):
            converged = True
            break
        previous = lam
    dt = limit / lam if lam > 0.0 else math.inf
    return StableStepEstimate(timestep=dt, stiffness=lam, scheme=name, stability_limit=limit,
                              nit=nit, converged=converged)


# -- adaptive steps ------------------------------------------------------------

#: Fraction of the estimated stable step that bounds the first adaptive step.
FIRST_STEP_STABILITY = 0.5


def first_adaptive_step(x0, forces0, mobility, error_tolerance, stable_timestep=math.inf):
    """The step an adaptive run tries first: the fastest bead moves √tol · a.

    The local error of a second-order step in a flow that varies on the
    length scale a of a bead is about (|v|δt)²/a, which that makes tol · a.
    Bounded by :data:`FIRST_STEP_STABILITY` of ``stable_timestep``
    (:func:`estimate_stable_timestep`); 1 time unit when nothing moves.
    """
    a = mobility.radius.value_in_unit(units.LENGTH)
    speed = float(np.abs(mobility.apply(x0, forces0)).max(initial=0.0))
    guess = math.sqrt(error_tolerance) * a / speed if speed > 0 else 1.0
    return min(guess, FIRST_STEP_STABILITY * stable_timestep)


def adaptive_step(x0, force_fn, mobility, constraints, dt, error_tolerance, scheme="heun_euler",
                  max_timestep=math.inf, min_timestep=0.0, forces0=None, check=None,
                  energy0=None, max_rejections=60, safety=0.9, until=math.inf, **kw):
    """One accepted step of an embedded pair, with the step size chosen by its error estimate.

    The step δt is tried; its error estimate e (the largest, over the beads,
    distance between the scheme's solution and its embedded lower-order
    one, before the constraint correction) is compared with
    ``error_tolerance`` · a (a the bead radius).  A step with e ≤ tol·a — and
    that passes ``check`` and the constraint solve — is accepted; otherwise
    δt shrinks and the step is tried again.  The next step is
    δt·min(5, max(0.2, ``safety``·(tol·a/e)^(1/(q+1)))), q the embedded order,
    and not longer than the accepted one after a refused try.

    Parameters
    ----------
    dt : float
        The step to try first.
    error_tolerance : float
        Largest local position error of one step, in bead radii.
    scheme : str
        A scheme with ``embedded`` weights (:data:`SCHEMES`:
        ``"heun_euler"``, ``"bogacki_shampine"``).
    max_timestep, min_timestep : float
        Bounds on δt; a step that must shrink below ``min_timestep`` raises
        the error that shrank it.
    until : float
        Time left to a time the run must land on exactly (``stepTo``, a
        sample time): a longer step is cut to it.  When that cut step is
        accepted at the first try, the next step is at least the uncut one,
        since the cut says nothing about the error.

    Returns
    -------
    x : (n, 3) ndarray
    report : StepReport
        Of the accepted step; ``timestep`` is the step taken, ``rejections``
        the tries refused before it.
    dt_next : float
        The step to try next.
    forces1 : ndarray or None
        Forces at ``x`` (with an energy check).
    """
    spec = get_scheme(scheme)
    if not spec.adaptive:
        raise ValueError(f"scheme {spec.name!r} has no embedded error estimate; use one of "
                         f"{[n for n in SCHEME_REGISTRY.names if get_scheme(n).adaptive]}")
    tol = error_tolerance * mobility.radius.value_in_unit(units.LENGTH)
    exponent = 1.0 / (spec.embedded_order + 1)
    dt = untrimmed = min(dt, max_timestep)
    trimmed = until < dt
    if trimmed:
        dt = until
    reasons = set()
    start = time.perf_counter()
    for rejections in range(max_rejections + 1):
        try:
            x, report, f1 = _step(x0, force_fn, mobility, constraints, dt, scheme=scheme,
                                  forces0=forces0, check=check, energy0=energy0, **kw)
        except _RETRIED as exc:
            if dt * 0.5 < min_timestep or rejections == max_rejections:
                raise
            reasons.add(type(exc).__name__)
            dt *= 0.5
            continue
        err = report.error_estimate
        factor = 5.0 if err == 0.0 else min(5.0, max(0.2, safety * (tol / err) ** exponent))
        if rejections:  # a refused try: do not grow the next step (it would be refused too)
            factor = min(factor, 1.0)
        if err <= tol or dt * factor < min_timestep:
            if not err <= tol:
                raise InstabilityError(
                    f"the error estimate {units.format_length(err)} of a step of "
                    f"{_format_time(dt)} exceeds error_tolerance·a = "
                    f"{units.format_length(tol)}, and the step cannot shrink below "
                    f"{_format_time(min_timestep)}")
            report = dataclasses.replace(report, rejections=rejections,
                                         wall_time=time.perf_counter() - start,
                                         substep_reasons=tuple(sorted(reasons)))
            dt_next = min(dt * factor, max_timestep)
            if trimmed and not rejections:
                dt_next = max(dt_next, untrimmed)
            return x, report, dt_next, f1
        reasons.add("error_estimate")
        dt *= factor
    raise InstabilityError(f"{max_rejections} tries of an adaptive step were all refused "
                           f"(last δt {_format_time(dt)})")  # pragma: no cover
