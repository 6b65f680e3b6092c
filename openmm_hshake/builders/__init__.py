"""Build OpenMM scenes from particles made of spheres (Kutteh 2004, Sec. IV).

* :mod:`.templates`: a :class:`Particle` is a template (bead coordinates in a
  local frame, its constraints, the bead radius, analytical properties);
  :func:`sphere`, :func:`rigid_dimer` (RSD), :func:`rigid_quadrimer` (RSQ)
  and :func:`chain` make them, with the orientation helpers;
* :mod:`.clusters`: :func:`rigid_cluster` and :func:`zmatrix_constraints`
  for a rigid cluster of any shape;
* :func:`pair_placements`: where two copies of a template go side by side
  (the sedimenting pairs of Sec. IV A);
* :func:`center_of_mass`: one configuration's centre of mass, computed by
  :func:`openmm_hshake.analysis.center_of_mass` (the one implementation);
* :mod:`.scene`: a :class:`Scene` places copies of templates in one
  ``openmm.System`` (constraints, carriers, external forces), with its
  Topology and positions.

Units: every physical argument accepts an :mod:`openmm.unit` Quantity; bare
floats are MD units (nm, kJ/mol, kJ/mol/nm, radians, dalton).
"""

from .. import _legacy, analysis
from .clusters import rigid_cluster, zmatrix_constraints
from .scene import Scene
from .templates import (EXTERNAL_FORCE_GROUP, GAP_FACTOR, Particle, chain,
                        orientation_from_axis_angle, pair_placements, rigid_dimer,
                        rigid_quadrimer, sphere, tilted_gravity_direction)

__all__ = ["Particle", "Scene", "sphere", "rigid_dimer", "rigid_quadrimer", "chain",
           "rigid_cluster", "zmatrix_constraints", "orientation_from_axis_angle",
           "tilted_gravity_direction", "center_of_mass", "pair_placements", "GAP_FACTOR",
           "EXTERNAL_FORCE_GROUP"]


def center_of_mass(positions, masses=None):
    """Centre of mass of one configuration, shape (3,) in nm (release 0.1.0's signature).

    Parameters
    ----------
    positions : array_like or openmm.unit.Quantity, shape (n, 3)
        Bare floats are nm.
    masses : array_like or openmm.unit.Quantity, shape (n,), optional
        Default: equal masses (the centroid); bare numbers are dalton.

    The computation is :func:`openmm_hshake.analysis.center_of_mass`, which
    also takes frames and bead subsets.
    """
    return analysis.center_of_mass(positions, masses=masses)[0]


sedimenting_pair = _legacy.renamed(
    "openmm_hshake.builders.sedimenting_pair", pair_placements,
    " (the scene of that name is openmm_hshake.scenes.sedimenting_pair)")
