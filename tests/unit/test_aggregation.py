"""Type-(2) simulations: constraints that appear during the run."""

import numpy as np
import openmm as mm
import openmm.app as app
import openmm.unit as u
import pytest

from helpers import random_rotation
from openmm_hshake import builders
from openmm_hshake.openmm.aggregation import AggregationReporter, Clusters, joint_constraints
from openmm_hshake.constraints import ConstraintSet
from openmm_hshake.errors import ConstraintGeometryError
from openmm_hshake.integrator import HSHAKEIntegrator
from openmm_hshake.mobility import RPY

D = 1000.0
WATER = 1e-3 * u.pascal * u.second


def _body(kind, rng, centre):
    if kind == "sphere":
        x, cons = np.zeros((1, 3)), []
    elif kind == "dimer":
        p = builders.rigid_dimer(D)
        x, cons = p.coordinates, list(p.constraints)
    else:
        p = builders.rigid_quadrimer(D)
        x, cons = p.coordinates, list(p.constraints)
    return x @ random_rotation(rng).T + centre, cons


def _shift(cons, k):
    return [type(c)(*(p + k for p in c.particles), c.target) for c in cons]


@pytest.mark.parametrize("kinds, expected", [
    (("sphere", "sphere"), 1), (("sphere", "dimer"), 2), (("sphere", "rigid"), 3),
    (("dimer", "dimer"), 4), (("dimer", "rigid"), 5), (("rigid", "rigid"), 6)])
def test_joint_makes_the_merged_cluster_rigid_without_redundancy(kinds, expected, rng):
    for _ in range(20):  # a new random contact until the joint is well conditioned
        xa, ca = _body(kinds[0], rng, np.zeros(3))
        xb, cb = _body(kinds[1], rng, np.zeros(3))
        e = rng.normal(size=3)
        e /= np.linalg.norm(e)
        p = int(np.argmax(xa @ e))  # A's bead furthest along e touches B's furthest along -e
        q = int(np.argmin(xb @ e))
        xb = xb - xb[q] + xa[p] + 1.02 * D * e
        x = np.vstack([xa, xb])
        na = len(xa)
        joint = joint_constraints(x, range(na), range(na, len(x)), p, na + q)
        if joint is not None:
            break
    assert joint is not None and len(joint) == expected
    merged = ConstraintSet(ca + _shift(cb, na) + joint, len(x))
    np.testing.assert_allclose(merged.values(x), 0.0, atol=1e-6 * D)
    # full rank, and exactly the rigid-body freedom is left: 3n − 6 (3n − 5 for a rod)
    n = len(x)
    rod = np.linalg.matrix_rank(x - x.mean(axis=0), tol=1e-6 * D) <= 1
    jac = merged.jacobian(x)
    assert np.linalg.matrix_rank(jac, tol=1e-9 * np.abs(jac).max()) == len(merged)
    assert len(merged) == 3 * n - (5 if rod else 6)


def _two_dimers():
    dimer = builders.rigid_dimer(D)
    scene = builders.Scene(dimer.bead_radius)
    a = scene.add(dimer, center=(0.0, 0.0, 0.0), orientation=0.3)
    b = scene.add(dimer, center=(1.6 * D, 0.3 * D, 0.8 * D), orientation=1.2)
    scene.add_gravity(5.1313e-15 * u.newton, direction=(0.3, 0.2, -1.0))
    return scene, list(a), list(b)


def _simulation(scene, **kw):
    integrator = HSHAKEIntegrator(0.01 * u.second, RPY(0.5 * u.micrometer, WATER),
                                  tolerance=1e-10, runtime_constraints=True, **kw)
    sim = app.Simulation(scene.topology, scene.system, integrator,
                         mm.Platform.getPlatformByName("Reference"))
    sim.context.setPositions(scene.positions)
    return sim


def _x(sim):
    return np.array(sim.context.getState(getPositions=True).getPositions(asNumpy=True)
                    .value_in_unit(u.nanometer))


def _rigid_body_velocity(sim, x):
    """Exact rigid-body bead velocities K (Kᵀ μ⁻¹ K)⁺ Kᵀ F from the dense mobility."""
    f = np.array(sim.context.getState(getForces=True, groups={0}).getForces(asNumpy=True)
                 .value_in_unit(u.kilojoule_per_mole / u.nanometer))
    n = len(x)
    k = np.zeros((3 * n, 6))
    for i, r in enumerate(x - x.mean(axis=0)):
        k[3 * i:3 * i + 3, :3] = np.eye(3)
        k[3 * i:3 * i + 3, 3:] = -np.array([[0, -r[2], r[1]], [r[2], 0, -r[0]],
                                            [-r[1], r[0], 0]])
    resist = np.linalg.inv(sim.integrator.mobility.matrix(x))
    return (k @ np.linalg.pinv(k.T @ resist @ k) @ k.T @ f.ravel()).reshape(n, 3)


