"""Angles and dihedrals of bead positions: the one implementation the package uses.

All use the atan2 forms, accurate near 0 and π (unlike the paper's arccos).
The dihedral follows the IUPAC sign convention of
:class:`~openmm_hshake.constraints.TorsionConstraint` (Kutteh 2004, Eq. 46):
positive for a clockwise rotation of the far bond seen along b → c.
Arguments ``a, b, c, d`` are bead indices (ints or index arrays) into ``x``
of shape (n, 3); the results are radians.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["wrap_angle", "angle_between", "bond_angle", "dihedral"]

_TWO_PI = 2.0 * math.pi


def wrap_angle(angle):
    """Map an angle (float or array, radians) into (-π, π]."""
    return math.pi - np.mod(math.pi - angle, _TWO_PI)


def angle_between(u, v):
    """Angle between vectors ``u`` and ``v`` (last axis), in [0, π]."""
    u = np.asarray(u, dtype=float)
    v = np.asarray(v, dtype=float)
    return np.arctan2(np.linalg.norm(np.cross(u, v), axis=-1), np.einsum("...i,...i->...", u, v))


def bond_angle(x, a, b, c):
    """Angle a-b-c at bead b, in [0, π]; a float for int indices, else an array."""
    out = angle_between(x[a] - x[b], x[c] - x[b])
    return float(out) if np.ndim(out) == 0 else out


def dihedral(x, a, b, c, d):
    """Signed dihedral a-b-c-d about the bond b-c, in (-π, π] (IUPAC sign)."""
    b1 = x[b] - x[a]
    b2 = x[c] - x[b]
    b3 = x[d] - x[c]
    n1 = np.cross(b1, b2)
    n2 = np.cross(b2, b3)
    out = np.arctan2(np.linalg.norm(b2, axis=-1) * np.einsum("...i,...i->...", b1, n2),
                     np.einsum("...i,...i->...", n1, n2))
    return float(out) if np.ndim(out) == 0 else out
