"""Angle and torsion constraints carried by an OpenMM System, and reading them back.

An :class:`openmm.System` only knows distance constraints.
:func:`add_angle_constraint` and :func:`add_torsion_constraint` store angle
and torsion constraints in zero-energy carrier forces (a
:class:`openmm.CustomAngleForce` and a :class:`openmm.CustomTorsionForce` in
force group :data:`CARRIER_FORCE_GROUP`) that survive
:class:`openmm.XmlSerializer` round trips; :func:`constraints_from_system`
reads all three kinds back.
"""

from __future__ import annotations


import openmm

from ..errors import ConstraintGeometryError
from ..constraints.model import (AngleConstraint, ConstraintSet, DistanceConstraint,
                                 TorsionConstraint)

__all__ = ["add_angle_constraint", "add_torsion_constraint", "constraints_from_system",
           "carrier_force_groups", "CARRIER_FORCE_GROUP", "ANGLE_CARRIER_NAME",
           "TORSION_CARRIER_NAME"]

CARRIER_FORCE_GROUP = 31
ANGLE_CARRIER_NAME = "HSHAKEAngleConstraints"
TORSION_CARRIER_NAME = "HSHAKETorsionConstraints"
_ANGLE_MARKER = "hshake_angle_constraint_carrier"
_TORSION_MARKER = "hshake_torsion_constraint_carrier"
_TARGET_PARAMETER = "hshake_target"


def _global_names(force):
    return {force.getGlobalParameterName(i) for i in range(force.getNumGlobalParameters())}


def _is_carrier(force, cls, name, marker):
    return isinstance(force, cls) and (force.getName() == name or marker in _global_names(force))


def _carriers(system, cls, name, marker):
    return [
        system.getForce(i)
        for i in range(system.getNumForces())
        if _is_carrier(system.getForce(i), cls, name, marker)
    ]


def _carrier(system, cls, name, marker):
    found = _carriers(system, cls, name, marker)
    if found:
        return found[0]
    force = cls("0")
    force.setName(name)
    force.addGlobalParameter(marker, 1.0)
    if cls is openmm.CustomAngleForce:
        force.addPerAngleParameter(_TARGET_PARAMETER)
    else:
        force.addPerTorsionParameter(_TARGET_PARAMETER)
    force.setForceGroup(CARRIER_FORCE_GROUP)
    system.addForce(force)
    return force


def _check_particles(system, particles):
    n = system.getNumParticles()
    for p in particles:
        if p >= n:
            raise ConstraintGeometryError(
                f"particle {p} does not exist: the system has {n} particles", None, particles
            )


def add_angle_constraint(system, a, b, c, angle):
    """Store an angle constraint a-b-c (angle at b) in ``system``.

    The constraint lives in a zero-energy :class:`openmm.CustomAngleForce`
    named :data:`ANGLE_CARRIER_NAME` in force group
    :data:`CARRIER_FORCE_GROUP`, created on first use; it survives
    :class:`openmm.XmlSerializer` round trips.  Only the HSHAKE integrator
    enforces it: other integrators see a force that does nothing.

    Parameters
    ----------
    system : openmm.System
    a, b, c : int
        Particle indices.
    angle : openmm.unit.Quantity or float
        Target angle, strictly between 0 and 180 degrees; bare floats are
        radians.

    Returns
    -------
    int
        Index of the angle within the carrier force.
    """
    con = AngleConstraint(a, b, c, angle)
    _check_particles(system, con.particles)
    force = _carrier(system, openmm.CustomAngleForce, ANGLE_CARRIER_NAME, _ANGLE_MARKER)
    return force.addAngle(*con.particles, [con.target])


def add_torsion_constraint(system, a, b, c, d, angle):
    """Store a torsion constraint a-b-c-d in ``system``.

    Like :func:`add_angle_constraint`, with a zero-energy
    :class:`openmm.CustomTorsionForce` named :data:`TORSION_CARRIER_NAME`.

    Parameters
    ----------
    system : openmm.System
    a, b, c, d : int
        Particle indices.
    angle : openmm.unit.Quantity or float
        Target signed dihedral (IUPAC convention); bare floats are radians.
        Wrapped into (-π, π].

    Returns
    -------
    int
        Index of the torsion within the carrier force.
    """
    con = TorsionConstraint(a, b, c, d, angle)
    _check_particles(system, con.particles)
    force = _carrier(system, openmm.CustomTorsionForce, TORSION_CARRIER_NAME, _TORSION_MARKER)
    return force.addTorsion(*con.particles, [con.target])


def _target_slot(force, n_parameters, getter):
    names = [getter(i) for i in range(n_parameters)]
    if _TARGET_PARAMETER not in names:
        raise ValueError(
            f"force {force.getName()!r} looks like an HSHAKE carrier but has no "
            f"per-term parameter {_TARGET_PARAMETER!r}"
        )
    return names.index(_TARGET_PARAMETER)


def constraints_from_system(system, platform=None):
    """Every HSHAKE constraint stored in ``system``, as a :class:`ConstraintSet`.

    Order: the System's distance constraints (``system.getConstraintParameters``)
    in their order, then the angle carriers' angles, then the torsion
    carriers' torsions.

    Parameters
    ----------
    system : openmm.System
    platform : {"reference", "cpu"} or None
        Kernel platform of the returned set.
    """
    items = []
    for i in range(system.getNumConstraints()):
        p, q, d = system.getConstraintParameters(i)
        items.append(DistanceConstraint(p, q, d))
    for force in _carriers(system, openmm.CustomAngleForce, ANGLE_CARRIER_NAME, _ANGLE_MARKER):
        slot = _target_slot(force, force.getNumPerAngleParameters(),
                            force.getPerAngleParameterName)
        for i in range(force.getNumAngles()):
            a, b, c, params = force.getAngleParameters(i)
            items.append(AngleConstraint(a, b, c, float(params[slot])))
    for force in _carriers(system, openmm.CustomTorsionForce, TORSION_CARRIER_NAME,
                           _TORSION_MARKER):
        slot = _target_slot(force, force.getNumPerTorsionParameters(),
                            force.getPerTorsionParameterName)
        for i in range(force.getNumTorsions()):
            a, b, c, d, params = force.getTorsionParameters(i)
            items.append(TorsionConstraint(a, b, c, d, float(params[slot])))
    return ConstraintSet(items, system.getNumParticles(), platform=platform)


def carrier_force_groups(system):
    """Sorted tuple of the force groups that hold HSHAKE carrier forces.

    The integrator leaves these groups out when it asks OpenMM for forces.
    """
    groups = set()
    for cls, name, marker in (
        (openmm.CustomAngleForce, ANGLE_CARRIER_NAME, _ANGLE_MARKER),
        (openmm.CustomTorsionForce, TORSION_CARRIER_NAME, _TORSION_MARKER),
    ):
        groups.update(f.getForceGroup() for f in _carriers(system, cls, name, marker))
    return tuple(sorted(groups))
