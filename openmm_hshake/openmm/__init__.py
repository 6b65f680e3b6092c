"""Everything that imports OpenMM: the integrator, constraint carriers, reporters, aggregation.

* :mod:`.integrator`: :class:`HSHAKEIntegrator` (an ``openmm.CustomIntegrator``)
  and :func:`restore_integrator`;
* :mod:`.variable`: :class:`VariableHSHAKEIntegrator`, error-controlled steps;
* :mod:`.carriers`: angle and torsion constraints stored in an ``openmm.System``;
* :mod:`.reporters`: :class:`HSHAKEReporter`, per-step solver statistics, and
  :class:`ColloidDataReporter`, OpenMM's StateDataReporter in seconds (time,
  energy, progress, speed in simulated s per wall-clock hour);
* :mod:`.aggregation`: type-(2) runs, rigid bonds formed on contact.

(The package is ``openmm_hshake.openmm``; ``import openmm`` inside it still
means OpenMM itself, imports being absolute.)
"""

from .aggregation import AggregationReporter
from .carriers import add_angle_constraint, add_torsion_constraint, constraints_from_system
from .integrator import HSHAKEIntegrator, restore_integrator
from .reporters import ColloidDataReporter, HSHAKEReporter
from .variable import VariableHSHAKEIntegrator

__all__ = ["HSHAKEIntegrator", "VariableHSHAKEIntegrator", "restore_integrator", "HSHAKEReporter",
           "ColloidDataReporter", "AggregationReporter",
           "add_angle_constraint", "add_torsion_constraint", "constraints_from_system"]
