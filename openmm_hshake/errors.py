"""Exceptions and warnings raised by openmm-hshake.

Every concrete error derives from :class:`HSHAKEError` and from the builtin
exception it refines, so ``except ValueError`` keeps working for callers that
do not know this package.  Errors carry the offending indices and residuals as
attributes, not only in their message.
"""

from __future__ import annotations

__all__ = [
    "HSHAKEError",
    "HSHAKEWarning",
    "ConstraintGeometryError",
    "OverlapError",
    "WallPenetrationError",
    "NonFiniteForceError",
    "NonFinitePositionError",
    "UnsupportedForceError",
    "PlatformNotAvailableError",
    "ConvergenceError",
    "InstabilityError",
    "EnergyIncreaseError",
    "DisplacementLimitError",
    "RadiusMismatchError",
    "ConstraintViolationError",
    "TimestepWarning",
    "WallOverlapWarning",
    "UnitsWarning",
    "OverlapWarning",
    "WallMismatchWarning",
]


class HSHAKEError(Exception):
    """Root of every error raised by openmm-hshake."""


class HSHAKEWarning(UserWarning):
    """Root of every warning issued by openmm-hshake."""


class ConstraintGeometryError(HSHAKEError, ValueError):
    """A constraint (or constraint set) is singular, impossible or redundant.

    Attributes
    ----------
    constraint_index : int or None
        Index of the offending constraint in its :class:`ConstraintSet`.
    particle_indices : tuple of int
        Particles of that constraint.
    """

    def __init__(self, message, constraint_index=None, particle_indices=()):
        super().__init__(message)
        self.constraint_index = constraint_index
        self.particle_indices = tuple(int(p) for p in particle_indices)


class OverlapError(HSHAKEError, ValueError):
    """Two beads coincide (or overlap where the model cannot represent it)."""

    def __init__(self, message, particle_indices=(), distance=None):
        super().__init__(message)
        self.particle_indices = tuple(int(p) for p in particle_indices)
        self.distance = distance


class WallPenetrationError(HSHAKEError, ValueError):
    """A bead centre lies below the no-slip wall plane.

    Attributes
    ----------
    particle_indices : tuple of int
        The beads below the wall.
    height : float
        Height of the lowest offending centre above the wall (negative).
    """

    def __init__(self, message, particle_indices=(), height=None):
        super().__init__(message)
        self.particle_indices = tuple(int(p) for p in particle_indices)
        self.height = height


class NonFiniteForceError(HSHAKEError, FloatingPointError):
    """A force (or velocity) computed for the step is NaN or infinite."""

    def __init__(self, message, particle_indices=()):
        super().__init__(message)
        self.particle_indices = tuple(int(p) for p in particle_indices)


class NonFinitePositionError(HSHAKEError, ValueError):
    """Positions handed to a mobility model or solver are NaN or infinite."""

    def __init__(self, message, particle_indices=()):
        super().__init__(message)
        self.particle_indices = tuple(int(p) for p in particle_indices)


class UnsupportedForceError(HSHAKEError, NotImplementedError):
    """The System holds a force the overdamped integrator cannot honour."""

    def __init__(self, message, force_index=None, force_name=None):
        super().__init__(message)
        self.force_index = force_index
        self.force_name = force_name


class PlatformNotAvailableError(HSHAKEError, NotImplementedError):
    """A kernel platform was requested that cannot be loaded here."""


class ConvergenceError(HSHAKEError, RuntimeError):
    """A constraint solve did not converge within its iteration limit.

    Attributes
    ----------
    result : ConstraintSolveResult
        Diagnostics of the failed solve (iterations, residual, worst constraint).
    constraint_index : int
        The constraint holding the largest residual.
    residual : float
        Its relative residual.
    """

    def __init__(self, message, result=None):
        super().__init__(message)
        self.result = result
        self.constraint_index = None if result is None else result.worst_constraint
        self.residual = None if result is None else result.residual
        self.particle_indices = () if result is None else tuple(result.worst_particles)


class InstabilityError(HSHAKEError, ArithmeticError):
    """A step was explicitly unstable, and sub-steps down to the limit did not help.

    The integrator checks every step (:class:`openmm_hshake.dynamics.StabilityCheck`)
    and integrates a failing one as 2, 4, … sub-steps; this error is raised
    only when the smallest allowed sub-step fails too.  The Context is left
    at the state before the step.

    Attributes
    ----------
    step : int or None
        The Context's step count before the offending step.
    """

    def __init__(self, message, step=None):
        super().__init__(message)
        self.step = step


class EnergyIncreaseError(InstabilityError):
    """A step raised the potential energy: the time step is unstable for these forces.

    In overdamped dynamics with conservative forces the exact motion, with or
    without constraints, can only lower the potential energy
    (dE/dt = −Fᵀ P μ F ≤ 0), so a rise beyond the tolerance means the step
    overshot.

    Attributes
    ----------
    energy_before, energy_after : float
        Potential energy (kJ/mol) before and after the offending step.
    step : int
        The Context's step count before the offending step (the state it is
        left in).
    """

    def __init__(self, message, energy_before=None, energy_after=None, step=None):
        super().__init__(message, step)
        self.energy_before = energy_before
        self.energy_after = energy_after


class DisplacementLimitError(InstabilityError):
    """A step moved a bead further than the stability check allows.

    Attributes
    ----------
    particle_indices : tuple of int
        The beads that moved too far.
    displacement : float
        The largest displacement, nm.
    limit : float
        The allowed displacement of that bead, nm.
    """

    def __init__(self, message, particle_indices=(), displacement=None, limit=None, step=None):
        super().__init__(message, step)
        self.particle_indices = tuple(int(p) for p in particle_indices)
        self.displacement = displacement
        self.limit = limit


class RadiusMismatchError(HSHAKEError, ValueError):
    """The mobility's bead radius differs from the radius the System's beads were built with.

    Attributes
    ----------
    mobility_radius, system_radius : float
        The two radii, nm.
    """

    def __init__(self, message, mobility_radius=None, system_radius=None):
        super().__init__(message)
        self.mobility_radius = mobility_radius
        self.system_radius = system_radius


class ConstraintViolationError(ConstraintGeometryError):
    """Positions violate a constraint by far more than the tolerance.

    Raised before a step when positions set on the Context are not on the
    constraint manifold (``integrator.apply_constraints()`` projects them
    there on purpose).

    Attributes
    ----------
    target, value : float
        The constraint's target and its current value (nm for distances,
        radians for angles and torsions).
    residual : float
        The relative violation, as the tolerance measures it.
    """

    def __init__(self, message, constraint_index=None, particle_indices=(), target=None,
                 value=None, residual=None):
        super().__init__(message, constraint_index, particle_indices)
        self.target = target
        self.value = value
        self.residual = residual


class TimestepWarning(HSHAKEWarning):
    """The time step exceeds the estimated stable step, or a step needed sub-steps."""


class WallOverlapWarning(HSHAKEWarning):
    """A bead centre is closer to the wall than its radius: the bead is inside the wall."""


class UnitsWarning(HSHAKEWarning):
    """The numbers suggest a unit mistake (bare floats are MD units: nm, ps, kJ/mol)."""


class OverlapWarning(HSHAKEWarning):
    """Two beads overlap (centre distance below the bead diameter)."""


class WallMismatchWarning(HSHAKEWarning):
    """The System's wall force and the mobility's no-slip wall are not the same wall."""
