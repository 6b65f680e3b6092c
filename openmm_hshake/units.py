"""Unit conversion at the public boundary.

Kernels never see units: every physical value is converted once, here, to
OpenMM's MD unit system

========== ===================================================
quantity   MD unit
========== ===================================================
length     nm
time       ps
energy     kJ/mol  (molar!)
force      kJ/mol/nm
velocity   nm/ps
viscosity  kJ/mol · ps / nm³  (= Pa·s × N_A × 1e-18)
mobility   (nm/ps) / (kJ/mol/nm)
========== ===================================================

Because OpenMM energies are molar, a per-particle physical quantity such as a
force in newtons or a viscosity in Pa·s is multiplied by Avogadro's number on
the way in.  The Stokes mobility of a sphere is therefore
``1 / (6 π η a N_A)`` in MD units.  Bare floats are taken to be already in
MD units (or, for the mobility models used on their own, in any consistent
unit system).
"""

from __future__ import annotations

import math

import numpy as np
import openmm.unit as u

__all__ = [
    "LENGTH",
    "TIME",
    "FORCE",
    "VISCOSITY",
    "ENERGY",
    "to_md",
    "positions_to_md",
    "stokes_mobility",
    "thermal_energy",
    "format_length",
]

LENGTH = u.nanometer
TIME = u.picosecond
ENERGY = u.kilojoule_per_mole
FORCE = u.kilojoule_per_mole / u.nanometer
VISCOSITY = u.kilojoule_per_mole * u.picosecond / u.nanometer**3
MOBILITY = (u.nanometer / u.picosecond) / FORCE
ANGLE = u.radian


def to_md(value, unit, name="value"):
    """Convert ``value`` to a bare number (or float64 array) in MD ``unit``.

    Parameters
    ----------
    value : float, array_like or openmm.unit.Quantity
        A bare number is assumed to be in MD units already.  A Quantity may be
        molar (kJ/mol/nm) or per particle (N, Pa·s); per-particle quantities
        are multiplied by Avogadro's number.
    unit : openmm.unit.Unit
        The MD unit wanted, e.g. :data:`VISCOSITY`.
    name : str
        Used in the error message.

    Raises
    ------
    TypeError
        If the Quantity's unit is not compatible with ``unit``.
    """
    if not u.is_quantity(value):
        if isinstance(value, (list, tuple)) and value and u.is_quantity(value[0]):
            return np.array([to_md(v, unit, name) for v in value], dtype=float)
        return value
    if value.unit.is_compatible(unit):
        out = value.value_in_unit(unit)
    else:
        molar = value * u.AVOGADRO_CONSTANT_NA
        if not molar.unit.is_compatible(unit):
            raise TypeError(
                f"{name} has unit {value.unit}, which is not compatible with {unit} "
                f"(or with {unit} per mole)"
            )
        out = molar.value_in_unit(unit)
    if isinstance(out, (list, tuple)):
        out = np.asarray([np.asarray(v, dtype=float) for v in out], dtype=float)
    return out


def positions_to_md(positions, name="positions"):
    """Return positions as a C-contiguous float64 array of shape (n, 3)."""
    arr = np.ascontiguousarray(to_md(positions, LENGTH, name), dtype=np.float64)
    if arr.ndim == 1 and arr.size % 3 == 0:
        arr = arr.reshape(-1, 3)
    if arr.ndim != 2 or arr.shape[1] != 3:
        raise ValueError(f"{name} must have shape (n_particles, 3), got {arr.shape}")
    return arr


def positive_scalar(value, unit, name):
    """Convert ``value`` to a positive finite float in MD ``unit``."""
    x = to_md(value, unit, name)
    try:
        x = float(x)
    except TypeError as exc:  # pragma: no cover - defensive
        raise TypeError(f"{name} must be a scalar, got {value!r}") from exc
    if not math.isfinite(x) or x <= 0.0:
        raise ValueError(f"{name} must be positive and finite, got {value!r}")
    return x


def stokes_mobility(radius, viscosity):
    """Stokes translational mobility 1/(6πηa) as a Quantity in MD units.

    Parameters
    ----------
    radius : openmm.unit.Quantity or float
        Sphere radius; bare floats are nm.
    viscosity : openmm.unit.Quantity or float
        Fluid viscosity, compatible with Pa·s; bare floats are kJ/mol·ps/nm³.

    Returns
    -------
    openmm.unit.Quantity
        In (nm/ps)/(kJ/mol/nm).
    """
    a = positive_scalar(radius, LENGTH, "radius")
    eta = positive_scalar(viscosity, VISCOSITY, "viscosity")
    return (1.0 / (6.0 * math.pi * eta * a)) * MOBILITY


def thermal_energy(temperature):
    """k_B T as a molar energy Quantity (kJ/mol)."""
    if u.is_quantity(temperature):
        t = temperature.value_in_unit(u.kelvin)
    else:
        t = float(temperature)
    return (u.MOLAR_GAS_CONSTANT_R * t * u.kelvin).in_units_of(ENERGY)


def format_length(nm, digits=4):
    """A length for a message, in nm and µm: ``format_length(523.4)`` -> '523.4 nm (0.5234 µm)'.

    Parameters
    ----------
    nm : float or openmm.unit.Quantity
        A length; bare floats are nm.
    digits : int
        Significant digits.
    """
    value = float(to_md(nm, LENGTH, "length"))
    return f"{value:.{digits}g} nm ({value * 1e-3:.{digits}g} µm)"
