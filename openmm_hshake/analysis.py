"""Trajectory analysis for the simulations of Kutteh (2004), Sec. IV.

Every function takes the trajectory first — an :class:`mdtraj.Trajectory`, or
an array of positions in nm of shape ``(n_frames, n_particles, 3)`` (a single
``(n_particles, 3)`` frame or a length Quantity is accepted too) — and returns
bare float64 ndarrays in nm, radians or dimensionless numbers, with the shape
given in its docstring, in the manner of ``mdtraj.compute_distances``.

Files: :func:`load_dcd` reads a DCD file into an :class:`mdtraj.Trajectory`
with the frames' real times (``mdtraj.load_dcd`` numbers them 0, 1, 2, …)
and beads that have a mass (:func:`mdtraj_topology`);
:func:`save_structure` writes PDBx/mmCIF, and PDB only where PDB's columns
hold the coordinates (micron-scale scenes do not fit).

Warnings
--------
Trajectories read from DCD files hold float32 coordinates (Å on disk, nm in
mdtraj): relative constraint residuals computed from them are limited to
about 1e-7, whatever the integrator's tolerance.

References
----------
R. Kutteh, "Methods for Stokesian dynamics simulations of nonspherical
particles and chains", Phys. Rev. E 69, 011406 (2004).
"""

from __future__ import annotations

import contextlib
import math
import os
import struct
import sys

import numpy as np
import openmm
import openmm.app as app
import openmm.unit as u

from . import units
from .constraints import Constraint, ConstraintSet
from .openmm.carriers import constraints_from_system

__all__ = [
    "positions_array",
    "center_of_mass",
    "orientation_angle",
    "pair_separation",
    "end_to_end",
    "rms_difference",
    "compute_constraint_violations",
    "central_difference_velocity",
    "friction_eq58",
    "friction_eq62",
    "friction_eq63",
    "load_dcd",
    "read_dcd_header",
    "mdtraj_topology",
    "save_structure",
    "AKMA_TIME_PS",
    "PS_PER_SECOND",
    "PDBX_EXTENSIONS",
]

#: The AKMA time unit of DCD headers, in ps (the value OpenMM's DCDFile uses).
AKMA_TIME_PS = 0.04888821

VELOCITY = u.nanometer / u.picosecond


# --------------------------------------------------------------------------
# input handling


def positions_array(traj):
    """Positions of ``traj`` as a float64 array of shape (n_frames, n_particles, 3), nm.

    Parameters
    ----------
    traj : mdtraj.Trajectory, array_like or openmm.unit.Quantity
        A Trajectory (its ``xyz``, nm), or positions of shape
        (n_frames, n_particles, 3) or (n_particles, 3); bare numbers are nm.
    """
    xyz = getattr(traj, "xyz", None)
    if xyz is not None and not u.is_quantity(traj):
        x = np.asarray(xyz, dtype=np.float64)
    else:
        x = np.asarray(units.to_md(traj, units.LENGTH, "traj"), dtype=np.float64)
    if x.ndim == 2:
        x = x[None]
    if x.ndim != 3 or x.shape[2] != 3:
        raise ValueError(
            f"traj must have shape (n_frames, n_particles, 3) or (n_particles, 3), got "
            f"{x.shape}")
    return x


def _indices(indices, n, name="indices"):
    if indices is None:
        return np.arange(n, dtype=np.int64)
    idx = np.atleast_1d(np.asarray(indices, dtype=np.int64))
    if idx.ndim != 1 or idx.size == 0:
        raise ValueError(f"{name} must be a non-empty 1-D sequence of bead indices")
    if idx.min() < -n or idx.max() >= n:
        raise IndexError(f"{name} must lie in [0, {n}), got {idx.tolist()[:10]}")
    return idx % n


def _length_scale(scale, name="scale"):
    return units.positive_scalar(scale, units.LENGTH, name)


# --------------------------------------------------------------------------
# geometry


