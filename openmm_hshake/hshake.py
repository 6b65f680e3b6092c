"""Release 0.1.0's module of the constraint solvers: a thin re-export of
:mod:`openmm_hshake.constraints.solvers` (whose ``SOLVERS`` also lists solvers
registered later)."""

from .constraints.solvers import (DIVERGENCE_FACTOR, LocalCorrection,  # noqa: F401
                                  projected_velocities, scatter_to_particles, solve)

__all__ = ["SOLVERS", "solve", "projected_velocities", "LocalCorrection", "scatter_to_particles",
           "DIVERGENCE_FACTOR"]


def __getattr__(name):
    if name == "SOLVERS":  # read live: solvers registered later are listed too
        from .constraints import solvers

        return solvers.SOLVERS
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
