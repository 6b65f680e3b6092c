"""The recipes of ``docs/extending.md``, followed for real, in this file only.

* A mobility model, :class:`ScaledDrag` (μ = c/(6πηa)·I, with an extra
  constructor parameter ``scale`` so that ``serial_parameters`` carries
  something), registered under an unused code: the shared verbs, an OpenMM
  Context integrating a rigid dimer with it, and an XML round trip through
  :func:`restore_integrator`.
* A constraint solver, ``test_plain_gauss_seidel`` (a plain Gauss–Seidel
  sweep written here in Python on the platform's value and gradient kernels,
  without stage II), registered under an unused code: ``solve()`` with it
  satisfies the constraints, and the integrator serialises and restores its
  code.
* A predictor scheme, Heun's method (recipe c): second order on a problem with
  an exact solution, and serialised by its code.

All three are unregistered when the module's fixture tears down, so the other
tests see the normal registries.
"""

import numpy as np
import openmm as mm
import openmm.unit as u
import pytest

from openmm_hshake import HSHAKEIntegrator, dynamics, restore_integrator
from openmm_hshake.constraints import ConstraintSet, DistanceConstraint
from openmm_hshake.constraints.solvers import (REGISTRY, Solver, SolveOutcome, register_solver,
                                               solve, unregister_solver)
from openmm_hshake.hydro import MODELS, RPY, MobilityModel, register_model
from openmm_hshake.hydro.registry import unregister_model
from openmm_hshake.results import SolveStatus

from test_model_conformance import (check_apply_matches_matrix, check_matrix_spd,
                                    check_one_sphere_stokes, check_pair_blocks_match_matrix,
                                    check_serial_round_trip)

MODEL_CODE = 9001   # unused by the library: test-only
SOLVER_CODE = 9001
SCHEME_CODE = 9001


# --------------------------------------------------------------------------
# recipe (a): a new mobility model


class ScaledDrag(MobilityModel):
    """Free draining with a scaled drag: μ_ij = δ_ij · scale/(6πηa) (rotation scale/(8πηa³))."""

    model = "test_scaled_drag"
    has_hydrodynamic_interactions = False

    def __init__(self, radius, viscosity, scale=1.0, platform=None):
        super().__init__(radius, viscosity, platform=platform)
        self._scale = float(scale)
        if not self._scale > 0:
            raise ValueError(f"scale must be positive, got {scale!r}")

    @property
    def scale(self):
        return self._scale

    def serial_parameters(self):
        return {**super().serial_parameters(), "scale": self._scale}

    @classmethod
    def serial_kwargs(cls, values):
        return {**super().serial_kwargs(values), "scale": float(values["scale"])}

    # not a kernel model: the verbs scale the free-draining kernels
    def matrix(self, positions, rotation=False):
        x = self._prepare(positions)
        return self._scale * self._platform.mobility_matrix(x, self._a, self._eta,
                                                            "free_draining", bool(rotation))

    def apply(self, positions, forces, torques=None):
        x = self._prepare(positions)
        f = self._vectors(forces, len(x), "forces")
        t = None if torques is None else np.ascontiguousarray(torques, dtype=float).reshape(-1, 3)
        vel, ang = self._platform.mobility_apply(x, self._a, self._eta, "free_draining", f, t)
        return self._scale * vel if t is None else (self._scale * vel, self._scale * ang)

    def pair_blocks(self, positions, pairs):
        x = self._prepare(positions)
        p = np.asarray(pairs, dtype=np.int64).reshape(-1, 2)
        return self._scale * self._platform.mobility_pair_blocks(
            x, self._a, self._eta, "free_draining", np.ascontiguousarray(p[:, 0]),
            np.ascontiguousarray(p[:, 1]))


# --------------------------------------------------------------------------
# recipe (b): a new constraint solver


