"""Beads next to the wall: Table IV's gap of 1e-6 D, and 1e-3 D (RPYWall).

Every run must either hold the constraints with every bead centre above the
wall, or stop with WallPenetrationError / ConvergenceError before returning
a position below it.
"""

import numpy as np
import pytest

import stress_cases as sc
from openmm_hshake import dynamics
from openmm_hshake.errors import HSHAKEError, WallPenetrationError

pytestmark = [pytest.mark.stress,
              # sub-steps are what these tests provoke; the warning that says so is expected
              pytest.mark.filterwarnings("ignore::openmm_hshake.errors.TimestepWarning"),
              # and they push beads to the wall, closer than a radius
              pytest.mark.filterwarnings("ignore::openmm_hshake.errors.WallOverlapWarning")]

PAPER_DT = 1e-4 * sc.PS_PER_S  # Table IV: δt = 1e-4 s, RK4, χ = 1e-10


def assert_clear_or_ok(trial):
    assert not trial.silent, trial.describe()


@pytest.mark.parametrize("gap", [1e-6, 1e-3])
@pytest.mark.parametrize("solver", ["hshake", "newton"])
def test_table_iv_chain_at_the_wall(gap, solver):
    """At the paper's δt the chain glides along x; rear beads sink into the damped layer."""
    problem = sc.wall_chain(gap)
    n_steps = 20
    trial = sc.run_trial(problem, PAPER_DT, n_steps, solver=solver)
    assert trial.ok, trial.describe()
    # replay to check the motion itself
    x = problem.x0.copy()
    for _ in range(n_steps):
        x, _ = dynamics.step(x, problem.forces, problem.mobility, problem.constraints,
                             PAPER_DT, scheme="rk4", solver=solver, tolerance=1e-10)
    assert (x[:, 2] > 0.0).all()
    u0 = sc.MU0 * sc.F_S
    ux = (x[:, 0] - problem.x0[:, 0]).mean() / (n_steps * PAPER_DT)
    # a chain parallel to a wall is slowed by it but moves faster than one bead
    assert 0.5 * u0 < ux < 1.2 * u0
    np.testing.assert_allclose(x[:, 1], 0.0, atol=1e-9 * sc.DIAMETER)  # no sideways drift
    dz = x[:, 2] - problem.x0[:, 2]
    assert dz[0] < 0.0 < dz[-1]  # rear bead towards the wall, front bead away


@pytest.mark.parametrize("gap", [1e-6, 1e-3])
@pytest.mark.parametrize("fraction", [0.1, 1.0, 4.0])
def test_wall_chain_large_steps_never_cross_the_wall(gap, fraction):
    problem = sc.wall_chain(gap)
    for solver in ("hshake", "newton"):
        trial = sc.run_trial(problem, sc.stokes_dt(fraction), 10, solver=solver)
        assert_clear_or_ok(trial)
        if fraction <= 1.0:
            assert trial.ok, trial.describe()


def test_dimer_pushed_into_the_wall_stops_before_crossing():
    """Euler at ~4 D per step would put a bead below the wall: WallPenetrationError."""
    problem = sc.wall_dimer_pushed(1e-6)
    dt = 8.0 * sc.PS_PER_S
    with pytest.raises(WallPenetrationError, match="below the wall") as info:
        dynamics.advance(problem.x0, problem.forces, problem.mobility, problem.constraints, dt)
    assert info.value.height < 0.0 and len(info.value.particle_indices) >= 1
    # a step never hands back positions below the wall, whatever δt
    for fraction in (0.5, 2.0, 8.0, 32.0):
        trial = sc.run_trial(problem, sc.stokes_dt(fraction), 10)
        assert_clear_or_ok(trial)


def test_step_halving_rescues_wall_penetration():
    problem = sc.wall_dimer_pushed(1e-6)
    dt = 8.0 * sc.PS_PER_S
    x, report = dynamics.advance(problem.x0, problem.forces, problem.mobility,
                                 problem.constraints, dt, max_halvings=4)
    assert report.halvings >= 1 and report.n_substeps >= 2
    assert (x[:, 2] >= 0.0).all()
    assert problem.constraints.residuals(x).max() < problem.tolerance


def test_start_below_the_wall_is_refused_even_with_halving():
    problem = sc.wall_dimer_pushed(1e-6)
    x0 = problem.x0.copy()
    x0[0, 2] = -1.0
    with pytest.raises(WallPenetrationError):
        dynamics.advance(x0, problem.forces, problem.mobility, problem.constraints,
                         sc.stokes_dt(0.01), max_halvings=5)


def test_integrator_keeps_last_good_state_on_wall_penetration():
    problem = sc.wall_dimer_pushed(1e-6)
    context, integrator = sc.openmm_context(problem, 8.0 * sc.PS_PER_S)
    integrator.setStepSize(0.5 * sc.PS_PER_S)
    integrator.step(2)
    before = sc.context_state(context)
    integrator.setStepSize(8.0 * sc.PS_PER_S)
    with pytest.raises(WallPenetrationError):
        integrator.step(1)
    after = sc.context_state(context)
    np.testing.assert_array_equal(after[0], before[0])
    assert after[1:] == before[1:]
    # and it carries on from there with a shorter step
    integrator.setStepSize(0.5 * sc.PS_PER_S)
    integrator.step(1)
    assert sc.context_state(context)[2] == before[2] + 1


def test_integrator_step_halving_rescues_wall_penetration():
    problem = sc.wall_dimer_pushed(1e-6)
    context, integrator = sc.openmm_context(problem, 8.0 * sc.PS_PER_S, step_halving=4)
    t0 = sc.context_state(context)[1]
    integrator.step(3)
    x, t, count = sc.context_state(context)
    assert count == 3 and t == pytest.approx(t0 + 3 * 8.0 * sc.PS_PER_S, rel=1e-12)
    assert (x[:, 2] >= 0.0).all()
    assert integrator.statistics.halved_steps >= 1
    assert integrator.statistics.n_steps == 3


def test_no_exception_type_other_than_package_errors():
    """A sweep of δt over four decades: each run is ok or a package error."""
    problem = sc.wall_dimer_pushed(1e-3)
    for fraction in np.geomspace(0.01, 100.0, 9):
        try:
            x = problem.x0
            for _ in range(5):
                x, _ = dynamics.step(x, problem.forces, problem.mobility, problem.constraints,
                                     sc.stokes_dt(fraction))
                assert (x[:, 2] >= 0.0).all() and np.isfinite(x).all()
        except HSHAKEError:
            pass