def center_of_mass(traj, indices=None, masses=None):
    """Centre of mass of the beads ``indices`` in every frame.

    Parameters
    ----------
    traj : mdtraj.Trajectory, array_like or openmm.unit.Quantity
        Shape (n_frames, n_particles, 3), or one configuration (n_particles, 3)
        (one frame); bare numbers are nm.
    indices : sequence of int, optional
        Default: all beads.
    masses : array_like or openmm.unit.Quantity, shape (len(indices),), optional
        Default: equal masses (the beads of the paper are identical).  Only
        their ratios matter; bare numbers are dalton.

    Returns
    -------
    ndarray, shape (n_frames, 3)
        In nm (one row for one configuration).

    This is the package's only centre of mass (``builders.center_of_mass``
    returns its row for one configuration).
    """
    x = positions_array(traj)
    idx = _indices(indices, x.shape[1])
    sel = x[:, idx]
    if masses is None:
        return sel.mean(axis=1)
    if u.is_quantity(masses):
        masses = masses.value_in_unit(u.dalton)
    m = np.asarray(masses, dtype=float).reshape(idx.size)
    return np.einsum("i,fik->fk", m, sel) / m.sum()


def orientation_angle(traj, indices, axis_beads=None, signed=True):
    """Axis angle Q(t) of a particle: the angle between its axis and +z.

    The axis is the vector from bead ``indices[axis_beads[0]]`` to bead
    ``indices[axis_beads[1]]``: by default the first and last bead of
    ``indices``, which is the axis of a dimer (bead 0 → bead 1) or a straight
    chain; for the quadrimer (a, b, c, d) pass ``axis_beads=(1, 3)``, the long
    diagonal b → d (``Particle.axis_beads``).

    Parameters
    ----------
    traj : mdtraj.Trajectory or array_like, shape (n_frames, n_particles, 3)
    indices : sequence of int
        Global bead indices of the particle.
    axis_beads : (int, int), optional
        Positions within ``indices`` of the tail and head of the axis.
    signed : bool
        ``True``: Q = atan2(a_x, a_z) in (−π, π], the signed angle of the
        axis projected onto the x-z plane, measured from +z and positive
        towards +x — the convention of
        :func:`openmm_hshake.builders.orientation_from_axis_angle` (for a
        particle whose axis stays in the x-z plane it is the exact angle).
        ``False``: the unsigned 3-D angle arccos(a_z/|a|) in [0, π].

    Returns
    -------
    ndarray, shape (n_frames,)
        In radians.
    """
    x = positions_array(traj)
    idx = _indices(indices, x.shape[1])
    tail, head = (0, -1) if axis_beads is None else axis_beads
    axis = x[:, idx[head]] - x[:, idx[tail]]
    if signed:
        q = np.arctan2(axis[:, 0], axis[:, 2])
        return np.where(q == -np.pi, np.pi, q)
    return np.arctan2(np.linalg.norm(axis[:, :2], axis=1), axis[:, 2])


def pair_separation(traj, indices_a, indices_b, scale=1.0, horizontal=False):
    """Centre-of-mass separation R of two particles, divided by ``scale``.

    Parameters
    ----------
    traj : mdtraj.Trajectory or array_like, shape (n_frames, n_particles, 3)
    indices_a, indices_b : sequence of int
        Beads of the two particles.
    scale : openmm.unit.Quantity or float
        Length unit of the result, e.g. the major semi-axis a for the paper's
        R/a; bare floats are nm.
    horizontal : bool
        ``False`` (default): the 3-D distance |R_b − R_a|.  ``True``: only its
        x-y part (for the symmetric pairs of Sec. IV A both are equal, the two
        centres staying at the same height).

    Returns
    -------
    ndarray, shape (n_frames,)
    """
    d = center_of_mass(traj, indices_b) - center_of_mass(traj, indices_a)
    if horizontal:
        d = d[:, :2]
    return np.linalg.norm(d, axis=1) / _length_scale(scale)


def end_to_end(traj, indices=None):
    """End-to-end vector r_last − r_first of a chain (Fig. 9).

    Parameters
    ----------
    traj : mdtraj.Trajectory or array_like, shape (n_frames, n_particles, 3)
    indices : sequence of int, optional
        Beads of the chain in chain order; default all beads.

    Returns
    -------
    ndarray, shape (n_frames, 3)
        In nm.
    """
    x = positions_array(traj)
    idx = _indices(indices, x.shape[1])
    return x[:, idx[-1]] - x[:, idx[0]]


