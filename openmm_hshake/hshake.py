"""Release 0.1.0's module of the constraint solvers: a thin re-export of
:mod:`openmm_hshake.constraints.solvers`."""

from .constraints.solvers import (DIVERGENCE_FACTOR, LocalCorrection,  # noqa: F401
                                  projected_velocities, scatter_to_particles, solve)

__all__ = ["SOLVERS", "solve", "projected_velocities", "LocalCorrection", "scatter_to_particles",
           "DIVERGENCE_FACTOR"]


def __getattr__(name):
    # SOLVERS grows when a solver is registered: read it from the registry
    if name == "SOLVERS":
        from .constraints import solvers

        return solvers.SOLVERS
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
