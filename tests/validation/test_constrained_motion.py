"""Constrained motion against independent references.

* Rigid bodies: the constrained displacement over a tiny step equals the exact
  rigid-body motion U = K (Kᵀ μ⁻¹ K)⁺ Kᵀ F computed here from the dense
  mobility matrix alone.
* Flexible chains: it equals the mobility-metric projection
  U = (I − μG(GᵀμG)⁻¹Gᵀ) μF.
* Chain friction (Kutteh 2004, Sec. IV D): Eq. 63 from an HSHAKE run equals
  Eq. 62, Σ_ij [(μ^tt)⁻¹]_ij,xx / (3πηD), in unbounded fluid.
"""

import numpy as np
import pytest

from helpers import random_rotation
from openmm_hshake import dynamics
from openmm_hshake.constraints import (AngleConstraint, ConstraintSet, DistanceConstraint,
                                       TorsionConstraint)
from openmm_hshake.mobility import RPY, RPYWall

A = 1.0  # bead radius
ETA = 1.0
D = 2.0 * A


def _cross(v):
    return np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])


def rigid_body_velocity(mobility, x, forces):
    """Exact rigid-body bead velocities from the dense torque-free mobility."""
    n = len(x)
    centre = x.mean(axis=0)
    k = np.zeros((3 * n, 6))
    for i in range(n):
        k[3 * i:3 * i + 3, :3] = np.eye(3)
        k[3 * i:3 * i + 3, 3:] = -_cross(x[i] - centre)  # Ω × (r_i − r_c)
    resistance = np.linalg.inv(mobility.matrix(x))
    body = np.linalg.pinv(k.T @ resistance @ k, rcond=1e-10) @ (k.T @ forces.ravel())
    return (k @ body).reshape(n, 3)


def projected_velocity(mobility, x, forces, constraints):
    """U = (I − μG(GᵀμG)⁻¹Gᵀ) μF from the dense matrix and the Jacobian."""
    mu = mobility.matrix(x)
    g = constraints.jacobian(x).T
    mug = mu @ g
    u = mu @ forces.ravel()
    u = u - mug @ np.linalg.solve(g.T @ mug, g.T @ u)
    return u.reshape(-1, 3)




def dimer():
    x = np.array([[0.0, 0.0, 0.0], [1.001 * D, 0.0, 0.0]])
    return x, [DistanceConstraint(0, 1, 1.001 * D)]


def bent_trimer():
    d = 1.1 * D
    x = np.array([[d, 0.0, 0.0], [0.0, 0.0, 0.0],
                  [d * np.cos(2 * np.pi / 3), d * np.sin(2 * np.pi / 3), 0.0]])
    return x, [DistanceConstraint(0, 1, d), DistanceConstraint(1, 2, d),
               AngleConstraint(0, 1, 2, 2 * np.pi / 3)]


def tetrahedron():
    d = 1.05 * D
    x = d / np.sqrt(8.0) * np.array([[1, 1, 1], [1, -1, -1], [-1, 1, -1], [-1, -1, 1]], float)
    cons = [DistanceConstraint(i, j, d) for i in range(4) for j in range(i + 1, 4)]
    return x, cons


def rhombic_quadrimer():
    """The paper's RSQ: d = 1.001 D, α_abc = 60°, α_bcd = 120°, τ_abcd = 0."""
    d = 1.001 * D
    b = np.zeros(3)
    c = np.array([d, 0.0, 0.0])
    a = b + d * np.array([np.cos(np.pi / 3), np.sin(np.pi / 3), 0.0])
    dd = c + d * np.array([np.cos(np.pi / 3), np.sin(np.pi / 3), 0.0])
    x = np.array([a, b, c, dd])
    return x, [DistanceConstraint(0, 1, d), DistanceConstraint(1, 2, d),
               DistanceConstraint(2, 3, d), AngleConstraint(0, 1, 2, np.pi / 3),
               AngleConstraint(1, 2, 3, 2 * np.pi / 3), TorsionConstraint(0, 1, 2, 3, 0.0)]


BODIES = {"dimer": dimer, "bent_trimer": bent_trimer, "tetrahedron": tetrahedron,
          "rhombic_quadrimer": rhombic_quadrimer}


def _place(x, rng, wall):
    x = (x - x.mean(axis=0)) @ random_rotation(rng).T
    if wall:
        x[:, 2] += 1.6 * D - x[:, 2].min() + A  # lowest bead a little above contact
    return x


def _one_step_velocity(mobility, x, forces, constraints, solver, dt):
    cs = ConstraintSet(constraints)
    x1, report = dynamics.step(x, lambda y: forces, mobility, cs, dt, scheme="euler",
                               solver=solver, tolerance=1e-14, max_iterations=5000)
    assert report.solve.success
    return (x1 - x) / dt


