"""The far-field mobility models, evaluated by the platform kernels.

Three models share one small interface (``matrix``, ``apply``,
``pair_blocks``):

* :class:`FreeDraining` -- Stokes drag only, no hydrodynamic interactions;
* :class:`RPY` -- Rotne–Prager–Yamakawa in unbounded fluid, with the overlap
  regularisation for r < 2a;
* :class:`RPYWall` -- Rotne–Prager–Blake (Swan & Brady 2007) above a no-slip
  plane wall, damped so that beads overlapping the wall keep the matrix
  positive definite.

Units and the shared verbs are those of :class:`~openmm_hshake.hydro.base.MobilityModel`.

Warnings
--------
These are far-field (RPY-level) mobilities.  They do not resolve lubrication:
near contact, and near the wall below a gap of about one radius, they differ
from the exact two-sphere and sphere-wall solutions (and from the multipole
mobility of Kutteh 2004) by several per cent up to orders of magnitude at
contact.  See ``docs/validation.md``.
"""

from __future__ import annotations

from .base import MobilityModel, WallModel

__all__ = ["FreeDraining", "RPY", "RPYWall"]


class FreeDraining(MobilityModel):
    """Stokes drag only: μ_ij = δ_ij/(6πηa), no hydrodynamic interactions.

    Parameters are those of :class:`MobilityModel`.
    """

    model = "free_draining"
    has_hydrodynamic_interactions = False


class RPY(MobilityModel):
    """Rotne–Prager–Yamakawa mobility in unbounded fluid.

    All four blocks (UF, UT, WF, WT) with the overlap regularisation for
    r < 2a (Wajnryb et al. 2013), which keeps the matrix positive definite for
    every configuration.  Parameters are those of :class:`MobilityModel`.

    References
    ----------
    Rotne & Prager, J. Chem. Phys. 50, 4831 (1969); Yamakawa, J. Chem. Phys.
    53, 436 (1970); Wajnryb, Mizerski, Zuk & Szymczak, JFM 731, R3 (2013).
    """

    model = "rpy"


class RPYWall(WallModel, MobilityModel):
    """Rotne–Prager–Blake mobility above a no-slip wall at z = ``wall_z``.

    The fluid fills z > wall_z.  Rotations follow the right-handed convention
    (a sphere pushed along +x rotates with ω_y > 0, as if rolling on the
    wall).  Beads whose centre lies within one radius of the wall are handled
    with the damping M = B·M̃(z_eff)·B, z_eff = max(z, a), b_i = z_i/a, which
    keeps the matrix positive definite; a bead whose centre lies below the
    wall raises :class:`~openmm_hshake.errors.WallPenetrationError`.

    Parameters
    ----------
    radius, viscosity, platform
        As :class:`MobilityModel`.
    wall_z : openmm.unit.Quantity or float
        Height of the wall plane; bare floats are nm.

    References
    ----------
    Swan & Brady, Phys. Fluids 19, 113306 (2007), App. C; Usabiaga et al.,
    J. Chem. Phys. 146, 134104 (2017), damping near the wall.
    """

    model = "rpy_wall"

    def __init__(self, radius, viscosity, wall_z=0.0, platform=None):
        super().__init__(radius, viscosity, platform=platform)
        self._init_wall(wall_z)

    def _prepare(self, positions):
        return self._shift_to_wall(super()._prepare(positions))
