"""Rigid clusters of any shape: a minimal, well-conditioned set of Z-matrix constraints.

:func:`rigid_cluster` makes a :class:`~openmm_hshake.builders.Particle` from
bead coordinates; :func:`zmatrix_constraints` chooses its distance, angle and
torsion constraints (3N − 6 for N ≥ 3 non-collinear beads).
"""

from __future__ import annotations

import math

import numpy as np

from .. import units
from ..constraints import (
    AngleConstraint,
    ConstraintSet,
    DistanceConstraint,
    TorsionConstraint,
)
from ..constraints.geometry import bond_angle, dihedral
from ..errors import ConstraintGeometryError, OverlapError
from ..units import format_length
from .templates import _GOOD_SIN, _MIN_SIN, Particle, _common_properties, _length, _sin_between

__all__ = ["rigid_cluster", "zmatrix_constraints"]


# --------------------------------------------------------------------------
# rigid clusters: Z-matrix constraints


def _best_pair(x, q, placed, dist):
    """References (i, j) for a new bead q with a well-conditioned angle q-i-j.

    Tries the four placed beads nearest to q as i; returns the first i with
    a j giving sin(q-i-j) ≥ _GOOD_SIN (j the nearest such to i), else the
    pair with the largest sine.
    """
    near = placed[np.argsort(dist[q, placed], kind="stable")[:4]]
    best = (-1.0, -1, -1)
    for i in near:
        others = placed[placed != i]
        s = _sin_between(x[q] - x[i], x[others] - x[i])
        good = np.flatnonzero(s >= _GOOD_SIN)
        if good.size:
            j = others[good[np.argmin(dist[i, others[good]])]]
            return int(i), int(j), float(s[np.flatnonzero(others == j)[0]])
        m = int(np.argmax(s))
        if s[m] > best[0]:
            best = (float(s[m]), int(i), int(others[m]))
    return best[1], best[2], best[0]


def _best_third(x, i, j, placed, dist):
    """Third reference k of a torsion q-i-j-k: angle i-j-k well conditioned."""
    others = placed[(placed != i) & (placed != j)]
    s = _sin_between(x[i] - x[j], x[others] - x[j])
    good = np.flatnonzero(s >= _GOOD_SIN)
    if good.size:
        k = others[good[np.argmin(dist[j, others[good]])]]
        return int(k), float(s[np.flatnonzero(others == k)[0]])
    m = int(np.argmax(s))
    return int(others[m]), float(s[m])


