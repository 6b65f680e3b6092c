"""Particle templates of Kutteh (2004), Sec. IV, and the helpers every builder shares.

Two layers:

* a :class:`Particle` is a *template*: bead coordinates in a local frame
  (centred at the centre of mass, body axis along z for axial particles), the
  holonomic constraints that hold it together (in local bead indices), the
  bead radius and a few analytical properties.  :func:`rigid_dimer` (RSD),
  :func:`rigid_quadrimer` (RSQ), :func:`chain` and :func:`rigid_cluster`
  make them;
* a :class:`~openmm_hshake.builders.Scene` (:mod:`.scene`) places copies of
  templates in one OpenMM System; :mod:`.clusters` makes templates of any
  rigid cluster.

Units
-----
Every physical argument accepts an :mod:`openmm.unit` Quantity; bare floats
are MD units (nm, kJ/mol, kJ/mol/nm, radians, dalton).  Forces given per
particle in newtons are multiplied by Avogadro's number
(:func:`openmm_hshake.units.to_md`).  Internally, and in the fields of
:class:`Particle`, lengths are bare floats in nm.

Conventions
-----------
*Axis angle Q.*  :func:`orientation_from_axis_angle` rotates the body z axis
by Q about the laboratory y axis, so that the axis points along
(sin Q, 0, cos Q): Q is the angle between the particle's axis and the upward
vertical +z, positive when the axis tilts towards +x.  This is the Q of the
paper's Figs. 2-8 for a particle moving in the x-z plane, and
:func:`openmm_hshake.analysis.orientation_angle` measures it back with the
same sign.

*Tilted wall.*  A wall tilted by J with respect to gravity is modelled as the
wall z = 0 with gravity at J to the wall plane, in the x-z plane
(:func:`tilted_gravity_direction`, downhill along −x).

References
----------
R. Kutteh, "Methods for Stokesian dynamics simulations of nonspherical
particles and chains", Phys. Rev. E 69, 011406 (2004).
"""

from __future__ import annotations

import functools
import math
import operator
import os
import sys
import warnings
from dataclasses import dataclass, field

import numpy as np
import openmm.unit as u
from scipy.spatial import cKDTree

from .. import units
from ..constraints import (
    AngleConstraint,
    ConstraintSet,
    DistanceConstraint,
    TorsionConstraint,
)
from ..errors import OverlapWarning
from ..units import format_length

__all__ = ["Particle", "sphere", "rigid_dimer", "rigid_quadrimer", "chain",
           "orientation_from_axis_angle", "tilted_gravity_direction", "pair_placements",
           "GAP_FACTOR", "EXTERNAL_FORCE_GROUP"]

#: Centre-centre distance of bonded beads in the paper's rigid particles, in
#: units of the bead diameter (d = 1.001 D, Sec. IV A).
GAP_FACTOR = 1.001

#: Force group of every force a :class:`Scene` adds.
EXTERNAL_FORCE_GROUP = 0

MASS = u.dalton

# sine below which a reference angle of the Z-matrix counts as collinear
_MIN_SIN = 1e-3
# sine above which a reference angle counts as well conditioned (30°-150°)
_GOOD_SIN = 0.5
# relative slack of the overlap test: centres closer than (1 - slack) · 2a overlap,
# so that beads touching at 2a up to rounding do not count
_OVERLAP_RTOL = 1e-9
# from this many beads on, overlap searches use a k-d tree instead of all pairs
_KDTREE_MIN = 5000
# at most this many pair distances per numpy chunk of the all-pairs search
_CHUNK_PAIRS = 1 << 18

_PACKAGE_DIR = os.path.dirname(os.path.dirname(os.path.abspath(__file__))) + os.sep


# --------------------------------------------------------------------------
# small converters


def _length(value, name):
    return units.positive_scalar(value, units.LENGTH, name)


def _angle(value, name):
    x = units.to_md(value, units.ANGLE, name)
    try:
        x = float(x)
    except TypeError as exc:
        raise TypeError(f"{name} must be a scalar angle, got {value!r}") from exc
    if not math.isfinite(x):
        raise ValueError(f"{name} must be finite, got {value!r}")
    return x


