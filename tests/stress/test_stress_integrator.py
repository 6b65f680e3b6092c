"""HSHAKEIntegrator in an OpenMM Context under failure, and automatic step halving.

A failed step must leave the Context at its last good state: positions
(bit for bit), time and step count, whatever stopped it (a package error, a
NaN force at an RK4 stage, even KeyboardInterrupt).  Step halving is off by
default; when on it rescues a step that fails at full δt and says so.
"""

import numpy as np
import openmm as mm
import pytest

import stress_cases as sc
from openmm_hshake import dynamics
from openmm_hshake.errors import ConvergenceError, NonFiniteForceError
from openmm_hshake.integrator import HSHAKEIntegrator

pytestmark = [pytest.mark.stress,
              # sub-steps are what these tests provoke; the warning that says so is expected
              pytest.mark.filterwarnings("ignore::openmm_hshake.errors.TimestepWarning")]

HARD = sc.stokes_dt(2.0)  # 2 D per step: fails at full δt, fine at δt/2
EASY = sc.stokes_dt(0.1)


def assert_same_state(after, before):
    np.testing.assert_array_equal(after[0], before[0])
    assert after[1] == before[1] and after[2] == before[2]


@pytest.mark.parametrize("platform", ["Reference", "CPU"])
@pytest.mark.parametrize("solver", ["hshake", "newton"])
def test_convergence_failure_keeps_the_last_good_state(platform, solver):
    problem = sc.random_force_chain()
    context, integrator = sc.openmm_context(problem, EASY, platform=platform, solver=solver)
    integrator.step(3)
    before = sc.context_state(context)
    report = integrator.last_report
    integrator.setStepSize(HARD)
    with pytest.raises(ConvergenceError):
        integrator.step(5)  # the very first of the five fails
    assert_same_state(sc.context_state(context), before)
    assert integrator.last_report is report and integrator.statistics.n_steps == 3
    integrator.setStepSize(EASY)
    integrator.step(1)
    x, _, count = sc.context_state(context)
    assert count == before[2] + 1
    assert problem.constraints.residuals(x).max() < problem.tolerance


def test_step_halving_is_on_by_default_and_off_raises():
    from openmm_hshake.openmm.integrator import DEFAULT_STEP_HALVING

    problem = sc.random_force_chain()
    integrator = HSHAKEIntegrator(HARD, problem.mobility)
    assert integrator._init_args()["step_halving"] == DEFAULT_STEP_HALVING == 20
    context, integrator = sc.openmm_context(problem, HARD, step_halving=0)
    before = sc.context_state(context)
    with pytest.raises(ConvergenceError):
        integrator.step(1)
    assert_same_state(sc.context_state(context), before)
    with pytest.raises(ConvergenceError):
        dynamics.advance(problem.x0, problem.forces, problem.mobility, problem.constraints,
                         HARD)


@pytest.mark.parametrize("solver", ["hshake", "newton"])
def test_step_halving_rescues_the_step_and_says_so(solver):
    problem = sc.random_force_chain()
    context, integrator = sc.openmm_context(problem, HARD, solver=solver, step_halving=3)
    t0 = sc.context_state(context)[1]
    halved = 0
    for _ in range(5):
        integrator.step(1)
        report = integrator.last_report
        assert report.n_substeps == 1 or report.halvings >= 1
        halved += int(report.halvings > 0)
    x, t, count = sc.context_state(context)
    assert halved >= 1
    assert integrator.statistics.halved_steps == halved
    assert integrator.statistics.n_steps == 5 and count == 5
    assert t == pytest.approx(t0 + 5 * HARD, rel=1e-12)  # the clock counts full steps
    assert problem.constraints.residuals(x).max() < problem.tolerance
    assert np.isfinite(x).all()


def test_advance_reports_the_halvings():
    problem = sc.random_force_chain()
    args = (problem.x0, problem.forces, problem.mobility, problem.constraints)
    _, plain = dynamics.advance(*args, EASY, max_halvings=3)
    assert plain.halvings == 0 and plain.n_substeps == 1
    x, report = dynamics.advance(*args, HARD, max_halvings=3)
    assert report.halvings >= 1 and report.n_substeps >= 2
    assert problem.constraints.residuals(x).max() < problem.tolerance
    # the sub-steps add up to one step of HARD: same place as two explicit halves
    x_half, _ = dynamics.advance(*args, 0.5 * HARD, max_halvings=2)
    x_two, _ = dynamics.advance(x_half, *args[1:], 0.5 * HARD, max_halvings=2)
    if report.n_substeps == 2:
        np.testing.assert_allclose(x, x_two, rtol=0, atol=1e-9 * sc.DIAMETER)


def test_exhausted_halving_raises_and_keeps_the_state():
    problem = sc.random_force_chain()
    context, integrator = sc.openmm_context(problem, sc.stokes_dt(200.0), step_halving=2)
    before = sc.context_state(context)
    with pytest.raises(ConvergenceError):
        integrator.step(1)
    assert_same_state(sc.context_state(context), before)
    assert integrator.statistics.n_steps == 0


def _chain_with_a_cliff(scheme="rk4"):
    """A chain pushed along +x into a region where the force is NaN (x > cliff)."""
    problem = sc.random_force_chain()
    system = mm.System()
    for _ in range(problem.n):
        system.addParticle(1.0)
    for c in problem.constraints:
        system.addConstraint(*c.particles, c.target)
    cliff = float(problem.x0[:, 0].max()) + 0.05 * sc.DIAMETER
    force = mm.CustomExternalForce(f"-fx*x - 1e-9*sqrt({cliff!r} - x)")
    force.addGlobalParameter("fx", sc.F_S)
    for i in range(problem.n):
        force.addParticle(i, [])
    system.addForce(force)
    integrator = HSHAKEIntegrator(sc.stokes_dt(0.2), problem.mobility, scheme=scheme)
    context = mm.Context(system, integrator, mm.Platform.getPlatformByName("Reference"))
    context.setPositions(problem.x0)
    integrator.bind(context)
    return context, integrator


def test_nan_force_at_an_rk4_stage_restores_the_start_of_the_step():
    context, integrator = _chain_with_a_cliff()
    before = sc.context_state(context)
    with pytest.raises(NonFiniteForceError, match="RK4 stage"):
        integrator.step(1)
    assert_same_state(sc.context_state(context), before)


def test_interrupted_step_is_rolled_back():
    """KeyboardInterrupt in the middle of an RK4 step: the Context is not left mid-stage."""
    problem = sc.random_force_chain()
    context, integrator = sc.openmm_context(problem, EASY)
    integrator._scheme = "rk4"
    integrator.step(1)
    before = sc.context_state(context)
    calls = {"n": 0}
    original = integrator._forces

    def interrupting(ctx):
        calls["n"] += 1
        if calls["n"] == 2:
            raise KeyboardInterrupt
        return original(ctx)

    integrator._forces = interrupting
    with pytest.raises(KeyboardInterrupt):
        integrator.step(1)
    assert calls["n"] == 2
    assert_same_state(sc.context_state(context), before)
    integrator._forces = original
    integrator.step(1)
    assert sc.context_state(context)[2] == before[2] + 1
