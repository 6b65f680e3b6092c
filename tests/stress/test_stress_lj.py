"""Stiff Lennard-Jones contacts between beads of two constrained chains.

The LJ stiffness, not the constraints, limits δt here: explicit Euler on a
gradient flow is stable only while δt·μ·k stays below about 2.  Below that the
energy falls at every step; above it the run oscillates (the energy rises),
which no constraint solver can detect, or the constraints fail clearly.
"""

import numpy as np
import openmm as mm
import openmm.unit as u
import pytest

import stress_cases as sc
from openmm_hshake import builders
from openmm_hshake.errors import NonFiniteForceError
from openmm_hshake.integrator import HSHAKEIntegrator

pytestmark = pytest.mark.stress

LIMIT = 5e-4 * sc.PS_PER_S  # about the largest stable δt (benchmarks/stability_search.py)


@pytest.mark.parametrize("solver", ["hshake", "newton"])
def test_stiff_contact_relaxes_downhill_below_the_limit(solver):
    problem = sc.lj_contacts(100.0)
    trial = sc.run_trial(problem, 0.25 * LIMIT, 20, solver=solver)
    assert trial.ok, trial.describe()
    e0 = problem.energy(problem.x0)
    x = problem.x0
    from openmm_hshake import dynamics
    for _ in range(5):
        x, _ = dynamics.step(x, problem.forces, problem.mobility, problem.constraints,
                             0.25 * LIMIT, solver=solver)
    assert problem.energy(x) < e0
    gap = np.linalg.norm(x[:8, None] - x[None, 8:], axis=-1).min() / sc.DIAMETER
    assert 0.95 < gap < 1.2  # the chains stay in contact near the LJ minimum


@pytest.mark.parametrize("solver", ["hshake", "newton"])
@pytest.mark.parametrize("factor", [2.0, 8.0, 64.0])
def test_beyond_the_limit_no_nan_and_no_broken_constraint(solver, factor):
    """Past the explicit limit: energy rise or a clear error, never NaN or a bad constraint."""
    problem = sc.lj_contacts(100.0)
    trial = sc.run_trial(problem, factor * LIMIT, 20, solver=solver)
    assert not trial.ok
    assert trial.failure["clear"] or trial.failure["kind"] == "energy rise", trial.describe()


def _lj_context(dt, scheme="euler"):
    particle = builders.chain(4, 1.0 * u.micrometer, 1.1 * u.micrometer, shape="straight",
                              lennard_jones=dict(sigma=1.0 * u.micrometer,
                                                 epsilon=100 * 300.0 * u.kelvin))
    scene = builders.Scene(particle.bead_radius)
    scene.add(particle, center=(0.0, 0.0, 0.0), name="a")
    scene.add(particle, center=(0.0, 1000.0, 0.0), name="b")  # in contact at r = σ
    mobility = sc.rpy()
    integrator = HSHAKEIntegrator(dt, mobility, scheme=scheme)
    context = mm.Context(scene.system, integrator, mm.Platform.getPlatformByName("Reference"))
    context.setPositions(scene.positions)
    integrator.bind(context)
    return context, integrator, scene


def test_integrator_lj_contact_runs_and_energy_falls():
    context, integrator, _ = _lj_context(0.25 * LIMIT)
    e = [context.getState(getEnergy=True).getPotentialEnergy().value_in_unit(
        u.kilojoule_per_mole)]
    for _ in range(10):
        integrator.step(1)
        e.append(context.getState(getEnergy=True).getPotentialEnergy().value_in_unit(
            u.kilojoule_per_mole))
    assert np.all(np.diff(e) < 0.0)


def test_integrator_coincident_lj_beads_raise_and_keep_the_state():
    """Beads on top of each other: infinite LJ force, NonFiniteForceError, state kept."""
    context, integrator, scene = _lj_context(0.25 * LIMIT)
    x = np.array(scene.positions.value_in_unit(u.nanometer))
    x[4:] += x[1] - x[4]  # chain b moved rigidly: its bead 0 onto bead 1 of chain a
    context.setPositions(x)
    before = sc.context_state(context)
    with pytest.raises(NonFiniteForceError, match="non-finite force"):
        integrator.step(1)
    after = sc.context_state(context)
    np.testing.assert_array_equal(after[0], before[0])
    assert after[1:] == before[1:]
