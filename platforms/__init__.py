"""Per-hardware kernels behind openmm-hshake's public API, and their registry.

Installed as ``openmm_hshake.platforms``.  Each platform is a package that
implements the array kernels of :mod:`openmm_hshake.platforms.protocol`
(which also holds the codes every platform shares):

``reference``
    Plain numpy, written for readability; the ground truth every other
    platform is tested against.
``cpu``
    Compiled with numba, parallel over cores, matrix-free mobility products.

A CUDA platform is not provided yet; ``docs/extending.md`` says how one is
added (a package here and one :func:`register_platform` entry).  Platforms
are imported lazily, so a missing optional dependency (numba) only disables
its platform; the reason is kept in :func:`platform_load_failures`.  Nothing
outside ``platforms/`` imports a platform's modules: the library asks
:func:`get_platform`.
"""

from __future__ import annotations

import dataclasses
import importlib

from ..errors import PlatformNotAvailableError
from ..registry import Registry
from .protocol import check_platform

__all__ = ["PlatformEntry", "PLATFORMS", "register_platform", "get_platform",
           "available_platforms", "platform_load_failures", "platform_code",
           "platform_from_code", "PLATFORM_ORDER"]


@dataclasses.dataclass(frozen=True)
class PlatformEntry:
    """A registered kernel platform.

    Attributes
    ----------
    name : str
    code : int
        Stable serialisation code (the integrator's ``hshake_platform``; 0 is
        reserved for "none chosen": the fastest that loads).
    module : str
        The module that implements the protocol, imported on first use.
    speed_rank : int
        Lower is tried first when no platform is named.
    """

    name: str
    code: int
    module: str
    speed_rank: int


#: name -> PlatformEntry, in code order; code 0 means "none chosen".
PLATFORMS = Registry("platform", PlatformEntry, reserved=(0,))

_loaded = {}
_failures = {}


def register_platform(name, code, module, speed_rank):
    """Register a platform package; its name and code must both be new."""
    return PLATFORMS.register(PlatformEntry(name, int(code), module, int(speed_rank)))


def __getattr__(name):
    if name == "PLATFORM_ORDER":  # the names, fastest first
        return _order()
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def _order():
    return tuple(sorted(PLATFORMS, key=lambda k: PLATFORMS[k].speed_rank))


# The codes of release 0.1.0; never renumber.
register_platform("cpu", 2, "openmm_hshake.platforms.cpu", speed_rank=10)
register_platform("reference", 1, "openmm_hshake.platforms.reference", speed_rank=100)


def _load(name):
    if name in _loaded:
        return _loaded[name]
    if name in _failures:
        return None
    try:
        module = check_platform(importlib.import_module(PLATFORMS[name].module))
    except Exception as exc:  # an optional dependency may be missing or broken
        _failures[name] = f"{type(exc).__name__}: {exc}"
        return None
    _loaded[name] = module
    return module


def get_platform(name=None):
    """Return the kernel module of platform ``name`` (default: fastest that loads).

    Parameters
    ----------
    name : {"reference", "cpu"}, a platform module, or None

    Raises
    ------
    PlatformNotAvailableError
        If the platform is unknown or fails to load; the message says why.
    """
    if name is None:
        for candidate in _order():
            module = _load(candidate)
            if module is not None:
                return module
        raise PlatformNotAvailableError(f"no platform could be loaded: {_failures}")
    if hasattr(name, "PLATFORM_NAME"):
        return name
    key = str(name).lower()
    if key not in PLATFORMS:
        raise PlatformNotAvailableError(
            f"unknown platform {name!r}; known platforms are {sorted(PLATFORMS)}"
        )
    module = _load(key)
    if module is None:
        raise PlatformNotAvailableError(f"platform {key!r} failed to load: {_failures[key]}")
    return module


def platform_code(name):
    """The serialisation code of platform ``name``; 0 for ``None`` (fastest that loads)."""
    return 0 if name is None else PLATFORMS.lookup(name).code


def platform_from_code(code):
    """The platform name stored as ``code`` (``None`` for 0)."""
    return None if int(code) == 0 else PLATFORMS.by_code(code).name


def available_platforms():
    """Names of the platforms that load on this machine, fastest first."""
    return [name for name in _order() if _load(name) is not None]


def platform_load_failures():
    """Dict mapping platform name to the reason it failed to load."""
    for name in _order():
        _load(name)
    return dict(_failures)
