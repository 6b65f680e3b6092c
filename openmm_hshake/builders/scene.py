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
from scipy.spatial import cKDTree

from .. import units
from ..constraints import AngleConstraint, DistanceConstraint, TorsionConstraint
from ..errors import OverlapWarning
from ..openmm.carriers import (_append_bead_radius, _bead_radius_carrier, add_angle_constraint,
                               add_torsion_constraint, constraints_from_system)
from ..units import format_length
from .templates import (_KDTREE_MIN, EXTERNAL_FORCE_GROUP, MASS, Particle, _energy,
                        _length, _overlap_cutoff, _overlaps_between, _overlaps_within,
                        _unit_vector, _vector, _warn)

__all__ = ["Scene", "BEAD_ELEMENT"]

#: The element of every bead in a Scene's Topology, a stand-in: a real element,
#: so that OpenMM and mdtraj write it to PDBx/mmCIF and read it back in any
#: process (a custom element would be unknown to a process that has not
#: registered it), and a monatomic, inert one (hydrogen, say, is hidden by
#: molecular viewers and treated specially by analysis tools).  All beads of a
#: scene share it, as they share one mass, so mass-weighted averages such as
#: ``mdtraj.compute_center_of_mass`` are plain means over the beads.  Its own
#: mass (39.948 Da) is not the bead mass: the System's particle masses are
#: :attr:`Scene.bead_mass`, and :func:`openmm_hshake.analysis.mdtraj_topology`
#: gives the mdtraj atoms the bead mass itself.
BEAD_ELEMENT = app.element.argon


# --------------------------------------------------------------------------
# the scene


_LJ_NAME = "HSHAKELennardJones"
_LJ_ENERGY = ("4*epsilon*((sigma/r)^12 - (sigma/r)^6); "
              "sigma = 0.5*(sigma1 + sigma2); epsilon = sqrt(epsilon1*epsilon2)")