def rms_difference(traj_a, traj_b, indices=None):
    """RMS difference K(t) of bead positions between two trajectories (Sec. IV C).

    K(t) = (Σ_i |r_i^a(t) − r_i^b(t)|² / N)^½ over the N beads ``indices``,
    frame by frame (the paper compares HSHAKE against SHAKE*, Fig. 9).

    Parameters
    ----------
    traj_a, traj_b : mdtraj.Trajectory or array_like, shape (n_frames, n_particles, 3)
        Same number of frames and particles.
    indices : sequence of int, optional
        Default: all beads.

    Returns
    -------
    ndarray, shape (n_frames,)
        In nm.
    """
    a = positions_array(traj_a)
    b = positions_array(traj_b)
    if a.shape != b.shape:
        raise ValueError(f"the trajectories differ in shape: {a.shape} and {b.shape}")
    idx = _indices(indices, a.shape[1])
    diff = a[:, idx] - b[:, idx]
    return np.sqrt(np.einsum("fik,fik->f", diff, diff) / idx.size)


def _constraint_set(constraints):
    if isinstance(constraints, ConstraintSet):
        return constraints
    if isinstance(constraints, openmm.System):
        return constraints_from_system(constraints)
    inner = getattr(constraints, "constraints", None)
    if isinstance(inner, ConstraintSet):  # a Scene or a Particle
        return inner
    items = list(constraints)
    if not all(isinstance(c, Constraint) for c in items):
        raise TypeError("constraints must be a ConstraintSet, a list of constraints, an "
                        "openmm.System or an object with a .constraints ConstraintSet")
    return ConstraintSet(items)


def compute_constraint_violations(traj, constraints):
    """Relative residuals |σ_k| / scale_k of every constraint in every frame.

    Parameters
    ----------
    traj : mdtraj.Trajectory or array_like, shape (n_frames, n_particles, 3)
    constraints : ConstraintSet, list of Constraint, openmm.System or Scene
        A System is read with
        :func:`~openmm_hshake.constraints.constraints_from_system`.

    Returns
    -------
    ndarray, shape (n_frames, n_constraints)
        The relative residuals of :meth:`ConstraintSet.residuals`: |r² − d²|/d²
        for distances, |φ − α|/α for angles, |wrap(τ − β)|/|β| for torsions
        (absolute radians when β = 0).

    Raises
    ------
    ConstraintGeometryError
        If a constraint is undefined in some frame.
    """
    cs = _constraint_set(constraints)
    x = positions_array(traj)
    out = np.empty((x.shape[0], len(cs)))
    for f in range(x.shape[0]):
        out[f] = cs.residuals(x[f]) if len(cs) else ()
    return out


def central_difference_velocity(traj, timestep):
    """Bead velocities U(t₀) = [r(t₀ + δt) − r(t₀ − δt)] / 2δt (Sec. IV D).

    Parameters
    ----------
    traj : mdtraj.Trajectory or array_like, shape (n_frames, n_particles, 3)
        Frames spaced by ``timestep``; at least 3.
    timestep : openmm.unit.Quantity or float
        Time between frames; bare floats are ps.

    Returns
    -------
    ndarray, shape (n_frames - 2, n_particles, 3)
        In nm/ps, for the interior frames 1 … n_frames − 2.
    """
    x = positions_array(traj)
    if x.shape[0] < 3:
        raise ValueError("central differences need at least 3 frames")
    dt = units.positive_scalar(timestep, units.TIME, "timestep")
    return (x[2:] - x[:-2]) / (2.0 * dt)


# --------------------------------------------------------------------------
# friction coefficients of a chain (Sec. IV D)


def _friction_inputs(mobility, viscosity, diameter):
    eta = mobility.viscosity if viscosity is None else viscosity
    eta = units.positive_scalar(eta, units.VISCOSITY, "viscosity")
    dia = 2.0 * mobility.radius if diameter is None else diameter
    dia = units.positive_scalar(dia, units.LENGTH, "diameter")
    return eta, dia


