"""Holonomic constraints and the solvers that enforce them in the mobility metric.

* :mod:`.model`: distance, angle and torsion constraints and
  :class:`ConstraintSet` (the array form the solvers and kernels use; it owns
  its cached structure, :mod:`.layout`), with its validation;
* :mod:`.geometry`: the one implementation of bond angles and dihedrals;
* :mod:`.solvers`: HSHAKE and the other solvers, one module per family, and
  their registry.

The OpenMM carriers of angle and torsion constraints live in
:mod:`openmm_hshake.openmm.carriers`; their names are re-exported here
(``openmm_hshake.constraints.add_angle_constraint`` as in release 0.1.0).
"""

from .geometry import wrap_angle
from .model import (ANGLE, DISTANCE, KIND_NAMES, TORSION, AngleConstraint, Constraint,
                    ConstraintSet, DistanceConstraint, TorsionConstraint, constraint_kernels)

_CARRIER_NAMES = ("add_angle_constraint", "add_torsion_constraint", "constraints_from_system",
                  "carrier_force_groups", "CARRIER_FORCE_GROUP", "ANGLE_CARRIER_NAME",
                  "TORSION_CARRIER_NAME")

__all__ = ["DISTANCE", "ANGLE", "TORSION", "KIND_NAMES", "Constraint", "DistanceConstraint",
           "AngleConstraint", "TorsionConstraint", "ConstraintSet", "constraint_kernels",
           "wrap_angle", *_CARRIER_NAMES]


def __getattr__(name):
    # the carriers import OpenMM and this package; loading them lazily keeps
    # the constraint model free of OpenMM and the import graph acyclic
    if name in _CARRIER_NAMES:
        from ..openmm import carriers

        return getattr(carriers, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
