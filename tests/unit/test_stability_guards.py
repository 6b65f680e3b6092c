"""Guards against silent failure on too-long steps (fast versions of tests/stress).

* a diverging constraint solve stops at once with ConvergenceError (status 5)
  instead of iterating to an overflow that was then misreported as a
  singular linearisation;
* ``dynamics.step`` never returns a bead below the wall, and step halving
  retries such a step;
* an interrupted integrator step leaves the Context where the step began.
"""

import numpy as np
import openmm as mm
import pytest
import openmm.unit as u

from helpers import one_bead_context
from openmm_hshake import dynamics, hshake
from openmm_hshake.constraints import ConstraintSet, DistanceConstraint
from openmm_hshake.errors import (ConvergenceError, NonFinitePositionError, TimestepWarning,
                                  WallPenetrationError)
from openmm_hshake.integrator import HSHAKEIntegrator
from openmm_hshake.mobility import RPY, RPYWall

A, ETA = 1.0, 1.0
D = 2 * A


def chain(rng, n=10, bond=1.1 * D):
    x = [np.zeros(3)]
    while len(x) < n:
        step = rng.normal(size=3)
        cand = x[-1] + bond * step / np.linalg.norm(step)
        if all(np.linalg.norm(cand - y) > 1.05 * D for y in x[:-1]):
            x.append(cand)
    cs = ConstraintSet([DistanceConstraint(i, i + 1, bond) for i in range(n - 1)])
    return np.array(x), cs


@pytest.mark.parametrize("solver", ["hshake", "newton", "coupled", "shake_star"])
def test_diverging_solve_stops_early_with_a_clear_error(rng, solver):
    x0, cs = chain(rng)
    mobility = RPY(A, ETA)
    f = rng.normal(size=x0.shape)
    f /= np.linalg.norm(f, axis=1).max()
    dt = 20.0 * D / mobility.stokes_mobility  # 20 D per step
    try:
        x, result = dynamics.step(x0, lambda y: f, mobility, cs, dt, solver=solver)
    except ConvergenceError as exc:
        assert "singular linearisation" not in str(exc)
        assert np.isfinite(exc.result.multipliers).all()
        if exc.result.status == 5:
            assert "diverged" in str(exc) and exc.result.message.startswith("diverged")
        return
    assert cs.residuals(x).max() < 1e-6  # it may also just work


def test_hshake_divergence_is_caught_within_a_few_sweeps(rng):
    x0, cs = chain(rng, n=16)
    mobility = RPY(A, ETA)
    f = rng.normal(size=x0.shape)
    f /= np.linalg.norm(f, axis=1).max()
    dt = 20.0 * D / mobility.stokes_mobility
    x_pred = x0 + dt * mobility.apply(x0, f)
    with pytest.raises(ConvergenceError, match="diverged") as info:
        hshake.solve(x_pred, x0, cs, mobility, dt, solver="hshake", max_iterations=100000)
    assert info.value.result.status == 5 and info.value.result.nit < 100
    assert info.value.residual > hshake.DIVERGENCE_FACTOR


def test_non_finite_prediction_is_named(rng):
    x0, cs = chain(rng, n=4)
    x_pred = x0.copy()
    x_pred[2, 1] = np.inf
    with pytest.raises(NonFinitePositionError, match="predicted positions"):
        hshake.solve(x_pred, x0, cs, RPY(A, ETA), 1.0)


def test_step_never_returns_a_bead_below_the_wall():
    mobility = RPYWall(A, ETA)
    x0 = np.array([[0.0, 0.0, 1.0 + 1e-6], [1.001 * D, 0.0, 1.0 + 1e-6]])
    cs = ConstraintSet([DistanceConstraint(0, 1, 1.001 * D)])
    f = np.tile([1.0, 0.0, -1.0], (2, 1))
    dt = 8.0 / mobility.stokes_mobility  # ~5 radii per step into the wall
    with pytest.raises(WallPenetrationError, match="below the wall"):
        dynamics.step(x0, lambda y: f, mobility, cs, dt)
    x, report = dynamics.advance(x0, lambda y: f, mobility, cs, dt, max_halvings=4)
    assert report.halvings >= 1 and (x[:, 2] >= 0).all()
    below = x0.copy()
    below[0, 2] = -0.1
    with pytest.raises(WallPenetrationError):  # no pointless retries from below the wall
        dynamics.advance(below, lambda y: f, mobility, cs, dt, max_halvings=4)