def plain_gauss_seidel(problem):
    """Stage I only, written out: sweep the constraints, each moving its own particles."""
    x, corr, tol, kernels = problem.x, problem.corr, problem.tol, problem.kernels
    cs = corr.constraints
    g = corr.g_local
    total = np.zeros(len(cs))
    for nit in range(1, problem.max_iterations + 1):
        moved = 0
        for k in range(len(cs)):
            row = slice(k, k + 1)
            args = (cs.kinds[row], cs.indices[row], cs.targets[row])
            sigma = kernels.constraint_values(x, *args)[0]
            if abs(sigma) < tol[k]:
                continue
            grad = kernels.constraint_gradients(x, *args)[0]
            slots = cs.indices[k] >= 0
            gamma = -sigma / np.sum(grad[slots] * g[k, slots])
            x[cs.indices[k, slots]] += gamma * g[k, slots]
            total[k] += gamma
            moved += 1
        if moved == 0:
            return SolveOutcome(x, total, nit, 0, SolveStatus.CONVERGED)
        problem.guard.check(x, nit, total)
    return SolveOutcome(x, total, problem.max_iterations, 0, SolveStatus.NOT_CONVERGED)


# --------------------------------------------------------------------------
# recipe (c): a new predictor scheme

HEUN = dynamics.Scheme("test_heun", SCHEME_CODE, stages=((), (1.0,)), weights=(1.0, 1.0),
                       denominator=2.0, label="Heun", order=2,
                       summary="test only: Heun's method (explicit trapezoid)")


@pytest.fixture(scope="module", autouse=True)
def registered():
    assert MODEL_CODE not in {e.code for e in MODELS.values()}
    assert SOLVER_CODE not in {s.code for s in REGISTRY.values()}
    register_model(ScaledDrag, MODEL_CODE)
    spec = register_solver(Solver("test_plain_gauss_seidel", SOLVER_CODE, plain_gauss_seidel,
                                  "test only: plain Gauss–Seidel, no stage II",
                                  hydrodynamic_coupling=False))
    heun = dynamics.register_scheme(HEUN)
    yield spec
    unregister_model(ScaledDrag.model)
    unregister_solver(spec.name)
    dynamics.unregister_scheme(heun.name)
    assert ScaledDrag.model not in MODELS
    assert spec.name not in REGISTRY


def test_registries_list_the_extensions():
    import openmm_hshake.constraints.solvers as solvers

    assert MODELS["test_scaled_drag"].cls is ScaledDrag
    assert MODELS["test_scaled_drag"].code == MODEL_CODE
    assert "test_plain_gauss_seidel" in solvers.SOLVERS
    with pytest.raises(ValueError, match="never reused"):
        register_model(type("Other", (ScaledDrag,), {"model": "test_other"}), MODEL_CODE)
    with pytest.raises(ValueError, match="never reused"):
        register_solver(Solver("test_other", SOLVER_CODE, plain_gauss_seidel, ""))


# --------------------------------------------------------------------------
# the model: conformance verbs, an OpenMM run, an XML round trip

A, ETA = 0.5, 0.8
X = A * np.array([[0.0, 0.0, 3.0], [2.6, 0.0, 3.4], [0.5, 2.7, 4.0], [3.0, 3.0, 2.5]])


@pytest.mark.parametrize("platform", ["reference", None])
def test_model_verbs(platform):
    model = ScaledDrag(A, ETA, scale=2.5, platform=platform)
    check_matrix_spd(model, X)
    check_apply_matches_matrix(model, X)
    check_pair_blocks_match_matrix(model, X)
    check_one_sphere_stokes(model, expected_scale=2.5)
    check_serial_round_trip(model, X)
    np.testing.assert_allclose(model.matrix(X), 2.5 * model.stokes_mobility * np.eye(12),
                               rtol=1e-14)


