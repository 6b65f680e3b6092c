"""Type-(2) simulations: rigid bonds that form during the run (aggregation).

Kutteh's constraint algorithm allows the constraint set to change between
steps: the decoupled structure of HSHAKE needs no global matrix to rebuild.
Here two beads of different clusters that come within a contact distance are
joined rigidly: a distance constraint between them plus the angle and torsion
constraints that make the merged cluster rigid, chosen so that the set is
never redundant.

Joining cluster A (bead p) and cluster B (bead q), each already rigid, the
relative motion has 1 (sphere–sphere), 2 (sphere–dimer), 3 (sphere–rigid
body), 4 (dimer–dimer), 5 (dimer–rigid body) or 6 (rigid–rigid) degrees of
freedom, and the joint adds exactly that many constraints:

* the bond d(p, q);
* the angle θ(p′, p, q) when A has two beads or more, θ(p, q, q′) when B has;
* the torsion τ(p′, p, q, q′) when both have;
* the torsion τ(p″, p′, p, q) when A is a non-collinear rigid body, and
  τ(p, q, q′, q″) when B is.

Reference beads p′, p″ (q′, q″) are picked inside each cluster so that every
angle, and every bond angle of every torsion, is as far from 0 and 180° as
possible; a contact whose best choice is still nearly collinear is not bonded
yet (it is tried again at the next check).
"""

from __future__ import annotations

import json

import numpy as np
import openmm.unit as u

from .. import units
from ..constraints import AngleConstraint, DistanceConstraint, TorsionConstraint
from ..constraints.geometry import bond_angle, dihedral

__all__ = ["find_contacts", "joint_constraints", "Clusters", "AggregationReporter",
           "MIN_SINE"]

#: Smallest sine of a joint's angles (and torsions' bond angles) accepted.
MIN_SINE = 0.1


def _sin_angle(x, a, b, c):
    u_, v_ = x[a] - x[b], x[c] - x[b]
    return np.linalg.norm(np.cross(u_, v_)) / (np.linalg.norm(u_) * np.linalg.norm(v_))


def _is_rigid_body(x, members):
    """Whether the cluster spans a plane (three or more non-collinear beads)."""
    if len(members) < 3:
        return False
    y = x[members] - x[members].mean(axis=0)
    s = np.linalg.svd(y, compute_uv=False)
    return s[1] > 1e-6 * s[0]


def _best_reference(x, members, p, q, exclude=()):
    """Bead p′ of ``members`` maximising sin θ(p′, p, q)."""
    best, best_sin = None, -1.0
    for r in members:
        if r == p or r in exclude:
            continue
        s = _sin_angle(x, r, p, q)
        if s > best_sin:
            best, best_sin = r, s
    return best, best_sin


def joint_constraints(x, cluster_a, cluster_b, p, q):
    """Constraints joining rigid clusters A ∋ p and B ∋ q rigidly at their current geometry.

    Parameters
    ----------
    x : (n, 3) ndarray
        Positions (nm).
    cluster_a, cluster_b : sequence of int
        Bead indices of the two clusters.
    p, q : int
        The beads in contact.

    Returns
    -------
    list of Constraint, or None
        ``None`` when no well-conditioned choice exists (nearly collinear).
    """
    x = np.asarray(x, dtype=float)
    a = [int(i) for i in cluster_a]
    b = [int(i) for i in cluster_b]
    out = [DistanceConstraint(p, q, float(np.linalg.norm(x[p] - x[q])))]
    sines = []
    p1 = q1 = None
    if len(a) >= 2:
        p1, s = _best_reference(x, a, p, q)
        sines.append(s)
        out.append(AngleConstraint(p1, p, q, bond_angle(x, p1, p, q)))
    if len(b) >= 2:
        q1, s = _best_reference(x, b, q, p)
        sines.append(s)
        out.append(AngleConstraint(p, q, q1, bond_angle(x, p, q, q1)))
    if p1 is not None and q1 is not None:
        out.append(TorsionConstraint(p1, p, q, q1, dihedral(x, p1, p, q, q1)))
    if p1 is not None and _is_rigid_body(x, a):
        p2, s = _best_reference(x, a, p1, p, exclude=(p,))
        sines.append(s)
        out.append(TorsionConstraint(p2, p1, p, q, dihedral(x, p2, p1, p, q)))
    if q1 is not None and _is_rigid_body(x, b):
        q2, s = _best_reference(x, b, q1, q, exclude=(q,))
        sines.append(s)
        out.append(TorsionConstraint(p, q, q1, q2, dihedral(x, p, q, q1, q2)))
    if sines and min(sines) < MIN_SINE:
        return None
    return out


