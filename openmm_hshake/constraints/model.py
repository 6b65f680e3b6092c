"""Holonomic constraints among beads: distances, angles and torsions.

A :class:`ConstraintSet` turns a list of :class:`DistanceConstraint`,
:class:`AngleConstraint` and :class:`TorsionConstraint` objects into the flat
arrays the HSHAKE solver and the platform kernels work on, evaluates the
constraint functions σ_k and their gradients (Wilson vectors), and checks that
a set can be satisfied at all (:meth:`ConstraintSet.validate`).

Angle and torsion constraints have no home in an :class:`openmm.System`, which
only knows distance constraints; :mod:`openmm_hshake.openmm.carriers` stores
them there.  This module does not import OpenMM.

Notes
-----
Constraint functions of Kutteh (2004), Sec. III D:

* distance, Eq. 40: σ = |r_i - r_j|² - d², tolerance scale d²;
* angle, Eq. 43: σ = φ_abc - α (φ the angle at b), tolerance scale α;
* torsion, Eq. 46: σ = wrap(τ_abcd - β) into (-π, π], with τ the *signed*
  dihedral (atan2 form, IUPAC sign convention) instead of the paper's arccos,
  which loses the sign and is singular at τ = 0 and τ = π.  Tolerance scale
  max(|β|, 1 rad): the paper's relative χ_t β for |β| ≥ 1 rad, an absolute
  χ_t radians below, where a relative tolerance on a nearly planar torsion
  would ask for less than the rounding of the positions.

The formulas of the gradients are in
the reference platform (``platforms/reference/constraints.py``).

References
----------
R. Kutteh, "Methods for Stokesian dynamics simulations of nonspherical
particles and chains", Phys. Rev. E 69, 011406 (2004).
"""

from __future__ import annotations

import functools
import itertools
import math
import operator
from collections.abc import Sequence

import numpy as np

from .. import units
from ..errors import ConstraintGeometryError, NonFinitePositionError
from ..platforms import get_platform
from ..platforms import protocol
from .geometry import wrap_angle
from .layout import DenseLayout, particle_groups

__all__ = [
    "DISTANCE",
    "ANGLE",
    "TORSION",
    "KIND_NAMES",
    "Constraint",
    "DistanceConstraint",
    "AngleConstraint",
    "TorsionConstraint",
    "ConstraintSet",
    "constraint_kernels",
    "wrap_angle",
]

DISTANCE = protocol.DISTANCE
ANGLE = protocol.ANGLE
TORSION = protocol.TORSION
KIND_NAMES = ("distance", "angle", "torsion")

# relative tolerance on target values when comparing or checking consistency
_TARGET_RTOL = 1e-9
# relative SVD threshold of the rank tests
_RANK_RTOL = 1e-8

_SINGULAR_REASONS = {
    protocol.COINCIDENT: "two of its beads coincide (a bond of zero length)",
    protocol.COLLINEAR_ANGLE: "its three beads are collinear (angle at 0 or 180 degrees)",
    protocol.COLLINEAR_TORSION_B: "its bond angle at the second bead is at 0 or 180 degrees",
    protocol.COLLINEAR_TORSION_C: "its bond angle at the third bead is at 0 or 180 degrees",
    protocol.NONFINITE: "a bead position is NaN or infinite",
}


def constraint_kernels(platform=None):
    """The platform module holding the constraint kernels of ``platform``.

    Parameters
    ----------
    platform : {"reference", "cpu"}, a platform module, or None
        ``None`` picks the fastest platform that loads.
    """
    return get_platform(platform)


# --------------------------------------------------------------------------
# single constraints


def _particle_index(p, name):
    if isinstance(p, (bool, np.bool_)):
        raise TypeError(f"{name} must be an integer particle index, got {p!r}")
    try:
        i = operator.index(p)
    except TypeError as exc:
        raise TypeError(f"{name} must be an integer particle index, got {p!r}") from exc
    if i < 0:
        raise ConstraintGeometryError(f"{name} must be non-negative, got {i}", None, ())
    return int(i)


