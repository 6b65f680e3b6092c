"""Angle and torsion constraints stored in an openmm.System (carrier forces)."""

import math

import numpy as np
import openmm
import openmm.unit as u
import pytest

from openmm_hshake.constraints import (
    ANGLE_CARRIER_NAME,
    CARRIER_FORCE_GROUP,
    TORSION_CARRIER_NAME,
    AngleConstraint,
    ConstraintSet,
    DistanceConstraint,
    TorsionConstraint,
    add_angle_constraint,
    add_torsion_constraint,
    carrier_force_groups,
    constraints_from_system,
)
from openmm_hshake.errors import ConstraintGeometryError


def make_system(n=6):
    system = openmm.System()
    for _ in range(n):
        system.addParticle(1.0)
    return system


def quadrimer_system():
    system = make_system(5)
    for i in range(3):
        system.addConstraint(i, i + 1, 1.001 * u.micrometer)
    add_angle_constraint(system, 0, 1, 2, 60 * u.degree)
    add_angle_constraint(system, 1, 2, 3, 2 * math.pi / 3)
    add_torsion_constraint(system, 0, 1, 2, 3, 0.0 * u.degree)
    return system


def round_trip(system):
    return openmm.XmlSerializer.deserialize(openmm.XmlSerializer.serialize(system))


def test_constraints_from_system():
    cs = constraints_from_system(quadrimer_system())
    assert isinstance(cs, ConstraintSet) and cs.n_particles == 5
    expected = [
        DistanceConstraint(0, 1, 1001.0),
        DistanceConstraint(1, 2, 1001.0),
        DistanceConstraint(2, 3, 1001.0),
        AngleConstraint(0, 1, 2, math.pi / 3),
        AngleConstraint(1, 2, 3, 2 * math.pi / 3),
        TorsionConstraint(0, 1, 2, 3, 0.0),
    ]
    assert [c.kind for c in cs] == [c.kind for c in expected]
    assert [c.particles for c in cs] == [c.particles for c in expected]
    np.testing.assert_allclose(cs.targets, [c.target for c in expected], rtol=1e-14)
    assert cs.targets[3] == pytest.approx(math.radians(60.0), rel=1e-15)
    cs.validate()


def test_xml_round_trip_preserves_constraints():
    system = quadrimer_system()
    before = constraints_from_system(system)
    restored = round_trip(system)
    after = constraints_from_system(restored)
    np.testing.assert_array_equal(after.kinds, before.kinds)
    np.testing.assert_array_equal(after.indices, before.indices)
    np.testing.assert_array_equal(after.targets, before.targets)
    assert after == before
    assert carrier_force_groups(restored) == (CARRIER_FORCE_GROUP,)
    # adding to the restored system reuses its carrier instead of making a new one
    add_angle_constraint(restored, 2, 3, 4, 1.0)
    names = [restored.getForce(i).getName() for i in range(restored.getNumForces())]
    assert names.count(ANGLE_CARRIER_NAME) == 1 and names.count(TORSION_CARRIER_NAME) == 1
    assert len(constraints_from_system(restored)) == len(before) + 1


def test_carriers_created_once_in_their_group():
    system = make_system()
    assert carrier_force_groups(system) == ()
    assert add_angle_constraint(system, 0, 1, 2, 1.0) == 0
    assert add_angle_constraint(system, 1, 2, 3, 1.5) == 1
    assert add_torsion_constraint(system, 0, 1, 2, 3, 0.3) == 0
    assert add_torsion_constraint(system, 1, 2, 3, 4, 4.0) == 1  # wrapped into (-pi, pi]
    assert system.getNumForces() == 2
    for force in system.getForces():
        assert force.getForceGroup() == CARRIER_FORCE_GROUP
    assert carrier_force_groups(system) == (CARRIER_FORCE_GROUP,)
    cs = constraints_from_system(system)
    assert cs.targets[-1] == pytest.approx(4.0 - 2 * math.pi)


def test_carrier_found_by_marker_when_renamed():
    system = make_system()
    add_angle_constraint(system, 0, 1, 2, 1.0)
    system.getForce(0).setName("renamed")
    system.getForce(0).setForceGroup(7)
    add_angle_constraint(system, 1, 2, 3, 1.0)
    assert system.getNumForces() == 1
    assert carrier_force_groups(round_trip(system)) == (7,)
    assert len(constraints_from_system(round_trip(system))) == 2


def test_carriers_have_zero_energy_and_force():
    system = quadrimer_system()
    context = openmm.Context(system, openmm.VerletIntegrator(0.001),
                             openmm.Platform.getPlatformByName("Reference"))
    rng = np.random.default_rng(3)
    context.setPositions(rng.normal(size=(5, 3)) * u.nanometer)
    state = context.getState(getEnergy=True, getForces=True, groups={CARRIER_FORCE_GROUP})
    assert state.getPotentialEnergy().value_in_unit(u.kilojoule_per_mole) == 0.0
    forces = state.getForces(asNumpy=True).value_in_unit(u.kilojoule_per_mole / u.nanometer)
    assert np.all(forces == 0.0)


def test_invalid_carrier_constraints_rejected():
    system = make_system(4)
    with pytest.raises(ConstraintGeometryError, match="particle 4"):
        add_angle_constraint(system, 0, 1, 4, 1.0)
    with pytest.raises(ConstraintGeometryError):
        add_angle_constraint(system, 0, 1, 2, 180 * u.degree)
    with pytest.raises(ConstraintGeometryError):
        add_torsion_constraint(system, 0, 1, 1, 2, 0.0)
    with pytest.raises(TypeError):
        add_angle_constraint(system, 0, 1, 2, 1.0 * u.nanometer)
    assert system.getNumForces() == 0
