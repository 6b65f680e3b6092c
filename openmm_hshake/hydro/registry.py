"""The registry of mobility models: name -> class -> stable serialisation code.

:class:`~openmm_hshake.HSHAKEIntegrator` stores a model by its code (the
global variable ``hshake_mobility_model``) and :func:`~openmm_hshake.restore_integrator`
rebuilds it from the code, so a code never changes meaning: never renumber
one, never reuse one.  A new model is one :func:`register_model` call
(``docs/extending.md``).
"""

from __future__ import annotations

import dataclasses

from ..registry import Registry
from .base import MobilityModel
from .farfield import RPY, FreeDraining, RPYWall
from .lubricated import LubricatedRPY, LubricatedRPYWall

__all__ = ["ModelEntry", "MODELS", "register_model", "unregister_model", "get_model",
           "model_by_code"]


@dataclasses.dataclass(frozen=True)
class ModelEntry:
    """A registered mobility model.

    Attributes
    ----------
    name : str
        ``cls.model``: the name scenes, the CLI and the sweeps use.
    code : int
        Stable serialisation code.
    cls : type
        The :class:`~openmm_hshake.hydro.base.MobilityModel` subclass.
    """

    name: str
    code: int
    cls: type


#: name -> ModelEntry, in code order.
MODELS = Registry("mobility model")


def register_model(cls, code):
    """Register ``cls`` (a MobilityModel subclass with a new ``model`` name) under ``code``."""
    if not (isinstance(cls, type) and issubclass(cls, MobilityModel)):
        raise TypeError(f"{cls!r} is not a MobilityModel subclass")
    if not isinstance(cls.model, str) or not cls.model:
        raise ValueError(f"{cls.__name__}.model must be a non-empty name")
    MODELS.register(ModelEntry(cls.model, code, cls))
    return cls


def unregister_model(name):
    """Remove a model (for tests that register their own)."""
    MODELS.unregister(name)


def get_model(name):
    """The :class:`ModelEntry` of the model named ``name``."""
    return MODELS.lookup(name)


def model_by_code(code):
    """The :class:`ModelEntry` with serialisation code ``code``."""
    return MODELS.by_code(code)


# The codes of release 0.1.0; never renumber.
register_model(FreeDraining, 0)
register_model(RPY, 1)
register_model(RPYWall, 2)
register_model(LubricatedRPY, 3)
register_model(LubricatedRPYWall, 4)