def _sum_xx(matrix, n, component):
    """e^T M^-1 e with e = the unit vector along ``component`` on each bead's force."""
    e = np.zeros(matrix.shape[0])
    e[component: 3 * n: 3] = 1.0
    try:
        from scipy.linalg import cho_factor, cho_solve

        y = cho_solve(cho_factor(matrix), e)
    except (ImportError, np.linalg.LinAlgError):  # not positive definite: plain solve
        y = np.linalg.solve(matrix, e)
    return float(e @ y)


def friction_eq62(mobility, positions, viscosity=None, diameter=None, component=0):
    """Normalised friction of a chain whose spheres rotate freely (OTR), Eq. 62.

    C = (1/(3πηD)) Σ_ij [(μ^tt)⁻¹]_ij,xx, with μ^tt the torque-free
    translational mobility ``mobility.matrix(positions)`` (3N × 3N).  A single
    sphere gives C = 6πηa/(3πηD) = 1; N spheres far apart give N.

    Parameters
    ----------
    mobility : MobilityModel
    positions : array_like or openmm.unit.Quantity, shape (n, 3)
        Bare floats are nm.
    viscosity : openmm.unit.Quantity or float, optional
        η, compatible with Pa·s (bare floats MD units); default the model's.
    diameter : openmm.unit.Quantity or float, optional
        D; default twice the model's radius.
    component : int
        0, 1 or 2: the direction of motion (x by default).

    Returns
    -------
    float

    Notes
    -----
    Kutteh (2004), Eqs. 55 and 62.  The sum is computed as eᵀ(μ^tt)⁻¹e with a
    Cholesky solve, e = (1, 0, 0, 1, 0, 0, …).
    """
    eta, dia = _friction_inputs(mobility, viscosity, diameter)
    m = mobility.matrix(positions)
    n = m.shape[0] // 3
    return _sum_xx(m, n, component) / (3.0 * math.pi * eta * dia)


def friction_eq58(mobility, positions, viscosity=None, diameter=None, component=0):
    """Normalised friction of a completely rigid (CR) chain, Eq. 58.

    The spheres translate together and do not rotate (Ω = 0), so the force
    is F = ζ^tt·U with ζ^tt the translational block of the grand friction
    matrix, the inverse of the 6N × 6N grand mobility
    ``mobility.matrix(positions, rotation=True)``:

    C_CR = (1/(3πηD)) Σ_ij [ζ^tt]_ij,xx = (1/(3πηD)) Σ_ij [(μ^tt − μ^tr (μ^rr)⁻¹ μ^rt)⁻¹]_ij,xx,

    the second form being Eq. 61 (a Schur complement).  C_CR ≥ C_OTR
    (Eq. 62): forbidding rotation adds dissipation (Table IV); in unbounded
    fluid far from walls the two nearly coincide (Table V).

    Parameters
    ----------
    mobility, positions, viscosity, diameter, component
        As :func:`friction_eq62`.

    Returns
    -------
    float
    """
    eta, dia = _friction_inputs(mobility, viscosity, diameter)
    m = mobility.matrix(positions, rotation=True)
    n = m.shape[0] // 6
    return _sum_xx(m, n, component) / (3.0 * math.pi * eta * dia)


def friction_eq63(force_total, velocity_x, viscosity, diameter):
    """Normalised friction from a simulation, C = F / (3πηD U_x), Eq. 63.

    Parameters
    ----------
    force_total : openmm.unit.Quantity or float
        Total external force on the chain along x, N F_s (a Quantity in N is
        per particle, bare floats are kJ/mol/nm).
    velocity_x : openmm.unit.Quantity, float or array_like
        Chain velocity U_x (e.g. from :func:`central_difference_velocity`);
        bare floats are nm/ps.
    viscosity : openmm.unit.Quantity or float
        η, compatible with Pa·s; bare floats are MD units.
    diameter : openmm.unit.Quantity or float
        D; bare floats are nm.

    Returns
    -------
    float or ndarray
        Same shape as ``velocity_x``.
    """
    f = float(units.to_md(force_total, units.FORCE, "force_total"))
    v = units.to_md(velocity_x, VELOCITY, "velocity_x")
    v = np.asarray(v, dtype=float)
    eta = units.positive_scalar(viscosity, units.VISCOSITY, "viscosity")
    dia = units.positive_scalar(diameter, units.LENGTH, "diameter")
    c = f / (3.0 * math.pi * eta * dia * v)
    return float(c) if c.ndim == 0 else c


