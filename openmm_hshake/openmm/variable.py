"""VariableHSHAKEIntegrator: overdamped dynamics with constraints and an adaptive time step.

The OpenMM convention of :class:`openmm.VariableLangevinIntegrator`: the
user gives an error tolerance instead of a step; each step's size is chosen
by an embedded Runge–Kutta pair (:func:`openmm_hshake.dynamics.adaptive_step`),
and :meth:`~VariableHSHAKEIntegrator.stepTo` integrates up to a time.
"""

from __future__ import annotations

import math

import openmm.unit as u

from .. import dynamics, units
from .integrator import HSHAKEIntegrator

__all__ = ["VariableHSHAKEIntegrator"]

# Growth per accepted step of the step ceiling set by a refused try.
_CEILING_GROWTH = 1.1



class VariableHSHAKEIntegrator(HSHAKEIntegrator):
    """Overdamped dynamics with HSHAKE constraints and error-controlled time steps.

    Each step is an embedded Runge–Kutta pair whose stages are all projected
    on the constraint tangent space (the direct method's velocities, Sec. II
    of Kutteh 2004), followed by the constraint correction of the chosen
    solver.  The difference between the pair's two solutions estimates the
    local error of the lower-order one; the step is accepted when the
    largest, over the beads, of that distance is at most ``error_tolerance``
    bead radii, and otherwise tried again shorter.  The next step grows or
    shrinks with the error (:func:`openmm_hshake.dynamics.adaptive_step`).
    A step that the stability checks of :class:`HSHAKEIntegrator` refuse
    (energy rise, displacement limit, constraint solve that fails, a bead
    crossing the wall) is tried again at half the length, and the steps
    that follow grow past the one accepted then by at most 10 % per step
    (stiff forces would otherwise make every other try fail).

    Parameters
    ----------
    error_tolerance : float
        Largest local position error of one step, in bead radii: the
        estimated error (distance between the two solutions of the pair,
        before the correction) of every bead's displacement in one step is
        at most ``error_tolerance`` · a.  The integrator advances the
        higher-order solution, so the true local error is usually smaller.
    mobility : MobilityModel
        As :class:`HSHAKEIntegrator`.
    scheme : {"heun_euler", "bogacki_shampine"}
        The embedded pair (:data:`openmm_hshake.dynamics.SCHEMES`): Heun's
        method with embedded Euler (orders 2(1), two force evaluations per
        try) or Bogacki–Shampine (3(2), four).
    solver, tolerance, max_iterations, platform, runtime_constraints, energy_tolerance,
    displacement_limit, strict
        As :class:`HSHAKEIntegrator`.
    max_step_size : openmm.unit.Quantity or float or None
        Upper bound on the step (bare floats are ps); ``None``: none.

    Notes
    -----
    :meth:`getStepSize` returns the size of the most recent step (OpenMM's
    convention for variable-step integrators); the step the next one will
    try is stored in the integrator's global variable ``hshake_next_step``,
    so checkpoints and States continue the same sequence of steps.
    ``step(n)`` takes n accepted steps; :meth:`stepTo` ends exactly at the
    time asked for.
    """

    def __init__(self, error_tolerance, mobility, scheme="heun_euler", solver="hshake",
                 tolerance=1e-6, max_iterations=1000, platform=None, max_step_size=None,
                 runtime_constraints=False, energy_tolerance=0.0,
                 displacement_limit=0.5, strict=False):
        if not dynamics.get_scheme(scheme).adaptive:
            raise ValueError(
                f"scheme {scheme!r} has no embedded error estimate; VariableHSHAKEIntegrator "
                "needs one of "
                f"{[n for n in dynamics.SCHEMES if dynamics.get_scheme(n).adaptive]}")
        if u.is_quantity(error_tolerance):
            raise TypeError("error_tolerance is a plain number of bead radii (e.g. 1e-3), not "
                            f"a Quantity: got {error_tolerance!r}")
        error_tolerance = float(error_tolerance)
        if not (math.isfinite(error_tolerance) and error_tolerance > 0):
            raise ValueError(f"error_tolerance must be a positive number of bead radii, got "
                             f"{error_tolerance!r}")
        max_step = math.inf if max_step_size is None else float(
            units.to_md(max_step_size, units.TIME, "max_step_size"))
        if not max_step > 0:
            raise ValueError(f"max_step_size must be a positive time, got {max_step_size!r}")
        # the CustomIntegrator's step size is the last step taken; 1 ps until then
        super().__init__(1.0, mobility, scheme=scheme, solver=solver, tolerance=tolerance,
                         max_iterations=max_iterations, platform=platform, step_halving=0,
                         runtime_constraints=runtime_constraints,
                         energy_tolerance=energy_tolerance,
                         displacement_limit=displacement_limit, strict=strict)
        self.addGlobalVariable("hshake_error_tolerance", error_tolerance)
        self.addGlobalVariable("hshake_max_step_size", 0.0 if math.isinf(max_step) else max_step)
        self.addGlobalVariable("hshake_next_step", 0.0)
        # the longest step the stability checks let through lately (0: none yet)
        self.addGlobalVariable("hshake_step_ceiling", 0.0)
        self._until = None

    # -- OpenMM's accessors ---------------------------------------------------
    def getErrorTolerance(self):
        """The error tolerance, in bead radii."""
        return self.getGlobalVariableByName("hshake_error_tolerance")

    def setErrorTolerance(self, tolerance):
        """Set the error tolerance, a plain number of bead radii."""
        if u.is_quantity(tolerance):
            raise TypeError("the error tolerance is a plain number of bead radii (e.g. 1e-3), "
                            f"not a Quantity: got {tolerance!r}")
        tolerance = float(tolerance)
        if not (math.isfinite(tolerance) and tolerance > 0):
            raise ValueError(f"error tolerance must be positive, got {tolerance!r}")
        self.setGlobalVariableByName("hshake_error_tolerance", tolerance)

    def getMaximumStepSize(self):
        """The largest step allowed, a Quantity in ps (``inf`` ps: no limit)."""
        value = self.getGlobalVariableByName("hshake_max_step_size")
        return (math.inf if value == 0.0 else value) * u.picosecond

    def setMaximumStepSize(self, size):
        """Bound the step (bare floats are ps); 0 or ``None`` removes the bound."""
        value = 0.0 if size is None else float(units.to_md(size, units.TIME, "size"))
        if not (value >= 0 and math.isfinite(value)):
            raise ValueError(f"maximum step size must be a finite time >= 0, got {size!r}")
        self.setGlobalVariableByName("hshake_max_step_size", value)

    def stepTo(self, time):
        """Advance until the Context's time is ``time`` (bare floats are ps), exactly."""
        target = float(units.to_md(time, units.TIME, "time"))
        context = self._find_context()
        if self._scene is None:
            self._bind_scene(context)
        now = context.getState().getTime().value_in_unit(u.picosecond)
        try:
            while now < target:
                self._until = target
                self._one_step(context)
                now = context.getState().getTime().value_in_unit(u.picosecond)
                if math.isclose(now, target, rel_tol=1e-12):
                    context.setTime(target * u.picosecond)
                    now = target
        finally:
            self._until = None

    # -- copying, pickling ----------------------------------------------------
    def _init_args(self):
        args = super()._init_args()
        for key in ("timestep", "step_halving", "_layout"):
            args.pop(key)
        max_step = self.getMaximumStepSize().value_in_unit(u.picosecond)
        args.update(error_tolerance=self.getErrorTolerance(),
                    max_step_size=None if math.isinf(max_step) else max_step)
        return args

    def __getstate__(self):
        return {"args": self._init_args(), "groups": int(self.getIntegrationForceGroups())}

    def __setstate__(self, state):
        self.__init__(**state["args"])
        self.setIntegrationForceGroups(state["groups"])

    # -- the step -------------------------------------------------------------------
    def _check_timestep(self, context, x_all):
        """At bind: the stable-step estimate bounds the first step."""
        self._estimate(context, x_all, max_iterations=10)

    def _failure_message(self, n, exc, hint):
        return (f"step {n} could not be made stable by shortening it: {exc}{hint}. The "
                f"Context is back at the state before step {n}. Check the forces (a "
                "singular or non-conservative force), or loosen the constraint tolerance")

    def _first_step(self, x0, f0):
        estimate = self.stable_step_estimate
        return dynamics.first_adaptive_step(
            x0, f0, self._mobility, self.getErrorTolerance(),
            math.inf if estimate is None else estimate.timestep)

    def _advance(self, x0, f0, e0, force_fn, check, dt):
        dt_try = self.getGlobalVariableByName("hshake_next_step")
        if dt_try <= 0.0:
            dt_try = self._first_step(x0, f0)
        until = math.inf
        if self._until is not None:  # stepTo: land on that time
            now = self._find_context().getState().getTime().value_in_unit(u.picosecond)
            until = self._until - now
        x1, report, dt_next, _ = dynamics.adaptive_step(
            x0, force_fn, self._mobility, self._scene["constraints"], dt_try,
            self.getErrorTolerance(), scheme=self._scheme,
            max_timestep=self.getMaximumStepSize().value_in_unit(u.picosecond),
            forces0=f0, check=check, energy0=e0, until=until, solver=self._solver,
            tolerance=self.getConstraintTolerance(), max_iterations=self._max_iterations,
            platform=self._platform)
        taken = report.timestep
        # Stiff forces: the error estimate lets the step grow past the stable
        # step, where the checks refuse it.  Remember the longest step they
        # let through, and grow past it only slowly.
        ceiling = self.getGlobalVariableByName("hshake_step_ceiling")
        if any(r != "error_estimate" for r in report.substep_reasons):
            ceiling = taken
        elif ceiling > 0.0:
            ceiling *= _CEILING_GROWTH
        if ceiling > 0.0:
            dt_next = min(dt_next, ceiling)
        self.setGlobalVariableByName("hshake_step_ceiling", ceiling)
        self.setGlobalVariableByName("hshake_next_step", dt_next)
        self.setStepSize(taken * u.picosecond)
        return x1, report, taken