class Constraint:
    """Base class of the holonomic constraints (not used directly).

    Attributes
    ----------
    particles : tuple of int
        The particle indices, in the order that defines the constraint.
    target : float
        The target value in MD units (nm for a distance, radians for an angle
        or a torsion).
    kind : str
        ``"distance"``, ``"angle"`` or ``"torsion"``.
    """

    kind = None
    kind_code = None
    _names = ()

    def __init__(self, particles, target):
        particles = tuple(
            _particle_index(p, name) for p, name in zip(particles, self._names, strict=True)
        )
        if len(set(particles)) != len(particles):
            raise ConstraintGeometryError(
                f"{self.kind} constraint needs distinct particles, got {particles}",
                None,
                particles,
            )
        self._particles = particles
        self._target = float(target)

    @property
    def particles(self):
        return self._particles

    @property
    def target(self):
        return self._target

    @property
    def scale(self):
        """The tolerance scale of the paper (see :attr:`ConstraintSet.scales`)."""
        raise NotImplementedError

    def canonical_key(self):
        """(kind, particles) equal for two constraints on the same coordinate."""
        reverse = tuple(reversed(self._particles))
        return (self.kind_code, min(self._particles, reverse))

    def __eq__(self, other):
        if not isinstance(other, Constraint):
            return NotImplemented
        return (self.kind, self._particles, self._target) == (
            other.kind,
            other._particles,
            other._target,
        )

    def __hash__(self):
        return hash((self.kind, self._particles, self._target))

    def __repr__(self):
        args = ", ".join(str(p) for p in self._particles)
        return f"{type(self).__name__}({args}, {self._target!r})"


class DistanceConstraint(Constraint):
    """|r_i - r_j| = d (Kutteh Eq. 40: σ = |r_ij|² - d²).

    Parameters
    ----------
    i, j : int
        Particle indices (distinct, non-negative).
    distance : openmm.unit.Quantity or float
        d, a length; bare floats are nm.  Positive and finite.
    """

    kind = "distance"
    kind_code = DISTANCE
    _names = ("i", "j")

    def __init__(self, i, j, distance):
        d = units.to_md(distance, units.LENGTH, "distance")
        try:
            d = float(d)
        except TypeError as exc:
            raise TypeError(f"distance must be a scalar, got {distance!r}") from exc
        if not math.isfinite(d) or d <= 0.0:
            raise ConstraintGeometryError(
                f"distance constraint between particles {i} and {j} needs a positive, "
                f"finite distance, got {distance!r}",
                None,
                (i, j),
            )
        super().__init__((i, j), d)

    @property
    def scale(self):
        return self._target**2


def _angle_value(angle, name):
    value = units.to_md(angle, units.ANGLE, name)
    try:
        return float(value)
    except TypeError as exc:
        raise TypeError(f"{name} must be a scalar, got {angle!r}") from exc


class AngleConstraint(Constraint):
    """The angle at b between the bonds b-a and b-c equals α (Kutteh Eq. 43).

    Parameters
    ----------
    a, b, c : int
        Particle indices; the angle is at ``b``.
    angle : openmm.unit.Quantity or float
        α, an angle; bare floats are radians.  Must lie strictly inside
        (0, π): at 0 or 180 degrees the gradient of the angle is singular (the
        target is rejected when sin α < 1e-6, the threshold at which the
        kernels call an angle collinear).
    """

    kind = "angle"
    kind_code = ANGLE
    _names = ("a", "b", "c")

    def __init__(self, a, b, c, angle):
        alpha = _angle_value(angle, "angle")
        if (
            not math.isfinite(alpha)
            or alpha <= 0.0
            or alpha >= math.pi
            or math.sin(alpha) < protocol.SINGULAR_SIN
        ):
            raise ConstraintGeometryError(
                f"angle constraint {a}-{b}-{c} needs a target strictly between 0 and "
                f"180 degrees, got {angle!r}: a straight or folded angle has a singular "
                "gradient",
                None,
                (a, b, c),
            )
        super().__init__((a, b, c), alpha)

    @property
    def scale(self):
        return self._target


class TorsionConstraint(Constraint):
    """The signed dihedral a-b-c-d about the bond b-c equals β (Kutteh Eq. 46).

    Parameters
    ----------
    a, b, c, d : int
        Particle indices.
    angle : openmm.unit.Quantity or float
        β, any finite angle (bare floats are radians); it is wrapped into
        (-π, π].  The dihedral follows the IUPAC sign convention: positive
        when, viewed along b → c, the near bond b-a must turn clockwise to
        eclipse the far bond c-d.
    """

    kind = "torsion"
    kind_code = TORSION
    _names = ("a", "b", "c", "d")

    def __init__(self, a, b, c, d, angle):
        beta = _angle_value(angle, "angle")
        if not math.isfinite(beta):
            raise ConstraintGeometryError(
                f"torsion constraint {a}-{b}-{c}-{d} needs a finite target, got {angle!r}",
                None,
                (a, b, c, d),
            )
        super().__init__((a, b, c, d), float(wrap_angle(beta)))

    @property
    def scale(self):
        return max(abs(self._target), 1.0)  # relative above 1 rad, absolute below