# --------------------------------------------------------------------------
# mdtraj topologies: beads with a mass


def _bead_element_class():
    """The mdtraj Element subclass of beads with the scene's bead mass (made once)."""
    global _BeadElement
    if _BeadElement is None:
        import mdtraj

        class BeadElement(mdtraj.element.Element):
            """The bead stand-in element of mdtraj with the bead mass (not registered)."""

            __slots__ = ()

            def __reduce__(self):  # pickles by mass, not by name (mdtraj's singletons)
                return (_bead_element, (self.mass,))

        _BeadElement = BeadElement
    return _BeadElement


_BeadElement = None
_BEAD_ELEMENTS = {}


def _bead_element(mass):
    """An mdtraj element like the bead stand-in but of ``mass`` dalton (one per mass).

    It is not entered in mdtraj's element tables (whose symbols must be
    unique): lookups by symbol, and files, give the stand-in itself.
    """
    import mdtraj

    from .builders.scene import BEAD_ELEMENT

    mass = float(mass)
    if mass not in _BEAD_ELEMENTS:
        base = mdtraj.element.get_by_symbol(BEAD_ELEMENT.symbol)
        _BEAD_ELEMENTS[mass] = tuple.__new__(
            _bead_element_class(), (base.number, base.name, base.symbol, mass, base.radius))
    return _BEAD_ELEMENTS[mass]


def mdtraj_topology(topology, bead_mass=None):
    """An :class:`mdtraj.Topology` of a scene whose beads have a mass.

    mdtraj makes an atom without an element a massless virtual site, so that
    ``mdtraj.compute_center_of_mass`` divides by a zero total mass.  A
    Scene's beads are atoms of the stand-in element
    :data:`~openmm_hshake.builders.scene.BEAD_ELEMENT` (argon), and here
    they get the bead mass.

    Parameters
    ----------
    topology : Scene, openmm.app.Topology, mdtraj.Topology or str
        A Scene (or any object with a ``.topology``), a Topology, or the path
        of a topology file mdtraj reads (``.cif``, ``.pdb``, …).  An mdtraj
        Topology is copied, not changed.
    bead_mass : openmm.unit.Quantity or float, optional
        Mass of each bead; bare floats are dalton.  Default: the ``bead_mass``
        of a Scene, otherwise the stand-in element's own mass (39.948 Da).

    Returns
    -------
    mdtraj.Topology
        Beads — atoms of the stand-in element, and atoms without an element
        (topologies written before beads had one) — are atoms of an element
        with the stand-in's symbol, name and radius and the bead mass.  Every
        other atom is left as it is.

    Notes
    -----
    All beads of a scene have one mass, so mass-weighted averages over them
    (``mdtraj.compute_center_of_mass``) are plain means with any bead mass;
    the bead mass matters where mdtraj uses masses themselves (e.g.
    ``mdtraj.compute_inertia_tensor``).  mdtraj stores the element by symbol
    in its files (HDF5), so a topology read back from one has the stand-in's
    mass again.
    """
    import mdtraj

    from .builders.scene import BEAD_ELEMENT

    if bead_mass is None:
        bead_mass = getattr(topology, "bead_mass", None)
    given = topology if isinstance(topology, mdtraj.Topology) else getattr(topology,
                                                                           "topology", None)
    top = _mdtraj_topology(topology)
    if isinstance(top, str):
        top = mdtraj.load_topology(top)
    elif top is given:  # the caller's (or a Trajectory's) own Topology: not to be changed
        top = top.copy()
    if bead_mass is None:
        element = mdtraj.element.get_by_symbol(BEAD_ELEMENT.symbol)
    else:
        element = _bead_element(units.positive_scalar(bead_mass, u.dalton, "bead_mass"))
    for atom in top.atoms:
        if not atom.element or atom.element.symbol == element.symbol:  # None or virtual
            atom.element = element
    return top


# --------------------------------------------------------------------------
# structure output


#: File extensions :func:`save_structure` writes as PDBx/mmCIF.
PDBX_EXTENSIONS = (".cif", ".mmcif", ".pdbx")


