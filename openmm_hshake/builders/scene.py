"""The :class:`Scene`: copies of particle templates placed in one OpenMM System.

A scene places copies of templates (rotate, then translate the centre of
mass) and accumulates the :class:`openmm.System` (particles, distance
constraints in ``System.addConstraint``, angle and torsion constraints in the
zero-energy carrier forces of :mod:`openmm_hshake.openmm.carriers`, external
forces), the :class:`openmm.app.Topology` and the positions, ready for
``openmm.app.Simulation(scene.topology, scene.system, integrator)``.
"""

from __future__ import annotations

import math

import numpy as np
import openmm
import openmm.app as app

from .. import units
from ..constraints import AngleConstraint, DistanceConstraint, TorsionConstraint
from ..openmm.carriers import (add_angle_constraint, add_torsion_constraint,
                               constraints_from_system)
from .templates import (EXTERNAL_FORCE_GROUP, MASS, Particle, _energy, _length, _unit_vector,
                        _vector)

__all__ = ["Scene"]


# --------------------------------------------------------------------------
# the scene


_LJ_NAME = "HSHAKELennardJones"
_LJ_ENERGY = ("4*epsilon*((sigma/r)^12 - (sigma/r)^6); "
              "sigma = 0.5*(sigma1 + sigma2); epsilon = sqrt(epsilon1*epsilon2)")
_PUSH_ENERGY = "-(fx*x + fy*y + fz*z)"
_WALL_ENERGY = (
    "select(step(s - rho), 0, select(step(s - sc), ewall, ec + fc*(sc - s)));"
    "ewall = eps*((rho/s)^12 - 2*(rho/s)^6 + 1);"
    "ec = eps*((rho/sc)^12 - 2*(rho/sc)^6 + 1);"
    "fc = 12*eps/rho*((rho/sc)^13 - (rho/sc)^7);"
    "s = z - z0"
)


