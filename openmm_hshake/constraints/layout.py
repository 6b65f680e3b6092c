"""Structure of a constraint set that every step reuses: computed once, owned by the set.

:class:`~openmm_hshake.constraints.ConstraintSet` caches these (they depend
on the constraint indices only, never on positions).
"""

from __future__ import annotations

import numpy as np

__all__ = ["DenseLayout", "particle_groups"]


class DenseLayout:
    """Index arrays of the dense plan that depend only on the constraint set.

    Row r = 3·(position of the bead in P_c) + component of ∇_sσ_k, for each
    used slot (k, s); owned and cached by the set
    (:meth:`ConstraintSet.dense_layout`).
    """

    def __init__(self, constraints, n):
        c = constraints.constrained_particles
        pos = -np.ones(n, dtype=np.int64)
        pos[c] = np.arange(len(c))
        idx = constraints.indices
        self.ok = idx >= 0
        self.rows = 3 * np.where(self.ok, pos[np.maximum(idx, 0)], 0)[:, :, None] + np.arange(3)
        self.cols = np.ascontiguousarray(np.broadcast_to(np.arange(len(idx))[:, None, None],
                                                         self.rows.shape))
        self.rows_ok, self.cols_ok = self.rows[self.ok], self.cols[self.ok]
        self.shape = (len(idx), 3 * len(c))  # of the Jacobian on P_c

    def jacobian(self, grad):
        """Dense ∇σ on P_c, (l, 3|P_c|)."""
        jac = np.zeros(self.shape)
        jac[self.cols_ok, self.rows_ok] = grad[self.ok]
        return jac


def particle_groups(constraints):
    """The particles of a constraint set: connected sets of constrained beads.

    Returns
    -------
    list of (beads, constraints) int64 array pairs
        Beads sorted, constraints in set order; particles with the same
        numbers of beads and constraints are stacked: ``beads`` has shape
        (n_particles_of_that_size, n_beads), ``constraints`` (…, n_constraints).
    """
    idx = constraints.indices
    parent = {}

    def find(p):
        while parent[p] != p:
            parent[p] = parent[parent[p]]
            p = parent[p]
        return p

    for row in idx:
        beads = [int(p) for p in row if p >= 0]
        for p in beads:
            parent.setdefault(p, p)
        root = find(beads[0])
        for p in beads[1:]:
            other = find(p)
            if other != root:
                parent[other] = root
    members, owned = {}, {}
    for p in sorted(parent):
        members.setdefault(find(p), []).append(p)
    for k, row in enumerate(idx):
        owned.setdefault(find(int(row[0])), []).append(k)
    shapes = {}
    for root, beads in members.items():
        shapes.setdefault((len(beads), len(owned[root])), []).append((beads, owned[root]))
    groups = [(np.array([b for b, _ in items], dtype=np.int64),
               np.array([k for _, k in items], dtype=np.int64)) for items in shapes.values()]
    return groups
