"""HSHAKEIntegrator inside OpenMM: Simulation, reporters, checkpoints, failures."""

import copy
import math
import os

import numpy as np
import openmm as mm
import openmm.app as app
import openmm.unit as u
import pytest

from openmm_hshake.constraints import add_angle_constraint, constraints_from_system
from openmm_hshake.errors import (ConstraintGeometryError, ConvergenceError,
                                  NonFiniteForceError, UnsupportedForceError,
                                  WallPenetrationError)
from openmm_hshake.integrator import HSHAKEIntegrator, restore_integrator
from openmm_hshake.mobility import RPY, RPYWall

RADIUS = 500.0  # nm, the paper's D = 1 µm
D = 2 * RADIUS
WATER = 1e-3 * u.pascal * u.second
F_S = 5.1313e-15 * u.newton  # the paper's gravity per sphere


def chain_system(n=5, height=3 * D, force=F_S, angle=True):
    """A bent chain of n beads with distances and one angle, pushed along x."""
    system = mm.System()
    for _ in range(n):
        system.addParticle(1.0)
    bond = 1.1 * D
    x = np.zeros((n, 3))
    direction = np.array([1.0, 0.0, 0.0])
    for i in range(1, n):
        if i == 3:
            direction = np.array([np.cos(0.6), np.sin(0.6), 0.0])
        x[i] = x[i - 1] + bond * direction
    x[:, 2] = height
    for i in range(n - 1):
        system.addConstraint(i, i + 1, bond)
    if angle:
        u_, v_ = x[1] - x[2], x[3] - x[2]
        add_angle_constraint(system, 1, 2, 3,
                             float(np.arccos(u_ @ v_ / np.linalg.norm(u_) / np.linalg.norm(v_))))
    push = mm.CustomExternalForce("-fx*x - fz*z")
    push.addGlobalParameter("fx", (force * u.AVOGADRO_CONSTANT_NA).value_in_unit(
        u.kilojoule_per_mole / u.nanometer))
    push.addGlobalParameter("fz", 0.0)
    for i in range(n):
        push.addParticle(i, [])
    system.addForce(push)
    topology = app.Topology()
    chain = topology.addChain()
    for i in range(n):
        topology.addAtom("B", None, topology.addResidue("CHN", chain))
    return system, topology, x


def make_simulation(platform="Reference", n=5, wall=False, tolerance=1e-10, scheme="euler",
                    solver="hshake", integrator_options=None, **kw):
    system, topology, x = chain_system(n, **kw)
    mobility = RPYWall(RADIUS * u.nanometer, WATER) if wall else RPY(RADIUS * u.nanometer,
                                                                       WATER)
    integrator = HSHAKEIntegrator(0.01 * u.second, mobility, scheme=scheme, solver=solver,
                                  tolerance=tolerance, **(integrator_options or {}))
    sim = app.Simulation(topology, system, integrator, mm.Platform.getPlatformByName(platform))
    sim.context.setPositions(x * u.nanometer)
    return sim


def positions(sim):
    return np.array(sim.context.getState(getPositions=True).getPositions(asNumpy=True)
                    .value_in_unit(u.nanometer))


def test_single_sphere_stokes_velocity_in_si():
    """One free sphere moves at F/(6πηa), computed here in SI units."""
    system = mm.System()
    system.addParticle(1.0)
    push = mm.CustomExternalForce("-f*x")
    push.addGlobalParameter("f", (F_S * u.AVOGADRO_CONSTANT_NA).value_in_unit(
        u.kilojoule_per_mole / u.nanometer))
    push.addParticle(0, [])
    system.addForce(push)
    integrator = HSHAKEIntegrator(0.005 * u.second, RPY(0.5 * u.micrometer, WATER))
    context = mm.Context(system, integrator, mm.Platform.getPlatformByName("Reference"))
    context.setPositions([mm.Vec3(0, 0, 0)] * u.nanometer)
    integrator.step(200)
    x = context.getState(getPositions=True).getPositions(asNumpy=True)[0, 0]
    v_si = 5.1313e-15 / (6 * math.pi * 1e-3 * 0.5e-6)  # m/s
    assert x.value_in_unit(u.meter) == pytest.approx(v_si * 200 * 0.005, rel=1e-12)
    assert context.getTime().value_in_unit(u.second) == pytest.approx(1.0, rel=1e-12)
    assert context.getStepCount() == 200


