"""openmm-hshake: Stokesian dynamics of constrained sphere assemblies in OpenMM.

Rigid or flexible particles built from spheres, joined by holonomic distance,
angle and torsion constraints, move through a viscous fluid: OpenMM computes
the forces, a hydrodynamic mobility turns them into velocities, and the HSHAKE
algorithm of Kutteh (Phys. Rev. E 69, 011406, 2004) enforces the constraints
in the mobility metric.
"""

from . import errors, mobility, units
from .errors import *  # noqa: F401,F403
from .mobility import RPY, FreeDraining, RPYWall

__version__ = "0.1.0"

__all__ = ["FreeDraining", "RPY", "RPYWall", "errors", "mobility", "units", "__version__"]
__all__ += errors.__all__
