"""A rigid cluster of 50 beads: a Z-matrix of 144 constraints (builders.rigid_cluster).

The cluster must move rigidly, with the rigid-body velocity of the
torque-free beads, U = K (Kᵀ μ⁻¹ K)⁻¹ Kᵀ F (K: the six rigid motions), the
mobility-metric projection of μF on the constraint tangent space.

HSHAKE's Gauss–Seidel sweep converges slowly on this stiffly coupled set
(about 2000 sweeps to χ = 1e-6 at 1e-3 D per step, 6000 at 1e-2 D, where
Newton needs 2–4 iterations): with the default limit of 1000 iterations it
stops with a ConvergenceError.
"""

import numpy as np
import pytest

import stress_cases as sc
from openmm_hshake import dynamics
from openmm_hshake.errors import ConvergenceError

pytestmark = pytest.mark.stress


@pytest.fixture(scope="module")
def cluster():
    return sc.rigid_cluster(50)


def rigid_velocity(x, f, mobility):
    c = x.mean(axis=0)
    n = len(x)
    k = np.zeros((3 * n, 6))
    for i, r in enumerate(x - c):
        k[3 * i:3 * i + 3, :3] = np.eye(3)
        k[3 * i:3 * i + 3, 3:] = -np.array([[0, -r[2], r[1]], [r[2], 0, -r[0]],
                                            [-r[1], r[0], 0]])
    mu = mobility.matrix(x)
    resistance = k.T @ np.linalg.solve(mu, k)
    return (k @ np.linalg.solve(resistance, k.T @ f.reshape(-1))).reshape(n, 3)


def test_cluster_has_the_zmatrix_size(cluster):
    assert cluster.n == 50 and len(cluster.constraints) == 144


@pytest.mark.parametrize("fraction", [0.01, 0.1, 0.5])
def test_newton_moves_the_cluster_rigidly(cluster, fraction):
    trial = sc.run_trial(cluster, sc.stokes_dt(fraction), 10, solver="newton")
    assert trial.ok, trial.describe()  # invariant: every pair distance kept to 1e-4 D
    assert trial.nit_max <= 8


def test_cluster_velocity_is_the_rigid_body_velocity(cluster):
    dt = sc.stokes_dt(1e-3)
    x1, _ = dynamics.step(cluster.x0, cluster.forces, cluster.mobility, cluster.constraints,
                          dt, solver="newton", tolerance=1e-10)
    u_rigid = rigid_velocity(cluster.x0, cluster.constant_forces, cluster.mobility)
    u_step = (x1 - cluster.x0) / dt
    err = np.abs(u_step - u_rigid).max() / np.abs(u_rigid).max()
    assert err < 1e-3, err  # O(δt): 3.6e-5 here


def test_hshake_and_newton_reach_the_same_rigid_positions(cluster):
    dt = sc.stokes_dt(1e-3)
    out = {}
    for solver in ("hshake", "newton"):
        out[solver], _ = dynamics.step(cluster.x0, cluster.forces, cluster.mobility,
                                       cluster.constraints, dt, solver=solver,
                                       max_iterations=4000)
    assert np.abs(out["hshake"] - out["newton"]).max() / sc.DIAMETER < 1e-4


def test_hshake_hits_its_iteration_limit_clearly(cluster):
    with pytest.raises(ConvergenceError, match="did not converge in 1000 iterations") as info:
        dynamics.step(cluster.x0, cluster.forces, cluster.mobility, cluster.constraints,
                      sc.stokes_dt(0.01), solver="hshake", max_iterations=1000)
    assert info.value.result.status == 1
    assert info.value.residual < 1e-2  # slow convergence, not divergence


def test_hshake_with_more_iterations_moves_rigidly(cluster):
    trial = sc.run_trial(cluster, sc.stokes_dt(1e-3), 2, solver="hshake", max_iterations=4000)
    assert trial.ok, trial.describe()
    assert trial.nit_max > 1000


@pytest.mark.parametrize("solver", ["hshake", "newton"])
def test_huge_steps_fail_clearly(cluster, solver):
    for fraction in (2.0, 10.0):
        trial = sc.run_trial(cluster, sc.stokes_dt(fraction), 5, solver=solver)
        assert not trial.silent, trial.describe()