def zmatrix_constraints(positions):
    """Non-redundant distance/angle/torsion constraints that make beads rigid.

    A Z-matrix: beads are added one at a time, nearest to the beads already
    placed first (starting next to the centroid).  The second bead gets a
    distance to the first; the third a distance and an angle; every later
    bead p a distance p-i, an angle p-i-j and a torsion p-i-j-k to placed
    beads, chosen near p with both angles p-i-j and i-j-k in 30°-150° where
    possible.  The three gradients of bead p (along the bond, in the plane
    p-i-j, normal to it) are then mutually orthogonal, so the Jacobian is
    block triangular with well-conditioned blocks and has full rank
    3n − 6 (1 for n = 2).

    Parameters
    ----------
    positions : array_like or openmm.unit.Quantity, shape (n, 3)
        Bead positions; bare floats are nm.

    Returns
    -------
    list of Constraint
        Targets measured at ``positions``, in placement order.

    Raises
    ------
    OverlapError
        If two beads coincide.
    ConstraintGeometryError
        If n ≥ 3 beads are (nearly) collinear: a straight rod cannot be made
        rigid with regular angle constraints (its angles are 180°).
    """
    x = units.positions_to_md(positions)
    n = len(x)
    if n < 2:
        return []
    if not np.all(np.isfinite(x)):
        raise ValueError("positions must be finite")
    diff = x[:, None, :] - x[None, :, :]
    dist = np.sqrt(np.einsum("ijk,ijk->ij", diff, diff))
    scale = float(dist.max())
    off = dist + np.diag(np.full(n, np.inf))
    if off.min() <= 1e-9 * scale:
        i, j = np.unravel_index(np.argmin(off), off.shape)
        raise OverlapError(
            f"beads {i} and {j} coincide (their centres are {format_length(off[i, j])} "
            "apart): a rigid cluster needs distinct beads", (i, j), float(off[i, j]))
    if n >= 3:
        sv = np.linalg.svd(x - x.mean(axis=0), compute_uv=False)
        if sv[1] <= _MIN_SIN * sv[0]:
            raise ConstraintGeometryError(
                f"the {n} beads are (nearly) collinear: a straight rod has angles of 180 "
                "degrees, where angle and torsion constraints are singular, and no set of "
                "regular constraints makes it rigid; rigid_cluster needs non-collinear beads",
                None, range(n))
    start = int(np.argmin(np.linalg.norm(x - x.mean(axis=0), axis=1)))
    placed_mask = np.zeros(n, dtype=bool)
    placed_mask[start] = True
    to_set = dist[start].copy()
    to_set[start] = np.inf
    second = int(np.argmin(to_set))
    placed_mask[second] = True
    to_set = np.minimum(to_set, dist[second])
    to_set[placed_mask] = np.inf
    out = [DistanceConstraint(second, start, dist[second, start])]
    while not placed_mask.all():
        placed = np.flatnonzero(placed_mask)
        free = np.flatnonzero(~placed_mask)
        candidates = free[np.argsort(to_set[free], kind="stable")[:8]]
        choice = None
        best = None
        for q in candidates:
            i, j, s = _best_pair(x, q, placed, dist)
            if best is None or s > best[3]:
                best = (int(q), i, j, s)
            if s >= _GOOD_SIN:
                choice = (int(q), i, j, s)
                break
        if choice is None:
            choice = best
        p, i, j, s = choice
        if s < _MIN_SIN:
            raise ConstraintGeometryError(
                f"bead {p} has no well-conditioned reference angle (best sine {s:.3g}): the "
                "cluster is too close to collinear to be made rigid with regular constraints",
                None, (p, i, j))
        out.append(DistanceConstraint(p, i, dist[p, i]))
        out.append(AngleConstraint(p, i, j, bond_angle(x, p, i, j)))
        if placed.size >= 3:
            k, sk = _best_third(x, i, j, placed, dist)
            if sk < _MIN_SIN:
                raise ConstraintGeometryError(
                    f"bead {p}: no well-conditioned torsion reference (best sine {sk:.3g}); "
                    "the cluster is too close to collinear", None, (p, i, j, k))
            out.append(TorsionConstraint(p, i, j, k, dihedral(x, p, i, j, k)))
        placed_mask[p] = True
        to_set = np.minimum(to_set, dist[p])
        to_set[placed_mask] = np.inf
    return out


def rigid_cluster(positions, diameter, name="CLU", validate=True, allow_overlap=False):
    """Any rigid shape made of beads, held by a Z-matrix of constraints.

    Parameters
    ----------
    positions : array_like or openmm.unit.Quantity, shape (n, 3)
        Bead centres (bare floats nm), in any frame: they are shifted to
        their centroid but not rotated.
    diameter : openmm.unit.Quantity or float
        Bead diameter D; bare floats are nm.
    name : str
        Particle name (the residue name stays ``"CLU"``).
    validate : bool
        Run :meth:`ConstraintSet.validate` at the built geometry (rank test
        included).
    allow_overlap : bool
        Beads whose centres are closer than ``diameter`` overlap; that warns
        with :class:`~openmm_hshake.errors.OverlapWarning` unless ``True``
        (coinciding beads are an error either way).

    Returns
    -------
    Particle
        With exactly 1 constraint for n = 2, 3 for n = 3 and 3n − 6 for
        n ≥ 3 (:func:`zmatrix_constraints`); ``analytical_properties`` holds
        the counts, ``diameter``, ``radius_of_gyration`` and
        ``principal_axes`` (rows: eigenvectors of the gyration tensor,
        largest extent first).

    Raises
    ------
    OverlapError, ConstraintGeometryError
        See :func:`zmatrix_constraints`.
    """
    dia = _length(diameter, "diameter")
    x = units.positions_to_md(positions).copy()
    if len(x) == 0:
        raise ValueError("a rigid cluster needs at least one bead")
    x -= x.mean(axis=0)
    cons = ConstraintSet(zmatrix_constraints(x), len(x))
    if validate and len(cons):
        cons.validate(x)
    props = _common_properties(cons, len(x))
    gyr = x.T @ x / len(x)
    w, v = np.linalg.eigh(gyr)
    props.update({
        "diameter": dia * units.LENGTH,
        "radius_of_gyration": math.sqrt(max(float(np.trace(gyr)), 0.0)) * units.LENGTH,
        "principal_axes": v[:, ::-1].T.copy(),
    })
    return Particle(name, x, cons, 0.5 * dia, props, residue_name="CLU",
                    allow_overlap=allow_overlap)