class Scene:
    """A growing OpenMM scene of particles built from beads.

    Parameters
    ----------
    bead_radius : openmm.unit.Quantity or float or None
        Radius shared by every bead (the mobility models take one radius);
        bare floats are nm.  ``None``: taken from the first particle added.
    bead_mass : openmm.unit.Quantity or float
        Mass of every bead (bare floats dalton).  Overdamped dynamics ignores
        it, but OpenMM needs a non-zero mass for constrained particles.

    Examples
    --------
    >>> import openmm.unit as u
    >>> rsd = rigid_dimer(1.0 * u.micrometer)
    >>> scene = Scene(rsd.bead_radius)
    >>> scene.add(rsd, center=(0.0, 0.0, 5000.0), orientation=0.5).tolist()
    [0, 1]
    >>> scene.system.getNumConstraints()
    1

    Notes
    -----
    :attr:`system` is the live System: forces added to it later are part of
    the scene.  Every force the scene adds is in force group
    :data:`EXTERNAL_FORCE_GROUP` (0); the angle and torsion carriers are in
    :data:`openmm_hshake.constraints.CARRIER_FORCE_GROUP`.
    """

    def __init__(self, bead_radius=None, bead_mass=1.0):
        self._radius = None if bead_radius is None else _length(bead_radius, "bead_radius")
        self._mass = units.positive_scalar(bead_mass, MASS, "bead_mass")
        self._system = openmm.System()
        self._topology = app.Topology()
        self._positions = np.zeros((0, 3))
        self._particles = []
        self._lj_force = None
        self._lj_members = []

    # -- properties -------------------------------------------------------
    @property
    def system(self):
        """The openmm.System (live object, not a copy)."""
        return self._system

    @property
    def topology(self):
        """The openmm.app.Topology: one chain and one residue per particle."""
        return self._topology

    @property
    def positions(self):
        """Bead positions, a Quantity wrapping an (n, 3) ndarray in nm (a copy)."""
        return self._positions.copy() * units.LENGTH

    @property
    def n_beads(self):
        return len(self._positions)

    @property
    def bead_radius(self):
        """The bead radius as a Quantity in nm (None before the first particle)."""
        return None if self._radius is None else self._radius * units.LENGTH

    @property
    def bead_mass(self):
        return self._mass * MASS

    @property
    def constraints(self):
        """Every constraint of the scene, read from :attr:`system`.

        A :class:`ConstraintSet` in the order of
        :func:`~openmm_hshake.constraints.constraints_from_system` (distances,
        then angles, then torsions), the order the integrator uses, so that
        constraint indices in its results refer to the same constraints.
        """
        return constraints_from_system(self._system)

    @property
    def particles(self):
        """List of (name, global bead indices) in the order added."""
        return [(name, idx.copy()) for name, idx, _ in self._particles]

    def indices(self, name):
        """Global bead indices (int64 array) of the particle called ``name``."""
        for n, idx, _ in self._particles:
            if n == name:
                return idx.copy()
        raise KeyError(f"no particle named {name!r}; the scene has "
                       f"{[n for n, _, _ in self._particles]}")

    def template(self, name):
        """The Particle template placed under ``name``."""
        for n, _, p in self._particles:
            if n == name:
                return p
        raise KeyError(f"no particle named {name!r}")

    # -- building ---------------------------------------------------------
    def add(self, particle, center=(0.0, 0.0, 0.0), orientation=None, name=None):
        """Place a copy of ``particle``; return its global bead indices.

        The local coordinates are rotated by ``orientation`` about the centre
        of mass, then translated so that the centre of mass is ``center``.

        Parameters
        ----------
        particle : Particle
        center : sequence of 3 floats or openmm.unit.Quantity
            Centre of mass; bare floats are nm.
        orientation : None, angle, or (3, 3) array_like
            ``None``: the local frame as is.  A scalar (float radians or an
            angle Quantity): the axis angle Q of
            :func:`orientation_from_axis_angle`.  A proper rotation matrix,
            applied as ``local @ R.T``.
        name : str, optional
            Unique name; default ``f"{particle.name}-{k}"`` with k the number
            of particles already in the scene.

        Returns
        -------
        ndarray of int64, shape (m,)
        """
        if not isinstance(particle, Particle):
            raise TypeError(f"particle must be a Particle, got {type(particle).__name__}")
        if self._radius is None:
            self._radius = particle.bead_radius
        elif not math.isclose(particle.bead_radius, self._radius, rel_tol=1e-12):
            raise ValueError(
                f"particle {particle.name!r} has bead radius {particle.bead_radius:g} nm, but "
                f"the scene's beads have radius {self._radius:g} nm (the mobility models "
                "support one radius)")
        if name is None:
            name = f"{particle.name}-{len(self._particles)}"
        name = str(name)
        if any(n == name for n, _, _ in self._particles):
            raise ValueError(f"the scene already holds a particle named {name!r}")
        x = particle.placed_coordinates(center, orientation)
        offset = self.n_beads
        idx = np.arange(offset, offset + particle.n_beads, dtype=np.int64)
        system = self._system
        for _ in range(particle.n_beads):
            system.addParticle(self._mass)
        top_chain = self._topology.addChain()
        residue = self._topology.addResidue(particle.residue_name, top_chain,
                                            id=str(len(self._particles) + 1))
        atoms = [self._topology.addAtom(f"B{k}", None, residue) for k in range(particle.n_beads)]
        for c in particle.constraints:
            p = tuple(int(idx[k]) for k in c.particles)
            if isinstance(c, DistanceConstraint):
                system.addConstraint(p[0], p[1], c.target)
                self._topology.addBond(atoms[c.particles[0]], atoms[c.particles[1]])
            elif isinstance(c, AngleConstraint):
                add_angle_constraint(system, *p, c.target)
            elif isinstance(c, TorsionConstraint):
                add_torsion_constraint(system, *p, c.target)
            else:  # pragma: no cover - ConstraintSet only holds these
                raise TypeError(f"unknown constraint {c!r}")
        self._positions = np.vstack([self._positions, x])
        self._particles.append((name, idx, particle))
        self._add_to_lennard_jones(particle, idx)
        return idx.copy()

    def _add_to_lennard_jones(self, particle, idx):
        lj = particle.lennard_jones
        if lj is None and self._lj_force is None:
            return
        if self._lj_force is None:
            force = openmm.CustomNonbondedForce(_LJ_ENERGY)
            force.setName(_LJ_NAME)
            force.addPerParticleParameter("sigma")
            force.addPerParticleParameter("epsilon")
            force.setForceGroup(EXTERNAL_FORCE_GROUP)
            if lj["cutoff"] is None:
                force.setNonbondedMethod(openmm.CustomNonbondedForce.NoCutoff)
            else:
                force.setNonbondedMethod(openmm.CustomNonbondedForce.CutoffNonPeriodic)
                force.setCutoffDistance(lj["cutoff"])
            for _ in range(int(idx[0])):
                force.addParticle([0.0, 0.0])
            self._system.addForce(force)
            self._lj_force = force
            self._lj_cutoff = lj["cutoff"]
        force = self._lj_force
        if lj is None:
            for _ in idx:
                force.addParticle([0.0, 0.0])
        else:
            if lj["cutoff"] != self._lj_cutoff:
                raise ValueError(
                    "all Lennard-Jones particles of a scene must share one cutoff; got "
                    f"{lj['cutoff']!r} after {self._lj_cutoff!r}")
            for _ in idx:
                force.addParticle([lj["sigma"], lj["epsilon"]])
            for a, b in particle.bonded_pairs:
                force.addExclusion(int(idx[a]), int(idx[b]))
            self._lj_members.extend(int(i) for i in idx)
        # restrict the pair loop to Lennard-Jones beads when others are present
        if len(self._lj_members) < force.getNumParticles():
            members = set(self._lj_members)
            if force.getNumInteractionGroups() == 0:
                force.addInteractionGroup(members, members)
            else:
                force.setInteractionGroupParameters(0, members, members)

    def _indices(self, indices):
        if indices is None:
            return np.arange(self.n_beads, dtype=np.int64)
        idx = np.atleast_1d(np.asarray(indices, dtype=np.int64))
        if idx.size and (idx.min() < 0 or idx.max() >= self.n_beads):
            raise IndexError(f"bead indices must lie in [0, {self.n_beads})")
        return idx

    def add_constant_force(self, indices, force_vector, name="HSHAKEConstantForce"):
        """A constant force on each of the given beads.

        A :class:`openmm.CustomExternalForce` with energy −(f·r) per bead, so
        that the force is exactly ``force_vector``.

        Parameters
        ----------
        indices : sequence of int or None
            Beads (global indices); ``None`` means every bead in the scene now.
        force_vector : openmm.unit.Quantity or array_like, shape (3,) or (len(indices), 3)
            Force per bead; a Quantity may be per particle (N) or molar
            (kJ/mol/nm); bare floats are kJ/mol/nm.
        name : str
            Name of the force.

        Returns
        -------
        int
            Index of the force in :attr:`system`.
        """
        idx = self._indices(indices)
        f = _vector(force_vector, units.FORCE, "force_vector", shape=None)
        if f.shape == (3,):
            f = np.broadcast_to(f, (idx.size, 3))
        elif f.shape != (idx.size, 3):
            raise ValueError(f"force_vector must have shape (3,) or ({idx.size}, 3), "
                             f"got {f.shape}")
        force = openmm.CustomExternalForce(_PUSH_ENERGY)
        force.setName(name)
        for p in ("fx", "fy", "fz"):
            force.addPerParticleParameter(p)
        for i, fi in zip(idx, f, strict=True):
            force.addParticle(int(i), [float(v) for v in fi])
        force.setForceGroup(EXTERNAL_FORCE_GROUP)
        return self._system.addForce(force)

    def add_gravity(self, force_per_bead, direction=(0.0, 0.0, -1.0), indices=None):
        """The same sedimentation force on every bead (Sec. IV: F_s = 5.1313e-15 N).

        Parameters
        ----------
        force_per_bead : openmm.unit.Quantity or float
            Magnitude F_s; a Quantity in N is per particle (multiplied by
            N_A), kJ/mol/nm is molar; bare floats are kJ/mol/nm.
        direction : array_like, shape (3,)
            Direction of gravity, normalised here; default −ẑ.  Use
            :func:`tilted_gravity_direction` for a tilted wall.
        indices : sequence of int or None
            Beads; default every bead in the scene now.

        Returns
        -------
        int
            Index of the force in :attr:`system`.
        """
        magnitude = units.to_md(force_per_bead, units.FORCE, "force_per_bead")
        magnitude = float(magnitude)
        if not math.isfinite(magnitude):
            raise ValueError(f"force_per_bead must be finite, got {force_per_bead!r}")
        e = _unit_vector(direction, "direction")
        return self.add_constant_force(indices, magnitude * e, name="HSHAKEGravity")

    def add_wall_repulsion(self, wall_z, strength, range, contact=None, indices=None,  # noqa: A002
                           linear_below=0.5):
        """A short-ranged repulsion that keeps beads above the wall z = ``wall_z``.

        With s = z − (wall_z + contact) the gap between a bead and the wall
        (``contact`` defaults to the bead radius, so s is the surface-to-wall
        gap) and ρ = ``range``, the energy of a bead is

        * 0 for s ≥ ρ (no force at all above the range);
        * ε[(ρ/s)¹² − 2(ρ/s)⁶ + 1] for s_c ≤ s < ρ: a Lennard-Jones wall
          shifted so that energy and force vanish at s = ρ, repulsive
          (upwards) everywhere below and diverging as s → 0;
        * continued linearly below s_c = ``linear_below`` · ρ, with the force
          at s_c (≈ 9.7e4 ε/ρ for the default ½), so that the force stays
          finite and upwards even for a bead pushed through s = 0.

        Parameters
        ----------
        wall_z : openmm.unit.Quantity or float
            Height of the wall plane; bare floats are nm.
        strength : openmm.unit.Quantity or float
            ε, an energy (bare kJ/mol), or a temperature Quantity meaning
            k_B T.
        range : openmm.unit.Quantity or float
            ρ, the gap below which the wall acts; bare floats are nm.
        contact : openmm.unit.Quantity or float, optional
            Height above the wall of the centre at zero gap; default the bead
            radius.
        indices : sequence of int or None
            Beads; default every bead in the scene now.
        linear_below : float
            s_c/ρ, in (0, 1).

        Returns
        -------
        int
            Index of the force (a :class:`openmm.CustomExternalForce`).
        """
        z_wall = float(units.to_md(wall_z, units.LENGTH, "wall_z"))
        eps = _energy(strength, "strength")
        rho = _length(range, "range")
        if contact is None:
            if self._radius is None:
                raise ValueError("contact defaults to the bead radius, which is unknown "
                                 "before a particle is added; pass contact or bead_radius")
            contact_md = self._radius
        else:
            contact_md = float(units.to_md(contact, units.LENGTH, "contact"))
        if not 0.0 < linear_below < 1.0:
            raise ValueError(f"linear_below must lie in (0, 1), got {linear_below!r}")
        idx = self._indices(indices)
        force = openmm.CustomExternalForce(_WALL_ENERGY)
        force.setName("HSHAKEWallRepulsion")
        for p in ("z0", "rho", "eps", "sc"):
            force.addPerParticleParameter(p)
        params = [z_wall + contact_md, rho, eps, linear_below * rho]
        for i in idx:
            force.addParticle(int(i), params)
        force.setForceGroup(EXTERNAL_FORCE_GROUP)
        return self._system.addForce(force)

    def __repr__(self):
        return (f"<Scene: {len(self._particles)} particles, {self.n_beads} beads, "
                f"{self._system.getNumForces()} forces>")