def find_contacts(x, labels, contact_distance):
    """Pairs (p, q), p < q, of beads of different clusters closer than ``contact_distance``.

    Parameters
    ----------
    x : (n, 3) ndarray
    labels : (n,) int array
        Cluster label of every bead.
    contact_distance : float
        In the units of ``x``.

    Returns
    -------
    list of (int, int, float)
        The pairs and their distances, closest first.
    """
    x = np.asarray(x, dtype=float)
    d = np.linalg.norm(x[:, None, :] - x[None, :, :], axis=-1)
    i, j = np.nonzero(np.triu(d < contact_distance, k=1))
    keep = labels[i] != labels[j]
    pairs = sorted(zip(i[keep], j[keep], d[i[keep], j[keep]]), key=lambda t: t[2])
    return [(int(p), int(q), float(r)) for p, q, r in pairs]


class Clusters:
    """Cluster membership of the beads, from a constraint set (union–find)."""

    def __init__(self, n, constraints=()):
        self.labels = np.arange(n)
        for c in constraints:
            for other in c.particles[1:]:
                self.merge(c.particles[0], other)

    def find(self, i):
        root = i
        while self.labels[root] != root:
            root = self.labels[root]
        while self.labels[i] != root:
            self.labels[i], i = root, self.labels[i]
        return root

    def merge(self, i, j):
        ri, rj = self.find(i), self.find(j)
        if ri != rj:
            self.labels[max(ri, rj)] = min(ri, rj)

    def members(self, i):
        root = self.find(i)
        return [k for k in range(len(self.labels)) if self.find(k) == root]

    def current_labels(self):
        return np.array([self.find(k) for k in range(len(self.labels))])

    def sizes(self):
        _, counts = np.unique(self.current_labels(), return_counts=True)
        return np.sort(counts)[::-1]


class AggregationReporter:
    """Bond beads rigidly when they touch: an OpenMM reporter driving the integrator.

    Every ``reportInterval`` steps, pairs of beads of different clusters
    closer than ``contact_distance`` are joined with
    :func:`joint_constraints` and handed to
    :meth:`HSHAKEIntegrator.add_constraints`; the integrator enforces them
    from the next step on.  Each event is recorded (step, time, beads,
    constraints) in :attr:`events` and, if ``log`` is given, appended to a
    JSON-lines file beside the trajectory.

    Parameters
    ----------
    integrator : HSHAKEIntegrator
    contact_distance : openmm.unit.Quantity or float
        Centre–centre distance below which two beads bond (bare floats nm).
    reportInterval : int
    log : str, optional
        Path of the JSON-lines event file.
    """

    def __init__(self, integrator, contact_distance, reportInterval=1, log=None):
        self.integrator = integrator
        self.contact = units.positive_scalar(contact_distance, units.LENGTH,
                                             "contact_distance")
        self.interval = int(reportInterval)
        self.events = []
        self.size_history = []
        self._log = open(log, "a") if log else None

    def describeNextReport(self, simulation):
        steps = self.interval - simulation.currentStep % self.interval
        return {"steps": steps, "periodic": False, "include": ["positions"]}

    def report(self, simulation, state):
        x = np.asarray(state.getPositions(asNumpy=True).value_in_unit(u.nanometer))
        clusters = Clusters(len(x), self.integrator.constraints)
        for p, q, r in find_contacts(x, clusters.current_labels(), self.contact):
            if clusters.find(p) == clusters.find(q):
                continue  # already joined by an earlier contact of this check
            joint = joint_constraints(x, clusters.members(p), clusters.members(q), p, q)
            if joint is None:
                continue
            self.integrator.add_constraints(joint)
            clusters.merge(p, q)
            event = {"step": simulation.currentStep,
                     "time_ps": state.getTime().value_in_unit(u.picosecond),
                     "beads": [p, q], "distance_nm": r,
                     "constraints": [(c.kind, list(c.particles), c.target) for c in joint]}
            self.events.append(event)
            if self._log:
                self._log.write(json.dumps(event) + "\n")
                self._log.flush()
        self.size_history.append((simulation.currentStep, clusters.sizes().tolist()))

    def close(self):
        if self._log:
            self._log.close()
            self._log = None