def _pdb_width_ok(value):
    """Whether ``value`` (Å) fits the PDB format's %8.3f coordinate columns."""
    return len(f"{value:8.3f}") <= 8


def save_structure(path, topology, positions=None):
    """Write a topology and one configuration as PDBx/mmCIF or PDB.

    The format follows the extension: ``.cif`` (also ``.mmcif``, ``.pdbx``)
    is PDBx/mmCIF, written by :class:`openmm.app.PDBxFile`, whose
    free-format columns hold any coordinate; ``.pdb`` is PDB, written by
    :class:`openmm.app.PDBFile` only when every coordinate fits PDB's fixed
    ``%8.3f`` Å columns (−999.999 to 9999.999 Å, i.e. −99.9999 to
    999.9999 nm).  Micron-scale scenes do not fit, and OpenMM's and
    mdtraj's PDB writers squeeze such coordinates in without a word, by
    dropping decimals and running the columns together; so a ``.pdb`` path
    for them is refused.

    Parameters
    ----------
    path : str or os.PathLike
    topology : Scene, openmm.app.Topology or mdtraj.Topology
        A Scene (or an object with ``.topology`` and ``.positions``) brings
        its positions.
    positions : openmm.unit.Quantity or array_like, shape (n_atoms, 3), optional
        Bare floats are nm.  Default: the Scene's positions.

    Raises
    ------
    ValueError
        For a ``.pdb`` path when a coordinate does not fit (the message names
        the largest offending coordinate in nm and µm and suggests ``.cif``),
        for another extension, or for positions of the wrong shape.
    """
    fspath = os.fspath(path)
    ext = os.path.splitext(fspath)[1].lower()
    if ext != ".pdb" and ext not in PDBX_EXTENSIONS:
        raise ValueError(f"save_structure writes {', '.join(PDBX_EXTENSIONS)} (PDBx/mmCIF) "
                         f"or .pdb files; got {fspath!r}")
    if positions is None:
        positions = getattr(topology, "positions", None)
        if positions is None:
            raise TypeError("save_structure needs positions (a Scene brings its own)")
    top = getattr(topology, "topology", topology)
    if not isinstance(top, app.Topology) and hasattr(top, "to_openmm"):  # mdtraj's
        top = top.to_openmm()
    if not isinstance(top, app.Topology):
        raise TypeError("topology must be a Scene, an openmm.app.Topology or an "
                        f"mdtraj.Topology; got {type(topology).__name__}")
    x = units.positions_to_md(positions)
    if x.shape[0] != top.getNumAtoms():
        raise ValueError(f"positions has {x.shape[0]} rows, but the topology has "
                         f"{top.getNumAtoms()} atoms")
    if ext == ".pdb":
        angstrom = 10.0 * x
        bad = (angstrom > 9999.99) | (angstrom < -999.99)  # candidates, checked one by one
        bad[bad] = [not _pdb_width_ok(v) for v in angstrom[bad]]
        if bad.any():
            flat = np.flatnonzero(bad)
            k = flat[np.argmax(np.abs(angstrom.ravel()[flat]))]
            bead, axis = divmod(int(k), 3)
            v = float(x.ravel()[k])
            stem = os.path.splitext(fspath)[0]
            raise ValueError(
                f"cannot write {fspath!s} as PDB: {flat.size} coordinate(s) do not fit the "
                "fixed-width %8.3f Å columns of PDB (-999.999 to 9999.999 Å, i.e. -99.9999 "
                f"to 999.9999 nm); the largest in size is {'xyz'[axis]} = {v:.6g} nm = "
                f"{v / 1000.0:.6g} µm (bead {bead}), whose decimals OpenMM's PDB writer "
                "would silently drop. Write PDBx/mmCIF instead, whose columns hold any "
                f"coordinate: save_structure({stem + '.cif'!r}, ...) (openmm.app.PDBxFile)")
        with open(fspath, "w") as fh:
            app.PDBFile.writeFile(top, x * units.LENGTH, fh)
    else:
        with open(fspath, "w") as fh:
            app.PDBxFile.writeFile(top, x * units.LENGTH, fh)


