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
import weakref

import numpy as np
import openmm
import openmm.unit as u

from .. import constraints as constraints_module
from .. import dynamics, hydro, platforms, units
from ..constraints import solvers
from ..errors import EnergyIncreaseError, UnsupportedForceError
from ..results import RunningStatistics
from . import carriers

__all__ = ["HSHAKEIntegrator", "restore_integrator"]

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
    scheme : {"euler", "rk4", "rk4_projected"}
        Predictor (:data:`openmm_hshake.dynamics.SCHEMES`): Euler (Eq. 9),
        classic RK4 (Eqs. 10–11), or RK4 with every stage projected on the
        constraint tangent space (fourth order; see :mod:`openmm_hshake.dynamics`).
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
        Automatic step halving: a step whose constraint solve does not
        converge (or diverges, or meets a singular linearisation), or that
        would put a bead below the wall, is retried as two half steps, down
        to δt/2^k with k = ``step_halving`` (:func:`openmm_hshake.dynamics.advance`).
        0 (default) turns it off; when it happens the step's
        :class:`~openmm_hshake.results.StepReport` says so (``halvings``,
        ``n_substeps``) and :attr:`statistics` counts it.
    energy_tolerance : openmm.unit.Quantity or float or None
        Stability check (off by default): the potential energy of the
        integration force groups must not rise from one step to the next by
        more than this (an energy; bare floats are kJ/mol) plus 1e-12 of its
        magnitude.  Overdamped motion under conservative forces only lowers
        it, so a rise means the step overshot.  The check reads the energy
        with the forces at the start of the next step (no extra force
        evaluation); on a rise it puts the Context back to the state before
        the offending step and raises
        :class:`~openmm_hshake.errors.EnergyIncreaseError`.  Do not use it
        with non-conservative forces.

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

    Warnings
    --------
    The Python class is what integrates.  An XML round trip (or
    ``context.getIntegrator()``) gives back a plain ``CustomIntegrator``; its
    first step poisons the positions with NaN, so that its output can never be
    mistaken for a trajectory.  Rebuild the real integrator with
    :func:`restore_integrator`.
    """

    def __init__(self, timestep, mobility, scheme="euler", solver="hshake", tolerance=1e-6,
                 max_iterations=1000, platform=None, step_halving=0,
                 runtime_constraints=False, energy_tolerance=None):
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
        # Only a plain copy ever runs this: inf − inf poisons the positions.
        m = LOST_CLASS_MARKER
        self.addComputePerDof("x", f"x + {m}*{m} - {m}*{m}")
        self._context_ref = None
        self._scene = None
        self.last_report = None
        self.statistics = RunningStatistics()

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
                    energy_tolerance=self._energy_tolerance)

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
        self.__init__(**state["args"])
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
        mirror = context.getPlatform().getName() not in ("Reference", "CPU")
        self._scene = {"n": n, "mobile": mobile, "all_mobile": len(mobile) == n,
                       "system_constraints": list(carriers.constraints_from_system(
                           system)),
                       "groups": groups, "mirror": mirror, "last_written": None,
                       "last_x": None, "runtime_version": None}
        if self._runtime_capacity:
            self._load_runtime_constraints()
        x = context.getState(getPositions=True).getPositions(asNumpy=True)
        self._scene["constraints"] = self._constraint_set(
            np.asarray(x.value_in_unit(u.nanometer)))
        return self._scene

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
        scene = self._scene
        p = state.getPositions(asNumpy=True).value_in_unit(u.nanometer)
        p = np.array(p, dtype=np.float64)
        if not scene["mirror"]:
            return p
        if scene["last_written"] is not None and np.array_equal(p, scene["last_written"]):
            return scene["last_x"].copy()
        mirror = np.array([list(v) for v in self.getPerDofVariableByName(_POSITION_MIRROR)])
        if mirror.shape == p.shape and np.allclose(mirror, p, rtol=1e-6, atol=1e-6):
            return mirror  # restored from a checkpoint or State
        return p  # the user set new positions

    def _write_positions(self, context, x):
        scene = self._scene
        context.setPositions(x)
        if scene["mirror"]:
            self.setPerDofVariableByName(_POSITION_MIRROR, [openmm.Vec3(*r) for r in x])
            scene["last_written"] = np.array(
                context.getState(getPositions=True).getPositions(asNumpy=True)
                .value_in_unit(u.nanometer))
            scene["last_x"] = x.copy()

    def _forces(self, context):
        state = context.getState(getForces=True, groups=self._scene["groups"])
        return np.array(state.getForces(asNumpy=True).value_in_unit(units.FORCE))

    # -- the step -----------------------------------------------------------
    def step(self, steps=1):
        """Advance the bound Context by ``steps`` time steps.

        Raises
        ------
        HSHAKEError
            (ConvergenceError, NonFiniteForceError, WallPenetrationError,
            ConstraintGeometryError, ...) on a failed step; the Context is left
            at the last good state (positions, time and step count), whatever
            the exception (an interrupted step is rolled back too).
        """
        context = self._find_context()
        if self._scene is None:
            self._bind_scene(context)
        for _ in range(int(steps)):
            self._one_step(context)

    def _one_step(self, context):
        scene = self._scene
        self._sync_runtime_constraints(context)
        check_energy = self._energy_tolerance is not None
        state = context.getState(getPositions=True, getForces=True, getEnergy=check_energy,
                                 groups=scene["groups"])
        x_all = self._positions(context, state)
        f_all = np.array(state.getForces(asNumpy=True).value_in_unit(units.FORCE))
        if check_energy:
            self._check_energy(context, x_all, state)
        mobile = scene["mobile"]
        dt = self.getStepSize().value_in_unit(u.picosecond)

        if scene["all_mobile"]:
            def force_fn(x):
                context.setPositions(x)
                return self._forces(context)
            x0, f0 = x_all, f_all
        else:
            def force_fn(x):
                full = x_all.copy()
                full[mobile] = x
                context.setPositions(full)
                return self._forces(context)[mobile]
            x0, f0 = x_all[mobile], f_all[mobile]
        try:
            x1, report = dynamics.advance(
                x0, force_fn, self._mobility, scene["constraints"], dt,
                max_halvings=self._step_halving, forces0=f0, scheme=self._scheme,
                solver=self._solver, tolerance=self.getConstraintTolerance(),
                max_iterations=self._max_iterations, platform=self._platform)
            # (dynamics.step has refused any position the mobility's wall forbids)
        except BaseException:
            # whatever stopped the step (an HSHAKEError, an OpenMM or numpy
            # error, KeyboardInterrupt), the force evaluations have moved the
            # Context to some stage's positions: put the last good ones back
            context.setPositions(x_all)
            raise
        if scene["all_mobile"]:
            new = x1
        else:
            new = x_all.copy()
            new[mobile] = x1
        self._write_positions(context, new)
        scene["energy_written"] = new if self._energy_tolerance is not None else None
        context.setTime(context.getState().getTime() + self.getStepSize())
        context.setStepCount(context.getStepCount() + 1)
        self.last_report = report
        self.statistics.add(report)

    def _check_energy(self, context, x_all, state):
        """Compare with the energy before the previous step; roll it back on a rise."""
        scene = self._scene
        energy = state.getPotentialEnergy().value_in_unit(units.ENERGY)
        prev = scene.get("energy_prev")
        ours = scene.get("energy_written")
        if prev is not None and ours is not None and np.array_equal(x_all, ours):
            e0, x_prev, t_prev, n_prev = prev
            limit = self._energy_tolerance + 1e-12 * max(abs(e0), abs(energy))
            if not energy - e0 <= limit:  # NaN included
                scene["energy_prev"] = scene["energy_written"] = None
                self._write_positions(context, x_prev)
                context.setTime(t_prev)
                context.setStepCount(n_prev)
                raise EnergyIncreaseError(
                    f"step {n_prev} raised the potential energy from {e0:.10g} to "
                    f"{energy:.10g} kJ/mol (by {energy - e0:.3g}, tolerance {limit:.3g}): "
                    "overdamped motion under conservative forces only lowers it, so the "
                    "time step is too long for these forces; the Context is back at the "
                    f"state before step {n_prev}", e0, energy, n_prev)
        scene["energy_prev"] = (energy, x_all.copy(), context.getState().getTime(),
                                context.getStepCount())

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
    new = HSHAKEIntegrator(integrator.getStepSize(), mobility,
                           scheme=dynamics.scheme_by_code(names["hshake_scheme"]).name,
                           solver=solvers.solver_by_code(names["hshake_solver"]).name,
                           tolerance=integrator.getConstraintTolerance(),
                           max_iterations=int(names["hshake_max_iterations"]),
                           platform=platform,
                           step_halving=int(names.get("hshake_step_halving", 0)),
                           energy_tolerance=(None if names.get("hshake_energy_tolerance", -1.0)
                                             < 0 else names["hshake_energy_tolerance"]),
                           runtime_constraints=any(
                               integrator.getPerDofVariableName(k) == "hshake_runtime_0"
                               for k in range(integrator.getNumPerDofVariables())))
    new.setIntegrationForceGroups(integrator.getIntegrationForceGroups())
    return new
