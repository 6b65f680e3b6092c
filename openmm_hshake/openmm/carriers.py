"""Angle and torsion constraints and bead radii carried by an OpenMM System.

An :class:`openmm.System` only knows distance constraints.
:func:`add_angle_constraint` and :func:`add_torsion_constraint` store angle
and torsion constraints in zero-energy carrier forces (a
:class:`openmm.CustomAngleForce` and a :class:`openmm.CustomTorsionForce` in
force group :data:`CARRIER_FORCE_GROUP`) that survive
:class:`openmm.XmlSerializer` round trips; :func:`constraints_from_system`
reads all three kinds back.

:func:`record_bead_radius` stores the radius the beads were built with in the
same way (a zero-energy :class:`openmm.CustomExternalForce`), so that the
radius travels with the System; :func:`bead_radii_from_system` reads it back.
"""

from __future__ import annotations


import operator

import numpy as np
import openmm

from .. import units
from ..errors import ConstraintGeometryError
from ..constraints.model import (AngleConstraint, ConstraintSet, DistanceConstraint,
                                 TorsionConstraint)

__all__ = ["add_angle_constraint", "add_torsion_constraint", "constraints_from_system",
           "record_bead_radius", "bead_radii_from_system", "carrier_force_groups",
           "CARRIER_FORCE_GROUP", "ANGLE_CARRIER_NAME", "TORSION_CARRIER_NAME",
           "BEAD_RADIUS_CARRIER_NAME"]

CARRIER_FORCE_GROUP = 31
ANGLE_CARRIER_NAME = "HSHAKEAngleConstraints"
TORSION_CARRIER_NAME = "HSHAKETorsionConstraints"
BEAD_RADIUS_CARRIER_NAME = "HSHAKEBeadRadius"
_ANGLE_MARKER = "hshake_angle_constraint_carrier"
_TORSION_MARKER = "hshake_torsion_constraint_carrier"
_RADIUS_MARKER = "hshake_bead_radius_carrier"
_TARGET_PARAMETER = "hshake_target"
_RADIUS_PARAMETER = "hshake_radius"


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
    elif cls is openmm.CustomTorsionForce:
        force.addPerTorsionParameter(_TARGET_PARAMETER)
    else:
        force.addPerParticleParameter(_RADIUS_PARAMETER)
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


# --------------------------------------------------------------------------
# bead radius


def _radius_carriers(system):
    return _carriers(system, openmm.CustomExternalForce, BEAD_RADIUS_CARRIER_NAME,
                     _RADIUS_MARKER)


def _bead_radius_carrier(system):
    """The bead-radius carrier force of ``system``, created on first use."""
    return _carrier(system, openmm.CustomExternalForce, BEAD_RADIUS_CARRIER_NAME,
                    _RADIUS_MARKER)


def _radius_slot(force):
    names = [force.getPerParticleParameterName(i)
             for i in range(force.getNumPerParticleParameters())]
    if _RADIUS_PARAMETER not in names:
        raise ValueError(
            f"force {force.getName()!r} looks like the HSHAKE bead-radius carrier but has "
            f"no per-particle parameter {_RADIUS_PARAMETER!r}")
    return names.index(_RADIUS_PARAMETER)


def _particle_list(system, particles):
    n = system.getNumParticles()
    out = []
    for p in particles:
        try:
            i = operator.index(p)
        except TypeError:
            raise TypeError(f"particle indices must be integers, got {p!r}") from None
        if not 0 <= i < n:
            raise IndexError(f"particle {p!r} does not exist: the System has {n} particles "
                             f"(indices 0 to {n - 1})")
        out.append(i)
    return out


def record_bead_radius(system, particles, radius):
    """Record in ``system`` the radius the given beads were built with.

    The radius lives in a zero-energy :class:`openmm.CustomExternalForce`
    named :data:`BEAD_RADIUS_CARRIER_NAME`, with one term per bead, in force
    group :data:`CARRIER_FORCE_GROUP` (which the integrator leaves out),
    created on first use; it survives :class:`openmm.XmlSerializer` round
    trips.  Other integrators see a force that does nothing.
    :class:`openmm_hshake.builders.Scene` records every bead it adds.

    Parameters
    ----------
    system : openmm.System
    particles : iterable of int
        Particle indices.  A particle recorded before gets the new radius
        (its record is updated, not duplicated).
    radius : openmm.unit.Quantity or float
        Bead radius, positive; bare floats are nm.

    See Also
    --------
    bead_radii_from_system
    """
    r = units.positive_scalar(radius, units.LENGTH, "radius")
    idx = _particle_list(system, particles)
    if not idx:
        return
    force = _bead_radius_carrier(system)
    existing = {}
    if force.getNumParticles():
        slot = _radius_slot(force)
        width = force.getNumPerParticleParameters()
        for k in range(force.getNumParticles()):
            existing[force.getParticleParameters(k)[0]] = k
    else:
        slot, width = 0, force.getNumPerParticleParameters()
    params = [0.0] * width
    params[slot] = r
    for i in idx:
        if i in existing:
            force.setParticleParameters(existing[i], i, params)
        else:
            existing[i] = force.addParticle(i, params)


def _append_bead_radius(force, particles, radius):
    """Append records for particles known to have none (the Scene's fast path)."""
    params = [float(radius)]
    for i in particles:
        force.addParticle(int(i), params)


def bead_radii_from_system(system):
    """The bead radii recorded in ``system`` by :func:`record_bead_radius`, in nm.

    Parameters
    ----------
    system : openmm.System

    Returns
    -------
    ndarray of float64, shape (system.getNumParticles(),), or None
        Each particle's recorded radius in nm, NaN for a particle without a
        record; ``None`` when the System records no radius at all (e.g. it
        was not built by :class:`openmm_hshake.builders.Scene`).  Where a
        particle has several records, the last one counts.
    """
    forces = _radius_carriers(system)
    if not any(f.getNumParticles() for f in forces):
        return None
    n = system.getNumParticles()
    out = np.full(n, np.nan)
    for force in forces:
        if not force.getNumParticles():
            continue
        slot = _radius_slot(force)
        for k in range(force.getNumParticles()):
            i, params = force.getParticleParameters(k)
            if not 0 <= i < n:
                raise ValueError(
                    f"the bead-radius carrier {force.getName()!r} records particle {i}, but "
                    f"the System has {n} particles")
            out[i] = float(params[slot])
    return out


def carrier_force_groups(system):
    """Sorted tuple of the force groups that hold HSHAKE carrier forces.

    The angle, torsion and bead-radius carriers.  The integrator leaves these
    groups out when it asks OpenMM for forces.
    """
    groups = set()
    for cls, name, marker in (
        (openmm.CustomAngleForce, ANGLE_CARRIER_NAME, _ANGLE_MARKER),
        (openmm.CustomTorsionForce, TORSION_CARRIER_NAME, _TORSION_MARKER),
        (openmm.CustomExternalForce, BEAD_RADIUS_CARRIER_NAME, _RADIUS_MARKER),
    ):
        groups.update(f.getForceGroup() for f in _carriers(system, cls, name, marker))
    return tuple(sorted(groups))