# --------------------------------------------------------------------------
# DCD input

#: Picoseconds per second: mdtraj times are ps, ``traj.time / PS_PER_SECOND``
#: is seconds (dividing by 1e12 rounds correctly; multiplying by 1e-12 may not).
PS_PER_SECOND = 1e12


def _timestep_from_float32(delta):
    """The time step (ps) that a DCD header's float32 AKMA value ``delta`` stands for.

    The shortest decimal, in ps, whose AKMA value rounds to ``delta`` (as
    OpenMM's DCDFile rounds it): δt itself for any δt of up to 6 significant
    digits in ps (0.01 s = 1e10 ps), and never further from δt than the
    float32 value is.
    """
    target = np.float32(delta)
    raw = float(target) * AKMA_TIME_PS
    if raw == 0.0 or not math.isfinite(raw):
        return raw
    for digits in range(1, 10):
        candidate = float(f"{raw:.{digits}g}")
        if np.float32(candidate / AKMA_TIME_PS) == target:
            return candidate
    return raw  # pragma: no cover - 9 digits always round-trip a float32


def read_dcd_header(path):
    """Frame count, first step, interval and time step stored in a DCD header.

    Parameters
    ----------
    path : str or os.PathLike

    Returns
    -------
    dict
        ``n_frames``, ``first_step``, ``interval`` (steps between frames),
        ``timestep`` (ps) and ``timestep_float32`` (ps, the header's
        single-precision AKMA value as is).  ``timestep`` is the shortest
        decimal in ps that the header's value stands for: the time step
        itself for any δt of up to 6 significant digits in ps (δt = 0.01 s
        is 1e10 ps, read back exactly, where ``timestep_float32`` is
        9999999884 ps).

    Raises
    ------
    ValueError
        If the file does not start with a CHARMM/NAMD ``CORD`` header with
        32-bit record markers.

    Notes
    -----
    OpenMM's ``DCDReporter`` writes ``first_step = interval`` whatever step
    the simulation is at when the reporter starts, so ``first_step`` is the
    step of the first frame only for runs that start at step 0; a
    variable-step integrator's frames have no fixed time step at all.
    """
    with open(os.fspath(path), "rb") as fh:
        head = fh.read(48)
    if len(head) < 48:
        raise ValueError(f"{path!s} is too short to be a DCD file")
    for order in "<>":
        marker = struct.unpack(order + "i", head[:4])[0]
        if marker == 84 and head[4:8] == b"CORD":
            ints = struct.unpack(order + "9i", head[8:44])
            delta = struct.unpack(order + "f", head[44:48])[0]
            return {"n_frames": ints[0], "first_step": ints[1], "interval": ints[2],
                    "timestep": _timestep_from_float32(delta),
                    "timestep_float32": float(delta) * AKMA_TIME_PS}
    raise ValueError(f"{path!s} does not start with a DCD 'CORD' header")


def _mdtraj_topology(topology):
    import mdtraj

    if isinstance(topology, mdtraj.Topology):
        return topology
    if isinstance(topology, app.Topology):
        return mdtraj.Topology.from_openmm(topology)
    inner = getattr(topology, "topology", None)
    if isinstance(inner, (app.Topology, mdtraj.Topology)):  # a Scene or Trajectory
        return _mdtraj_topology(inner)
    if isinstance(topology, (str, os.PathLike)):
        return os.fspath(topology)
    raise TypeError(
        "topology must be an openmm.app.Topology, an mdtraj.Topology, an object with a "
        f".topology (a Scene) or the path of a topology file; got {type(topology).__name__}")


@contextlib.contextmanager
def _quiet_c_output():
    """Send what C code writes to file descriptors 1 and 2 to os.devnull.

    mdtraj's DCD reader (the VMD ``dcdplugin``) prints "dcdplugin) detected
    …" with C stdio, which Python's ``sys.stdout`` does not see.  Python's
    streams and C's stdio buffers are flushed before the descriptors are
    redirected and again before they are restored, so that nothing written
    before comes out late and nothing written inside leaks out later.  The
    descriptors are the process's: what other threads write meanwhile is
    lost as well (the read is short).
    """
    def flush():
        for stream in (sys.stdout, sys.stderr):
            try:
                stream.flush()
            except (AttributeError, OSError, ValueError):  # closed or replaced streams
                pass
        if _LIBC is not None:
            _LIBC.fflush(None)

    flush()
    try:
        saved = [os.dup(1), os.dup(2)]
    except OSError:  # no descriptors 1 and 2 (a detached process): nothing to silence
        yield
        return
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, 1)
        os.dup2(devnull, 2)
        yield
    finally:
        flush()
        os.dup2(saved[0], 1)
        os.dup2(saved[1], 2)
        for fd in (*saved, devnull):
            os.close(fd)


