"""The mobility model base class and the wall piece of the wall models.

Every model of :mod:`openmm_hshake.hydro` subclasses :class:`MobilityModel`:
it converts the radius and viscosity to MD units once, validates positions,
and implements the shared verbs (``matrix``, ``apply``, ``pair_blocks``) on
the kernels of a platform (:mod:`openmm_hshake.platforms`).  A model with a
no-slip wall mixes in :class:`WallModel` first.

Units
-----
The constructor takes ``openmm.unit`` quantities (radius as a length,
viscosity compatible with Pa·s) and converts them to OpenMM MD units: the
Stokes mobility is then 1/(6πηa·N_A) in (nm/ps)/(kJ/mol/nm), because OpenMM
energies are molar.  Positions and forces given as plain arrays are taken in
the same consistent units as the plain-float parameters (MD units when the
parameters were Quantities).
"""

from __future__ import annotations

import math

import numpy as np
import openmm.unit as u

from .. import units
from ..errors import NonFinitePositionError, WallPenetrationError
from ..platforms import get_platform

__all__ = ["MobilityModel", "WallModel"]


class MobilityModel:
    """Base class of the mobility models (equal spheres).

    Parameters
    ----------
    radius : openmm.unit.Quantity or float
        Bead radius a, a length; bare floats are nm (MD units) or any
        consistent unit.  Equal radii only: all beads share this radius.
    viscosity : openmm.unit.Quantity or float
        Fluid viscosity η, compatible with Pa·s; bare floats are
        kJ/mol·ps/nm³ (MD units) or any consistent unit.
    platform : {"reference", "cpu"} or None
        Kernel platform; ``None`` picks the fastest that loads.

    Attributes
    ----------
    precision : str
        Always ``"double"``: kernels work in float64.
    """

    model = None
    has_wall = False
    has_hydrodynamic_interactions = True
    precision = "double"

    def __init__(self, radius, viscosity, platform=None):
        if np.ndim(units.to_md(radius, units.LENGTH, "radius")) != 0:
            radii = np.asarray(units.to_md(radius, units.LENGTH, "radius"), dtype=float)
            if radii.size and np.all(radii == radii.flat[0]):
                radius = float(radii.flat[0])
            else:
                raise ValueError(
                    "mixed bead radii are not supported yet: every bead must have the "
                    "same radius (pass one scalar radius)"
                )
        self._a = units.positive_scalar(radius, units.LENGTH, "radius")
        self._eta = units.positive_scalar(viscosity, units.VISCOSITY, "viscosity")
        self._platform = get_platform(platform)

    # -- properties -------------------------------------------------------
    @property
    def radius(self):
        """Bead radius as a Quantity in nm."""
        return self._a * units.LENGTH

    @property
    def viscosity(self):
        """Viscosity as a Quantity in kJ/mol·ps/nm³ (molar MD units)."""
        return self._eta * units.VISCOSITY

    @property
    def platform(self):
        """Name of the kernel platform in use."""
        return self._platform.PLATFORM_NAME

    @property
    def stokes_mobility(self):
        """Single-sphere Stokes mobility μ₀ = 1/(6πηa) as a bare float."""
        return 1.0 / (6.0 * math.pi * self._eta * self._a)

    @property
    def stokes_rotational_mobility(self):
        """Single-sphere rotational mobility 1/(8πηa³) as a bare float."""
        return 1.0 / (8.0 * math.pi * self._eta * self._a**3)

    def diffusion_coefficient(self, temperature):
        """Stokes–Einstein D = k_B T μ₀ as a Quantity in nm²/ps."""
        kt = units.thermal_energy(temperature).value_in_unit(units.ENERGY)
        return kt * self.stokes_mobility * u.nanometer**2 / u.picosecond

    def __repr__(self):
        extra = f", wall_z={self._wall_z!r}" if self.has_wall else ""
        return (f"{type(self).__name__}(radius={self._a!r}, viscosity={self._eta!r}"
                f"{extra}, platform={self.platform!r})")

    def __getstate__(self):
        state = dict(self.__dict__)
        state["_platform"] = self.platform
        return state

    def __setstate__(self, state):
        state = dict(state)
        state["_platform"] = get_platform(state["_platform"])
        self.__dict__.update(state)

    # -- serialisation ----------------------------------------------------
    def serial_parameters(self):
        """Constructor arguments besides radius, viscosity and platform, as floats.

        :class:`~openmm_hshake.HSHAKEIntegrator` stores each as the global
        variable ``hshake_<name>`` (MD units) beside the model's registry code;
        :meth:`from_serial_parameters` takes them back.
        """
        return {}

    @classmethod
    def serial_kwargs(cls, values):
        """Constructor keyword arguments from the stored ``values`` (name -> float)."""
        return {}

    @classmethod
    def from_serial_parameters(cls, radius, viscosity, values, platform=None):
        """Rebuild a model from MD-unit radius, viscosity and stored parameter values."""
        return cls(radius, viscosity, platform=platform, **cls.serial_kwargs(values))

    # -- input checks -----------------------------------------------------
    def _prepare(self, positions):
        """Validate positions and return them float64, wall shifted to z = 0."""
        x = units.positions_to_md(positions)
        bad = ~np.isfinite(x).all(axis=1)
        if bad.any():
            idx = np.flatnonzero(bad)
            raise NonFinitePositionError(
                f"positions of bead(s) {idx[:10].tolist()} are not finite", idx)
        return x

    def _vectors(self, values, n, name):
        arr = np.ascontiguousarray(units.to_md(values, units.FORCE, name), dtype=np.float64)
        arr = arr.reshape(n, 3) if arr.size == 3 * n else arr
        if arr.shape != (n, 3):
            raise ValueError(f"{name} must have shape ({n}, 3), got {arr.shape}")
        return arr

    # -- the shared verbs -------------------------------------------------
    def matrix(self, positions, rotation=False):
        """Dense mobility matrix.

        Parameters
        ----------
        positions : (n, 3) array_like or Quantity
        rotation : bool
            ``False``: the (3n, 3n) torque-free translational mobility (UF
            block), particle-major (x1, y1, z1, x2, ...).  ``True``: the
            (6n, 6n) grand mobility ``[[UF, UT], [WF, WT]]``.

        Returns
        -------
        ndarray
            In (length/time)/force of the model's unit system.
        """
        x = self._prepare(positions)
        return self._platform.mobility_matrix(x, self._a, self._eta, self.model, bool(rotation))

    def apply(self, positions, forces, torques=None):
        """Velocities (and angular velocities) from forces (and torques).

        Parameters
        ----------
        positions : (n, 3) array_like or Quantity
        forces : (n, 3) array_like or Quantity
            Forces; Quantities may be molar (kJ/mol/nm) or per particle (N).
        torques : (n, 3) array_like or None
            Torques in force·length of the same unit system.  ``None`` means
            torque-free spheres and only ``U`` is returned.

        Returns
        -------
        U : (n, 3) ndarray
            Translational velocities.
        W : (n, 3) ndarray
            Angular velocities, only when ``torques`` is given.
        """
        x = self._prepare(positions)
        n = len(x)
        f = self._vectors(forces, n, "forces")
        if torques is None:
            vel, _ = self._platform.mobility_apply(x, self._a, self._eta, self.model, f, None)
            return vel
        t = np.ascontiguousarray(torques, dtype=np.float64).reshape(n, 3)
        return self._platform.mobility_apply(x, self._a, self._eta, self.model, f, t)

    def pair_blocks(self, positions, pairs):
        """3×3 translational blocks μ_ij for a list of pairs, without the full matrix.

        Parameters
        ----------
        positions : (n, 3) array_like
        pairs : (m, 2) int array_like
            Target index i and source index j of each block; i == j gives the
            self block.

        Returns
        -------
        (m, 3, 3) ndarray
        """
        x = self._prepare(positions)
        p = np.asarray(pairs, dtype=np.int64).reshape(-1, 2)
        if p.size and (p.min() < 0 or p.max() >= len(x)):
            raise IndexError(f"pair indices must lie in [0, {len(x)})")
        i = np.ascontiguousarray(p[:, 0])
        j = np.ascontiguousarray(p[:, 1])
        return self._platform.mobility_pair_blocks(x, self._a, self._eta, self.model, i, j)


