"""Release 0.1.0's module names, kept importable: one table and one import hook.

``import openmm_hshake.mobility`` (or ``from openmm_hshake.mobility import RPY``,
or unpickling an object of 0.1.0 whose class lives there) gives the module
that now holds that code: ``openmm_hshake.mobility`` *is*
``openmm_hshake.hydro``.  Nothing new should import these names.
"""

from __future__ import annotations

import functools
import importlib
import importlib.abc
import importlib.util
import sys
import warnings

__all__ = ["MOVED", "install", "renamed"]

PACKAGE = "openmm_hshake"

#: 0.1.0 module (under openmm_hshake) -> the module that holds its code now.
MOVED = {
    "mobility": "hydro",
    "lubrication": "hydro.lubricated",
    "sphere_wall": "hydro.sphere_wall",
    "two_sphere": "hydro.two_sphere",
    "stresslet": "hydro.stresslet",
    "hshake": "constraints.solvers",
    "integrator": "openmm.integrator",
    "reporters": "openmm.reporters",
    "aggregation": "openmm.aggregation",
    "scenes": "studies.scenes",
    "accuracy": "studies.accuracy",
    "sweep": "studies.sweep",
    "reproduce": "studies.paper",
}


def target(name):
    """The current module of the 0.1.0 module ``openmm_hshake.<name>``, imported."""
    return importlib.import_module(f"{PACKAGE}.{MOVED[name]}")


class _Finder(importlib.abc.MetaPathFinder, importlib.abc.Loader):
    """Finds ``openmm_hshake.<old name>`` and loads it as its current module."""

    def find_spec(self, fullname, path=None, target_=None):
        package, _, name = fullname.rpartition(".")
        if package == PACKAGE and name in MOVED:
            return importlib.util.spec_from_loader(fullname, self)
        return None

    def create_module(self, spec):
        module = target(spec.name.rpartition(".")[2])
        spec.loader_state = module.__spec__  # the import system will overwrite it
        return module

    def exec_module(self, module):
        # already executed under its current name; the import system has just
        # given it the legacy spec: give it back its own (so that it stays a
        # package and importlib.resources still finds its data)
        module.__spec__ = module.__spec__.loader_state


def install():
    """Put the finder on ``sys.meta_path`` (once)."""
    if not any(isinstance(f, _Finder) for f in sys.meta_path):
        sys.meta_path.append(_Finder())


def renamed(old, new, note=""):
    """Release 0.1.0's function name ``old`` for ``new``: calls it, with a DeprecationWarning."""

    @functools.wraps(new)
    def wrapper(*args, **kwargs):
        warnings.warn(f"{old} is now {new.__module__}.{new.__qualname__}{note}",
                      DeprecationWarning, stacklevel=2)
        return new(*args, **kwargs)

    wrapper.__doc__ = f"Release 0.1.0's name of :func:`{new.__module__}.{new.__qualname__}` " \
                      "(deprecated)."
    return wrapper