def _libc():
    try:
        import ctypes

        libc = ctypes.CDLL(None)
        libc.fflush.argtypes = [ctypes.c_void_p]
        return libc
    except (OSError, AttributeError, ImportError):  # pragma: no cover - no C library
        return None


_LIBC = _libc()


def load_dcd(path, topology, timestep=None, report_interval=None, first_step=None,
             stride=None, bead_mass=None):
    """Read a DCD file into an :class:`mdtraj.Trajectory` with correct times.

    ``mdtraj.load_dcd`` sets the time of DCD frames to their index (whatever
    the header says).  Here frame k of the file gets

        time_k = (first_step + k · report_interval) · timestep   (ps)

    where each of the three defaults to the value in the DCD header written
    by OpenMM (:func:`read_dcd_header`; the header's single-precision time
    step is read as the shortest decimal it stands for, exact for δt = 0.01 s
    and any δt of up to 6 significant digits in ps).  OpenMM's
    ``DCDReporter`` records ``first_step = report_interval`` (its first frame
    is written after ``report_interval`` steps of a run that starts at step
    0); ``openmm.app.DCDFile`` records the ``firstStep`` it was given
    (default 0).  Pass ``first_step=0`` for time_k = k · report_interval ·
    timestep, or the step the run started at plus ``report_interval`` for a
    continued run.

    mdtraj's C reader prints "dcdplugin) detected …" lines; they are sent
    to os.devnull here.

    Parameters
    ----------
    path : str or os.PathLike
    topology : Scene, openmm.app.Topology, mdtraj.Topology or str
        A Scene's (or any object's) ``.topology`` is used; a string is the
        path of a topology file (``.cif``, ``.pdb``).  Beads get a mass, as
        in :func:`mdtraj_topology`.
    timestep : openmm.unit.Quantity or float, optional
        Integration time step; bare floats are ps.  Default: from the header.
    report_interval : int, optional
        Steps between frames; default from the header.
    first_step : int, optional
        Step number of the first frame; default from the header.
    stride : int, optional
        Read every ``stride``-th frame (times follow the frames read).
    bead_mass : openmm.unit.Quantity or float, optional
        Mass of the beads in the trajectory's topology; default a Scene's
        ``bead_mass`` (see :func:`mdtraj_topology`).

    Returns
    -------
    mdtraj.Trajectory
        Positions in nm (DCD stores Å), ``time`` in ps as mdtraj expects:
        ``traj.time / PS_PER_SECOND`` (1e12) is seconds.
        ``mdtraj.compute_center_of_mass(traj)`` is the mean bead position.

    Notes
    -----
    The time step of a variable-step run (:class:`VariableHSHAKEIntegrator`)
    varies, and neither the header nor this function knows it: use the time
    column of its reporter instead.
    """
    import mdtraj

    header = {"timestep": None, "interval": 1, "first_step": 0}
    try:
        header = read_dcd_header(path)
    except ValueError:
        if timestep is None:
            raise  # without a header, the time step must be given
    if timestep is None:
        dt = header["timestep"]
    else:
        dt = units.positive_scalar(timestep, units.TIME, "timestep")
    interval = int(header["interval"] if report_interval is None else report_interval)
    start = int(header["first_step"] if first_step is None else first_step)
    top = mdtraj_topology(topology, bead_mass=bead_mass)
    with _quiet_c_output():
        traj = mdtraj.load_dcd(os.fspath(path), top=top, stride=stride)
    k = np.arange(traj.n_frames, dtype=np.float64) * (1 if stride is None else int(stride))
    traj.time = (start + k * interval) * dt
    return traj
