"""Angle constraints near 180° and torsions whose bond angle nears 0° or 180°.

σ = φ − α has a kink at φ = π (φ = atan2(|u×v|, u·v) folds back), so a step
whose sideways motion exceeds about (π − α)·bond cannot be corrected: the
solve must fail clearly (ConvergenceError), not return a folded angle.  A
torsion's gradient grows as 1/sin(bond angle), and the dihedral is undefined
at a straight bond angle (ConstraintGeometryError).
"""

import math

import numpy as np
import pytest

import stress_cases as sc
from openmm_hshake import builders, dynamics
from openmm_hshake.constraints import geometry
from openmm_hshake.constraints import (AngleConstraint, ConstraintSet, DistanceConstraint,
                                       TorsionConstraint)
from openmm_hshake.errors import ConstraintGeometryError, ConvergenceError

pytestmark = pytest.mark.stress

BOND = 1.1 * sc.DIAMETER


def sideways_limit(angle_deg):
    """Displacement per step (in D) at which the angle could be folded through 180°."""
    return math.radians(180.0 - angle_deg) * BOND / sc.DIAMETER


@pytest.mark.parametrize("angle_deg", [179.0, 179.9])
@pytest.mark.parametrize("solver", ["hshake", "newton"])
def test_near_straight_angle(angle_deg, solver):
    problem = sc.near_straight_angle(angle_deg)
    limit = sideways_limit(angle_deg)
    trial = sc.run_trial(problem, sc.stokes_dt(0.1 * limit), 30, solver=solver)
    assert trial.ok, trial.describe()
    for factor in (1.0, 3.0, 30.0, 300.0):
        trial = sc.run_trial(problem, sc.stokes_dt(factor * limit), 20, solver=solver)
        assert not trial.silent, trial.describe()
        if not trial.ok:
            assert trial.failure["kind"].startswith(("ConvergenceError",
                                                     "ConstraintGeometryError"))
            assert "singular linearisation" not in trial.failure["message"]


def test_near_straight_angle_keeps_its_value():
    """The trimer stays bent at 179.9° (not folded to 180° or to the other side)."""
    problem = sc.near_straight_angle(179.9)
    x = problem.x0
    for _ in range(30):
        x, _ = dynamics.step(x, problem.forces, problem.mobility, problem.constraints,
                             sc.stokes_dt(0.1 * sideways_limit(179.9)), tolerance=1e-10)
        phi = geometry.bond_angle(x, 0, 1, 2)
        assert math.degrees(phi) == pytest.approx(179.9, abs=1e-7)


def test_straight_start_is_a_geometry_error():
    """Beads exactly collinear with a 179° target: the gradient is undefined at t0."""
    x0 = np.array([[-BOND, 0.0, 0.0], [0.0, 0.0, 0.0], [BOND, 0.0, 0.0]])
    cs = ConstraintSet([DistanceConstraint(0, 1, BOND), DistanceConstraint(1, 2, BOND),
                        AngleConstraint(0, 1, 2, math.radians(179.0))])
    f = np.zeros((3, 3))
    f[1, 1] = sc.F_S
    for solver in ("hshake", "newton"):
        with pytest.raises(ConstraintGeometryError, match="collinear"):
            dynamics.step(x0, lambda x: f, sc.rpy(), cs, sc.stokes_dt(0.01), solver=solver)


@pytest.mark.parametrize("bond_angle", [179.0, 1.0])
@pytest.mark.parametrize("solver", ["hshake", "newton"])
def test_torsion_with_nearly_straight_or_folded_bond_angle(bond_angle, solver):
    problem = sc.torsion_near_linear(bond_angle)
    trial = sc.run_trial(problem, sc.stokes_dt(1e-4), 20, solver=solver)
    assert trial.ok, trial.describe()
    for fraction in (1e-3, 1e-2, 0.1, 1.0):
        trial = sc.run_trial(problem, sc.stokes_dt(fraction), 20, solver=solver)
        assert not trial.silent, trial.describe()
        if not trial.ok:
            assert "singular linearisation" not in trial.failure["message"]


def test_torsion_with_straight_bond_angle_is_a_geometry_error():
    bond = BOND
    x0 = np.array([[-bond, 0, 0], [0, 0, 0], [bond, 0, 0], [bond, bond, 0.0]])
    cs = ConstraintSet([DistanceConstraint(0, 1, bond), DistanceConstraint(1, 2, bond),
                        DistanceConstraint(2, 3, bond), TorsionConstraint(0, 1, 2, 3, 1.0)])
    f = np.full((4, 3), 0.3 * sc.F_S)
    for solver in ("hshake", "newton"):
        with pytest.raises(ConstraintGeometryError, match="bond angle"):
            dynamics.step(x0, lambda x: f, sc.rpy(), cs, sc.stokes_dt(0.01), solver=solver)


def test_integrator_keeps_last_good_state_when_an_angle_fails():
    problem = sc.near_straight_angle(179.9)
    small = sc.stokes_dt(0.1 * sideways_limit(179.9))
    context, integrator = sc.openmm_context(problem, small)
    integrator.step(3)
    before = sc.context_state(context)
    integrator.setStepSize(sc.stokes_dt(300 * sideways_limit(179.9)))
    with pytest.raises((ConvergenceError, ConstraintGeometryError)):
        integrator.step(1)
    after = sc.context_state(context)
    np.testing.assert_array_equal(after[0], before[0])
    assert after[1:] == before[1:]
    integrator.setStepSize(small)
    integrator.step(2)
    x = sc.context_state(context)[0]
    assert math.degrees(geometry.bond_angle(x, 0, 1, 2)) == pytest.approx(179.9, abs=1e-3)


def test_motion_that_straightens_a_torsion_bond_angle_fails_at_the_same_time():
    """The forces drive the free bond angle of the 179° case to 180° near t = 0.11 s.

    Whatever δt, the run stops there with a ConvergenceError whose message
    names the torsion and its nearly straight bond angle: a time-step limit
    that step halving cannot lift.
    """
    problem = sc.torsion_near_linear(179.0)
    times = []
    for dt_s in (0.005, 0.002):
        trial = sc.run_trial(problem, dt_s * sc.PS_PER_S, 200)
        assert not trial.ok and trial.failure["clear"], trial.describe()
        assert "torsion 0-1-2-3" in trial.failure["message"]
        assert "from straight" in trial.failure["message"]
        times.append(trial.failure["step"] * dt_s)
    assert times[0] == pytest.approx(times[1], abs=0.01)
    assert 0.09 < times[0] < 0.13
    x, report = None, None
    with pytest.raises(ConvergenceError):
        x = problem.x0
        for _ in range(200):
            x, report = dynamics.advance(x, problem.forces, problem.mobility,
                                         problem.constraints, 0.005 * sc.PS_PER_S,
                                         max_halvings=2)