@pytest.mark.parametrize("platform", ["Reference", "CPU"])
def test_tight_tolerance_holds_on_openmm_platforms(platform):
    sim = make_simulation(platform, wall=True, tolerance=1e-10)
    sim.step(30)
    cs = constraints_from_system(sim.system)
    assert cs.residuals(positions(sim)).max() < 1e-10
    assert sim.integrator.last_report.solve.residual < 1e-10


def test_simulation_reporters_and_time(tmp_path):
    sim = make_simulation(wall=True)
    dcd = tmp_path / "run.dcd"
    log = tmp_path / "log.csv"
    sim.reporters.append(app.DCDReporter(str(dcd), 5))
    sim.reporters.append(app.StateDataReporter(str(log), 5, step=True, time=True,
                                               potentialEnergy=True, temperature=True))
    sim.step(20)
    assert sim.currentStep == 20
    assert sim.context.getTime().value_in_unit(u.second) == pytest.approx(0.2)
    lines = log.read_text().strip().splitlines()
    assert len(lines) == 5
    last = lines[-1].split(",")
    assert int(last[0]) == 20 and float(last[-1]) == 0.0  # overdamped: 0 K
    assert os.path.getsize(dcd) > 0
    stats = sim.integrator.statistics
    assert stats.n_steps == 20 and stats.mean_iterations >= 1


def test_run_for_clock_time():
    sim = make_simulation()
    sim.runForClockTime(0.5 * u.second)
    assert sim.currentStep > 0
    assert sim.context.getTime().value_in_unit(u.second) == pytest.approx(0.01 * sim.currentStep)


def test_checkpoint_continuation_is_bit_identical(tmp_path):
    sim = make_simulation(wall=True, scheme="rk4")
    sim.step(5)
    sim.saveCheckpoint(str(tmp_path / "c.chk"))
    sim.saveState(str(tmp_path / "s.xml"))
    sim.step(7)
    reference = positions(sim)
    sim.loadCheckpoint(str(tmp_path / "c.chk"))
    assert sim.currentStep == 5
    sim.step(7)
    np.testing.assert_array_equal(positions(sim), reference)
    sim.loadState(str(tmp_path / "s.xml"))
    sim.step(7)
    np.testing.assert_array_equal(positions(sim), reference)


def test_deepcopy_runs_the_same_trajectory():
    sim = make_simulation()
    clone = copy.deepcopy(sim.integrator)
    assert isinstance(clone, HSHAKEIntegrator) and clone.solver == "hshake"
    system, topology, x = chain_system()
    other = app.Simulation(topology, system, clone, mm.Platform.getPlatformByName("Reference"))
    other.context.setPositions(x * u.nanometer)
    sim.step(4)
    other.step(4)
    np.testing.assert_array_equal(positions(sim), positions(other))


def test_lost_python_class_fails_loudly_and_restores():
    sim = make_simulation()
    plain = mm.XmlSerializer.deserialize(mm.XmlSerializer.serialize(sim.integrator))
    assert not isinstance(plain, HSHAKEIntegrator)
    system, topology, x = chain_system()
    context = mm.Context(system, plain, mm.Platform.getPlatformByName("Reference"))
    context.setPositions(x * u.nanometer)
    plain.step(1)
    assert np.isnan(context.getState(getPositions=True).getPositions(asNumpy=True)
                    ._value).all()
    restored = restore_integrator(plain)
    assert isinstance(restored, HSHAKEIntegrator)
    assert restored.getConstraintTolerance() == sim.integrator.getConstraintTolerance()
    assert type(restored.mobility) is RPY
    assert restored.mobility.radius == sim.integrator.mobility.radius


@pytest.mark.parametrize("make_force", [
    lambda: mm.CMMotionRemover(),
    lambda: mm.AndersenThermostat(300, 1.0),
])
def test_refuses_forces_it_cannot_honour(make_force):
    system, topology, x = chain_system()
    force = make_force()
    index = system.addForce(force)
    integrator = HSHAKEIntegrator(0.01 * u.second, RPY(RADIUS, WATER))
    context = mm.Context(system, integrator, mm.Platform.getPlatformByName("Reference"))
    context.setPositions(x)
    with pytest.raises(UnsupportedForceError, match=type(force).__name__) as info:
        integrator.step(1)
    assert info.value.force_index == index
    assert f"removeForce({index})" in str(info.value)


