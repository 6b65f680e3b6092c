"""Release 0.1.0's module of the mobility models: a thin re-export of :mod:`openmm_hshake.hydro`."""

from .hydro import (RPY, FreeDraining, LubricatedRPY, LubricatedRPYWall, MobilityModel,  # noqa: F401
                    RPYWall, WallModel)

__all__ = ["MobilityModel", "FreeDraining", "RPY", "RPYWall", "LubricatedRPY",
           "LubricatedRPYWall", "WallModel"]