_CLASSES = (DistanceConstraint, AngleConstraint, TorsionConstraint)


# --------------------------------------------------------------------------
# triangle geometry used by ConstraintSet.validate


def _triangle_angles(sides):
    """Angles opposite each of three sides (law of cosines)."""
    s0, s1, s2 = sides
    out = []
    for a, b, c in ((s0, s1, s2), (s1, s2, s0), (s2, s0, s1)):
        cos = (b * b + c * c - a * a) / (2.0 * b * c)
        out.append(math.acos(min(1.0, max(-1.0, cos))))
    return out


def _solve_triangle(sides, angles):
    """Candidate triangles (side triples) from exactly three known elements.

    ``sides[v]`` is the side opposite vertex v, ``angles[v]`` the angle at v
    (dicts with the known entries).  Returns ``(candidates, degenerate)``:
    a list of side triples, and whether the solution is a degenerate
    (collinear or tangent) one.  An empty list means no triangle exists.
    """
    eps = _TARGET_RTOL
    if len(sides) == 3:
        s = sorted(sides.values())
        if s[2] > s[0] + s[1] * (1.0 + eps):
            return [], False
        if s[2] >= (s[0] + s[1]) * (1.0 - eps):
            return [], True
        return [(sides[0], sides[1], sides[2])], False
    if len(angles) >= 2:
        # two angles (and one side): the third angle follows
        total = sum(angles.values())
        if len(angles) == 2:
            if total >= math.pi * (1.0 - eps):
                return [], total <= math.pi * (1.0 + eps)
            missing = ({0, 1, 2} - set(angles)).pop()
            angles = {**angles, missing: math.pi - total}
        (v, s_v), = sides.items()
        k = s_v / math.sin(angles[v])
        return [tuple(k * math.sin(angles[w]) for w in range(3))], False
    # two sides and one angle
    (v, alpha), = angles.items()
    if v not in sides:
        # the angle lies between the two known sides (SAS): always solvable
        b, c = (sides[w] for w in sorted(sides))
        a = math.sqrt(max(b * b + c * c - 2.0 * b * c * math.cos(alpha), 0.0))
        full = dict(sides)
        full[v] = a
        return [(full[0], full[1], full[2])], False
    # the angle is opposite a known side (SSA): zero, one or two triangles
    (w,) = [u for u in sides if u != v]
    ratio = sides[w] * math.sin(alpha) / sides[v]
    if ratio > 1.0 + eps:
        return [], False
    if ratio >= 1.0 - eps:
        return [], True
    out = []
    for angle_w in (math.asin(ratio), math.pi - math.asin(ratio)):
        angle_u = math.pi - alpha - angle_w
        if angle_u <= 0.0:
            continue
        k = sides[v] / math.sin(alpha)
        full = {v: sides[v], w: sides[w]}
        (u,) = {0, 1, 2} - {v, w}
        full[u] = k * math.sin(angle_u)
        out.append((full[0], full[1], full[2]))
    return out, False


def _triangle_matches(triangle, sides, angles):
    ang = _triangle_angles(triangle)
    ok_s = all(abs(triangle[v] - s) <= _TARGET_RTOL * 10 * s for v, s in sides.items())
    ok_a = all(abs(ang[v] - a) <= 1e-7 for v, a in angles.items())
    return ok_s and ok_a


def _cayley_menger(d2):
    """288 V² of a tetrahedron from its squared edge lengths d2[(i, j)]."""
    m = np.ones((5, 5))
    m[0, 0] = 0.0
    for i in range(4):
        m[i + 1, i + 1] = 0.0
        for j in range(i + 1, 4):
            m[i + 1, j + 1] = m[j + 1, i + 1] = d2[i, j]
    return float(np.linalg.det(m))


# --------------------------------------------------------------------------
# the set