@pytest.mark.parametrize("wall", [False, True], ids=["unbounded", "wall"])
@pytest.mark.parametrize("body", sorted(BODIES))
def test_rigid_body_limit(body, wall, rng, platform):
    """HSHAKE, coupled and direct+correction give the exact rigid-body motion."""
    x, constraints = BODIES[body]()
    x = _place(x, rng, wall)
    mobility = (RPYWall if wall else RPY)(A, ETA, platform=platform)
    forces = rng.normal(size=x.shape)
    exact = rigid_body_velocity(mobility, x, forces)
    scale = np.abs(exact).max()
    dt = 1e-6 / scale
    for solver in ("hshake", "coupled", "newton", "direct_correction"):
        u = _one_step_velocity(mobility, x, forces, constraints, solver, dt)
        assert np.abs(u - exact).max() < 1e-6 * scale, solver
    u_star = _one_step_velocity(mobility, x, forces, constraints, "shake_star", dt)
    if len(constraints) == 1:
        # one constraint has no far-field part: SHAKE* and HSHAKE coincide
        assert np.abs(u_star - exact).max() < 1e-6 * scale
    else:
        assert np.abs(u_star - exact).max() > 1e-3 * scale


@pytest.mark.parametrize("wall", [False, True], ids=["unbounded", "wall"])
def test_flexible_chain_projection(wall, rng, platform):
    """A flexible chain moves with the mobility-metric projection of μF."""
    n = 8
    steps = rng.normal(size=(n - 1, 3))
    steps *= 1.2 * D / np.linalg.norm(steps, axis=1)[:, None]
    x = np.vstack([np.zeros(3), np.cumsum(steps, axis=0)])
    if wall:
        x[:, 2] += A + 0.5 * D - x[:, 2].min()
    cons = [DistanceConstraint(i, i + 1, 1.2 * D) for i in range(n - 1)]
    cons += [AngleConstraint(2, 3, 4, float(_angle(x, 2, 3, 4)))]
    cons += [TorsionConstraint(4, 5, 6, 7, float(_dihedral(x, 4, 5, 6, 7)))]
    mobility = (RPYWall if wall else RPY)(A, ETA, platform=platform)
    forces = rng.normal(size=x.shape)
    exact = projected_velocity(mobility, x, forces, ConstraintSet(cons))
    scale = np.abs(exact).max()
    dt = 1e-6 / scale
    for solver in ("hshake", "coupled", "newton", "direct_correction"):
        u = _one_step_velocity(mobility, x, forces, cons, solver, dt)
        assert np.abs(u - exact).max() < 1e-6 * scale, solver


def _angle(x, a, b, c):
    u, v = x[a] - x[b], x[c] - x[b]
    return np.arccos(u @ v / np.linalg.norm(u) / np.linalg.norm(v))


def _dihedral(x, a, b, c, d):
    b0, b1, b2 = x[a] - x[b], x[c] - x[b], x[d] - x[c]
    b1n = b1 / np.linalg.norm(b1)
    v = b0 - (b0 @ b1n) * b1n
    w = b2 - (b2 @ b1n) * b1n
    return np.arctan2(np.cross(b1n, v) @ w, v @ w)


def straight_chain(n, height=None):
    x = np.zeros((n, 3))
    x[:, 0] = 1.1 * D * np.arange(n)
    if height is not None:
        x[:, 2] = height
    return x, [DistanceConstraint(i, i + 1, 1.1 * D) for i in range(n - 1)]


def friction_eq62(mobility, x):
    """Eq. 62: C = Σ_ij [(μ^tt)⁻¹]_ij,xx / (3πηD)."""
    r = np.linalg.inv(mobility.matrix(x))
    return r[0::3, 0::3].sum() / (3 * np.pi * ETA * D)


def friction_from_run(mobility, x, constraints, solver):
    """Eq. 63: C = N F_s / (3πηD U_x) with U_x from a short constrained run."""
    n = len(x)
    f = np.zeros_like(x)
    f[:, 0] = 1.0
    dt = 1e-6 / mobility.stokes_mobility
    u = _one_step_velocity(mobility, x, f, constraints, solver, dt)
    return n / (3 * np.pi * ETA * D * u[:, 0].mean()), u


@pytest.mark.parametrize("n", [5, 10, 20, 30])
def test_chain_friction_unbounded(n):
    """Kutteh Sec. IV D in unbounded fluid: Eq. 63 equals Eq. 62; SHAKE* lower."""
    mobility = RPY(A, ETA)
    x, cons = straight_chain(n)
    c62 = friction_eq62(mobility, x)
    c63, u = friction_from_run(mobility, x, cons, "hshake")
    assert abs(c63 / c62 - 1) < 1e-6
    assert np.abs(u[:, 1:]).max() < 1e-9 * abs(u[:, 0]).max()  # no transverse motion
    c_star, _ = friction_from_run(mobility, x, cons, "shake_star")
    assert c_star < c63


@pytest.mark.parametrize("n", [5, 15])
def test_chain_friction_near_wall(n):
    """Table IV height: Eq. 63 is the projection; Eq. 62 differs by tenths of a percent."""
    mobility = RPYWall(A, ETA)
    x, cons = straight_chain(n, height=(0.5 + 1e-6) * D)
    c63, u = friction_from_run(mobility, x, cons, "hshake")
    f = np.zeros_like(x)
    f[:, 0] = 1.0
    exact = projected_velocity(mobility, x, f, ConstraintSet(cons))
    c_proj = n / (3 * np.pi * ETA * D * exact[:, 0].mean())
    assert abs(c63 / c_proj - 1) < 1e-6
    c62 = friction_eq62(mobility, x)
    assert 1e-4 < abs(c63 / c62 - 1) < 2e-2
    assert np.abs(exact[:, 2]).max() > 1e-2 * exact[:, 0].mean()  # beads move normal to wall
    c_star, _ = friction_from_run(mobility, x, cons, "shake_star")
    assert c_star < c63