def test_added_constraints_hold_and_merged_cluster_moves_rigidly(tmp_path):
    scene, a, b = _two_dimers()
    sim = _simulation(scene)
    sim.step(3)
    x = _x(sim)
    d = np.linalg.norm(x[a][:, None] - x[b][None], axis=-1)
    p, q = a[int(np.argmin(d) // 2)], b[int(np.argmin(d) % 2)]
    joint = joint_constraints(x, a, b, p, q)
    assert len(joint) == 4  # dimer–dimer
    sim.saveCheckpoint(str(tmp_path / "before.chk"))
    sim.integrator.add_constraints(joint)
    assert len(sim.integrator.constraints) == 2 + 4
    sim.step(1)
    cs = sim.integrator.constraints
    x1 = _x(sim)
    assert cs.residuals(x1).max() < 1e-10  # old and new constraints, at the next step
    # the merged tetramer now moves as one rigid body: compare with K (Kᵀ μ⁻¹ K)⁺ Kᵀ F
    sim.integrator.setStepSize(1e-6 * u.second)  # displacement ~1e-3 nm on 1000 nm beads
    sim.integrator.setConstraintTolerance(1e-15)
    sim.step(1)  # first removes the 1e-10 residual left by the last long step
    x1 = _x(sim)
    exact = _rigid_body_velocity(sim, x1)
    sim.step(1)
    u_run = (_x(sim) - x1) / (1e-6 * 1e12)
    assert np.abs(u_run - exact).max() < 1e-6 * np.abs(exact).max()
    sim.integrator.setStepSize(0.01 * u.second)
    sim.integrator.setConstraintTolerance(1e-10)
    # a checkpoint from before the bonding event restores the constraint set of that time
    sim.saveCheckpoint(str(tmp_path / "after.chk"))
    sim.loadCheckpoint(str(tmp_path / "before.chk"))
    sim.step(1)
    assert len(sim.integrator.runtime_constraints) == 0
    # and one from after it carries the new constraints into a fresh Simulation
    fresh = _simulation(scene)
    fresh.loadCheckpoint(str(tmp_path / "after.chk"))
    fresh.step(1)
    assert [c.particles for c in fresh.integrator.runtime_constraints] == [
        c.particles for c in joint]
    assert fresh.integrator.constraints.residuals(_x(fresh)).max() < 1e-10


def test_redundant_addition_is_refused_and_changes_nothing():
    scene, a, b = _two_dimers()
    sim = _simulation(scene)
    sim.step(1)
    with pytest.raises(ConstraintGeometryError):
        sim.integrator.add_constraints(list(scene.constraints))  # duplicates
    assert len(sim.integrator.runtime_constraints) == 0


def test_integrator_without_runtime_constraints_refuses():
    scene, a, b = _two_dimers()
    integrator = HSHAKEIntegrator(0.01 * u.second, RPY(0.5 * u.micrometer, WATER))
    context = mm.Context(scene.system, integrator, mm.Platform.getPlatformByName("Reference"))
    context.setPositions(scene.positions)
    with pytest.raises(ValueError, match="runtime_constraints=True"):
        integrator.add_constraints([])


def test_aggregation_reporter_bonds_touching_spheres(tmp_path):
    wca = dict(sigma=D, epsilon=300 * u.kelvin, cutoff=2 ** (1 / 6) * D)
    sphere = builders.sphere(D, lennard_jones=wca)
    scene = builders.Scene(sphere.bead_radius)
    scene.add(sphere, center=(0.0, 0.0, 0.0))
    scene.add(sphere, center=(0.0, 0.0, 2.0 * D))  # falls onto the first one
    scene.add(sphere, center=(20 * D, 0.0, 0.0))  # far away: never bonds
    scene.add_gravity(5.1313e-15 * u.newton, indices=[1])
    sim = _simulation(scene)
    rep = AggregationReporter(sim.integrator, 1.15 * D, reportInterval=2,
                              log=str(tmp_path / "bonds.jsonl"))
    sim.reporters.append(rep)
    sim.step(400)
    rep.close()
    assert len(rep.events) == 1
    event = rep.events[0]
    assert event["beads"] == [0, 1] and event["step"] % 2 == 0
    cs = sim.integrator.constraints
    assert len(cs) == 1 and cs.residuals(_x(sim)).max() < 1e-10
    assert Clusters(3, cs).sizes().tolist() == [2, 1]
    assert (tmp_path / "bonds.jsonl").read_text().count("\n") == 1
