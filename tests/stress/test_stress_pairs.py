"""Two beads at a surface gap of 1e-4 D, overlapping (r < 2a) and coincident (RPY)."""

import numpy as np
import pytest

import stress_cases as sc
from openmm_hshake import dynamics
from openmm_hshake.constraints import ConstraintSet, DistanceConstraint
from openmm_hshake.errors import ConstraintGeometryError

pytestmark = pytest.mark.stress

SEPARATIONS = [1.0001, 1.0, 0.75, 0.1, 1e-3]  # centre distance / D (2a = D)


@pytest.mark.parametrize("separation", SEPARATIONS)
@pytest.mark.parametrize("fraction", [0.01, 0.5, 3.0])
def test_free_pair_pushed_together(separation, fraction):
    """No constraint: the pair closes in (and may pass) smoothly, centroid fixed."""
    problem = sc.pair(separation, constrained=False)
    trial = sc.run_trial(problem, sc.stokes_dt(fraction), 10)
    assert trial.ok, trial.describe()
    x = problem.x0
    x1, _ = dynamics.step(x, problem.forces, problem.mobility, problem.constraints,
                          sc.stokes_dt(fraction))
    gap0 = x[1, 0] - x[0, 0]
    gap1 = x1[1, 0] - x1[0, 0]
    # the relative velocity is 2 μ0 F_s (1 − μ12/μ0) > 0, continuous through contact
    assert gap1 < gap0
    np.testing.assert_allclose(x1[:, 1:], 0.0, atol=1e-12 * sc.DIAMETER)
    # the regularised mobility stays positive definite in the overlap
    assert np.linalg.eigvalsh(problem.mobility.matrix(x1)).min() > 0.0


@pytest.mark.parametrize("separation", SEPARATIONS)
@pytest.mark.parametrize("solver", ["hshake", "newton"])
def test_constrained_pair_near_contact_and_overlapping(separation, solver):
    """A distance constraint at contact or in overlap: rigid dimer translating and turning."""
    problem = sc.pair(separation, constrained=True)
    for fraction in (0.01, 0.3):
        trial = sc.run_trial(problem, sc.stokes_dt(fraction), 20, solver=solver)
        assert trial.ok, (fraction, trial.describe())
    # beyond, ok or a clear error (SHAKE has no solution once the turn per step is too big)
    for fraction in (1.0, 3.0, 10.0):
        trial = sc.run_trial(problem, sc.stokes_dt(fraction), 10, solver=solver)
        assert not trial.silent, (fraction, trial.describe())


def test_constrained_pair_turns_towards_the_force_difference():
    """F_s x̂ on bead 0 and F_s ŷ on bead 1: the bond turns, its centre drifts along x+y."""
    problem = sc.pair(1.0001, constrained=True)
    x1, _ = dynamics.step(problem.x0, problem.forces, problem.mobility, problem.constraints,
                          sc.stokes_dt(0.01), tolerance=1e-10)
    c0, c1 = problem.x0.mean(axis=0), x1.mean(axis=0)
    drift = c1 - c0
    assert drift[0] > 0 and drift[1] > 0
    bond0, bond1 = problem.x0[1] - problem.x0[0], x1[1] - x1[0]
    assert np.cross(bond0, bond1)[2] > 0  # counter-clockwise (bead 1 pushed along +y)


def test_coincident_beads_free_and_constrained():
    mobility = sc.rpy()
    x0 = np.zeros((2, 3))
    f = np.array([[sc.F_S, 0.0, 0.0], [0.0, sc.F_S, 0.0]])
    # free: the pair is one sphere; both beads move with the same velocity
    x1, _ = dynamics.step(x0, lambda x: f, mobility, ConstraintSet([], 2), sc.stokes_dt(0.1))
    assert np.isfinite(x1).all()
    np.testing.assert_allclose(x1[0], x1[1], rtol=0, atol=1e-12 * sc.DIAMETER)
    # constrained to a distance: its gradient vanishes, a clear geometry error
    cs = ConstraintSet([DistanceConstraint(0, 1, sc.DIAMETER)])
    for solver in ("hshake", "newton"):
        with pytest.raises(ConstraintGeometryError, match="coincide"):
            dynamics.step(x0, lambda x: f, mobility, cs, sc.stokes_dt(0.1), solver=solver)
