"""Build OpenMM scenes from particles made of spheres (Kutteh 2004, Sec. IV).

* :mod:`.templates`: a :class:`Particle` is a template (bead coordinates in a
  local frame, its constraints, the bead radius, analytical properties);
  :func:`sphere`, :func:`rigid_dimer` (RSD), :func:`rigid_quadrimer` (RSQ)
  and :func:`chain` make them, with the orientation helpers;
* :mod:`.clusters`: :func:`rigid_cluster` and :func:`zmatrix_constraints`
  for a rigid cluster of any shape;
* :func:`pair_placements`: where two copies of a template go side by side
  (the sedimenting pairs of Sec. IV A);
* :func:`center_of_mass` is :func:`openmm_hshake.analysis.center_of_mass`
  (one implementation: frames or one configuration, bead subsets, masses);
* :mod:`.scene`: a :class:`Scene` places copies of templates in one
  ``openmm.System`` (constraints, carriers, external forces), with its
  Topology and positions.

Units: every physical argument accepts an :mod:`openmm.unit` Quantity; bare
floats are MD units (nm, kJ/mol, kJ/mol/nm, radians, dalton).
"""

from ..analysis import center_of_mass
from .clusters import rigid_cluster, zmatrix_constraints
from .scene import Scene
from .templates import (EXTERNAL_FORCE_GROUP, GAP_FACTOR, Particle, chain,
                        orientation_from_axis_angle, pair_placements, rigid_dimer,
                        rigid_quadrimer, sphere, tilted_gravity_direction)

__all__ = ["Particle", "Scene", "sphere", "rigid_dimer", "rigid_quadrimer", "chain",
           "rigid_cluster", "zmatrix_constraints", "orientation_from_axis_angle",
           "tilted_gravity_direction", "center_of_mass", "pair_placements", "GAP_FACTOR",
           "EXTERNAL_FORCE_GROUP"]