def dimer_context(integrator, force_x=50.0):
    """Two beads, a rigid bond along y, bead 0 pushed along x (kJ/mol/nm)."""
    system = mm.System()
    for _ in range(2):
        system.addParticle(1.0)
    system.addConstraint(0, 1, 2.0)
    push = mm.CustomExternalForce("-fx*x")
    push.addGlobalParameter("fx", force_x)
    push.addParticle(0, [])
    system.addForce(push)
    context = mm.Context(system, integrator, mm.Platform.getPlatformByName("Reference"))
    context.setPositions(np.array([[0.0, 0.0, 5.0], [0.0, 2.0, 5.0]]) * u.nanometer)
    return context


def context_positions(context):
    return np.array(context.getState(getPositions=True).getPositions(asNumpy=True)
                    .value_in_unit(u.nanometer))


def test_integrator_runs_the_new_model_and_restores_it():
    scale, dt, steps, force = 3.0, 0.01, 20, 50.0
    model = ScaledDrag(A * u.nanometer, 1e-3 * u.pascal * u.second, scale=scale)
    integrator = HSHAKEIntegrator(dt * u.picosecond, model, tolerance=1e-10)
    context = dimer_context(integrator, force)
    integrator.step(steps)
    x = context_positions(context)
    assert abs(np.linalg.norm(x[0] - x[1]) - 2.0) < 1e-9
    # equal mobilities: the bond corrections cancel in the centroid, which moves
    # at scale·μ₀·F/2 exactly (an independent check that the scale is used)
    mu0 = model.stokes_mobility
    np.testing.assert_allclose(x.mean(axis=0)[0], steps * dt * scale * mu0 * force / 2,
                               rtol=1e-9)
    assert x[0, 0] > x[1, 0] > 0.0  # the pushed bead leads, the bond turns

    plain = mm.XmlSerializer.deserialize(mm.XmlSerializer.serialize(integrator))
    assert not isinstance(plain, HSHAKEIntegrator)
    names = {plain.getGlobalVariableName(k): plain.getGlobalVariable(k)
             for k in range(plain.getNumGlobalVariables())}
    assert names["hshake_mobility_model"] == MODEL_CODE
    assert names["hshake_scale"] == scale
    restored = restore_integrator(plain)
    assert type(restored.mobility) is ScaledDrag
    assert restored.mobility.scale == scale
    assert restored.mobility.radius == model.radius
    np.testing.assert_allclose(restored.mobility.matrix(X), model.matrix(X), rtol=1e-14)
    # the restored integrator continues the same trajectory
    again = dimer_context(restored, force)
    again.setPositions(x * u.nanometer)
    integrator.step(3)
    restored.step(3)
    np.testing.assert_allclose(context_positions(again), context_positions(context), rtol=1e-13)


# --------------------------------------------------------------------------
# the solver: solve(), and the integrator's code


def chain_problem(rng, n=6):
    steps = rng.normal(size=(n, 3))
    steps /= np.linalg.norm(steps, axis=1)[:, None]
    x0 = 4.0 * np.cumsum(steps, axis=0)
    cs = ConstraintSet([DistanceConstraint(i, i + 1, 4.0) for i in range(n - 1)], n + 1,
                       platform="reference")
    x0 = np.vstack([x0, x0[0] + [10.0, 0.0, 0.0]])  # one free bead
    x_pred = x0 + 0.05 * rng.normal(size=x0.shape)
    return cs, x0, x_pred


def test_solve_with_the_new_solver_satisfies_the_constraints(rng):
    cs, x0, x_pred = chain_problem(rng)
    mobility = RPY(0.5, 1.0, platform="reference")
    tolerance = 1e-10
    x, result = solve(x_pred, x0, cs, mobility, 0.1, solver="test_plain_gauss_seidel",
                      tolerance=tolerance)
    assert result.solver == "test_plain_gauss_seidel"
    assert result.status == SolveStatus.CONVERGED and result.nit > 1
    # independent check: the bond lengths themselves
    lengths = np.linalg.norm(x[1:6] - x[:5], axis=1)
    assert np.all(np.abs(lengths**2 - 16.0) < tolerance * 16.0)
    np.testing.assert_array_equal(x[6], x_pred[6])  # no hydrodynamic coupling: free bead stays
    # the same iteration as SHAKE* (stage I only, on the compiled sweep)
    want, _ = solve(x_pred, x0, cs, mobility, 0.1, solver="shake_star", tolerance=tolerance)
    np.testing.assert_allclose(x, want, rtol=0, atol=1e-8)