class WallModel:
    """The wall of a mobility model: its height, and where beads may be.

    Mixed into the models with a no-slip wall at z = ``wall_z``.  A model whose
    beads may not touch the wall (lubrication diverges there) sets
    :attr:`wall_contact_height` to the bead radius; otherwise only centres
    below the wall plane are refused.
    """

    has_wall = True
    #: None: bead centres must satisfy z ≥ wall_z; a float h: z > wall_z + h.
    wall_contact_height = None

    def _init_wall(self, wall_z):
        self._wall_z = float(units.to_md(wall_z, units.LENGTH, "wall_z"))
        if not math.isfinite(self._wall_z):
            raise ValueError(f"wall_z must be finite, got {wall_z!r}")

    @property
    def wall_z(self):
        """Height of the wall plane as a Quantity in nm."""
        return self._wall_z * units.LENGTH

    def serial_parameters(self):
        return {"wall_z": self._wall_z, **super().serial_parameters()}

    @classmethod
    def serial_kwargs(cls, values):
        return {**super().serial_kwargs(values), "wall_z": float(values["wall_z"])}

    def wall_error(self, x_shifted, idx, step=False):
        """The :class:`~openmm_hshake.errors.WallPenetrationError` for beads ``idx``.

        The one place its message is written.  ``x_shifted``: positions with
        the wall at z = 0; ``idx``: the beads :meth:`beads_off_limits` found;
        ``step``: the positions are a step's result (the message then says
        what to change), not the model's input.  Lengths are given in nm and
        µm (MD units, as for a model built from Quantities).
        """
        x = x_shifted

        def fmt(length):
            return units.format_length(length, digits=6)

        k = int(idx[np.argmin(x[idx, 2])])
        z = float(x[k, 2])
        more = f" (and {len(idx) - 1} more beads)" if len(idx) > 1 else ""
        contact = self.wall_contact_height
        if step:
            where = ("below the wall" if contact is None else
                     f"into contact with the wall (centre {fmt(z)} above it, "
                     f"radius {fmt(contact)})")
            return WallPenetrationError(
                f"the step would put bead {k} {where}{more}; reduce the time step, enable "
                "step halving or add a repulsive wall force (Scene.add_wall_repulsion)",
                idx, z)
        if contact is None:
            return WallPenetrationError(
                f"bead {k} lies {fmt(-z)} below the wall plane z = {fmt(self._wall_z)}"
                + more,
                idx, z)
        return WallPenetrationError(
            f"bead {k} touches or crosses the wall: its centre is {fmt(z)} above "
            f"the wall plane z = {fmt(self._wall_z)}, not more than one radius "
            f"({fmt(contact)}); sphere–wall lubrication diverges at contact" + more,
            idx, z - contact)

    def beads_off_limits(self, heights):
        """Indices of the beads this model cannot take, from their heights above the wall."""
        h = np.asarray(heights, dtype=float)
        contact = self.wall_contact_height
        return np.flatnonzero(~(h >= 0.0) if contact is None else ~(h > contact))

    def _shift_to_wall(self, x):
        """Positions with the wall moved to z = 0; raises for beads off limits."""
        if self._wall_z != 0.0:
            x = x.copy()
            x[:, 2] -= self._wall_z
        idx = self.beads_off_limits(x[:, 2])
        if idx.size:
            raise self.wall_error(x, idx)
        return x


_WallModel = WallModel  # the name of 0.1.0
