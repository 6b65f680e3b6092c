"""openmm-hshake: Stokesian dynamics of constrained sphere assemblies in OpenMM.

Rigid or flexible particles built from spheres, joined by holonomic distance,
angle and torsion constraints, move through a viscous fluid: OpenMM computes
the forces, a hydrodynamic mobility turns them into velocities, and the HSHAKE
algorithm of Kutteh (Phys. Rev. E 69, 011406, 2004) enforces the constraints
in the mobility metric.

Layout (``docs/extending.md`` says where a new model, solver, scheme or
platform goes):

* :mod:`.hydro`: mobility models and their registry;
* :mod:`.constraints`: the constraint model and :mod:`.constraints.solvers`;
* :mod:`.dynamics`: predictors (the scheme registry), one step, step halving;
* :mod:`.openmm`: the integrator, constraint carriers, reporters, aggregation;
* :mod:`.builders`: particle templates, rigid clusters, scenes;
* :mod:`.analysis`: observables of trajectories;
* :mod:`.studies`: scenes, error against run time, sweeps, the paper;
* ``openmm_hshake.platforms``: the kernels (reference, cpu) and their registry;
* :mod:`.errors`, :mod:`.results`, :mod:`.units`: cross-cutting.
"""

from . import analysis, builders, constraints, dynamics, errors, hydro, results, units
from .constraints import (AngleConstraint, ConstraintSet, DistanceConstraint, TorsionConstraint,
                          add_angle_constraint, add_torsion_constraint)
from .errors import *  # noqa: F401,F403
from .hydro import RPY, FreeDraining, LubricatedRPY, LubricatedRPYWall, RPYWall
from .openmm import (ColloidDataReporter, HSHAKEIntegrator, HSHAKEReporter,
                     VariableHSHAKEIntegrator, restore_integrator)
from .results import ConstraintSolveResult, SolveStatus, StepReport
from .studies import scenes
from . import _legacy

_legacy.install()


def __getattr__(name):
    # openmm_hshake.mobility and the other module names of release 0.1.0
    if name in _legacy.MOVED:
        return _legacy.target(name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")

__version__ = "0.1.0"

__all__ = [
    "HSHAKEIntegrator", "VariableHSHAKEIntegrator", "restore_integrator", "HSHAKEReporter",
    "ColloidDataReporter",
    "FreeDraining", "RPY", "RPYWall", "LubricatedRPY", "LubricatedRPYWall",
    "DistanceConstraint", "AngleConstraint", "TorsionConstraint", "ConstraintSet",
    "add_angle_constraint", "add_torsion_constraint",
    "ConstraintSolveResult", "SolveStatus", "StepReport",
    "analysis", "builders", "constraints", "dynamics", "errors", "hydro", "results", "scenes",
    "units", "__version__",
]
__all__ += errors.__all__