def _vector(value, unit, name, shape=(3,)):
    """A vector (or array) given as Quantity, tuple of Quantities or numbers -> float64."""
    if u.is_quantity(value):
        raw = value.value_in_unit(value.unit)
        value = np.asarray(raw, dtype=float) * value.unit
    out = np.asarray(units.to_md(value, unit, name), dtype=float)
    if shape is not None and out.shape != shape:
        try:
            out = out.reshape(shape)
        except ValueError:
            raise ValueError(f"{name} must have shape {shape}, got {out.shape}") from None
    if not np.all(np.isfinite(out)):
        raise ValueError(f"{name} must be finite, got {value!r}")
    return out


def _energy(value, name):
    """An energy in kJ/mol; a temperature Quantity means k_B T."""
    if u.is_quantity(value) and value.unit.is_compatible(u.kelvin):
        return units.thermal_energy(value).value_in_unit(units.ENERGY)
    return units.positive_scalar(value, units.ENERGY, name)


def _unit_vector(value, name):
    if u.is_quantity(value):
        value = value.value_in_unit(value.unit)
    v = np.asarray(value, dtype=float).reshape(-1)
    if v.shape != (3,) or not np.all(np.isfinite(v)):
        raise ValueError(f"{name} must be a finite 3-vector, got {value!r}")
    norm = float(np.linalg.norm(v))
    if norm == 0.0:
        raise ValueError(f"{name} must be a non-zero vector, got {value!r}")
    return v / norm


def _warn(message, category):
    """``warnings.warn`` attributed to the first caller outside this package."""
    level = 1
    frame = sys._getframe(0)
    while frame is not None:
        code = frame.f_code
        internal = code.co_filename.startswith(_PACKAGE_DIR) or (
            code.co_filename == "<string>" and code.co_name == "__init__")  # dataclass
        if not internal:
            break
        frame = frame.f_back
        level += 1
    warnings.warn(message, category, stacklevel=level)


# --------------------------------------------------------------------------
# overlap searches: (count, i, j, distance) of the pairs closer than a cutoff


_NO_OVERLAP = (0, -1, -1, math.inf)


def _overlap_cutoff(radius):
    """Centre distance below which two beads of radius ``radius`` overlap, nm."""
    return 2.0 * radius * (1.0 - _OVERLAP_RTOL)


def _overlaps_within(x, cutoff):
    """Pairs i < j of the rows of ``x`` closer than ``cutoff``.

    Returns
    -------
    tuple
        (number of such pairs, i, j, distance) of the closest pair;
        ``(0, -1, -1, inf)`` when there is none.
    """
    m = len(x)
    if m < 2:
        return _NO_OVERLAP
    if m * m > 2 * _CHUNK_PAIRS:
        pairs = cKDTree(x).query_pairs(np.nextafter(cutoff, 0.0), output_type="ndarray")
        if not len(pairs):
            return _NO_OVERLAP
        d = np.linalg.norm(x[pairs[:, 0]] - x[pairs[:, 1]], axis=1)
        k = int(np.argmin(d))
        return len(pairs), int(pairs[k, 0]), int(pairs[k, 1]), float(d[k])
    i, j = np.triu_indices(m, 1)
    d = np.linalg.norm(x[i] - x[j], axis=1)
    close = d < cutoff
    if not close.any():
        return _NO_OVERLAP
    k = int(np.argmin(d))
    return int(close.sum()), int(i[k]), int(j[k]), float(d[k])


