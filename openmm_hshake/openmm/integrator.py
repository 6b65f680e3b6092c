"""HSHAKEIntegrator: overdamped Stokesian dynamics with HSHAKE constraints.

The integrator is an :class:`openmm.CustomIntegrator` whose Python
:meth:`~HSHAKEIntegrator.step` does the work: OpenMM computes the forces of
the integration force groups, a mobility model turns them into velocities, an
Euler or RK4 predictor advances the positions and a constraint solver (HSHAKE
by default) corrects them.  It works with :class:`openmm.app.Simulation`
unchanged: ``Simulation.step`` calls the Python method.
"""

from __future__ import annotations

import copy
import gc
import math
import warnings
import weakref

import numpy as np
import openmm
import openmm.unit as u

from .. import constraints as constraints_module
from .. import dynamics, hydro, platforms, units
from ..constraints import geometry, solvers
from ..errors import (ConstraintViolationError, ConvergenceError, InstabilityError,
                      RadiusMismatchError, TimestepWarning, UnitsWarning, UnsupportedForceError,
                      WallMismatchWarning, WallOverlapWarning, WallPenetrationError)
from ..results import RunningStatistics
from . import carriers

__all__ = ["HSHAKEIntegrator", "restore_integrator"]

#: Unit roundoff of single precision (positions in a DCD, forces on GPU/CPU platforms).
_SINGLE = 2.0 ** -24
#: A user's positions may violate a constraint by this many tolerances before
#: the integrator refuses them (plus what rounding to single precision explains).
_VIOLATION_FACTOR = 100.0
#: Default limit of automatic step halving: sub-steps down to δt/2^20.
DEFAULT_STEP_HALVING = 20
#: Default displacement limit of one step, in bead radii.
DEFAULT_DISPLACEMENT_LIMIT = 0.5

# Global variable that marks the integrator; its name is the explanation a
# user sees when the Python class was lost (XML round trip).
LOST_CLASS_MARKER = "HSHAKE_python_class_lost__call_openmm_hshake_restore_integrator"
_POSITION_MIRROR = "hshake_positions"
# Run-time constraints: 6 numbers each (kind, 4 particles, target) in 12
# per-DOF variables, i.e. room for 6 per particle.
_RUNTIME_VARIABLES = 12
_RUNTIME_FIELDS = 6

# The integrator stores its model, scheme, solver and platform by the stable
# codes of their registries (hydro.registry, dynamics, constraints.solvers,
# platforms): a code never changes meaning, so files of older releases restore.
# Model parameters that every release-0.1.0 integrator carried, in this order
# (0 where the model has no such parameter); a new model's other parameters
# follow them as hshake_<name>.
_LEGACY_MODEL_PARAMETERS = ("wall_z", "pair_cutoff", "stresslets")

# Forces whose effect an overdamped, non-Brownian integrator cannot honour.
_REFUSED_FORCES = {
    "CMMotionRemover": "it removes centre-of-mass velocity, which has no meaning in "
                       "overdamped dynamics",
    "AndersenThermostat": "thermostats act on velocities, which overdamped dynamics "
                          "does not have",
    "MonteCarloBarostat": "barostats rescale a periodic box; the mobility models are "
                          "not periodic",
    "MonteCarloAnisotropicBarostat": "barostats rescale a periodic box",
    "MonteCarloMembraneBarostat": "barostats rescale a periodic box",
    "MonteCarloFlexibleBarostat": "barostats rescale a periodic box",
}