def test_only_integration_force_groups_are_used():
    """A force outside the integration groups changes nothing."""
    runs = []
    for with_extra in (False, True):
        system, topology, x = chain_system(angle=False)
        if with_extra:
            extra = mm.CustomExternalForce("1e3*y")
            for i in range(system.getNumParticles()):
                extra.addParticle(i, [])
            extra.setForceGroup(3)
            system.addForce(extra)
        integrator = HSHAKEIntegrator(0.01 * u.second, RPY(RADIUS * u.nanometer, WATER))
        integrator.setIntegrationForceGroups({0})
        context = mm.Context(system, integrator, mm.Platform.getPlatformByName("Reference"))
        context.setPositions(x)
        integrator.step(3)
        runs.append(context.getState(getPositions=True).getPositions(asNumpy=True)._value)
    np.testing.assert_array_equal(runs[0], runs[1])
    assert np.abs(runs[0] - x).max() > 1.0  # it did move


def test_massless_particles_do_not_move():
    system, topology, x = chain_system(angle=False)
    system.addParticle(0.0)
    system.getForce(0).addParticle(5, [])
    x = np.vstack([x, [[0.0, 5 * D, 3 * D]]])
    integrator = HSHAKEIntegrator(0.01 * u.second, RPY(RADIUS * u.nanometer, WATER))
    context = mm.Context(system, integrator, mm.Platform.getPlatformByName("Reference"))
    context.setPositions(x)
    integrator.step(3)
    p = context.getState(getPositions=True).getPositions(asNumpy=True).value_in_unit(
        u.nanometer)
    np.testing.assert_array_equal(p[5], x[5])
    assert p[0, 0] > x[0, 0]


def _state(sim):
    st = sim.context.getState(getPositions=True)
    return (np.array(st.getPositions(asNumpy=True)._value), st.getTime()._value,
            sim.context.getStepCount())


def _assert_same_state(a, b):
    np.testing.assert_array_equal(a[0], b[0])
    assert a[1:] == b[1:]


def test_failed_step_keeps_last_good_state_convergence():
    sim = make_simulation(scheme="rk4")
    sim.step(2)
    before = _state(sim)
    sim.integrator._max_iterations = 1
    with pytest.raises(ConvergenceError, match="constraint"):
        sim.step(1)
    _assert_same_state(_state(sim), before)


def test_failed_step_keeps_last_good_state_nan_force():
    system, topology, x = chain_system(angle=False)
    bad = mm.CustomExternalForce("sqrt(x - 1e9)")
    for i in range(system.getNumParticles()):
        bad.addParticle(i, [])
    system.addForce(bad)
    integrator = HSHAKEIntegrator(0.01 * u.second, RPY(RADIUS * u.nanometer, WATER))
    sim = app.Simulation(topology, system, integrator, mm.Platform.getPlatformByName("Reference"))
    sim.context.setPositions(x)
    before = _state(sim)
    with pytest.raises(NonFiniteForceError, match="particle"):
        sim.step(1)
    _assert_same_state(_state(sim), before)


def test_failed_step_keeps_last_good_state_wall():
    # the force drives the chain into the wall: without sub-steps the step
    # would cross it; with them (the default) the beads end inside the wall
    # (closer than a radius), which strict mode refuses
    for options in ({"step_halving": 0}, {"strict": True}):
        sim = make_simulation(wall=True, height=1.2 * RADIUS, angle=False,
                              integrator_options=options)
        sim.context.setParameter("fz", -3.0)
        before = _state(sim)
        with pytest.raises(WallPenetrationError, match="bead"):
            sim.step(1)
        _assert_same_state(_state(sim), before)


def test_impossible_constraint_set_is_rejected_before_the_first_step():
    system, topology, x = chain_system(n=3, angle=False)
    system.addConstraint(0, 2, 5.0 * D)  # violates the triangle inequality with 1.1 D bonds
    integrator = HSHAKEIntegrator(0.01 * u.second, RPY(RADIUS * u.nanometer, WATER))
    context = mm.Context(system, integrator, mm.Platform.getPlatformByName("Reference"))
    context.setPositions(x)
    with pytest.raises(ConstraintGeometryError, match="triangle"):
        integrator.step(1)
    assert context.getStepCount() == 0