def _overlaps_between(x, y, cutoff, tree=None):
    """Pairs (row i of ``x``, row j of ``y``) closer than ``cutoff``.

    ``tree``, a :class:`scipy.spatial.cKDTree` of ``y``, is used when given;
    otherwise the distances are computed in chunks of ``x``'s rows.  Returns
    (count, i, j, distance) of the closest pair like :func:`_overlaps_within`.
    """
    if not len(x) or not len(y):
        return _NO_OVERLAP
    if tree is not None:
        d, j = tree.query(x, k=1, distance_upper_bound=cutoff)
        close = d < cutoff
        if not close.any():
            return _NO_OVERLAP
        count = int(np.sum(tree.query_ball_point(x[close], np.nextafter(cutoff, 0.0),
                                                 return_length=True)))
        i = int(np.argmin(d))
        return count, i, int(j[i]), float(d[i])
    count, best = 0, _NO_OVERLAP
    rows = max(1, _CHUNK_PAIRS // len(y))
    for start in range(0, len(x), rows):
        chunk = x[start:start + rows]
        d = np.sqrt(((chunk[:, None, :] - y[None, :, :]) ** 2).sum(axis=-1))
        close = d < cutoff
        n_close = int(close.sum())
        if n_close:
            count += n_close
            i, j = np.unravel_index(int(np.argmin(d)), d.shape)
            if d[i, j] < best[3]:
                best = (0, start + int(i), int(j), float(d[i, j]))
    return (count,) + best[1:] if count else _NO_OVERLAP


def _sin_between(u_vec, v_rows):
    """sin of the angles between u and each row of v (0 where a vector vanishes)."""
    cross = np.linalg.norm(np.cross(u_vec[None, :], v_rows), axis=1)
    den = np.linalg.norm(u_vec) * np.linalg.norm(v_rows, axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        out = np.where(den > 0.0, cross / np.where(den > 0.0, den, 1.0), 0.0)
    return out


# --------------------------------------------------------------------------
# orientation and placement helpers


def orientation_from_axis_angle(Q, azimuth=0.0):
    """Rotation matrix that tilts the body z axis by Q away from the vertical.

    The matrix is R = R_z(azimuth) · R_y(Q): the body axis ẑ goes to
    (sin Q cos φ, sin Q sin φ, cos Q), φ = ``azimuth``.  With ``azimuth = 0``
    the axis stays in the x-z plane, at angle Q from +z, positive towards +x;
    a body lying in its local x-z plane (the quadrimer) stays in the
    laboratory x-z plane.

    Parameters
    ----------
    Q : openmm.unit.Quantity or float
        Axis angle; bare floats are radians.
    azimuth : openmm.unit.Quantity or float
        Rotation about the laboratory z axis applied afterwards; bare floats
        are radians.

    Returns
    -------
    ndarray, shape (3, 3)
        A proper rotation matrix; apply it as ``local @ R.T``.
    """
    q = _angle(Q, "Q")
    phi = _angle(azimuth, "azimuth")
    cq, sq = math.cos(q), math.sin(q)
    cp, sp = math.cos(phi), math.sin(phi)
    ry = np.array([[cq, 0.0, sq], [0.0, 1.0, 0.0], [-sq, 0.0, cq]])
    rz = np.array([[cp, -sp, 0.0], [sp, cp, 0.0], [0.0, 0.0, 1.0]])
    return rz @ ry


def tilted_gravity_direction(J):
    """Unit direction of gravity for a wall tilted by J relative to gravity.

    Kutteh's (2004, Sec. IV B) J is the angle between gravity and the wall
    plane: J = 0 is gravity parallel to the wall, J = 90° gravity normal to
    it.  The wall stays the plane z = 0 (fluid above) and gravity is turned
    instead: direction (−cos J, 0, −sin J), "downhill" along −x, with the
    component sin J pushing towards the wall.

    Parameters
    ----------
    J : openmm.unit.Quantity or float
        Angle between gravity and the wall plane; bare floats are radians.

    Returns
    -------
    ndarray, shape (3,)
    """
    j = _angle(J, "J")
    return np.array([-math.cos(j), 0.0, -math.sin(j)])


def _rotation(orientation):
    if orientation is None:
        return np.eye(3)
    if u.is_quantity(orientation) or np.ndim(orientation) == 0:
        return orientation_from_axis_angle(orientation)
    rot = np.asarray(orientation, dtype=float)
    if rot.shape != (3, 3):
        raise ValueError(
            "orientation must be None, an axis angle Q or a 3x3 rotation matrix, got an "
            f"array of shape {rot.shape}")
    if not np.allclose(rot @ rot.T, np.eye(3), atol=1e-10) or np.linalg.det(rot) < 0.0:
        raise ValueError(
            "orientation must be a proper rotation matrix (orthonormal, determinant +1); "
            "a reflection would flip the sign of torsion constraints")
    return rot


def pair_placements(particle, separation, Q=0.0, height=0.0):
    """Placements of two identical particles side by side (Sec. IV A).

    The centres of mass lie on the x axis at ±R/2 (at height ``height``), both
    particles with the same axis angle Q (``Q = 0``: axes vertical, the
    paper's starting configuration).

    Parameters
    ----------
    particle : Particle
        The template (only used for its name; placements are generic).
    separation : openmm.unit.Quantity or float
        Centre-of-mass separation R; bare floats are nm.  For R/a = 3 with
        ``a = particle.analytical_properties["major_semi_axis"]``, pass
        ``3 * a``.
    Q : openmm.unit.Quantity or float
        Axis angle of both particles; bare floats are radians.
    height : openmm.unit.Quantity or float
        z of both centres of mass; bare floats are nm.

    Returns
    -------
    list of dict
        Two dicts with keys ``center``, ``orientation`` and ``name``, to be
        used as ``scene.add(particle, **placement)``.

    Examples
    --------
    >>> import openmm.unit as u
    >>> rsd = rigid_dimer(1.0 * u.micrometer)
    >>> a = rsd.analytical_properties["major_semi_axis"]
    >>> scene = Scene(rsd.bead_radius)
    >>> for placement in pair_placements(rsd, 3 * a):
    ...     _ = scene.add(rsd, **placement)
    >>> scene.system.getNumParticles()
    4
    """
    r = _length(separation, "separation")
    z = float(units.to_md(height, units.LENGTH, "height"))
    rot = orientation_from_axis_angle(Q)
    base = getattr(particle, "name", "particle")
    return [
        {"center": (-0.5 * r, 0.0, z), "orientation": rot.copy(), "name": f"{base}-left"},
        {"center": (0.5 * r, 0.0, z), "orientation": rot.copy(), "name": f"{base}-right"},
    ]


# --------------------------------------------------------------------------
# the particle template


@dataclass(eq=False)
class Particle:
    """A particle template: beads in a local frame and the constraints joining them.

    Parameters
    ----------
    name : str
        Short name, e.g. ``"RSD"``.
    coordinates : array_like or openmm.unit.Quantity, shape (m, 3)
        Local bead positions (bare floats nm).  They are shifted so that their
        centroid (the centre of mass of equal beads) is the origin.  Axial
        particles have their body axis along z.
    constraints : iterable of Constraint
        Distance, angle and torsion constraints in local bead indices 0..m-1;
        stored as a :class:`~openmm_hshake.constraints.ConstraintSet`.
    bead_radius : openmm.unit.Quantity or float
        Radius of every bead; stored in nm.
    analytical_properties : dict
        Known values for tests and analysis (lengths as Quantities in nm).
    residue_name : str
        Residue name in the Topology (``"RSD"``, ``"RSQ"``, ``"CHN"``,
        ``"CLU"``).
    lennard_jones : dict or None
        ``{"sigma": nm, "epsilon": kJ/mol, "cutoff": nm or None}`` for a
        Lennard-Jones 6-12 interaction of these beads with every other
        Lennard-Jones bead of the scene, bonded (1-2) pairs excluded.
    axis_beads : tuple of int or None
        Local indices (tail, head) of the beads defining the body axis.
    allow_overlap : bool
        ``False`` (default): warn with :class:`~openmm_hshake.errors.OverlapWarning`
        when two beads' centres are closer than the bead diameter 2a (with a
        relative slack of 1e-9, so that touching beads do not count).
        ``True``: the overlap is intended; no warning here, nor from
        :meth:`Scene.add` for the beads of this template among themselves.

    Attributes
    ----------
    positions : openmm.unit.Quantity
        The local coordinates as a Quantity in nm.
    system, topology, constraint_set
        Of a :class:`Scene` holding only this particle at the origin
        (:meth:`to_scene`), built on first access.
    """

    name: str
    coordinates: np.ndarray
    constraints: ConstraintSet
    bead_radius: float
    analytical_properties: dict = field(default_factory=dict)
    residue_name: str = "PAR"
    lennard_jones: dict | None = None
    axis_beads: tuple | None = None
    allow_overlap: bool = False

    def __post_init__(self):
        x = units.positions_to_md(self.coordinates, "coordinates").copy()
        if not np.all(np.isfinite(x)):
            raise ValueError("particle coordinates must be finite")
        x -= x.mean(axis=0)
        x.setflags(write=False)
        self.coordinates = x
        self.bead_radius = _length(self.bead_radius, "bead_radius")
        if not isinstance(self.constraints, ConstraintSet):
            self.constraints = ConstraintSet(list(self.constraints), len(x))
        elif self.constraints.n_particles > len(x):
            raise ValueError(
                f"the constraints refer to {self.constraints.n_particles} beads, but the "
                f"particle has {len(x)}")
        if self.axis_beads is not None:
            self.axis_beads = tuple(operator.index(k) for k in self.axis_beads)
        self.allow_overlap = bool(self.allow_overlap)
        if not self.allow_overlap:
            self._warn_overlap()

    def _warn_overlap(self):
        diameter = 2.0 * self.bead_radius
        count, i, j, d = _overlaps_within(self.coordinates, _overlap_cutoff(self.bead_radius))
        if not count:
            return
        more = f" ({count} overlapping pairs in all)" if count > 1 else ""
        _warn(f"particle template {self.name!r}: beads {i} and {j} overlap: their centres "
              f"are {format_length(d)} apart, less than the bead diameter "
              f"{format_length(diameter)}{more}. Pass allow_overlap=True when building the "
              "template if the overlap is intended.", OverlapWarning)

    @property
    def n_beads(self):
        """Number of beads m."""
        return len(self.coordinates)

    @property
    def bead_diameter(self):
        """Bead diameter D as a Quantity in nm."""
        return 2.0 * self.bead_radius * units.LENGTH

    @property
    def positions(self):
        """Local coordinates as a Quantity (m, 3) in nm."""
        return np.array(self.coordinates) * units.LENGTH

    @property
    def bonded_pairs(self):
        """Local index pairs joined by a distance constraint, list of tuples."""
        return [c.particles for c in self.constraints if isinstance(c, DistanceConstraint)]

    def placed_coordinates(self, center=(0.0, 0.0, 0.0), orientation=None):
        """Bead positions after rotating by ``orientation`` and moving the centre of mass.

        Parameters are those of :meth:`Scene.add`.

        Returns
        -------
        ndarray, shape (m, 3)
            In nm.
        """
        rot = _rotation(orientation)
        c = _vector(center, units.LENGTH, "center")
        return self.coordinates @ rot.T + c

    def to_scene(self, center=(0.0, 0.0, 0.0), orientation=None, bead_mass=1.0):
        """A new :class:`Scene` holding only this particle."""
        from .scene import Scene  # the scene builds on these templates

        scene = Scene(self.bead_radius, bead_mass=bead_mass)
        scene.add(self, center=center, orientation=orientation)
        return scene

    @functools.cached_property
    def _scene(self):
        return self.to_scene()

    @property
    def system(self):
        """The openmm.System of this particle alone at the origin (cached)."""
        return self._scene.system

    @property
    def topology(self):
        """The openmm.app.Topology of this particle alone (cached)."""
        return self._scene.topology

    @property
    def constraint_set(self):
        """The constraints as a ConstraintSet in local indices."""
        return self.constraints

    def __repr__(self):
        return (f"<Particle {self.name!r}: {self.n_beads} beads, {len(self.constraints)} "
                f"constraints, bead radius {self.bead_radius:g} nm>")


def _counts(cs):
    return {kind: int(np.sum(cs.kinds == code))
            for code, kind in enumerate(("distance", "angle", "torsion"))}


def _common_properties(particle_constraints, n):
    counts = _counts(particle_constraints)
    return {
        "n_beads": n,
        "n_constraints": len(particle_constraints),
        "n_distance": counts["distance"],
        "n_angle": counts["angle"],
        "n_torsion": counts["torsion"],
    }


# --------------------------------------------------------------------------
# builders


def _lennard_jones(lennard_jones):
    """Validate and convert a ``dict(sigma=..., epsilon=..., cutoff=None)``."""
    if lennard_jones is None:
        return None
    params = dict(lennard_jones)
    unknown = set(params) - {"sigma", "epsilon", "cutoff"}
    if unknown or not {"sigma", "epsilon"} <= set(params):
        raise ValueError(
            "lennard_jones must be a dict with keys 'sigma', 'epsilon' and optionally "
            f"'cutoff', got {sorted(params)}")
    cutoff = params.get("cutoff")
    return {
        "sigma": _length(params["sigma"], "sigma"),
        "epsilon": _energy(params["epsilon"], "epsilon"),
        "cutoff": None if cutoff is None else _length(cutoff, "cutoff"),
    }


def sphere(diameter, lennard_jones=None):
    """A single free sphere (no constraints), e.g. for aggregation scenes.

    Parameters
    ----------
    diameter : openmm.unit.Quantity or float
        Bead diameter D; bare floats are nm.
    lennard_jones : dict or None
        As for :func:`chain`; with ``cutoff = 2^(1/6) σ`` it is the purely
        repulsive WCA contact force.
    """
    dia = _length(diameter, "diameter")
    return Particle("SPH", np.zeros((1, 3)), ConstraintSet([], 1), 0.5 * dia,
                    {"diameter": dia * units.LENGTH, "n_constraints": 0},
                    residue_name="SPH", lennard_jones=_lennard_jones(lennard_jones))


def rigid_dimer(diameter, gap_factor=GAP_FACTOR, allow_overlap=False):
    """RSD: two beads held at d = ``gap_factor`` · D by one distance constraint.

    The beads lie on the z axis at ∓d/2 (bead 0 below, bead 1 above), so the
    body axis (bead 0 → bead 1) is +z.

    Parameters
    ----------
    diameter : openmm.unit.Quantity or float
        Bead diameter D; bare floats are nm.
    gap_factor : float
        d/D; the paper uses 1.001.
    allow_overlap : bool
        The beads overlap when ``gap_factor`` < 1; that warns with
        :class:`~openmm_hshake.errors.OverlapWarning` unless ``True``.

    Returns
    -------
    Particle
        ``analytical_properties``: ``bond_length`` d, ``diameter`` D,
        ``length`` d + D (overall extent along the axis),
        ``major_semi_axis`` a = (d + D)/2 (the paper's scale a of R/a and
        Z/a), ``aspect_ratio`` (d + D)/D ≈ 2, ``axis`` (0, 0, 1),
        ``axis_beads`` (0, 1) and the constraint counts.

    Notes
    -----
    Kutteh (2004), Sec. IV A: "a is the length of the major semiaxis" of the
    (prolate) particle; for the dimer of two spheres of diameter D at centre
    distance d this is (d + D)/2, consistent with the stated aspect ratio
    ≈ 2.
    """
    dia = _length(diameter, "diameter")
    gap = units.positive_scalar(gap_factor, u.dimensionless, "gap_factor")
    d = gap * dia
    x = np.array([[0.0, 0.0, -0.5 * d], [0.0, 0.0, 0.5 * d]])
    cons = ConstraintSet([DistanceConstraint(0, 1, d)], 2)
    props = _common_properties(cons, 2)
    props.update({
        "bond_length": d * units.LENGTH,
        "diameter": dia * units.LENGTH,
        "length": (d + dia) * units.LENGTH,
        "major_semi_axis": 0.5 * (d + dia) * units.LENGTH,
        "aspect_ratio": (d + dia) / dia,
        "axis": np.array([0.0, 0.0, 1.0]),
        "axis_beads": (0, 1),
    })
    return Particle("RSD", x, cons, 0.5 * dia, props, residue_name="RSD", axis_beads=(0, 1),
                    allow_overlap=allow_overlap)


def rigid_quadrimer(diameter, gap_factor=GAP_FACTOR, allow_overlap=False):
    """RSQ: the paper's rigid planar rhombic quadrimer a, b, c, d.

    Constraints (Sec. IV A): d_ab = d_bc = d_cd = ``gap_factor`` · D, angle
    abc = 60°, angle bcd = 120°, torsion abcd = 0 (three distances, two
    angles, one torsion: 3·4 − 6 = 6).  The rhombus has side L = d_ab, short
    diagonal ac = L and long diagonal bd = √3 L, the major axis.  It lies in
    the local x-z plane with b at (0, 0, −√3L/2), d at (0, 0, +√3L/2) and a, c
    at (∓L/2, 0, 0): bead indices 0, 1, 2, 3 are a, b, c, d, and the body
    axis b → d is +z.

    Parameters
    ----------
    diameter : openmm.unit.Quantity or float
        Bead diameter D; bare floats are nm.
    gap_factor : float
        L/D; the paper uses 1.001.
    allow_overlap : bool
        The beads overlap when ``gap_factor`` < 1 (the sides and the short diagonal
        are L); that warns with
        :class:`~openmm_hshake.errors.OverlapWarning` unless ``True``.

    Returns
    -------
    Particle
        ``analytical_properties``: ``bond_length`` L, ``diameter`` D,
        ``long_diagonal`` √3 L, ``short_diagonal`` L, ``length`` √3 L + D
        and ``width`` L + D (overall extents along and across the axis),
        ``major_semi_axis`` a = (√3 L + D)/2, ``aspect_ratio``
        (√3 L + D)/(L + D) ≈ 1.37, ``axis`` (0, 0, 1), ``axis_beads``
        (1, 3), the target angles and the constraint counts.

    Notes
    -----
    The paper measures Q between the z axis and bd for a quadrimer, and gives
    the aspect ratio ≈ 1.37, which is (√3 · 1.001 + 1)/(1.001 + 1) = 1.366
    for the overall extents; accordingly a = (√3 L + D)/2 ≈ 1.367 D.
    """
    dia = _length(diameter, "diameter")
    gap = units.positive_scalar(gap_factor, u.dimensionless, "gap_factor")
    side = gap * dia
    h = 0.5 * math.sqrt(3.0) * side
    x = np.array([
        [-0.5 * side, 0.0, 0.0],  # a
        [0.0, 0.0, -h],  # b
        [0.5 * side, 0.0, 0.0],  # c
        [0.0, 0.0, h],  # d
    ])
    cons = ConstraintSet([
        DistanceConstraint(0, 1, side),
        DistanceConstraint(1, 2, side),
        DistanceConstraint(2, 3, side),
        AngleConstraint(0, 1, 2, math.pi / 3.0),
        AngleConstraint(1, 2, 3, 2.0 * math.pi / 3.0),
        TorsionConstraint(0, 1, 2, 3, 0.0),
    ], 4)
    props = _common_properties(cons, 4)
    props.update({
        "bond_length": side * units.LENGTH,
        "diameter": dia * units.LENGTH,
        "long_diagonal": 2.0 * h * units.LENGTH,
        "short_diagonal": side * units.LENGTH,
        "length": (2.0 * h + dia) * units.LENGTH,
        "width": (side + dia) * units.LENGTH,
        "major_semi_axis": 0.5 * (2.0 * h + dia) * units.LENGTH,
        "aspect_ratio": (2.0 * h + dia) / (side + dia),
        "angle_abc": (math.pi / 3.0) * u.radian,
        "angle_bcd": (2.0 * math.pi / 3.0) * u.radian,
        "torsion_abcd": 0.0 * u.radian,
        "axis": np.array([0.0, 0.0, 1.0]),
        "axis_beads": (1, 3),
    })
    return Particle("RSQ", x, cons, 0.5 * dia, props, residue_name="RSQ", axis_beads=(1, 3),
                    allow_overlap=allow_overlap)


def _rng(seed):
    if isinstance(seed, np.random.Generator):
        return seed
    return np.random.default_rng(seed)


def _random_chain(n, bond, min_separation, rng, max_attempts=200, max_restarts=200):
    """Random self-avoiding chain: non-bonded centres at least ``min_separation`` apart."""
    for _ in range(max_restarts):
        x = np.zeros((n, 3))
        ok = True
        for k in range(1, n):
            for _attempt in range(max_attempts):
                step = rng.normal(size=3)
                step *= bond / np.linalg.norm(step)
                trial = x[k - 1] + step
                if k >= 2:
                    dist = np.linalg.norm(x[: k - 1] - trial, axis=1)
                    if dist.min() < min_separation:
                        continue
                x[k] = trial
                break
            else:
                ok = False
                break
        if ok:
            return x
    raise RuntimeError(
        f"could not grow a self-avoiding chain of {n} beads (bond {format_length(bond)}, "
        f"minimum non-bonded separation {format_length(min_separation)}); lower "
        "min_separation or lengthen the bonds")


def chain(n, diameter, bond_length, shape="straight", seed=None, lennard_jones=None,
          min_separation=None, rng=None, allow_overlap=False):
    """A flexible chain of ``n`` beads joined by n − 1 distance constraints.

    Parameters
    ----------
    n : int
        Number of beads (≥ 2).
    diameter : openmm.unit.Quantity or float
        Bead diameter D; bare floats are nm.
    bond_length : openmm.unit.Quantity or float
        Centre-centre distance of consecutive beads; bare floats are nm
        (Sec. IV C: 1.4 D; Sec. IV D: 1.1 D).
    shape : {"straight", "random"}
        ``"straight"``: beads on the x axis, centred at the origin.
        ``"random"``: a random self-avoiding walk (random bond directions,
        non-bonded centres at least ``min_separation`` apart), centred at
        its centroid.
    seed : int, numpy.random.Generator or None
        Random source of the ``"random"`` shape.  ``rng`` is an alias (give
        one of the two).
    lennard_jones : dict or None
        ``dict(sigma=..., epsilon=..., cutoff=None)``: a Lennard-Jones 6-12
        potential 4ε[(σ/r)¹² − (σ/r)⁶] between non-bonded beads (bonded 1-2
        pairs are excluded).  ``sigma`` a length (bare nm), ``epsilon`` an
        energy (bare kJ/mol) or a temperature Quantity meaning k_B T (the
        paper: σ = D, ε = k_B T at 300 K), ``cutoff`` an optional length
        (CutoffNonPeriodic, no shift) or None (NoCutoff).
    min_separation : openmm.unit.Quantity or float, optional
        Smallest non-bonded centre distance of the random shape; default D
        (the beads do not overlap).
    allow_overlap : bool
        The beads overlap when ``bond_length`` < D (consecutive beads), or for the random
        shape when ``min_separation`` < D lets non-bonded beads come closer
        than D; that warns with
        :class:`~openmm_hshake.errors.OverlapWarning` unless ``True``.

    Returns
    -------
    Particle
        ``analytical_properties``: ``bond_length``, ``diameter``,
        ``contour_length`` (n − 1) b, ``length`` (n − 1) b + D (for the
        straight chain, the paper's L = N D + (N − 1) δ with b = D + δ),
        ``shape`` and the constraint counts; ``axis`` (1, 0, 0) and
        ``axis_beads`` (0, n − 1) for the straight chain.
    """
    n = operator.index(n)
    if n < 2:
        raise ValueError(f"a chain needs at least 2 beads, got {n}")
    dia = _length(diameter, "diameter")
    bond = _length(bond_length, "bond_length")
    if shape == "straight":
        x = np.zeros((n, 3))
        x[:, 0] = (np.arange(n) - 0.5 * (n - 1)) * bond
    elif shape == "random":
        if rng is not None:
            if seed is not None:
                raise ValueError("give seed or rng, not both")
            seed = rng
        sep = dia if min_separation is None else _length(min_separation, "min_separation")
        x = _random_chain(n, bond, sep, _rng(seed))
    else:
        raise ValueError(f"shape must be 'straight' or 'random', got {shape!r}")
    cons = ConstraintSet([DistanceConstraint(k, k + 1, bond) for k in range(n - 1)], n)
    lj = _lennard_jones(lennard_jones)
    props = _common_properties(cons, n)
    props.update({
        "bond_length": bond * units.LENGTH,
        "diameter": dia * units.LENGTH,
        "contour_length": (n - 1) * bond * units.LENGTH,
        "length": ((n - 1) * bond + dia) * units.LENGTH,
        "shape": shape,
    })
    axis_beads = None
    if shape == "straight":
        props["axis"] = np.array([1.0, 0.0, 0.0])
        props["axis_beads"] = axis_beads = (0, n - 1)
    return Particle("CHN", x, cons, 0.5 * dia, props, residue_name="CHN",
                    lennard_jones=lj, axis_beads=axis_beads, allow_overlap=allow_overlap)
