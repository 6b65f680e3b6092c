"""Hydrodynamics: mobility models that turn forces (and torques) into velocities.

* :mod:`.base`: :class:`MobilityModel` (units, validation, the shared verbs
  ``matrix``, ``apply``, ``pair_blocks``) and :class:`WallModel`, the wall
  piece of the models with a no-slip wall;
* :mod:`.farfield`: :class:`FreeDraining`, :class:`RPY`, :class:`RPYWall`,
  evaluated by the platform kernels;
* :mod:`.lubricated`: :class:`LubricatedRPY`, :class:`LubricatedRPYWall`,
  built on the far field with the exact two-sphere (:mod:`.two_sphere`) and
  sphere–wall (:mod:`.sphere_wall`) solutions and the stresslets
  (:mod:`.stresslet`);
* :mod:`.blocks`: the numpy pair-block math all of them (and the reference
  platform) share;
* :mod:`.registry`: name -> class -> stable serialisation code.
"""

from .base import MobilityModel, WallModel
from .farfield import RPY, FreeDraining, RPYWall
from .lubricated import LubricatedRPY, LubricatedRPYWall
from .registry import MODELS, get_model, model_by_code, register_model

__all__ = ["MobilityModel", "WallModel", "FreeDraining", "RPY", "RPYWall", "LubricatedRPY",
           "LubricatedRPYWall", "MODELS", "get_model", "model_by_code", "register_model"]