class ConstraintSet(Sequence):
    """An ordered set of holonomic constraints, in array form for the solver.

    Parameters
    ----------
    constraints : iterable of Constraint
        Distance, angle and torsion constraints, in the order HSHAKE visits
        them in stage I.
    n_particles : int, optional
        Number of particles of the system; if given, every index must be
        smaller.  Defaults to one more than the largest index.
    platform : {"reference", "cpu"}, platform module or None, keyword-only
        Kernel platform for :meth:`values` and :meth:`gradients`; ``None``
        picks the fastest that loads.

    Attributes
    ----------
    kinds : ndarray of int64, shape (l,)
        :data:`DISTANCE` (0), :data:`ANGLE` (1) or :data:`TORSION` (2).
    indices : ndarray of int64, shape (l, 4)
        Particle indices per constraint, padded with -1.
    targets : ndarray of float64, shape (l,)
        d in nm for distances (not d²); α or β in radians.
    scales : ndarray of float64, shape (l,)
        The paper's tolerance scale: d² for distances (tolerance |σ| < χ d²),
        α for angles, max(|β|, 1 rad) for torsions (relative above 1 rad,
        absolute below).
    constrained_particles : ndarray of int64
        Sorted indices of all particles in some constraint (P_c).
    n_particles : int
        As given, or one more than the largest index.

    All arrays are read-only.
    """

    def __init__(self, constraints, n_particles=None, *, platform=None):
        items = list(constraints)
        for k, c in enumerate(items):
            if not isinstance(c, Constraint):
                raise TypeError(
                    f"constraint {k} must be a DistanceConstraint, AngleConstraint or "
                    f"TorsionConstraint, got {type(c).__name__}"
                )
        self._constraints = tuple(items)
        n_con = len(items)
        kinds = np.array([c.kind_code for c in items], dtype=np.int64).reshape(n_con)
        indices = np.full((n_con, 4), -1, dtype=np.int64)
        for k, c in enumerate(items):
            indices[k, : len(c.particles)] = c.particles
        targets = np.array([c.target for c in items], dtype=np.float64).reshape(n_con)
        scales = np.array([c.scale for c in items], dtype=np.float64).reshape(n_con)
        used = indices[indices >= 0]
        largest = int(used.max()) if used.size else -1
        if n_particles is None:
            n_particles = largest + 1
        else:
            n_particles = operator.index(n_particles)
            if largest >= n_particles:
                k = int(np.flatnonzero(np.any(indices >= n_particles, axis=1))[0])
                raise ConstraintGeometryError(
                    f"{self._describe_item(k, items[k])} refers to particle {largest}, but "
                    f"the system has only {n_particles} particles",
                    k,
                    items[k].particles,
                )
        self.n_particles = int(n_particles)
        self.kinds = kinds
        self.indices = indices
        self.targets = targets
        self.scales = scales
        self.constrained_particles = np.unique(used).astype(np.int64)
        # C_i in CSR form: constraints of particle p are
        # _by_particle[_offsets[p]:_offsets[p + 1]]
        rows = np.nonzero(indices >= 0)[0]
        order = np.argsort(used, kind="stable")
        self._by_particle = rows[order].astype(np.int64)
        self._offsets = np.zeros(max(self.n_particles, largest + 1) + 1, dtype=np.int64)
        np.add.at(self._offsets, used + 1, 1)
        np.cumsum(self._offsets, out=self._offsets)
        for arr in (self.kinds, self.indices, self.targets, self.scales,
                    self.constrained_particles, self._by_particle, self._offsets):
            arr.setflags(write=False)
        self._platform = platform
        self._kernel_module = None
        self._free_cache = {}  # n -> unconstrained particles
        self._layout_cache = {}  # n -> DenseLayout

    # ---- sequence protocol

    def __len__(self):
        return len(self._constraints)

    def __getitem__(self, item):
        if isinstance(item, slice):
            return ConstraintSet(self._constraints[item], self.n_particles, platform=self._platform)
        return self._constraints[item]

    def __iter__(self):
        return iter(self._constraints)

    def __eq__(self, other):
        if not isinstance(other, ConstraintSet):
            return NotImplemented
        return self._constraints == other._constraints and self.n_particles == other.n_particles

    __hash__ = None

    def __repr__(self):
        counts = ", ".join(
            f"{int(np.sum(self.kinds == code))} {name}" for code, name in enumerate(KIND_NAMES)
        )
        return (f"<ConstraintSet of {len(self)} constraints ({counts}) on "
                f"{self.n_particles} particles>")

    # ---- bookkeeping

    @property
    def kernels(self):
        """The module with this set's constraint kernels (see :func:`constraint_kernels`)."""
        if self._kernel_module is None:
            self._kernel_module = constraint_kernels(self._platform)
        return self._kernel_module

    def constraints_of(self, i):
        """C_i: sorted int64 indices of the constraints that contain particle ``i``."""
        i = operator.index(i)
        if i < 0 or i + 1 >= self._offsets.size:
            return np.zeros(0, dtype=np.int64)
        return np.sort(self._by_particle[self._offsets[i] : self._offsets[i + 1]])

    def unconstrained_particles(self, n=None):
        """Sorted int64 indices in ``range(n)`` that belong to no constraint.

        ``n`` defaults to :attr:`n_particles`.
        """
        n = self.n_particles if n is None else operator.index(n)
        if n not in self._free_cache:
            free = np.setdiff1d(np.arange(n, dtype=np.int64), self.constrained_particles)
            free.flags.writeable = False
            self._free_cache[n] = free
        return self._free_cache[n]

    def dense_layout(self, n=None):
        """The index layout of the dense plan on P_c for ``n`` particles (cached).

        Returns
        -------
        openmm_hshake.constraints.layout.DenseLayout
        """
        n = self.n_particles if n is None else operator.index(n)
        if n not in self._layout_cache:
            self._layout_cache[n] = DenseLayout(self, n)
        return self._layout_cache[n]

    @functools.cached_property
    def particle_groups(self):
        """The particles of the set: connected sets of constrained beads (cached).

        See :func:`openmm_hshake.constraints.layout.particle_groups`.
        """
        return particle_groups(self)

    @functools.cached_property
    def distance_weights(self):
        """1/d² for distance constraints, 0 for angles and torsions, (l,) read-only.

        The weights of the solvers' divergence test (a NaN or inf value of any
        constraint still makes the weighted maximum NaN).
        """
        w = np.where(self.kinds == DISTANCE, 1.0 / self.scales, 0.0)
        w.setflags(write=False)
        return w

    @staticmethod
    def _describe_item(k, c):
        return f"constraint {k} ({c.kind} {'-'.join(str(p) for p in c.particles)})"

    def describe(self, k):
        """Short text naming constraint ``k``, e.g. ``"constraint 3 (angle 4-5-6)"``."""
        return self._describe_item(k, self._constraints[k])

    def _names(self, ks, limit=12):
        ks = [int(k) for k in ks]
        text = ", ".join(self.describe(k) for k in ks[:limit])
        if len(ks) > limit:
            text += f" and {len(ks) - limit} more"
        return text

    # ---- evaluation

    def _positions(self, x):
        x = units.positions_to_md(x)
        if self.constrained_particles.size and x.shape[0] <= self.constrained_particles[-1]:
            raise ValueError(
                f"positions hold {x.shape[0]} particles, but the constraints refer to "
                f"particle {int(self.constrained_particles[-1])}"
            )
        return x

    def _raise_singular(self, codes, which):
        if not codes.any():  # every constraint regular (code 0): the usual case
            return
        bad = np.flatnonzero(np.isin(codes, which))
        if bad.size == 0:
            return
        k = int(bad[0])
        c = self._constraints[k]
        more = f" ({bad.size - 1} more constraints are singular too)" if bad.size > 1 else ""
        if codes[k] == protocol.NONFINITE:
            raise NonFinitePositionError(
                f"{self.describe(k)}: {_SINGULAR_REASONS[protocol.NONFINITE]}{more}", c.particles
            )
        raise ConstraintGeometryError(
            f"{self.describe(k)} is singular at these positions: "
            f"{_SINGULAR_REASONS[int(codes[k])]}{more}",
            k,
            c.particles,
        )

    def _codes(self, x):
        return self.kernels.constraint_singularities(x, self.kinds, self.indices, self.targets)

    def check_geometry(self, x):
        """Raise if the gradient of some constraint is singular at ``x``.

        Parameters
        ----------
        x : array_like or openmm.unit.Quantity, shape (n_particles, 3)
            Positions; bare floats are nm.

        Raises
        ------
        ConstraintGeometryError
            Naming the first singular constraint (``constraint_index``,
            ``particle_indices``): beads of a distance constraint coincide, an
            angle is (within sin φ < 1e-6) at 0 or 180 degrees, a torsion's
            bond angle at b or c is, or a bond has zero length.
        NonFinitePositionError
            If a constrained bead's position is NaN or infinite.
        """
        x = self._positions(x)
        self._raise_singular(self._codes(x), list(_SINGULAR_REASONS))

    def values(self, x):
        """σ_k(x), shape (l,) (Eqs. 40, 43, 46; torsions wrapped into (-π, π]).

        Raises
        ------
        ConstraintGeometryError
            If a value is undefined: a zero-length bond of an angle or torsion,
            or a torsion whose bond angle is straight.  (Coincident beads of a
            distance constraint or a straight angle have a well-defined value;
            only their gradient is singular.)
        NonFinitePositionError
            If a constrained bead's position is NaN or infinite.
        """
        x = self._positions(x)
        codes = self._codes(x)
        defined = ((self.kinds == DISTANCE) & (codes == protocol.COINCIDENT)) | (
            codes == protocol.COLLINEAR_ANGLE
        )
        self._raise_singular(np.where(defined, protocol.REGULAR, codes), list(_SINGULAR_REASONS))
        return self.kernels.constraint_values(x, self.kinds, self.indices, self.targets)

    def residuals(self, x):
        """Relative violations |σ_k(x)| / scale_k, shape (l,)."""
        return np.abs(self.values(x)) / self.scales

    def gradients(self, x):
        """∇_{slot s} σ_k(x), shape (l, 4, 3); padded slots are zero.

        The analytic Wilson vectors: the gradient of the constraint function
        with respect to the position of the particle in slot s.

        Raises
        ------
        ConstraintGeometryError, NonFinitePositionError
            As :meth:`check_geometry`: a singular gradient is never returned.
        """
        x = self._positions(x)
        grad = self.kernels.constraint_gradients(x, self.kinds, self.indices, self.targets)
        if not np.isfinite(grad).all():  # singular rows are NaN: say which and why
            self.check_geometry(x)
        return grad

    wilson_vectors = gradients

    def jacobian(self, x):
        """Dense Jacobian ∂σ_k/∂x_{3p+c}, shape (l, 3 n), with n = len(x)."""
        x = self._positions(x)
        grad = self.gradients(x)
        jac = np.zeros((len(self), 3 * x.shape[0]))
        k, s = np.nonzero(self.indices >= 0)
        cols = 3 * self.indices[k, s][:, None] + np.arange(3)
        jac[k[:, None], cols] = grad[k, s]
        return jac

    # ---- validation

    def clusters(self):
        """Connected clusters: list of (particles, constraint indices), int64 arrays."""
        parent = {}

        def find(p):
            root = p
            while parent.setdefault(root, root) != root:
                root = parent[root]
            while parent[p] != root:
                parent[p], p = root, parent[p]
            return root

        for row in self.indices:
            ps = [int(p) for p in row if p >= 0]
            for p in ps[1:]:
                ra, rb = find(ps[0]), find(p)
                if ra != rb:
                    parent[rb] = ra
        groups = {}
        for k, row in enumerate(self.indices):
            groups.setdefault(find(int(row[0])), []).append(k)
        out = []
        for ks in groups.values():
            ks = np.array(ks, dtype=np.int64)
            ps = np.unique(self.indices[ks][self.indices[ks] >= 0])
            out.append((ps.astype(np.int64), ks))
        return out

    def validate(self, x=None, *, rank_limit=1500):
        """Reject constraint sets that cannot be satisfied or are redundant.

        Checks, in order:

        1. duplicates: two constraints on the same coordinate (same kind and
           particles, an angle or torsion read backwards included) are
           redundant if their targets agree and contradictory otherwise;
        2. triangles: every triple of beads carrying distance and angle
           constraints among themselves must be a realisable triangle
           (triangle inequality, angle sums below 180°, the law of cosines and
           of sines).  A degenerate triangle — the triangle inequality holding
           with equality, or an SSA case with a single, right-angled solution —
           is rejected too: its beads are then collinear (or at a tangency),
           where the constraint gradients are linearly dependent; this also
           protects a torsion whose bond angle such a triangle would
           straighten.  More than three constraints on one triangle are
           reported as inconsistent or redundant;
        3. tetrahedra: six distance constraints on four beads must have a
           positive Cayley–Menger determinant (a flat tetrahedron is singular);
        4. counting: a connected cluster of n constrained beads admits at most
           1 constraint (n = 2) or 3n - 6 (n >= 3);
        5. rank: without ``x``, the Jacobian of each cluster at a random
           (generic) configuration must have full rank — this finds
           dependencies that hold in every configuration, such as a sub-cluster
           that is over-counted; with ``x``, :meth:`check_geometry` runs and
           the Jacobian at ``x`` itself must have full rank.  Ranks come from
           an SVD of the row-normalised Jacobian with a relative threshold of
           1e-8.  Clusters that are trees of distance constraints are always
           of full rank at regular geometry and are skipped.

        Parameters
        ----------
        x : array_like or openmm.unit.Quantity, shape (n_particles, 3), optional
            A configuration (bare floats in nm) at which to test the rank.
        rank_limit : int, keyword-only
            Skip the rank test of clusters holding more constraints than this
            (the SVD costs O(l² n)); the other tests still run.

        Raises
        ------
        ConstraintGeometryError
            Naming the offending constraints; ``constraint_index`` and
            ``particle_indices`` refer to the first of them.
        """
        self._check_duplicates()
        clusters = self.clusters()
        over_counted = self._over_counted(clusters)
        if over_counted is None or len(self) <= 500:
            # the triangle and tetrahedron searches are cheap for the sparse
            # sets that pass the count, and give the more specific message
            self._check_triangles()
            self._check_tetrahedra()
        if over_counted is not None:
            self._fail(*over_counted)
        if x is not None:
            x = self._positions(x)
            self.check_geometry(x)
            self._check_rank(clusters, x, rank_limit, "at the given configuration")
        else:
            rng = np.random.default_rng(12345)
            x_generic = rng.normal(size=(max(self.n_particles, 1), 3))
            self._check_rank(clusters, x_generic, rank_limit, "in every configuration")

    def _fail(self, ks, message):
        k = int(ks[0])
        raise ConstraintGeometryError(message, k, self._constraints[k].particles)

    def _check_duplicates(self):
        seen = {}
        for k, c in enumerate(self._constraints):
            key = c.canonical_key()
            if key in seen:
                j = seen[key]
                other = self._constraints[j]
                if abs(other.target - c.target) <= _TARGET_RTOL * max(abs(c.target), 1.0):
                    self._fail(
                        [j, k],
                        f"redundant constraints: {self._names([j, k])} constrain the same "
                        "coordinate to the same value",
                    )
                self._fail(
                    [j, k],
                    f"contradictory constraints: {self._names([j, k])} constrain the same "
                    f"coordinate to {other.target!r} and {c.target!r}",
                )
            seen[key] = k

    def _triangle_data(self):
        pairs = {}
        triples = {}
        adjacency = {}
        for k, c in enumerate(self._constraints):
            if c.kind_code == DISTANCE:
                i, j = c.particles
                pairs[frozenset((i, j))] = k
                adjacency.setdefault(i, set()).add(j)
                adjacency.setdefault(j, set()).add(i)
            elif c.kind_code == ANGLE:
                triples.setdefault(frozenset(c.particles), []).append(k)
        return pairs, triples, adjacency

    def _check_triangles(self):
        pairs, triples, adjacency = self._triangle_data()
        candidates = set(triples)
        for i, neighbours in adjacency.items():
            for j in neighbours:
                if j <= i:
                    continue
                for m in neighbours & adjacency[j]:
                    if m > j:
                        candidates.add(frozenset((i, j, m)))
        torsion_triples = {}
        for k, c in enumerate(self._constraints):
            if c.kind_code == TORSION:
                a, b, cc, d = c.particles
                for t in (frozenset((a, b, cc)), frozenset((b, cc, d))):
                    torsion_triples.setdefault(t, []).append(k)
        for triple in sorted(candidates, key=sorted):
            verts = sorted(triple)
            sides, angles, ks = {}, {}, []
            for v, p in enumerate(verts):
                others = [q for q in verts if q != p]
                k = pairs.get(frozenset(others))
                if k is not None:
                    sides[v] = self._constraints[k].target
                    ks.append(k)
            for k in triples.get(triple, []):
                v = verts.index(self._constraints[k].particles[1])
                angles[v] = self._constraints[k].target
                ks.append(k)
            ks.sort()
            self._check_one_triangle(verts, sides, angles, ks, torsion_triples.get(triple, []))

    def _check_one_triangle(self, verts, sides, angles, ks, torsions):
        label = "-".join(str(p) for p in verts)
        names = self._names(ks)
        if len(angles) >= 2:
            total = sum(angles.values())
            if len(angles) == 3:
                if abs(total - math.pi) > 1e-9:
                    self._fail(ks, f"unsatisfiable constraints on beads {label}: the angles of "
                               f"a triangle must sum to 180 degrees ({names})")
                self._fail(ks, f"redundant constraints on beads {label}: three angles of a "
                           f"triangle always sum to 180 degrees, so one is dependent ({names})")
            if total >= math.pi * (1.0 - _TARGET_RTOL):
                self._fail(ks, f"unsatisfiable constraints on beads {label}: two angles of a "
                           f"triangle must sum to less than 180 degrees ({names})")
        n_known = len(sides) + len(angles)
        if n_known < 3:
            return
        items = [("s", v) for v in sides] + [("a", v) for v in angles]
        found_any = False
        for subset in itertools.combinations(items, 3):
            sub_s = {v: sides[v] for kind, v in subset if kind == "s"}
            sub_a = {v: angles[v] for kind, v in subset if kind == "a"}
            if not sub_s:
                continue
            candidates, degenerate = _solve_triangle(sub_s, sub_a)
            if degenerate:
                extra = ""
                if torsions:
                    extra = (f"; this straightens a bond angle of {self._names(torsions)}, "
                             "whose dihedral is then undefined")
                self._fail(ks, f"singular constraints on beads {label}: they force the three "
                           f"beads onto a line (a degenerate triangle), where the constraint "
                           f"gradients are linearly dependent ({names}){extra}")
            if not candidates:
                self._fail(ks, f"unsatisfiable constraints on beads {label}: no triangle has "
                           f"these side lengths and angles ({names})")
            if n_known == 3:
                return
            found_any = True
            if any(_triangle_matches(t, sides, angles) for t in candidates):
                self._fail(ks, f"redundant constraints on beads {label}: more than three "
                           f"constraints on one triangle ({names})")
        if found_any:
            self._fail(ks, f"inconsistent constraints on beads {label}: more than three "
                       f"constraints on one triangle, and they contradict each other ({names})")

    def _check_tetrahedra(self):
        pairs, _, adjacency = self._triangle_data()
        for i, ni in adjacency.items():
            for j in ni:
                if j <= i:
                    continue
                common = ni & adjacency[j]
                for m in common:
                    if m <= j:
                        continue
                    for q in common & adjacency[m]:
                        if q <= m:
                            continue
                        quad = (i, j, m, q)
                        d2 = np.zeros((4, 4))
                        ks = []
                        for (s, p), (t, r) in itertools.combinations(enumerate(quad), 2):
                            k = pairs[frozenset((p, r))]
                            d2[s, t] = d2[t, s] = self._constraints[k].target ** 2
                            ks.append(k)
                        ks.sort()
                        volume = _cayley_menger(d2)
                        scale = float(d2.max()) ** 3
                        label = "-".join(str(p) for p in quad)
                        if volume < -1e-10 * scale:
                            self._fail(ks, f"unsatisfiable constraints on beads {label}: no "
                                       f"tetrahedron has these six edge lengths (negative "
                                       f"Cayley-Menger determinant) ({self._names(ks)})")
                        if volume <= 1e-10 * scale:
                            self._fail(ks, f"singular constraints on beads {label}: the six "
                                       f"distances force a flat tetrahedron, where their "
                                       f"gradients are linearly dependent ({self._names(ks)})")

    def _over_counted(self, clusters):
        """(constraints, message) of the first cluster with too many constraints."""
        for particles, ks in clusters:
            n = particles.size
            limit = 1 if n == 2 else 3 * n - 6
            if ks.size > limit:
                return ks, (f"redundant constraints: {ks.size} constraints on a cluster of "
                            f"{n} beads (at most {limit} can be independent): "
                            f"{self._names(ks)}")
        return None

    def _check_rank(self, clusters, x, rank_limit, where):
        for particles, ks in clusters:
            if ks.size > rank_limit:
                continue
            if np.all(self.kinds[ks] == DISTANCE) and ks.size == particles.size - 1:
                continue  # a tree of distances: full rank at regular geometry
            kinds, indices, targets = self.kinds[ks], self.indices[ks], self.targets[ks]
            codes = self.kernels.constraint_singularities(x, kinds, indices, targets)
            if np.any(codes != protocol.REGULAR):
                continue  # only for a random configuration (x given: checked before)
            grad = self.kernels.constraint_gradients(x, kinds, indices, targets)
            grad /= np.sqrt(np.einsum("ksc,ksc->k", grad, grad))[:, None, None]
            # row-normalised Jacobian restricted to this cluster's particles
            rows, slots = np.nonzero(indices >= 0)
            local = np.searchsorted(particles, indices[rows, slots])
            jac = np.zeros((ks.size, 3 * particles.size))
            jac[rows[:, None], 3 * local[:, None] + np.arange(3)] = grad[rows, slots]
            sv = np.linalg.svd(jac, compute_uv=False)
            rank = int(np.sum(sv > _RANK_RTOL * sv[0]))
            if rank < ks.size:
                u = np.linalg.svd(jac, full_matrices=True)[0]
                null = u[:, rank:]
                weight = np.max(np.abs(null), axis=1)
                involved = ks[weight > 1e-6 * weight.max()]
                self._fail(involved, f"redundant constraints: the Jacobian has rank {rank} "
                           f"< {ks.size} {where}; dependent constraints: "
                           f"{self._names(involved)}")


# --------------------------------------------------------------------------
# OpenMM carriers