def test_integrator_serialises_the_new_solver():
    integrator = HSHAKEIntegrator(0.01 * u.picosecond, RPY(A * u.nanometer,
                                                           1e-3 * u.pascal * u.second),
                                  solver="test_plain_gauss_seidel", tolerance=1e-10)
    context = dimer_context(integrator)
    integrator.step(5)
    x = context_positions(context)
    assert abs(np.linalg.norm(x[0] - x[1]) - 2.0) < 1e-9
    plain = mm.XmlSerializer.deserialize(mm.XmlSerializer.serialize(integrator))
    assert plain.getGlobalVariableByName("hshake_solver") == SOLVER_CODE
    restored = restore_integrator(plain)
    assert restored.solver == "test_plain_gauss_seidel"
    assert type(restored.mobility) is RPY


def test_unregistered_code_is_refused_on_restore():
    """A code outside the registries fails loudly on restore."""
    integrator = HSHAKEIntegrator(0.01 * u.picosecond, RPY(A, ETA))
    plain = mm.XmlSerializer.deserialize(mm.XmlSerializer.serialize(integrator))
    plain.setGlobalVariableByName("hshake_solver", SOLVER_CODE + 1)
    with pytest.raises(ValueError, match="no solver has code"):
        restore_integrator(plain)


# --------------------------------------------------------------------------
# recipe (c), checked: the order of Heun's method, and its code


def test_heun_scheme_is_second_order_on_an_exact_decay():
    """dx/dt = −kμ x (free draining, a harmonic tether): x(t) = x0 exp(−kμt), exactly."""
    mobility = ScaledDrag(A, ETA, scale=1.0)
    rate = 0.3
    k = rate / mobility.stokes_mobility
    x0 = np.array([[1.0, -2.0, 0.5]])
    t_end = 2.0

    def error(n):
        x = x0.copy()
        for _ in range(n):
            x, _ = dynamics.step(x, lambda y: -k * y, mobility, ConstraintSet([], 1),
                                 t_end / n, scheme="test_heun")
        return np.abs(x - x0 * np.exp(-rate * t_end)).max()

    errors = [error(n) for n in (10, 20, 40)]
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    np.testing.assert_allclose(orders, 2.0, atol=0.05)


def test_heun_scheme_is_serialised_by_its_code():
    integrator = HSHAKEIntegrator(0.01 * u.picosecond, RPY(A, ETA), scheme="test_heun")
    plain = mm.XmlSerializer.deserialize(mm.XmlSerializer.serialize(integrator))
    assert plain.getGlobalVariableByName("hshake_scheme") == SCHEME_CODE
    assert restore_integrator(plain).scheme == "test_heun"


def test_a_removed_code_is_not_reused():
    """After unregistering, the code stays taken: an old file cannot restore something else."""
    from openmm_hshake.constraints import solvers

    temporary = register_solver(Solver("test_temporary", 9002, plain_gauss_seidel, "test only"))
    unregister_solver(temporary.name)
    with pytest.raises(ValueError, match="never reused"):
        register_solver(Solver("test_other", 9002, plain_gauss_seidel, "test only"))
    register_solver(temporary)  # the same name may come back under its own code
    unregister_solver(temporary.name)
    assert "test_temporary" not in solvers.SOLVERS
    with pytest.raises(TypeError, match="Solver entries"):
        register_solver(("test_tuple", 9003, None))