class HSHAKEIntegrator(openmm.CustomIntegrator):
    """Overdamped (Stokesian) dynamics with holonomic constraints, Kutteh (2004).

    Parameters
    ----------
    timestep : openmm.unit.Quantity or float
        Time step δt; bare floats are ps.
    mobility : MobilityModel
        Any registered model (:data:`openmm_hshake.hydro.MODELS`):
        :class:`~openmm_hshake.FreeDraining`, :class:`~openmm_hshake.RPY`,
        :class:`~openmm_hshake.RPYWall`, :class:`~openmm_hshake.LubricatedRPY` or
        :class:`~openmm_hshake.LubricatedRPYWall`, built with the beads' radius
        and the fluid viscosity (use Quantities, so that it is in MD units).
    scheme : {"euler", "rk4", "rk4_projected", "heun_euler", "bogacki_shampine"}
        Predictor (:data:`openmm_hshake.dynamics.SCHEMES`): Euler (Eq. 9),
        classic RK4 (Eqs. 10–11), RK4 with every stage projected on the
        constraint tangent space (fourth order; see :mod:`openmm_hshake.dynamics`),
        or the projected embedded pairs of :class:`VariableHSHAKEIntegrator`
        run with a fixed step (second and third order).
    solver : str
        ``"hshake"`` (default), ``"shake_star"``, ``"coupled"``, ``"newton"``,
        ``"direct"``, ``"direct_correction"`` or ``"particle_newton"``
        (:data:`openmm_hshake.constraints.solvers.SOLVERS`).
    tolerance : float
        Relative constraint tolerance χ (|σ| < χ·d² for distances, χ·α for
        angles; absolute χ rad for zero torsions).  Stored as OpenMM's
        constraint tolerance.
    max_iterations : int
        Iteration limit of the constraint solver.
    platform : {"reference", "cpu"} or None
        Kernel platform of the constraint solver (the mobility has its own).
    step_halving : int
        Limit of the automatic sub-steps (default 20): a step that fails
        because it is too long — the stability check below refuses it, its
        constraint solve does not converge (or diverges, or meets a singular
        linearisation), or it would put a bead below the wall — is integrated
        as two half steps, recursively down to δt/2^k with k =
        ``step_halving`` (:func:`openmm_hshake.dynamics.advance`), before the
        error is raised.  Only the sub-steps that fail are split, so a
        transient (a bead launched off a stiff wall) costs a few levels, not
        2^k sub-steps.  The step still advances the time by δt.  The next
        step starts from the sub-steps that the end of this one needed, and
        every 8th step tries one level coarser.  :attr:`last_report` says what happened (``n_substeps``,
        ``halvings``, ``substep_reasons``) and :attr:`statistics` counts it;
        the first sub-stepped step of a run warns once
        (:class:`~openmm_hshake.errors.TimestepWarning`) with the estimated
        stable step.  0 turns sub-steps off (the behaviour of release 0.1.0).
    energy_tolerance : openmm.unit.Quantity or float or None
        Energy check (on by default): a step must not raise the potential
        energy of the integration force groups by more than this (an energy;
        bare floats are kJ/mol, default 0) plus a bound on its rounding
        error.  Overdamped motion under conservative forces only lowers it
        (every OpenMM Force derives from its energy), so a rise means the
        explicit step overshot.  The energy at the end of a step is read
        with the forces that the next step uses, so the check costs no extra
        force evaluation.  ``None`` turns it off.  A step that fails the
        check is integrated as sub-steps; when the smallest fails too,
        :class:`~openmm_hshake.errors.EnergyIncreaseError` is raised and the
        Context is left at the state before the step.
    displacement_limit : float or None
        Displacement check: no bead may move more than this many bead radii
        in one step (default 0.5), nor towards the wall by more than this
        fraction of its centre's height above it; a step that does is
        integrated as sub-steps
        (:class:`~openmm_hshake.errors.DisplacementLimitError` at the limit).
        ``None`` turns it off.
    strict : bool
        Under a far-field wall model (``RPYWall``), a bead whose centre comes
        closer to the wall than its radius is inside the wall: by default
        the integrator warns once per run
        (:class:`~openmm_hshake.errors.WallOverlapWarning`); ``strict=True``
        raises :class:`~openmm_hshake.errors.WallPenetrationError` instead,
        leaving the Context at the state before the step.

    Notes
    -----
    * Constraints: distance constraints come from ``System.addConstraint``;
      angle and torsion constraints from the carriers written by
      :func:`openmm_hshake.openmm.carriers.add_angle_constraint` and
      :func:`~openmm_hshake.openmm.carriers.add_torsion_constraint`.  Their force
      groups are never evaluated.
    * Precision: the integrator computes in float64 and keeps a float64 copy
      of the positions in the per-DOF variable ``hshake_positions`` when the
      Context's platform stores positions in single precision, so that
      tolerances down to 1e-10 hold whatever platform computes the forces.
    * Velocities are meaningless in overdamped dynamics: the kinetic-energy
      expression is 0 and :meth:`computeSystemTemperature` returns 0 K.
    * Mass-0 particles do not move, as in OpenMM.  They are left out of the
      hydrodynamics entirely: they neither feel nor exert hydrodynamic forces
      (use them for virtual markers, not for obstacles), and they may not take
      part in constraints.
    * The Context is found on the first step (the Python ``Context`` holds a
      reference to its integrator); :meth:`bind` sets it explicitly.
    * Careless input is caught when the integrator binds (its first step),
      and whenever positions are set on the Context: a mobility radius that
      differs from the radius recorded in the System by
      :class:`~openmm_hshake.builders.Scene` raises
      :class:`~openmm_hshake.errors.RadiusMismatchError`; positions that
      violate a constraint by more than 100 tolerances raise
      :class:`~openmm_hshake.errors.ConstraintViolationError`
      (:meth:`apply_constraints` projects them on purpose); a time step
      above the estimated stable step (:meth:`stable_timestep`) warns
      (:class:`~openmm_hshake.errors.TimestepWarning`); numbers that look
      like a unit mistake warn (:class:`~openmm_hshake.errors.UnitsWarning`).
    * Forces are reused: those computed at the end of a step (with its
      energy check) drive the next one, as OpenMM's own integrators reuse
      theirs.  New positions, a changed Context parameter or a loaded State
      make the integrator compute them again.  A Force changed with
      ``updateParametersInContext()`` between steps is not visible to that
      test: call :meth:`invalidate_forces` after it.

    Warnings
    --------
    The Python class is what integrates.  An XML round trip (or
    ``context.getIntegrator()``) gives back a plain ``CustomIntegrator``; its
    first step poisons the positions with NaN, so that its output can never be
    mistaken for a trajectory.  Rebuild the real integrator with
    :func:`restore_integrator`.
    """

    def __init__(self, timestep, mobility, scheme="euler", solver="hshake", tolerance=1e-6,
                 max_iterations=1000, platform=None, step_halving=DEFAULT_STEP_HALVING,
                 runtime_constraints=False, energy_tolerance=0.0,
                 displacement_limit=DEFAULT_DISPLACEMENT_LIMIT, strict=False, _layout=1):
        dt = float(units.to_md(timestep, units.TIME, "timestep"))
        if not (math.isfinite(dt) and dt > 0):
            raise ValueError(f"timestep must be positive and finite, got {timestep!r}")
        if not isinstance(mobility, hydro.MobilityModel):
            raise TypeError(f"mobility must be a MobilityModel instance (one of the registered "
                            f"models {list(hydro.MODELS)}, e.g. RPY(radius, viscosity)), got "
                            f"{type(mobility).__name__}")
        model_code = hydro.get_model(mobility.model).code
        scheme_code = dynamics.get_scheme(scheme).code
        solver_code = solvers.get_solver(solver).code
        if not (tolerance > 0):
            raise ValueError(f"tolerance must be positive, got {tolerance!r}")
        platform_code = platforms.platform_code(platform)
        super().__init__(dt)
        self.setConstraintTolerance(float(tolerance))
        self.setKineticEnergyExpression("0")
        self._mobility = mobility
        self._scheme = scheme
        self._solver = solver
        self._max_iterations = int(max_iterations)
        self._platform = platform
        self._step_halving = int(step_halving)
        if self._step_halving < 0:
            raise ValueError(f"step_halving must be >= 0, got {step_halving!r}")
        if energy_tolerance is None:
            self._energy_tolerance = None
        else:
            self._energy_tolerance = float(units.to_md(energy_tolerance, units.ENERGY,
                                                       "energy_tolerance"))
            if not (math.isfinite(self._energy_tolerance) and self._energy_tolerance >= 0):
                raise ValueError(f"energy_tolerance must be a finite energy >= 0, got "
                                 f"{energy_tolerance!r}")
        if displacement_limit is None:
            self._displacement_limit = None
        else:
            self._displacement_limit = float(displacement_limit)
            if not (math.isfinite(self._displacement_limit) and self._displacement_limit > 0):
                raise ValueError(f"displacement_limit must be a positive number of bead radii "
                                 f"(or None), got {displacement_limit!r}")
        self._strict = bool(strict)
        # Everything needed to rebuild the Python object from XML.
        self.addGlobalVariable(LOST_CLASS_MARKER, 1e308)
        self.addGlobalVariable("hshake_mobility_model", model_code)
        self.addGlobalVariable("hshake_radius", mobility.radius.value_in_unit(units.LENGTH))
        self.addGlobalVariable("hshake_viscosity",
                               mobility.viscosity.value_in_unit(units.VISCOSITY))
        parameters = dict(mobility.serial_parameters())
        for name in _LEGACY_MODEL_PARAMETERS:
            self.addGlobalVariable(f"hshake_{name}", float(parameters.pop(name, 0.0)))
        for name, value in parameters.items():
            self.addGlobalVariable(f"hshake_{name}", float(value))
        self.addGlobalVariable("hshake_scheme", scheme_code)
        self.addGlobalVariable("hshake_solver", solver_code)
        self.addGlobalVariable("hshake_max_iterations", self._max_iterations)
        self.addGlobalVariable("hshake_platform", platform_code)
        self.addGlobalVariable("hshake_step_halving", self._step_halving)
        self.addGlobalVariable("hshake_energy_tolerance",
                               -1.0 if self._energy_tolerance is None else self._energy_tolerance)
        self.addPerDofVariable(_POSITION_MIRROR, 0.0)
        self._runtime_capacity = _RUNTIME_VARIABLES * 3 // _RUNTIME_FIELDS \
            if runtime_constraints else 0
        self._runtime = []
        self.addGlobalVariable("hshake_runtime_count", 0)
        self.addGlobalVariable("hshake_runtime_version", 0)
        if runtime_constraints:
            for k in range(_RUNTIME_VARIABLES):
                self.addPerDofVariable(f"hshake_runtime_{k}", -1.0)
        # Added after release 0.1.0.  An integrator restored from a 0.1.0 file
        # keeps that release's variables (``_layout=0``), so that its
        # checkpoints load; it runs without the new checks, as 0.1.0 did.
        self._layout = int(_layout)
        if self._layout >= 1:
            self.addGlobalVariable("hshake_displacement_limit", -1.0 if self._displacement_limit
                                   is None else self._displacement_limit)
            self.addGlobalVariable("hshake_strict", float(self._strict))
            self.addGlobalVariable("hshake_substep_hint", 0)
        elif displacement_limit is not None or strict:
            raise ValueError("an integrator with the variables of release 0.1.0 has no "
                             "displacement limit or strict mode")
        self._substep_hint = 0
        # Only a plain copy ever runs this: inf − inf poisons the positions.
        m = LOST_CLASS_MARKER
        self.addComputePerDof("x", f"x + {m}*{m} - {m}*{m}")
        self._context_ref = None
        self._scene = None
        self.last_report = None
        self.statistics = RunningStatistics()
        self.stable_step_estimate = None

    # -- OpenMM-style accessors ------------------------------------------
    @property
    def mobility(self):
        """The mobility model."""
        return self._mobility

    @property
    def scheme(self):
        return self._scheme

    @property
    def solver(self):
        return self._solver

    @property
    def max_iterations(self):
        return self._max_iterations

    def computeSystemTemperature(self):
        """0 K: overdamped, non-Brownian dynamics has no kinetic temperature."""
        return 0.0 * u.kelvin

    def reset_statistics(self):
        """Reset the running averages of :attr:`statistics`."""
        self.statistics.reset()

    # -- copying and pickling ---------------------------------------------
    def _init_args(self):
        return dict(timestep=self.getStepSize(), mobility=self._mobility,
                    scheme=self._scheme, solver=self._solver,
                    tolerance=self.getConstraintTolerance(),
                    max_iterations=self._max_iterations, platform=self._platform,
                    step_halving=self._step_halving,
                    runtime_constraints=bool(self._runtime_capacity),
                    energy_tolerance=self._energy_tolerance,
                    displacement_limit=self._displacement_limit, strict=self._strict,
                    _layout=self._layout)

    def __deepcopy__(self, memo):
        args = self._init_args()
        args["mobility"] = copy.deepcopy(self._mobility, memo)
        new = type(self)(**args)
        new.setIntegrationForceGroups(self.getIntegrationForceGroups())
        return new

    def __copy__(self):
        return self.__deepcopy__({})

    def __getstate__(self):
        args = self._init_args()
        args["timestep"] = args["timestep"].value_in_unit(u.picosecond)
        return {"args": args, "groups": int(self.getIntegrationForceGroups())}

    def __setstate__(self, state):
        args = dict(state["args"])
        if "displacement_limit" not in args:  # pickled by release 0.1.0
            args.update(displacement_limit=None, strict=False, _layout=0)
        self.__init__(**args)
        self.setIntegrationForceGroups(state["groups"])

    # -- binding ------------------------------------------------------------
    def bind(self, context):
        """Use ``context`` (the Context this integrator is bound to)."""
        if getattr(context, "_integrator", None) is not self:
            raise ValueError("this integrator is not the one bound to that Context")
        self._context_ref = weakref.ref(context)
        self._scene = None
        return context

    def _find_context(self):
        context = self._context_ref() if self._context_ref is not None else None
        if context is not None:
            return context
        # openmm.Context keeps a Python reference to its integrator in
        # ``_integrator``; find the Context holding this one.
        for holder in gc.get_referrers(self):
            if isinstance(holder, openmm.Context) and \
                    getattr(holder, "_integrator", None) is self:
                return self.bind(holder)
            if isinstance(holder, dict) and holder.get("_integrator") is self:
                for owner in gc.get_referrers(holder):
                    if isinstance(owner, openmm.Context) and owner.__dict__ is holder:
                        return self.bind(owner)
        raise RuntimeError("HSHAKEIntegrator is not bound to a Context; create a Context "
                           "(or Simulation) with it first, or call integrator.bind(context)")

    def _bind_scene(self, context):
        system = context.getSystem()
        for k in range(system.getNumForces()):
            force = system.getForce(k)
            name = type(force).__name__
            if name in _REFUSED_FORCES:
                raise UnsupportedForceError(
                    f"force {k} ({name}) is not supported by HSHAKEIntegrator: "
                    f"{_REFUSED_FORCES[name]}. Remove it from the System "
                    f"(system.removeForce({k})).", force_index=k, force_name=name)
        if system.usesPeriodicBoundaryConditions():
            raise UnsupportedForceError(
                "the System uses periodic boundary conditions, but the mobility models are "
                "for unbounded fluid or a single wall; use non-periodic forces "
                "(e.g. NoCutoff / CutoffNonPeriodic)")
        n = system.getNumParticles()
        masses = np.array([system.getParticleMass(i).value_in_unit(u.dalton) for i in range(n)])
        mobile = np.flatnonzero(masses > 0)
        carrier_groups = set(carriers.carrier_force_groups(system))
        mask = self.getIntegrationForceGroups()
        groups = {g for g in range(32) if (mask >> g) & 1} - carrier_groups
        platform_name = context.getPlatform().getName()
        mirror = platform_name not in ("Reference", "CPU")
        double = platform_name == "Reference" or any(
            context.getPlatform().getPropertyValue(context, name) == "double"
            for name in context.getPlatform().getPropertyNames() if name == "Precision")
        self._check_radius(system)
        self._scene = {
            "n": n, "mobile": mobile, "all_mobile": len(mobile) == n,
            "system_constraints": list(carriers.constraints_from_system(system)),
            "groups": groups, "mirror": mirror, "last_written": None, "last_x": None,
            "runtime_version": None, "cache": None,
            "roundoff": 2.0 ** -53 if double else _SINGLE,
            "warned": set(), "first_step": True,
            "radius": self._mobility.radius.value_in_unit(units.LENGTH),
            "parameters": [name for name in context.getParameters()
                           if not (name.startswith("hshake_") and name.endswith("_carrier"))]}
        try:
            return self._bind_positions(context)
        except BaseException:
            self._scene = None  # a failed bind leaves nothing half-bound: the next step binds
            raise

    def _bind_positions(self, context):
        """The part of binding that reads the positions (and may refuse them)."""
        scene = self._scene
        mobile = scene["mobile"]
        if self._runtime_capacity:
            self._load_runtime_constraints()
        x = np.asarray(context.getState(getPositions=True).getPositions(asNumpy=True)
                       .value_in_unit(u.nanometer))
        if scene["n"] > 1 and not x.any():
            raise ValueError("the Context's positions have not been set (every particle is at "
                             "the origin): call context.setPositions(scene.positions) before "
                             "the first step")
        scene["constraints"] = self._constraint_set(x)
        self._check_units(x[mobile])
        self._check_walls(context.getSystem())
        self._check_timestep(context, x)
        return scene

    # -- careless input ---------------------------------------------------------
    def _check_radius(self, system):
        radii = carriers.bead_radii_from_system(system)
        if radii is None:
            return
        a = self._mobility.radius.value_in_unit(units.LENGTH)
        bad = np.flatnonzero(np.isfinite(radii) & ~np.isclose(radii, a, rtol=1e-6, atol=0.0))
        if bad.size:
            k = int(bad[0])
            raise RadiusMismatchError(
                f"the mobility's bead radius is {units.format_length(a)}, but particle {k} "
                f"(and {bad.size - 1} more) was built with radius "
                f"{units.format_length(radii[k])}: build the mobility with the Scene's "
                "bead_radius (bare floats are nm)" if bad.size > 1 else
                f"the mobility's bead radius is {units.format_length(a)}, but particle {k} "
                f"was built with radius {units.format_length(radii[k])}: build the mobility "
                "with the Scene's bead_radius (bare floats are nm)", a, float(radii[k]))

    def _warn_once(self, key, message, category):
        warned = self._scene["warned"]
        if key not in warned:
            warned.add(key)
            warnings.warn(message, category, stacklevel=4)

    def _check_units(self, x):
        eta = self._mobility.viscosity.value_in_unit(units.VISCOSITY)
        if eta < 1.0:  # 1.66e-6 Pa·s: below every gas (air 1.8e-5 Pa·s)
            pa_s = (eta * units.VISCOSITY / u.AVOGADRO_CONSTANT_NA).value_in_unit(
                u.pascal * u.second)
            self._warn_once(
                "viscosity", f"the mobility's viscosity is {eta:.4g} kJ/mol·ps/nm³ = "
                f"{pa_s:.3g} Pa·s, below that of any fluid (water: 1e-3 Pa·s = 602 "
                "kJ/mol·ps/nm³): bare floats are MD units; give the viscosity as a Quantity "
                "(e.g. 1e-3*u.pascal*u.second)", UnitsWarning)
        a = self._mobility.radius.value_in_unit(units.LENGTH)
        if len(x) > 1 and a < 1.0:
            span = float(np.ptp(x, axis=0).max())
            if span > 1000.0:
                self._warn_once(
                    "units", f"the mobility's bead radius is {units.format_length(a)} but the "
                    f"positions span {units.format_length(span)}: bare floats are MD units "
                    "(nm, ps, kJ/mol); give the radius as a Quantity (e.g. 0.5*u.micrometer)",
                    UnitsWarning)

    def _check_walls(self, system):
        """Warn when a Scene's wall force and the mobility's wall are not the same wall."""
        from ..builders.scene import WALL_FORCE_NAMES  # (builders import this package)

        a = self._scene["radius"]
        mobility = self._mobility
        for k in range(system.getNumForces()):
            force = system.getForce(k)
            if force.getName() not in WALL_FORCE_NAMES or force.getNumParticles() == 0:
                continue
            plane = force.getParticleParameters(0)[1][0] - a  # z0 minus the default contact
            if isinstance(mobility, hydro.FreeDraining):
                return  # no hydrodynamic interactions: a wall has nothing to change
            if not getattr(mobility, "has_wall", False):
                self._warn_once(
                    "wall", f"the System has a wall force ({force.getName()}, force {k}) "
                    f"at about z = {units.format_length(plane)}, but the mobility "
                    f"{type(mobility).__name__} has no wall, so the hydrodynamics ignore "
                    f"it: use RPYWall(..., wall_z={plane * 1e-3:.4g}*u.micrometer) (or "
                    "LubricatedRPYWall)", WallMismatchWarning)
                return
            wall_z = mobility.wall_z.value_in_unit(units.LENGTH)
            if abs(plane - wall_z) > a:
                self._warn_once(
                    "wall", f"the System's wall force ({force.getName()}, force {k}) acts "
                    f"at about z = {units.format_length(plane)}, but the mobility's "
                    f"no-slip wall is at z = {units.format_length(wall_z)}: give both the "
                    "same wall_z", WallMismatchWarning)
                return

    def _check_positions(self, x_all):
        """Checks of positions the user set: constraints satisfied, beads outside the wall."""
        scene = self._scene
        cs = scene["constraints"]
        x = x_all[scene["mobile"]]
        if len(cs):
            residuals = cs.residuals(x)
            a = self._mobility.radius.value_in_unit(units.LENGTH)
            limit = (_VIOLATION_FACTOR * self.getConstraintTolerance()
                     + 64.0 * _SINGLE * float(np.abs(x).max()) / a)
            k = int(np.argmax(residuals))
            if residuals[k] > limit:
                self._raise_violation(cs, x, k, residuals[k], limit)
        self._check_inside_wall(x)

    def _raise_violation(self, cs, x, k, residual, limit):
        c = cs[k]
        particles = tuple(int(self._scene["mobile"][p]) for p in c.particles)
        if c.kind == "distance":
            value = float(np.linalg.norm(x[c.particles[0]] - x[c.particles[1]]))
            what = (f"target {units.format_length(c.target)}, current distance "
                    f"{units.format_length(value)} ({100 * (value / c.target - 1):+.3g} %)")
        else:
            measure = geometry.bond_angle if c.kind == "angle" else geometry.dihedral
            value = float(measure(x, *c.particles))
            what = (f"target {math.degrees(c.target):.6g}°, current angle "
                    f"{math.degrees(value):.6g}°")
        raise ConstraintViolationError(
            f"the positions violate constraint {k} ({c.kind} "
            f"{'-'.join(str(p) for p in particles)}): {what}; its relative residual "
            f"{residual:.3g} ({'|r² − d²|/d²' if c.kind == 'distance' else '|θ − α|/α'}, "
            "as the tolerance measures it) exceeds the "
            f"{limit:.3g} allowed (100 × the tolerance, plus what rounding the positions to "
            "single precision explains). Set positions that satisfy the constraints, or call "
            "integrator.apply_constraints() to project them", k, particles, c.target, value,
            float(residual))

    def _check_inside_wall(self, x):
        mobility = self._mobility
        if not getattr(mobility, "has_wall", False) or mobility.wall_contact_height is not None:
            return
        a = mobility.radius.value_in_unit(units.LENGTH)
        heights = x[:, 2] - mobility.wall_z.value_in_unit(units.LENGTH)
        inside = np.flatnonzero(heights < a)
        if not inside.size:
            return
        k = int(inside[np.argmin(heights[inside])])
        bead = int(self._scene["mobile"][k])
        message = (f"bead {bead}'s centre is {units.format_length(heights[k])} above the wall, "
                   f"less than its radius {units.format_length(a)}: the bead is inside the "
                   "wall, which is not physical (RPYWall regularises the mobility there)"
                   + (f"; {inside.size - 1} more beads are inside it too"
                      if inside.size > 1 else ""))
        fix = ("add a wall repulsion (Scene.add_double_layer_wall or "
               "Scene.add_wall_repulsion), or start the beads at least a radius above the wall")
        if self._strict:
            raise WallPenetrationError(f"{message} (strict=True): {fix}", inside,
                                       float(heights[k]))
        self._warn_once("inside_wall", f"{message}; {fix}, or pass strict=True to raise. This "
                        "warning is given once per run: later beads inside the wall are not "
                        "reported", WallOverlapWarning)

    def _check_timestep(self, context, x_all):
        estimate = self._estimate(context, x_all, max_iterations=10)
        dt = self.getStepSize().value_in_unit(u.picosecond)
        if dt > estimate.timestep:
            self._warn_once(
                "timestep", f"the time step {dt / dynamics.PS_PER_S:.4g} s exceeds the "
                f"estimated stable {self._scheme} step {estimate.seconds:.3g} s of this scene "
                "at its current positions: steps will be integrated as sub-steps (at extra "
                f"cost). Use timestep <= {estimate.seconds:.3g} s, or soften the stiffest "
                "force (for a wall, Scene.add_double_layer_wall)", TimestepWarning)

    def _constraint_set(self, x, runtime=None):
        """The ConstraintSet the step enforces: System's plus run-time ones, validated.

        Indices are mapped onto the mobile (mass > 0) particles.  Impossible or
        redundant sets raise :class:`ConstraintGeometryError` here, before
        any step uses them.
        """
        scene = self._scene
        items = scene["system_constraints"] + list(
            self._runtime if runtime is None else runtime)
        mobile = scene["mobile"]
        involved = sorted({p for c in items for p in c.particles})
        massless = np.setdiff1d(involved, mobile)
        if len(massless):
            raise UnsupportedForceError(
                f"particle(s) {massless[:10].tolist()} have mass 0 but take part in "
                "constraints; massless particles cannot be constrained")
        if not scene["all_mobile"]:
            remap = -np.ones(scene["n"], dtype=np.int64)
            remap[mobile] = np.arange(len(mobile))
            items = [type(c)(*(int(remap[p]) for p in c.particles), c.target) for c in items]
        cs = constraints_module.ConstraintSet(items, len(mobile))
        if len(cs):
            cs.validate(x[mobile])
        return cs

    # -- constraints that appear during the run (type-(2) simulations) ------
    @property
    def constraints(self):
        """The ConstraintSet in force: the System's plus those added at run time.

        Indices refer to the System's particles.
        """
        scene = self._scene or self._bind_scene(self._find_context())
        return constraints_module.ConstraintSet(
            scene["system_constraints"] + list(self._runtime), scene["n"])

    @property
    def runtime_constraints(self):
        """The constraints added with :meth:`add_constraints`, in order."""
        return tuple(self._runtime)

    def add_constraints(self, constraints):
        """Enforce more constraints from the next step on (aggregation, Sec. III).

        Parameters
        ----------
        constraints : sequence of DistanceConstraint, AngleConstraint, TorsionConstraint
            In the System's particle indices, with their targets.

        Raises
        ------
        ConstraintGeometryError
            If the enlarged set would be impossible or redundant at the
            current positions; nothing is changed then.

        Notes
        -----
        Needs ``runtime_constraints=True`` at construction: the added
        constraints are stored in per-DOF variables of the integrator, so
        checkpoints and States carry them (a checkpoint taken before a
        bonding event restores the constraint set of that time).
        """
        self._set_runtime(list(self._runtime) + list(constraints))

    def remove_constraints(self, indices):
        """Stop enforcing the run-time constraints at ``indices`` (of :attr:`runtime_constraints`)."""
        drop = {int(k) for k in indices}
        if drop - set(range(len(self._runtime))):
            raise IndexError(f"run-time constraint indices must lie in [0, {len(self._runtime)})")
        self._set_runtime([c for k, c in enumerate(self._runtime) if k not in drop])

    def _set_runtime(self, runtime):
        if not self._runtime_capacity:
            raise ValueError("this integrator was built without runtime_constraints=True, so it "
                             "cannot change its constraint set during the run")
        context = self._find_context()
        if self._scene is None:
            self._bind_scene(context)
        n = self._scene["n"]
        if len(runtime) > self._runtime_capacity * n:
            raise ValueError(f"at most {self._runtime_capacity * n} run-time constraints fit "
                             f"in this integrator's storage, {len(runtime)} requested")
        x = context.getState(getPositions=True).getPositions(asNumpy=True)
        cs = self._constraint_set(np.asarray(x.value_in_unit(u.nanometer)), runtime)
        self._runtime = list(runtime)
        self._scene["constraints"] = cs
        self._store_runtime_constraints()

    def _store_runtime_constraints(self):
        n = self._scene["n"]
        buffer = np.full((_RUNTIME_VARIABLES, n, 3), 0.0).reshape(-1)
        rows = np.full((len(self._runtime), _RUNTIME_FIELDS), -1.0)
        for r, c in enumerate(self._runtime):
            rows[r, 0] = c.kind_code
            rows[r, 1:1 + len(c.particles)] = c.particles
            rows[r, 5] = c.target
        buffer[:rows.size] = rows.ravel()
        for k, block in enumerate(buffer.reshape(_RUNTIME_VARIABLES, n, 3)):
            self.setPerDofVariableByName(f"hshake_runtime_{k}", [openmm.Vec3(*v) for v in block])
        version = self.getGlobalVariableByName("hshake_runtime_version") + 1
        self.setGlobalVariableByName("hshake_runtime_version", version)
        self.setGlobalVariableByName("hshake_runtime_count", len(self._runtime))
        self._scene["runtime_version"] = version

    def _load_runtime_constraints(self):
        """Read the run-time constraints back (after loadCheckpoint / loadState)."""
        count = int(self.getGlobalVariableByName("hshake_runtime_count"))
        rows = np.concatenate([
            np.array([list(v) for v in self.getPerDofVariableByName(f"hshake_runtime_{k}")])
            .reshape(-1) for k in range(_RUNTIME_VARIABLES)])[:count * _RUNTIME_FIELDS]
        kinds = (constraints_module.DistanceConstraint, constraints_module.AngleConstraint,
                 constraints_module.TorsionConstraint)
        runtime = []
        for row in rows.reshape(count, _RUNTIME_FIELDS):
            cls = kinds[int(row[0])]
            runtime.append(cls(*(int(p) for p in row[1:2 + cls.kind_code + 1]), float(row[5])))
        self._runtime = runtime
        self._scene["runtime_version"] = self.getGlobalVariableByName("hshake_runtime_version")

    def _sync_runtime_constraints(self, context):
        if not self._runtime_capacity:
            return
        version = self.getGlobalVariableByName("hshake_runtime_version")
        if version != self._scene["runtime_version"]:  # a checkpoint or State was loaded
            self._load_runtime_constraints()
            x = context.getState(getPositions=True).getPositions(asNumpy=True)
            self._scene["constraints"] = self._constraint_set(
                np.asarray(x.value_in_unit(u.nanometer)))

    # -- positions with full precision ------------------------------------
    def _positions(self, context, state):
        """Float64 positions and whether they are the ones this integrator wrote last."""
        scene = self._scene
        p = state.getPositions(asNumpy=True).value_in_unit(u.nanometer)
        p = np.array(p, dtype=np.float64)
        ours = scene["last_written"] is not None and np.array_equal(p, scene["last_written"])
        if not scene["mirror"]:
            return p, ours
        if ours:
            return scene["last_x"].copy(), True
        mirror = np.array([list(v) for v in self.getPerDofVariableByName(_POSITION_MIRROR)])
        if mirror.shape == p.shape and np.allclose(mirror, p, rtol=1e-6, atol=1e-6):
            return mirror, False  # restored from a checkpoint or State
        return p, False  # the user set new positions

    def _write_positions(self, context, x, already_set=False):
        """Put x in the Context (``already_set``: the last force evaluation did)."""
        scene = self._scene
        if not already_set:
            context.setPositions(x)
        if scene["mirror"]:
            self.setPerDofVariableByName(_POSITION_MIRROR, [openmm.Vec3(*r) for r in x])
        scene["last_written"] = np.array(
            context.getState(getPositions=True).getPositions(asNumpy=True)
            .value_in_unit(u.nanometer)) if scene["mirror"] else np.array(x, dtype=np.float64)
        scene["last_x"] = x.copy()

    def _forces(self, context):
        state = context.getState(getForces=True, groups=self._scene["groups"])
        return np.array(state.getForces(asNumpy=True).value_in_unit(units.FORCE))

    def _forces_and_energy(self, context):
        state = context.getState(getForces=True, getEnergy=True, groups=self._scene["groups"])
        return (np.array(state.getForces(asNumpy=True).value_in_unit(units.FORCE)),
                state.getPotentialEnergy().value_in_unit(units.ENERGY))

    def invalidate_forces(self):
        """Compute the forces again at the next step (after ``updateParametersInContext``)."""
        if self._scene is not None:
            self._scene["cache"] = None

    def _evaluators(self, context, x_all):
        """force_fn(x) and energy_fn(x) on the mobile particles, and the record of the last
        energy evaluation (full forces), from which the next step's forces are taken."""
        scene = self._scene
        mobile = scene["mobile"]
        record = {}
        if scene["all_mobile"]:
            def full(x):
                return x
        else:
            def full(x):
                out = x_all.copy()
                out[mobile] = x
                return out

        def force_fn(x):
            context.setPositions(full(x))
            f = self._forces(context)
            return f if scene["all_mobile"] else f[mobile]

        def energy_fn(x):
            context.setPositions(full(x))
            f, e = self._forces_and_energy(context)
            record.update(x=x, forces=f, energy=e)
            return (f if scene["all_mobile"] else f[mobile]), e

        return force_fn, energy_fn, record

    # -- the stable step -------------------------------------------------------
    def stable_timestep(self, context=None, max_iterations=20):
        """Estimate the largest stable step of this integrator's scheme at the current positions.

        A few power iterations on μ·(−∂F/∂x) with force differences
        (:func:`openmm_hshake.dynamics.estimate_stable_timestep`): the
        stiffest force, along the mobility, sets the step.  The Context is
        left as it was.  Forces not yet felt (a wall the beads have not
        reached) are not seen.  The full result is kept in
        :attr:`stable_step_estimate`.

        Returns
        -------
        openmm.unit.Quantity
            In ps (``inf`` ps when no force is stiff); ``.value_in_unit(u.second)``
            for seconds.
        """
        context = self._find_context() if context is None else self.bind(context)
        if self._scene is None:
            self._bind_scene(context)
        state = context.getState(getPositions=True)
        x_all, _ = self._positions(context, state)
        return self._estimate(context, x_all, max_iterations).timestep * u.picosecond

    def _estimate(self, context, x_all, max_iterations):
        scene = self._scene
        force_fn, _, _ = self._evaluators(context, x_all)
        try:
            estimate = dynamics.estimate_stable_timestep(
                x_all[scene["mobile"]], force_fn, self._mobility, self._scheme,
                max_iterations=max_iterations)
        finally:
            context.setPositions(x_all)
            scene["cache"] = None
        self.stable_step_estimate = estimate
        return estimate

    # -- constraints on purpose -------------------------------------------------
    def apply_constraints(self, context=None):
        """Project the Context's positions onto the constraints, in the mobility metric.

        The integrator's solver corrects the positions along μ∇σ (Eq. 12 with
        the current positions as both r' and r(t0)), to the integrator's
        tolerance.  Use it on positions that violate the constraints on
        purpose (a hand-built or perturbed configuration); the integrator
        refuses to step from such positions otherwise.

        Returns
        -------
        ConstraintSolveResult
        """
        context = self._find_context() if context is None else self.bind(context)
        if self._scene is None:
            self._bind_scene(context)
        scene = self._scene
        x_all, _ = self._positions(context, context.getState(getPositions=True))
        mobile = scene["mobile"]
        x = x_all[mobile]
        dt = self.getStepSize().value_in_unit(u.picosecond)
        corrected, result = solvers.solve(x, x, scene["constraints"], self._mobility, dt,
                                          solver=self._solver,
                                          tolerance=self.getConstraintTolerance(),
                                          max_iterations=self._max_iterations,
                                          platform=self._platform)
        new = x_all.copy()
        new[mobile] = corrected
        self._write_positions(context, new)
        scene["cache"] = None
        return result

    # -- the step -----------------------------------------------------------
    def step(self, steps=1):
        """Advance the bound Context by ``steps`` time steps.

        Raises
        ------
        HSHAKEError
            (ConvergenceError, InstabilityError, NonFiniteForceError,
            WallPenetrationError, ConstraintGeometryError, ...) on a failed
            step; the Context is left at the last good state (positions, time
            and step count), whatever the exception (an interrupted step is
            rolled back too).
        """
        context = self._find_context()
        if self._scene is None:
            self._bind_scene(context)
        for _ in range(int(steps)):
            self._one_step(context)

    def _start(self, context):
        """Positions, forces and energy at the start of a step (forces reused when valid)."""
        scene = self._scene
        self._sync_runtime_constraints(context)
        cache = scene["cache"]
        check_energy = self._energy_tolerance is not None
        # with nothing to reuse, positions and forces come in one call
        state = context.getState(getPositions=True) if cache is not None else context.getState(
            getPositions=True, getForces=True, getEnergy=check_energy, groups=scene["groups"])
        x_all, ours = self._positions(context, state)
        if not ours:
            self._check_positions(x_all)
        if cache is not None:
            if ours and cache["parameters"] == self._parameters(context):
                return x_all, cache["forces"], cache["energy"]
            state = context.getState(getForces=True, getEnergy=check_energy,
                                     groups=scene["groups"])
        f_all = np.array(state.getForces(asNumpy=True).value_in_unit(units.FORCE))
        energy = state.getPotentialEnergy().value_in_unit(units.ENERGY) if check_energy \
            else None
        return x_all, f_all, energy

    def _parameters(self, context):
        """The values of the Context's parameters that forces may use (not our carriers'
        markers); a Context never gains parameters after it is made."""
        return tuple(context.getParameter(name) for name in self._scene["parameters"])

    def _check(self, energy_fn):
        if self._energy_tolerance is None and self._displacement_limit is None:
            return None
        return dynamics.StabilityCheck(
            energy_fn=None if self._energy_tolerance is None else energy_fn,
            energy_tolerance=self._energy_tolerance or 0.0,
            roundoff=self._scene["roundoff"], displacement_limit=self._displacement_limit,
            radius=self._scene["radius"])

    def _advance(self, x0, f0, e0, force_fn, check, dt):
        """One step of δt from x0: (positions, report, time advanced in ps)."""
        # Start from the sub-steps the last step needed; every 8th step tries
        # one level coarser, so that the sub-steps end when the stiffness does.
        hint = self._get_hint()
        if self._scene["context_step"] % 8 == 0:
            hint -= 1
        x1, report = dynamics.advance(
            x0, force_fn, self._mobility, self._scene["constraints"], dt,
            max_halvings=self._step_halving, forces0=f0, check=check, energy0=e0,
            min_halvings=min(hint, self._step_halving), scheme=self._scheme,
            solver=self._solver, tolerance=self.getConstraintTolerance(),
            max_iterations=self._max_iterations, platform=self._platform)
        self._set_hint(report.final_halvings)
        return x1, report, dt

    def _get_hint(self):
        if self._layout >= 1:  # carried by checkpoints and States
            return int(self.getGlobalVariableByName("hshake_substep_hint"))
        return 0  # release 0.1.0 always tried the whole step first

    def _set_hint(self, halvings):
        if self._layout >= 1:
            self.setGlobalVariableByName("hshake_substep_hint", halvings)

    def _one_step(self, context):
        scene = self._scene
        x_all, f_all, e0 = self._start(context)
        mobile = scene["mobile"]
        force_fn, energy_fn, record = self._evaluators(context, x_all)
        check = self._check(energy_fn)
        if not scene["all_mobile"]:
            x0, f0 = x_all[mobile], f_all[mobile]
        else:
            x0, f0 = x_all, f_all
        dt = self.getStepSize().value_in_unit(u.picosecond)
        scene["context_step"] = context.getStepCount()
        try:
            x1, report, taken = self._advance(x0, f0, e0, force_fn, check, dt)
            # (dynamics.step has refused any position the mobility's wall forbids)
            self._check_inside_wall(x1)
        except (InstabilityError, ConvergenceError, WallPenetrationError) as exc:
            context.setPositions(x_all)
            scene["cache"] = None
            if self._step_halving == 0 and not isinstance(exc, InstabilityError):
                raise  # (no sub-steps were tried: the error says it all)
            raise self._explain(exc, context, x_all) from exc
        except BaseException:
            # whatever stopped the step (an HSHAKEError, an OpenMM or numpy
            # error, KeyboardInterrupt), the force evaluations have moved the
            # Context to some stage's positions: put the last good ones back
            context.setPositions(x_all)
            scene["cache"] = None
            raise
        if scene["all_mobile"]:
            new = x1
        else:
            new = x_all.copy()
            new[mobile] = x1
        evaluated = bool(record) and (record["x"] is x1 or np.array_equal(record["x"], x1))
        self._write_positions(context, new, already_set=evaluated)
        if evaluated:
            scene["cache"] = {"forces": record["forces"], "energy": record["energy"],
                              "parameters": self._parameters(context)}
        else:
            scene["cache"] = None
        context.setTime(context.getState().getTime() + taken * u.picosecond)
        context.setStepCount(context.getStepCount() + 1)
        self.last_report = report
        self.statistics.add(report)
        self._after_step(context, x_all, new, f0, e0, report)

    def _after_step(self, context, x_all, x_new, f0, e0, report):
        """Warnings that a finished step can give (once per run)."""
        scene = self._scene
        if scene["first_step"]:
            scene["first_step"] = False
            a = self._mobility.radius.value_in_unit(units.LENGTH)
            if report.max_displacement < 1e-9 * a and np.abs(f0).max(initial=0.0) > 0.0:
                self._warn_once(
                    "first_step", f"the first step moved no bead by more than 1e-9 of its "
                    f"radius (at most {units.format_length(report.max_displacement)} in "
                    f"{self.getStepSize().value_in_unit(u.second):.4g} s): check the units. "
                    "Bare floats are MD units (nm, ps, kJ/mol): a timestep of 0.01 is 0.01 ps, "
                    "and a force of 1e-15 is 1e-15 kJ/mol/nm", UnitsWarning)
        if report.halvings and report.substep_reasons and "substeps" not in scene["warned"]:
            self._warn_substeps(context, x_all, x_new, report)
        elif report.n_substeps == 1 and e0 is not None and "overshoot" not in scene["warned"]:
            self._check_overshoot(context, x_all, x_new, f0, e0, report)

    def _stable_step_text(self, context, *positions):
        """The stable-step estimate at the given positions (the smallest), for a message."""
        estimate = min(self._estimate(context, x, max_iterations=10).seconds for x in positions)
        self._write_positions(context, positions[-1])
        if math.isinf(estimate):
            return ("no stiffness is measurable at these positions (a force that switches on "
                    "abruptly, like the edge of Scene.add_wall_repulsion, is not seen)")
        return f"the estimated stable {self._scheme} step there is {estimate:.3g} s"

    def _warn_substeps(self, context, x_all, x_new, report):
        reasons = ", ".join(_REASONS.get(r, r) for r in report.substep_reasons)
        dt = self.getStepSize().value_in_unit(u.second)
        shortest = dt / 2 ** report.halvings
        self._warn_once(
            "substeps", f"step {context.getStepCount() - 1} was integrated as "
            f"{report.n_substeps} sub-steps, the shortest {shortest:.3g} s (δt/"
            f"{2 ** report.halvings}), because {reasons}; "
            f"{self._stable_step_text(context, x_all, x_new)}, δt is {dt:.3g} s. Sub-steps "
            "keep the run stable at extra cost (statistics.halved_steps counts them). The "
            "stiffest force sets the stable step: a softer one (for a wall, "
            "Scene.add_double_layer_wall) allows longer steps; a shorter timestep or "
            "VariableHSHAKEIntegrator only chooses the short steps for you. This warning is "
            "given once per run.", TimestepWarning)

    def _check_overshoot(self, context, x_all, x_new, f0, e0, report):
        """Warn once when a step lost most of its first-order energy decrease.

        For Euler on a mode of stiffness λ the energy falls by (1 − λδt/2) of
        the work F·Δx: less than a quarter of it means λδt > 1.5, a step that
        overshoots the minimum along that mode and zigzags, though it is
        still (barely) stable.
        """
        drop = e0 - report.energy
        if self._scene["all_mobile"]:
            work = float(np.vdot(f0, x_new - x_all))
        else:
            mobile = self._scene["mobile"]
            work = float(np.vdot(f0, x_new[mobile] - x_all[mobile]))
        if work > 0.0 and drop < 0.25 * work and work > 1e-6 * (abs(e0) + abs(report.energy)):
            dt = self.getStepSize().value_in_unit(u.second)
            self._warn_once(
                "overshoot", f"step {context.getStepCount() - 1} lowered the potential energy "
                f"by only {drop / work:.2f} of the work of the forces: the step overshoots "
                "along the stiffest mode, and the motion zigzags from step to step; "
                f"{self._stable_step_text(context, x_all, x_new)}, δt is {dt:.3g} s. Use a "
                "timestep below half the stable step (or VariableHSHAKEIntegrator). This "
                "warning is given once per run.", TimestepWarning)

    def _failure_message(self, n, exc, hint):
        dt = self.getStepSize().value_in_unit(u.second)
        return (f"step {n} (δt = {dt:.4g} s) is unstable even in sub-steps of "
                f"δt/{2 ** self._step_halving}: {exc}{hint}. The Context is back at the "
                f"state before step {n}. Use a shorter timestep, a larger step_halving, "
                "softer forces, or VariableHSHAKEIntegrator")

    def _explain(self, exc, context, x_all):
        """The InstabilityError of a step that sub-steps could not save, with the step and
        the estimated stable step in its message."""
        n = context.getStepCount()
        try:
            estimate = self._estimate(context, x_all, max_iterations=10).seconds
            hint = f"; the estimated stable {self._scheme} step here is {estimate:.3g} s"
        except Exception:  # the explanation must not hide the error
            hint = ""
        message = self._failure_message(n, exc, hint)
        new = copy.copy(exc)
        new.args = (message,)
        new.step = n
        return new