def test_interrupted_step_leaves_the_context_where_it_was(rng):
    x0, cs = chain(rng, n=5)
    system = mm.System()
    for _ in range(len(x0)):
        system.addParticle(1.0)
    for c in cs:
        system.addConstraint(*c.particles, c.target)
    push = mm.CustomExternalForce("-x")
    for i in range(len(x0)):
        push.addParticle(i, [])
    system.addForce(push)
    mobility = RPY(A, ETA)
    integrator = HSHAKEIntegrator(0.1 / mobility.stokes_mobility, mobility, scheme="rk4")
    context = mm.Context(system, integrator, mm.Platform.getPlatformByName("Reference"))
    context.setPositions(x0)
    integrator.bind(context)
    original = integrator._forces
    calls = {"n": 0}

    def interrupt_at_stage_two(ctx):
        calls["n"] += 1
        if calls["n"] == 2:
            raise KeyboardInterrupt
        return original(ctx)

    integrator._forces = interrupt_at_stage_two
    with pytest.raises(KeyboardInterrupt):
        integrator.step(1)
    state = context.getState(getPositions=True)
    np.testing.assert_array_equal(np.array(state.getPositions(asNumpy=True)._value), x0)
    assert context.getStepCount() == 0 and state.getTime()._value == 0.0


def harmonic_context(ratio, energy_tolerance=0.0, **kw):
    """One free-draining bead in a harmonic well, Euler at μkδt = ``ratio``.

    x_{n+1} = (1 − μkδt) x_n: the energy falls for 0 < μkδt < 2 and rises above 2
    (the analytic stability limit of explicit Euler on this well).
    """
    from openmm_hshake.mobility import FreeDraining

    mobility = FreeDraining(A, ETA)
    k, dt = 10.0, ratio / (10.0 * mobility.stokes_mobility)
    kw.setdefault("displacement_limit", None)  # the bead moves more than its radius
    integ = HSHAKEIntegrator(dt, mobility, energy_tolerance=energy_tolerance, **kw)
    ctx = one_bead_context("0.5*k*(x^2+y^2+z^2)", integ, (0.3, -0.2, 0.1), k=k)
    return ctx, integ


def test_energy_check_passes_a_stable_step():
    # μkδt = 1.9 is stable but zigzags (1 − μkδt = −0.9): the energy falls by
    # only 1 − μkδt/2 = 0.05 of the work, which the integrator says once
    ctx, integ = harmonic_context(1.9)
    with pytest.warns(TimestepWarning, match="only 0.05 of the work") as record:
        integ.step(30)
    assert len(record) == 1
    x = ctx.getState(getPositions=True).getPositions(asNumpy=True)._value
    np.testing.assert_allclose(x[0], np.array([0.3, -0.2, 0.1]) * (-0.9) ** 30, rtol=1e-10)


def test_energy_check_catches_the_unstable_step_and_rolls_it_back():
    from openmm_hshake.errors import EnergyIncreaseError

    # without sub-steps the offending step raises: |1 − μkδt| = 1.1, the
    # energy would rise by 21 %; the Context stays at the state before it
    ctx, integ = harmonic_context(2.1, step_halving=0)
    with pytest.warns(TimestepWarning, match="exceeds the estimated stable euler step"):
        with pytest.raises(EnergyIncreaseError) as err:
            integ.step(1)
    state = ctx.getState(getPositions=True, getEnergy=True)
    np.testing.assert_array_equal(state.getPositions(asNumpy=True)._value[0], [0.3, -0.2, 0.1])
    assert ctx.getStepCount() == 0 and state.getTime()._value == 0.0
    e = err.value
    assert e.step == 0 and e.energy_after == pytest.approx(1.21 * e.energy_before, rel=1e-12)
    assert "step 0" in str(e) and "s" in str(e)


def test_unstable_step_is_integrated_as_sub_steps_by_default():
    # two Euler half steps at μkδt/2 = 1.05: x → (1 − 1.05)² x, the exact
    # Euler result of the halves, and the time still advances by δt
    ctx, integ = harmonic_context(2.1)
    dt = integ.getStepSize()
    with pytest.warns(TimestepWarning):
        integ.step(1)
    x = ctx.getState(getPositions=True).getPositions(asNumpy=True)._value[0]
    np.testing.assert_allclose(x, np.array([0.3, -0.2, 0.1]) * 0.05 ** 2, rtol=1e-10)
    report = integ.last_report
    assert (report.n_substeps, report.halvings) == (2, 1)
    assert report.substep_reasons == ("EnergyIncreaseError",)
    assert report.timestep == pytest.approx(dt.value_in_unit(u.picosecond), rel=1e-15)
    assert ctx.getState().getTime() == dt and integ.statistics.halved_steps == 1


def test_energy_check_off_lets_the_unstable_run_go_on():
    ctx, integ = harmonic_context(2.1, energy_tolerance=None, step_halving=0)
    with pytest.warns(TimestepWarning):
        integ.step(3)
    x = ctx.getState(getPositions=True).getPositions(asNumpy=True)._value[0]
    np.testing.assert_allclose(x, np.array([0.3, -0.2, 0.1]) * (-1.1) ** 3, rtol=1e-10)


def test_energy_tolerance_is_restored():
    from openmm_hshake.integrator import restore_integrator

    ctx, integ = harmonic_context(2.1, energy_tolerance=0.5)
    restored = mm.XmlSerializer.deserialize(mm.XmlSerializer.serialize(integ))
    assert restore_integrator(restored)._energy_tolerance == 0.5
