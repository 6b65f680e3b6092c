"""Trajectory analysis for the simulations of Kutteh (2004), Sec. IV.

Every function takes the trajectory first — an :class:`mdtraj.Trajectory`, or
an array of positions in nm of shape ``(n_frames, n_particles, 3)`` (a single
``(n_particles, 3)`` frame or a length Quantity is accepted too) — and returns
bare float64 ndarrays in nm, radians or dimensionless numbers, with the shape
given in its docstring, in the manner of ``mdtraj.compute_distances``.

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

import math
import os
import struct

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
    "AKMA_TIME_PS",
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
# DCD input


def read_dcd_header(path):
    """Frame count, first step, interval and time step stored in a DCD header.

    Parameters
    ----------
    path : str or os.PathLike

    Returns
    -------
    dict
        ``n_frames``, ``first_step``, ``interval`` (steps between frames) and
        ``timestep`` (ps, from the float32 AKMA value, so to about 7 digits).

    Raises
    ------
    ValueError
        If the file does not start with a CHARMM/NAMD ``CORD`` header with
        32-bit record markers.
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
                    "timestep": float(delta) * AKMA_TIME_PS}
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
        f".topology (a Scene) or a path to a PDB file; got {type(topology).__name__}")


def load_dcd(path, topology, timestep=None, report_interval=None, first_step=None,
             stride=None):
    """Read a DCD file into an :class:`mdtraj.Trajectory` with correct times.

    mdtraj sets the time of DCD frames to their index.  Here frame k of the
    file gets

        time_k = (first_step + k · report_interval) · timestep   (ps)

    where each of the three defaults to the value in the DCD header written
    by OpenMM (:func:`read_dcd_header`).  OpenMM's ``DCDReporter`` records
    ``first_step = report_interval`` (its first frame is written after
    ``report_interval`` steps); ``openmm.app.DCDFile`` records the
    ``firstStep`` it was given (default 0).  Pass ``first_step=0`` for
    time_k = k · report_interval · timestep.

    Parameters
    ----------
    path : str or os.PathLike
    topology : openmm.app.Topology, mdtraj.Topology, Scene or str
        A Scene's (or any object's) ``.topology`` is used; a string is a PDB
        file path.  Element-less beads become mdtraj virtual sites.
    timestep : openmm.unit.Quantity or float, optional
        Integration time step; bare floats are ps.  Default: from the header
        (float32 precision).
    report_interval : int, optional
        Steps between frames; default from the header.
    first_step : int, optional
        Step number of the first frame; default from the header.
    stride : int, optional
        Read every ``stride``-th frame (times follow the frames read).

    Returns
    -------
    mdtraj.Trajectory
        Positions in nm (DCD stores Å), ``time`` in ps.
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
    traj = mdtraj.load_dcd(os.fspath(path), top=_mdtraj_topology(topology), stride=stride)
    k = np.arange(traj.n_frames, dtype=np.float64) * (1 if stride is None else int(stride))
    traj.time = (start + k * interval) * dt
    return traj
