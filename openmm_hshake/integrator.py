"""Release 0.1.0's module of the integrator: a thin re-export of
:mod:`openmm_hshake.openmm.integrator`."""

from .openmm.integrator import HSHAKEIntegrator, restore_integrator  # noqa: F401

__all__ = ["HSHAKEIntegrator", "restore_integrator"]