_PUSH_ENERGY = "-(fx*x + fy*y + fz*z)"
#: Names of the wall forces a Scene adds; their first per-particle parameter
#: z0 is the centre height at contact (the wall plane plus ``contact``).
WALL_FORCE_NAMES = ("HSHAKEWallRepulsion", "HSHAKEDoubleLayerWall")
# B exp(−s/λ) for s ≥ 0, continued linearly (force B/λ) below contact.
_DOUBLE_LAYER_ENERGY = "select(step(s), b*exp(-s/lambda), b*(1 - s/lambda)); s = z - z0"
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
    :data:`EXTERNAL_FORCE_GROUP` (0); the angle, torsion and bead-radius
    carriers are in :data:`openmm_hshake.constraints.CARRIER_FORCE_GROUP`.
    The radius of every bead is recorded in the System
    (:func:`openmm_hshake.openmm.carriers.record_bead_radius`).

    Forces added with ``indices=None`` (:meth:`add_gravity`,
    :meth:`add_wall_repulsion`, :meth:`add_constant_force`) act on every
    bead of the scene, including beads added afterwards; the order of adding
    forces and particles does not matter.  A Context made from :attr:`system`
    does not see particles added after it was created: make a new one.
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
        self._starts = []  # first global bead index of each particle
        self._all_bead_forces = []  # (force, per-particle parameters) of indices=None forces
        self._radius_force = None
        self._tree = None  # cKDTree of the first _tree_n positions (large scenes)
        self._tree_n = 0

    # -- properties -------------------------------------------------------
    @property
    def system(self):
        """The openmm.System (live object, not a copy)."""
        return self._system

    @property
    def topology(self):
        """The openmm.app.Topology: one chain and one residue per particle.

        The beads of a particle are atoms B0, B1, … of element
        :data:`BEAD_ELEMENT`, bonded along its distance constraints.
        """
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
    def add(self, particle, center=(0.0, 0.0, 0.0), orientation=None, name=None,
            allow_overlap=False):
        """Place a copy of ``particle``; return its global bead indices.

        The local coordinates are rotated by ``orientation`` about the centre
        of mass, then translated so that the centre of mass is ``center``.
        The new beads join every force added with ``indices=None``, and their
        radius is recorded in :attr:`system`.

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
        allow_overlap : bool
            ``False`` (default): warn with
            :class:`~openmm_hshake.errors.OverlapWarning` when a new bead's
            centre is closer than the bead diameter 2a (relative slack 1e-9:
            touching beads are fine) to a bead already in the scene or to
            another bead of the same particle (unless the template was built
            with ``allow_overlap=True``).  ``True``: the overlap is intended,
            no check.

        Returns
        -------
        ndarray of int64, shape (m,)

        Warns
        -----
        OverlapWarning
            Naming the closest overlapping pair (global bead indices and
            particle names), its distance and the diameter.
        """
        if not isinstance(particle, Particle):
            raise TypeError(f"particle must be a Particle, got {type(particle).__name__}")
        if self._radius is None:
            self._radius = particle.bead_radius
        elif not math.isclose(particle.bead_radius, self._radius, rel_tol=1e-12):
            raise ValueError(
                f"particle {particle.name!r} has bead radius "
                f"{format_length(particle.bead_radius)}, but the scene's beads have "
                f"radius {format_length(self._radius)} (the mobility models support one "
                "radius); build the template with the scene's bead diameter")
        if name is None:
            name = f"{particle.name}-{len(self._particles)}"
        name = str(name)
        if any(n == name for n, _, _ in self._particles):
            raise ValueError(f"the scene already holds a particle named {name!r}")
        x = particle.placed_coordinates(center, orientation)
        if not allow_overlap:
            self._check_overlap(x, particle, name)
        offset = self.n_beads
        idx = np.arange(offset, offset + particle.n_beads, dtype=np.int64)
        system = self._system
        for _ in range(particle.n_beads):
            system.addParticle(self._mass)
        if self._radius_force is None:
            self._radius_force = _bead_radius_carrier(system)
        _append_bead_radius(self._radius_force, idx, self._radius)
        atoms = self._add_topology_residue(particle)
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
        self._starts.append(offset)
        self._add_to_lennard_jones(particle, idx)
        for force, params in self._all_bead_forces:
            for i in idx:
                force.addParticle(int(i), params)
        return idx.copy()

    def _add_topology_residue(self, particle):
        """A chain and a residue for ``particle``; its beads as atoms B0, B1, …

        Every bead is an atom of element :data:`BEAD_ELEMENT`, so that mdtraj
        gives it a mass (an element-less atom becomes a massless mdtraj
        virtual site, and mass-weighted averages come out NaN).
        """
        top_chain = self._topology.addChain()
        residue = self._topology.addResidue(particle.residue_name, top_chain,
                                            id=str(len(self._particles) + 1))
        return [self._topology.addAtom(f"B{k}", BEAD_ELEMENT, residue)
                for k in range(particle.n_beads)]

    # -- overlap check ----------------------------------------------------
    def _particle_name_of(self, bead):
        k = int(np.searchsorted(self._starts, bead, side="right")) - 1
        return self._particles[k][0]

    def _existing_tree(self):
        """(tree, n) with ``tree`` a cKDTree of the first n positions, or (None, 0).

        Only for scenes of at least ``_KDTREE_MIN`` beads; the tree is rebuilt
        when the beads it does not cover (checked pair by pair) exceed
        ``max(_KDTREE_MIN, n / 4)``, so that rebuilds stay rare.
        """
        n = self.n_beads
        if n < _KDTREE_MIN:
            return None, 0
        if self._tree is None or n - self._tree_n > max(_KDTREE_MIN, self._tree_n // 4):
            self._tree = cKDTree(self._positions)
            self._tree_n = n
        return self._tree, self._tree_n

    def _check_overlap(self, x, particle, name):
        """Warn when the new beads ``x`` overlap each other or the scene's beads."""
        cutoff = _overlap_cutoff(self._radius)
        offset = self.n_beads
        found = []  # (count, global i, global j, distance)
        if not particle.allow_overlap:
            count, i, j, d = _overlaps_within(x, cutoff)
            if count:
                found.append((count, offset + i, offset + j, d))
        tree, n_tree = self._existing_tree()
        if tree is not None:
            count, i, j, d = _overlaps_between(x, self._positions[:n_tree], cutoff, tree=tree)
            if count:
                found.append((count, j, offset + i, d))
        count, i, j, d = _overlaps_between(x, self._positions[n_tree:], cutoff)
        if count:
            found.append((count, n_tree + j, offset + i, d))
        if not found:
            return
        total = sum(f[0] for f in found)
        _, a, b, d = min(found, key=lambda f: f[3])
        if a >= offset:
            pair = f"beads {a} and {b} of particle {name!r} (being added)"
        else:
            pair = (f"bead {a} (particle {self._particle_name_of(a)!r}) and bead {b} "
                    f"(particle {name!r}, being added)")
        more = f" ({total} overlapping pairs in all)" if total > 1 else ""
        _warn(f"{pair} overlap: their centres are {format_length(d)} apart, less than the "
              f"bead diameter {format_length(2.0 * self._radius)}{more}. Move the particle, "
              "or pass allow_overlap=True to Scene.add if the overlap is intended.",
              OverlapWarning)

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
                def show(c):
                    return "no cutoff" if c is None else format_length(c)

                raise ValueError(
                    "all Lennard-Jones particles of a scene must share one cutoff; got "
                    f"{show(lj['cutoff'])} after {show(self._lj_cutoff)}")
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
            if self.n_beads == 0:
                raise IndexError(
                    "the scene has no beads yet, so explicit bead indices refer to nothing; "
                    "add the particles first, or pass indices=None for every bead (beads "
                    "added later included)")
            raise IndexError(f"bead indices must lie in [0, {self.n_beads}), got "
                             f"{idx.min()} to {idx.max()}")
        return idx

    def _add_external_force(self, force, idx, params, every_bead=None):
        """Add ``force`` with a term per bead of ``idx`` (parameters ``params``).

        ``every_bead``: the per-particle parameters of a force meant for every
        bead of the scene; beads added later get a term with them.
        """
        for i, p in zip(idx, params, strict=True):
            force.addParticle(int(i), list(p))
        force.setForceGroup(EXTERNAL_FORCE_GROUP)
        if every_bead is not None:
            self._all_bead_forces.append((force, [float(v) for v in every_bead]))
        return self._system.addForce(force)

    def add_constant_force(self, indices, force_vector, name="HSHAKEConstantForce"):
        """A constant force on each of the given beads.

        A :class:`openmm.CustomExternalForce` with energy −(f·r) per bead, so
        that the force is exactly ``force_vector``.

        Parameters
        ----------
        indices : sequence of int or None
            Beads (global indices), which must exist already.  ``None``: every
            bead of the scene, including beads added later by :meth:`add`
            (so the force may be added before the particles).
        force_vector : openmm.unit.Quantity or array_like, shape (3,) or (len(indices), 3)
            Force per bead; a Quantity may be per particle (N) or molar
            (kJ/mol/nm); bare floats are kJ/mol/nm.  With ``indices=None`` it
            must be one 3-vector, the same for every bead.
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
            every = f if indices is None else None
            f = np.broadcast_to(f, (idx.size, 3))
        elif indices is None:
            raise ValueError(
                "with indices=None the force acts on every bead, including beads added "
                f"later, so force_vector must be one 3-vector; got shape {f.shape}. For a "
                "different force on each bead pass indices=range(scene.n_beads)")
        elif f.shape != (idx.size, 3):
            raise ValueError(f"force_vector must have shape (3,) or ({idx.size}, 3), "
                             f"got {f.shape}")
        else:
            every = None
        force = openmm.CustomExternalForce(_PUSH_ENERGY)
        force.setName(name)
        for p in ("fx", "fy", "fz"):
            force.addPerParticleParameter(p)
        params = [[float(v) for v in fi] for fi in f]
        return self._add_external_force(force, idx, params, every_bead=every)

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
            Beads (global indices), which must exist already; default
            ``None``: every bead of the scene, including beads added later.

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
            radius (which must be known: give the Scene a ``bead_radius`` or
            add a particle first).
        indices : sequence of int or None
            Beads (global indices), which must exist already; default
            ``None``: every bead of the scene, including beads added later.
        linear_below : float
            s_c/ρ, in (0, 1).

        Returns
        -------
        int
            Index of the force (a :class:`openmm.CustomExternalForce`).
        """
        eps = _energy(strength, "strength")
        rho = _length(range, "range")
        if not 0.0 < linear_below < 1.0:
            raise ValueError(f"linear_below must lie in (0, 1), got {linear_below!r}")
        return self._wall_force(WALL_FORCE_NAMES[0], _WALL_ENERGY, wall_z, contact, indices,
                                "add_wall_repulsion",
                                rho=rho, eps=eps, sc=linear_below * rho)

    def _wall_force(self, name, energy, wall_z, contact, indices, method, **parameters):
        """A CustomExternalForce ``energy`` of the height above the contact plane z0 (the
        wall plus ``contact``), with per-bead ``parameters``; returns its index."""
        z0 = float(units.to_md(wall_z, units.LENGTH, "wall_z")) + self._contact(contact, method)
        idx = self._indices(indices)
        force = openmm.CustomExternalForce(energy)
        force.setName(name)
        for p in ("z0", *parameters):
            force.addPerParticleParameter(p)
        params = [z0, *parameters.values()]
        return self._add_external_force(force, idx, [params] * idx.size,
                                        every_bead=params if indices is None else None)

    def _contact(self, contact, method):
        """The centre height at zero gap, nm: ``contact``, or the bead radius."""
        if contact is not None:
            return float(units.to_md(contact, units.LENGTH, "contact"))
        if self._radius is None:
            raise ValueError(
                f"{method}: contact defaults to the bead radius, which this scene does not "
                "know yet (Scene() without bead_radius, and no particle added). Create the "
                "scene as Scene(bead_radius=...), pass contact=... (e.g. the bead radius), or "
                "add a particle first")
        return self._radius

    def add_double_layer_wall(self, wall_z, strength, debye_length, contact=None,
                              indices=None):
        """A screened electrostatic (double-layer) repulsion from the wall z = ``wall_z``.

        The repulsion between a charged colloid and a like-charged glass wall
        in an electrolyte, in the Derjaguin approximation: with s the
        surface-to-wall gap (centre height above the wall minus ``contact``,
        by default the bead radius) the energy of a bead is

        * B exp(−s/λ_D) for s ≥ 0, λ_D the Debye length;
        * continued linearly below contact, B(1 − s/λ_D), so that a bead
          pushed through s = 0 feels the finite force B/λ_D upwards.

        A bead of weight F comes to rest at the gap s* = λ_D ln(B/(λ_D F)),
        where the stiffness of the wall equals F/λ_D whatever B is: the
        stable Euler step there is about 2λ_D/v, v the bead's sedimentation
        speed at that gap (:meth:`HSHAKEIntegrator.stable_timestep`).  This
        is why it is the wall to use for sedimenting colloids: a
        Lennard-Jones wall (:meth:`add_wall_repulsion`) of the same range
        rests where its force switches on, with a stiffness of order ε/ρ²,
        many times F/λ_D.

        Parameters
        ----------
        wall_z : openmm.unit.Quantity or float
            Height of the wall plane; bare floats are nm.
        strength : openmm.unit.Quantity or float
            B, an energy (bare floats kJ/mol) or a temperature Quantity
            meaning k_B T.  For micron silica spheres at glass B is of order
            10³ k_B T; the rest height depends on it only logarithmically.
        debye_length : openmm.unit.Quantity or float
            λ_D; bare floats are nm.  0.304 nm/√I for a monovalent salt of
            ionic strength I in mol/L: 10 nm at 1 mM, 30 nm at 0.1 mM.
        contact : openmm.unit.Quantity or float, optional
            Height above the wall of the centre at zero gap; default the
            bead radius.
        indices : sequence of int or None
            Beads (global indices); ``None`` means every bead of the scene,
            including beads added later.

        Returns
        -------
        int
            Index of the force (a :class:`openmm.CustomExternalForce`).
        """
        b = _energy(strength, "strength")
        debye = _length(debye_length, "debye_length")
        return self._wall_force(WALL_FORCE_NAMES[1], _DOUBLE_LAYER_ENERGY, wall_z, contact,
                                indices, "add_double_layer_wall", b=b, **{"lambda": debye})

    def __repr__(self):
        return (f"<Scene: {len(self._particles)} particles, {self.n_beads} beads, "
                f"{self._system.getNumForces()} forces>")
