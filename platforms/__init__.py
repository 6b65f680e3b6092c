"""Per-hardware kernels behind openmm-hshake's public API.

Installed as ``openmm_hshake.platforms``.  Each platform is a module that
implements the array kernels listed in :mod:`openmm_hshake.platforms._kernel`:

``reference``
    Plain numpy, written for readability; the ground truth every other
    platform is tested against.
``cpu``
    Compiled with numba, parallel over cores, matrix-free mobility products.

A CUDA platform is not provided yet.  Platforms are imported lazily, so a
missing optional dependency (numba) only disables its platform; the reason is
kept in :func:`platform_load_failures`.
"""

from __future__ import annotations

import importlib

from ..errors import PlatformNotAvailableError
from ._kernel import check_platform

__all__ = ["get_platform", "available_platforms", "platform_load_failures", "PLATFORM_ORDER"]

# Fastest first.
_PLATFORMS = {
    "cpu": "openmm_hshake.platforms.cpu",
    "reference": "openmm_hshake.platforms.reference",
}
PLATFORM_ORDER = tuple(_PLATFORMS)

_loaded = {}
_failures = {}


def _load(name):
    if name in _loaded:
        return _loaded[name]
    if name in _failures:
        return None
    try:
        module = check_platform(importlib.import_module(_PLATFORMS[name]))
    except Exception as exc:  # an optional dependency may be missing or broken
        _failures[name] = f"{type(exc).__name__}: {exc}"
        return None
    _loaded[name] = module
    return module


def get_platform(name=None):
    """Return the kernel module of platform ``name`` (default: fastest that loads).

    Parameters
    ----------
    name : {"reference", "cpu"} or None

    Raises
    ------
    PlatformNotAvailableError
        If the platform is unknown or fails to load; the message says why.
    """
    if name is None:
        for candidate in PLATFORM_ORDER:
            module = _load(candidate)
            if module is not None:
                return module
        raise PlatformNotAvailableError(f"no platform could be loaded: {_failures}")
    if hasattr(name, "PLATFORM_NAME"):
        return name
    key = str(name).lower()
    if key not in _PLATFORMS:
        raise PlatformNotAvailableError(
            f"unknown platform {name!r}; known platforms are {sorted(_PLATFORMS)}"
        )
    module = _load(key)
    if module is None:
        raise PlatformNotAvailableError(f"platform {key!r} failed to load: {_failures[key]}")
    return module


def available_platforms():
    """Names of the platforms that load on this machine, fastest first."""
    return [name for name in PLATFORM_ORDER if _load(name) is not None]


def platform_load_failures():
    """Dict mapping platform name to the reason it failed to load."""
    for name in PLATFORM_ORDER:
        _load(name)
    return dict(_failures)
