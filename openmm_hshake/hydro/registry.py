"""The registry of mobility models: name -> class -> stable serialisation code.

:class:`~openmm_hshake.HSHAKEIntegrator` stores a model by its code (the
global variable ``hshake_mobility_model``) and :func:`~openmm_hshake.restore_integrator`
rebuilds it from the code, so a code never changes meaning: never renumber
one, never reuse one.  A new model is one :func:`register_model` call
(``docs/extending.md``).
"""

from __future__ import annotations

import dataclasses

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
MODELS = {}


def register_model(cls, code):
    """Register ``cls`` (a MobilityModel subclass with a new ``model`` name) under ``code``."""
    if not (isinstance(cls, type) and issubclass(cls, MobilityModel)):
        raise TypeError(f"{cls!r} is not a MobilityModel subclass")
    name = cls.model
    if not isinstance(name, str) or not name:
        raise ValueError(f"{cls.__name__}.model must be a non-empty name")
    if name in MODELS:
        raise ValueError(f"a mobility model named {name!r} is registered already")
    taken = {e.code: e.name for e in MODELS.values()}
    if int(code) in taken:
        raise ValueError(f"model code {code} belongs to {taken[int(code)]!r}: serialisation "
                         "codes are never reused")
    MODELS[name] = ModelEntry(name, int(code), cls)
    ordered = sorted(MODELS.values(), key=lambda e: e.code)
    MODELS.clear()
    MODELS.update((e.name, e) for e in ordered)
    return cls


def unregister_model(name):
    """Remove a model (for tests that register their own)."""
    del MODELS[name]


def get_model(name):
    """The :class:`ModelEntry` of the model named ``name``."""
    try:
        return MODELS[name]
    except KeyError:
        raise ValueError(f"unknown mobility model {name!r}; choose one of "
                         f"{list(MODELS)}") from None


def model_by_code(code):
    """The :class:`ModelEntry` with serialisation code ``code``."""
    for entry in MODELS.values():
        if entry.code == int(code):
            return entry
    raise ValueError(f"no mobility model has code {code!r} (known: "
                     f"{ {e.code: e.name for e in MODELS.values()} })")


# The codes of release 0.1.0; never renumber.
register_model(FreeDraining, 0)
register_model(RPY, 1)
register_model(RPYWall, 2)
register_model(LubricatedRPY, 3)
register_model(LubricatedRPYWall, 4)