_REASONS = {"EnergyIncreaseError": "the potential energy rose",
            "DisplacementLimitError": "a bead moved further than the displacement limit",
            "ConvergenceError": "the constraint solve did not converge",
            "ConstraintGeometryError": "the constraint linearisation became singular",
            "WallPenetrationError": "a bead would have crossed the wall",
            "error_estimate": "the error estimate exceeded the tolerance"}


def restore_integrator(integrator):
    """Rebuild an :class:`HSHAKEIntegrator` from a plain ``CustomIntegrator``.

    An XML round trip (``XmlSerializer``) or ``context.getIntegrator()``
    returns OpenMM's base class, which has lost the Python ``step``.  The
    parameters were stored as global variables and are read back here.  The
    returned integrator is new: create a new Context with it.
    """
    if isinstance(integrator, HSHAKEIntegrator):
        return integrator
    names = {integrator.getGlobalVariableName(k): integrator.getGlobalVariable(k)
             for k in range(integrator.getNumGlobalVariables())}
    if LOST_CLASS_MARKER not in names:
        raise ValueError("this integrator was not created by HSHAKEIntegrator")
    platform = platforms.platform_from_code(names["hshake_platform"])
    cls = hydro.model_by_code(names["hshake_mobility_model"]).cls
    values = {key[len("hshake_"):]: value for key, value in names.items()
              if key.startswith("hshake_")}
    mobility = cls.from_serial_parameters(names["hshake_radius"], names["hshake_viscosity"],
                                          values)
    common = dict(
        mobility=mobility, scheme=dynamics.scheme_by_code(names["hshake_scheme"]).name,
        solver=solvers.solver_by_code(names["hshake_solver"]).name,
        tolerance=integrator.getConstraintTolerance(),
        max_iterations=int(names["hshake_max_iterations"]), platform=platform,
        energy_tolerance=(None if names.get("hshake_energy_tolerance", -1.0) < 0
                          else names["hshake_energy_tolerance"]),
        displacement_limit=(None if names.get("hshake_displacement_limit", -1.0) < 0
                            else names["hshake_displacement_limit"]),
        strict=bool(names.get("hshake_strict", 0.0)),
        runtime_constraints=any(integrator.getPerDofVariableName(k) == "hshake_runtime_0"
                                for k in range(integrator.getNumPerDofVariables())))
    if "hshake_error_tolerance" in names:
        from .variable import VariableHSHAKEIntegrator

        new = VariableHSHAKEIntegrator(
            names["hshake_error_tolerance"],
            max_step_size=names["hshake_max_step_size"] or None, **common)
        new.setGlobalVariableByName("hshake_next_step", names["hshake_next_step"])
        new.setStepSize(integrator.getStepSize())
    else:
        new = HSHAKEIntegrator(integrator.getStepSize(),
                               step_halving=int(names.get("hshake_step_halving", 0)),
                               _layout=1 if "hshake_substep_hint" in names else 0, **common)
    new.setIntegrationForceGroups(integrator.getIntegrationForceGroups())
    return new
