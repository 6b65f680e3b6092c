"""Builders of the paper's particles and the Scene that places them."""

import math
import time

import mdtraj
import numpy as np
import openmm
import openmm.app as app
import openmm.unit as u
import pytest

from helpers import random_rotation
from openmm_hshake import units
from openmm_hshake.builders import (
    Particle,
    Scene,
    chain,
    orientation_from_axis_angle,
    pair_placements,
    rigid_cluster,
    rigid_dimer,
    rigid_quadrimer,
    tilted_gravity_direction,
)
from openmm_hshake.constraints import (
    ANGLE_CARRIER_NAME,
    CARRIER_FORCE_GROUP,
    TORSION_CARRIER_NAME,
    AngleConstraint,
    ConstraintSet,
    DistanceConstraint,
    TorsionConstraint,
    constraints_from_system,
)
from openmm_hshake.errors import ConstraintGeometryError, OverlapError

D_UM = 1.0 * u.micrometer
D = 1000.0  # nm


def reference_context(system, positions):
    ctx = openmm.Context(system, openmm.VerletIntegrator(1.0),
                         openmm.Platform.getPlatformByName("Reference"))
    ctx.setPositions(positions)
    return ctx


def energy_and_forces(system, positions, groups=None):
    ctx = reference_context(system, np.asarray(positions) * u.nanometer)
    kwargs = {} if groups is None else {"groups": groups}
    state = ctx.getState(getEnergy=True, getForces=True, **kwargs)
    e = state.getPotentialEnergy().value_in_unit(u.kilojoule_per_mole)
    f = state.getForces(asNumpy=True).value_in_unit(u.kilojoule_per_mole / u.nanometer)
    return e, np.asarray(f)




def canonical(constraints):
    return sorted((c.kind, c.canonical_key()[1], round(c.target, 9)) for c in constraints)


def random_cluster(rng, n, spacing=1.0):
    """n random points in 3-D, no two closer than 0.8 spacing."""
    side = spacing * (2.0 * n) ** (1.0 / 3.0)
    pts = []
    while len(pts) < n:
        p = rng.uniform(0.0, side, size=3)
        if all(np.linalg.norm(p - q) >= 0.8 * spacing for q in pts):
            pts.append(p)
    return np.array(pts)


def rigid_motions(x, rng, count=5):
    """Random infinitesimal rigid displacements ω × r + t, flattened."""
    out = []
    for _ in range(count):
        omega, t = rng.normal(size=3), rng.normal(size=3)
        out.append((np.cross(omega, x) + t).reshape(-1))
    return np.array(out)


def normalised_rank(jac):
    jac = jac / np.linalg.norm(jac, axis=1)[:, None]
    sv = np.linalg.svd(jac, compute_uv=False)
    return int(np.sum(sv > 1e-8 * sv[0]))


# --------------------------------------------------------------------------
# the paper's particles


def test_dimer_geometry():
    p = rigid_dimer(D_UM)
    assert p.n_beads == 2 and len(p.constraints) == 1
    c = p.constraints[0]
    assert isinstance(c, DistanceConstraint) and c.particles == (0, 1)
    assert c.target == pytest.approx(1.001 * D, rel=1e-14)
    assert np.linalg.norm(p.coordinates[1] - p.coordinates[0]) == pytest.approx(1001.0, rel=1e-14)
    assert p.constraints.residuals(p.coordinates).max() < 1e-12
    np.testing.assert_allclose(p.coordinates.mean(axis=0), 0.0, atol=1e-12)
    # body axis bead 0 -> bead 1 along +z
    axis = p.coordinates[1] - p.coordinates[0]
    np.testing.assert_allclose(axis / np.linalg.norm(axis), [0, 0, 1], atol=1e-15)
    props = p.analytical_properties
    assert props["n_constraints"] == 1
    assert props["major_semi_axis"].value_in_unit(u.nanometer) == pytest.approx(1000.5)
    assert props["aspect_ratio"] == pytest.approx(2.001)
    assert p.bead_radius == pytest.approx(500.0)
    assert p.residue_name == "RSD" and p.axis_beads == (0, 1)


def test_quadrimer_geometry():
    p = rigid_quadrimer(D_UM)
    x = p.coordinates
    kinds = [c.kind for c in p.constraints]
    assert kinds.count("distance") == 3 and kinds.count("angle") == 2
    assert kinds.count("torsion") == 1
    a, b, c, d = x
    side = 1.001 * D
    for i, j in ((a, b), (b, c), (c, d)):
        assert np.linalg.norm(i - j) == pytest.approx(side, rel=1e-14)

    def angle(p0, p1, p2):
        u1, u2 = p0 - p1, p2 - p1
        return math.degrees(math.acos(np.dot(u1, u2) / np.linalg.norm(u1) / np.linalg.norm(u2)))

    assert angle(a, b, c) == pytest.approx(60.0, abs=1e-10)
    assert angle(b, c, d) == pytest.approx(120.0, abs=1e-10)
    # torsion 0: the four beads are coplanar and a, d lie on the same side of bc
    assert abs(np.dot(np.cross(b - a, c - b), d - c)) < 1e-9 * side**3
    n1 = np.cross(b - a, c - b)
    n2 = np.cross(c - b, d - c)
    assert np.dot(n1, n2) > 0
    assert p.constraints.residuals(x).max() < 1e-12
    # long diagonal b -> d along +z, short diagonal ac = side
    np.testing.assert_allclose((d - b) / np.linalg.norm(d - b), [0, 0, 1], atol=1e-15)
    assert np.linalg.norm(d - b) == pytest.approx(math.sqrt(3) * side, rel=1e-14)
    assert np.linalg.norm(c - a) == pytest.approx(side, rel=1e-14)
    props = p.analytical_properties
    a_major = props["major_semi_axis"].value_in_unit(u.nanometer)
    assert a_major == pytest.approx(0.5 * (math.sqrt(3) * 1001.0 + 1000.0))
    assert props["aspect_ratio"] == pytest.approx(1.37, abs=0.005)  # the paper's value
    assert p.axis_beads == (1, 3)
    np.testing.assert_allclose(x.mean(axis=0), 0.0, atol=1e-12)


@pytest.mark.parametrize("make", [rigid_dimer, rigid_quadrimer])
def test_placed_particles_satisfy_constraints(make, rng):
    p = make(D_UM)
    scene = Scene(p.bead_radius)
    placements = [
        dict(center=(0.0, 0.0, 0.0)),
        dict(center=(1e4, -2e4, 3e6), orientation=0.7),
        dict(center=(5.0, 6.0, 7.0) * u.micrometer, orientation=135 * u.degree),
        dict(center=(-3e3, 0.0, 1e3), orientation=random_rotation(rng)),
    ]
    for k, placement in enumerate(placements):
        idx = scene.add(p, **placement)
        assert idx.tolist() == list(range(k * p.n_beads, (k + 1) * p.n_beads))
    x = scene.positions.value_in_unit(u.nanometer)
    assert scene.constraints.residuals(x).max() < 1e-12
    np.testing.assert_allclose(x[p.n_beads:2 * p.n_beads].mean(axis=0), [1e4, -2e4, 3e6],
                               rtol=1e-15, atol=1e-9)
    np.testing.assert_allclose(x[2 * p.n_beads:3 * p.n_beads].mean(axis=0),
                               [5000.0, 6000.0, 7000.0], atol=1e-9)


def test_orientation_from_axis_angle():
    for q in (0.0, 0.3, -1.2, math.pi / 2, 2.5):
        r = orientation_from_axis_angle(q)
        np.testing.assert_allclose(r @ r.T, np.eye(3), atol=1e-15)
        assert np.linalg.det(r) == pytest.approx(1.0)
        np.testing.assert_allclose(r @ [0, 0, 1], [math.sin(q), 0, math.cos(q)], atol=1e-15)
    r = orientation_from_axis_angle(90 * u.degree, azimuth=90 * u.degree)
    np.testing.assert_allclose(r @ [0, 0, 1], [0, 1, 0], atol=1e-15)


def test_scene_axis_follows_Q():
    p = rigid_dimer(D_UM)
    scene = Scene(p.bead_radius)
    idx = scene.add(p, orientation=math.radians(135.0))
    x = scene.positions.value_in_unit(u.nanometer)[idx]
    axis = (x[1] - x[0]) / np.linalg.norm(x[1] - x[0])
    q = math.radians(135.0)
    np.testing.assert_allclose(axis, [math.sin(q), 0, math.cos(q)], atol=1e-14)


def test_reflection_is_rejected():
    with pytest.raises(ValueError, match="proper rotation"):
        Scene(500.0).add(rigid_quadrimer(D), orientation=np.diag([1.0, 1.0, -1.0]))


def test_pair_placements():
    p = rigid_quadrimer(D_UM)
    a = p.analytical_properties["major_semi_axis"]
    scene = Scene(p.bead_radius)
    ids = [scene.add(p, **pl) for pl in pair_placements(p, 3 * a, height=2000 * a)]
    x = scene.positions.value_in_unit(u.nanometer)
    a_nm = a.value_in_unit(u.nanometer)
    com = [x[i].mean(axis=0) for i in ids]
    np.testing.assert_allclose(com[1] - com[0], [3 * a_nm, 0, 0], rtol=1e-12)
    np.testing.assert_allclose(com[0][2], 2000 * a_nm, rtol=1e-14)
    for i in ids:  # axes vertical (Q = 0)
        axis = x[i[3]] - x[i[1]]
        np.testing.assert_allclose(axis / np.linalg.norm(axis), [0, 0, 1], atol=1e-14)
    assert [name for name, _ in scene.particles] == ["RSQ-left", "RSQ-right"]


# --------------------------------------------------------------------------
# chains


def test_straight_chain():
    p = chain(5, D_UM, 1.1 * D_UM)
    x = p.coordinates
    assert len(p.constraints) == 4
    assert all(isinstance(c, DistanceConstraint) for c in p.constraints)
    np.testing.assert_allclose(np.diff(x[:, 0]), 1100.0, rtol=1e-14)
    np.testing.assert_allclose(x[:, 1:], 0.0)
    assert p.constraints.residuals(x).max() < 1e-12
    length = p.analytical_properties["length"].value_in_unit(u.nanometer)
    assert length == pytest.approx(5 * D + 0.1 * D * 4)  # L = N D + 0.1 D (N - 1)


def test_random_chain_is_self_avoiding_and_reproducible():
    p = chain(32, D_UM, 1.4 * D_UM, shape="random", seed=7)
    x = p.coordinates
    assert p.constraints.residuals(x).max() < 1e-12
    dist = np.linalg.norm(x[:, None] - x[None], axis=-1)
    nonbonded = np.abs(np.subtract.outer(np.arange(32), np.arange(32))) >= 2
    assert dist[nonbonded].min() >= D * (1 - 1e-12)
    # not straight
    assert np.linalg.norm(x[-1] - x[0]) < 31 * 1.4 * D * 0.99
    again = chain(32, D_UM, 1.4 * D_UM, shape="random", seed=7)
    np.testing.assert_array_equal(again.coordinates, x)
    other = chain(32, D_UM, 1.4 * D_UM, shape="random", seed=np.random.default_rng(8))
    assert not np.allclose(other.coordinates, x)
    via_rng = chain(32, D_UM, 1.4 * D_UM, shape="random", rng=np.random.default_rng(8))
    np.testing.assert_array_equal(via_rng.coordinates, other.coordinates)


def test_chain_lennard_jones_exclusions_and_energy():
    eps = units.thermal_energy(300 * u.kelvin).value_in_unit(u.kilojoule_per_mole)
    p = chain(3, D_UM, 1.4 * D_UM, lennard_jones=dict(sigma=D_UM, epsilon=300 * u.kelvin))
    assert p.lennard_jones["epsilon"] == pytest.approx(eps)
    scene = Scene(p.bead_radius)
    scene.add(p)
    forces = [scene.system.getForce(k) for k in range(scene.system.getNumForces())]
    lj = [f for f in forces if isinstance(f, openmm.CustomNonbondedForce)]
    assert len(lj) == 1
    lj = lj[0]
    assert lj.getNonbondedMethod() == openmm.CustomNonbondedForce.NoCutoff
    assert lj.getForceGroup() == 0
    excl = {tuple(sorted(lj.getExclusionParticles(k))) for k in range(lj.getNumExclusions())}
    assert excl == {(0, 1), (1, 2)}
    # only the 0-2 pair interacts: E(σ) = 0, E(2^(1/6) σ) = -ε
    for r, expected in ((D, 0.0), (2 ** (1 / 6) * D, -eps), (1.5 * D, None)):
        x = np.array([[0.0, 0.0, 0.0], [0.5 * r, 0.3 * D, 0.0], [r, 0.0, 0.0]])
        e, _ = energy_and_forces(scene.system, x)
        if expected is None:
            expected = 4 * eps * ((D / r) ** 12 - (D / r) ** 6)
        assert e == pytest.approx(expected, abs=1e-9 * eps)


def test_lennard_jones_only_among_lennard_jones_beads():
    scene = Scene(500.0)
    scene.add(rigid_dimer(D))
    # all three at the origin on purpose: the positions are set below
    scene.add(chain(2, D, 1.4 * D, lennard_jones=dict(sigma=D, epsilon=1.0)), allow_overlap=True)
    scene.add(chain(2, D, 1.4 * D, lennard_jones=dict(sigma=D, epsilon=1.0)), allow_overlap=True)
    lj = [scene.system.getForce(k) for k in range(scene.system.getNumForces())
          if isinstance(scene.system.getForce(k), openmm.CustomNonbondedForce)][0]
    assert lj.getNumParticles() == 6
    # dimer beads 0, 1 sit on top of chain beads: no LJ with them; chains interact
    x = np.array([[0, 0, 0], [1001, 0, 0], [0, 0, 0.5 * D], [1400, 0, 0.5 * D],
                  [2 ** (1 / 6) * D, 0, 0.5 * D], [2 ** (1 / 6) * D + 1400, 0, 0.5 * D]])
    # pairs (2,4) at r_m, (3,5) at r_m, (2,5) and (3,4) farther
    e, _ = energy_and_forces(scene.system, x, groups={0})

    def lj_e(r):
        return 4 * ((D / r) ** 12 - (D / r) ** 6)

    rm = 2 ** (1 / 6) * D
    expected = 2 * lj_e(rm) + lj_e(abs(rm + 1400)) + lj_e(abs(rm - 1400))
    assert e == pytest.approx(expected, rel=1e-9)


# --------------------------------------------------------------------------
# rigid clusters


@pytest.mark.parametrize("n", [3, 4, 5, 8, 13, 21, 34, 50])
def test_rigid_cluster_random(n, rng):
    x = random_cluster(rng, n, spacing=D)
    p = rigid_cluster(x * u.nanometer, D_UM, allow_overlap=True)  # beads 0.8 D apart
    cs = p.constraints
    assert len(cs) == 3 * n - 6
    assert p.analytical_properties["n_constraints"] == 3 * n - 6
    cs.validate(p.coordinates)
    assert cs.residuals(p.coordinates).max() < 1e-12
    jac = cs.jacobian(p.coordinates)
    assert normalised_rank(jac) == 3 * n - 6
    # rigid motions lie in the null space; with rank 3n - 6 they span it
    motions = rigid_motions(p.coordinates, rng)
    scale = np.linalg.norm(jac, axis=1)[:, None] * np.linalg.norm(motions, axis=1)[None, :]
    assert np.max(np.abs(jac @ motions.T) / scale) < 1e-12
    # coordinates are the input shifted to the centroid
    np.testing.assert_allclose(p.coordinates, x - x.mean(axis=0), atol=1e-9)


def test_rigid_cluster_small_and_planar(rng):
    two = rigid_cluster(np.array([[0.0, 0, 0], [1.2, 0, 0]]), 1.0)
    assert len(two.constraints) == 1
    grid = np.array([[i, j, 0.0] for i in range(4) for j in range(3)]) * 1.1
    p = rigid_cluster(grid, 1.0)
    assert len(p.constraints) == 3 * 12 - 6
    assert normalised_rank(p.constraints.jacobian(p.coordinates)) == 30
    assert p.constraints.residuals(p.coordinates).max() < 1e-12
    # the quadrimer's shape rebuilt as a generic cluster
    q = rigid_cluster(rigid_quadrimer(1.0).coordinates, 1.0)
    assert len(q.constraints) == 6
    q.constraints.validate(q.coordinates)


def test_rigid_cluster_rejects_collinear_and_coincident():
    rod = np.array([[0.0, 0, 0], [1.0, 0, 0], [2.0, 0, 0], [3.0, 0, 0]])
    with pytest.raises(ConstraintGeometryError, match="collinear"):
        rigid_cluster(rod, 1.0)
    with pytest.raises(OverlapError):
        rigid_cluster(np.array([[0.0, 0, 0], [1.0, 0, 0], [1.0, 0, 0], [0, 1.0, 0]]), 1.0)


def test_rigid_cluster_of_50_beads_is_fast(rng):
    rigid_cluster(random_cluster(rng, 6), 1.0, allow_overlap=True)  # warm up (numba JIT)
    x = random_cluster(rng, 50)
    t0 = time.perf_counter()
    p = rigid_cluster(x, 1.0, allow_overlap=True)
    elapsed = time.perf_counter() - t0
    assert len(p.constraints) == 144
    assert elapsed < 1.0


def test_rigid_cluster_in_scene_rotated(rng):
    x = random_cluster(rng, 10, spacing=D)
    p = rigid_cluster(x, D, allow_overlap=True)
    scene = Scene(p.bead_radius)
    scene.add(p, center=(1e5, 2e5, 3e5), orientation=random_rotation(rng))
    pos = scene.positions.value_in_unit(u.nanometer)
    assert scene.constraints.residuals(pos).max() < 1e-12


# --------------------------------------------------------------------------
# the scene


def mixed_scene():
    rsd = rigid_dimer(D_UM)
    rsq = rigid_quadrimer(D_UM)
    chn = chain(6, D_UM, 1.4 * D_UM)
    scene = Scene(0.5 * D_UM, bead_mass=2.0 * u.amu)
    ids = [
        scene.add(rsd, center=(0, 0, 0) * u.micrometer),
        scene.add(rsd, center=(5, 0, 0) * u.micrometer, orientation=0.4, name="second"),
        scene.add(rsq, center=(0, 6, 0) * u.micrometer, orientation=1.0),
        scene.add(chn, center=(0, 0, 20) * u.micrometer),
    ]
    return scene, ids, (rsd, rsd, rsq, chn)


def test_scene_composition():
    scene, ids, parts = mixed_scene()
    assert [i.tolist() for i in ids] == [[0, 1], [2, 3], [4, 5, 6, 7], list(range(8, 14))]
    assert [name for name, _ in scene.particles] == ["RSD-0", "second", "RSQ-2", "CHN-3"]
    np.testing.assert_array_equal(scene.indices("second"), [2, 3])
    system = scene.system
    assert system.getNumParticles() == 14
    assert system.getParticleMass(3).value_in_unit(u.dalton) == pytest.approx(2.0)
    assert system.getNumConstraints() == 1 + 1 + 3 + 5
    forces = {system.getForce(k).getName(): system.getForce(k)
              for k in range(system.getNumForces())}
    assert forces[ANGLE_CARRIER_NAME].getNumAngles() == 2
    assert forces[TORSION_CARRIER_NAME].getNumTorsions() == 1
    assert forces[ANGLE_CARRIER_NAME].getForceGroup() == CARRIER_FORCE_GROUP
    # the scene's constraints are those of the templates, shifted by their offsets
    expected = []
    for idx, p in zip(ids, parts, strict=True):
        for c in p.constraints:
            expected.append(type(c)(*(int(idx[k]) for k in c.particles), c.target))
    cs = scene.constraints
    assert isinstance(cs, ConstraintSet) and len(cs) == 13
    assert canonical(cs) == canonical(expected)
    assert canonical(constraints_from_system(system)) == canonical(expected)
    assert cs.residuals(scene.positions).max() < 1e-12
    cs.validate(scene.positions)


def test_scene_topology_and_mdtraj():
    scene, ids, _ = mixed_scene()
    top = scene.topology
    assert top.getNumAtoms() == 14 and top.getNumChains() == 4 and top.getNumResidues() == 4
    assert [r.name for r in top.residues()] == ["RSD", "RSD", "RSQ", "CHN"]
    assert [len(list(c.atoms())) for c in top.chains()] == [2, 2, 4, 6]
    assert top.getNumBonds() == 10  # one per distance constraint
    mt = mdtraj.Topology.from_openmm(top)
    assert mt.n_atoms == 14 and mt.n_residues == 4
    traj = mdtraj.Trajectory(scene.positions.value_in_unit(u.nanometer)[None], mt)
    assert traj.n_frames == 1


def test_simulation_from_scene():
    scene, _, _ = mixed_scene()
    scene.add_gravity(5.1313e-15 * u.newton)
    sim = app.Simulation(scene.topology, scene.system, openmm.VerletIntegrator(1e-6),
                         openmm.Platform.getPlatformByName("Reference"))
    sim.context.setPositions(scene.positions)
    pos = sim.context.getState(getPositions=True).getPositions(asNumpy=True)
    np.testing.assert_allclose(pos.value_in_unit(u.nanometer),
                               scene.positions.value_in_unit(u.nanometer), atol=1e-9)


def test_xml_round_trip_keeps_constraints():
    scene, _, _ = mixed_scene()
    scene.add_gravity(1.0)
    scene.add_wall_repulsion(0.0, 1.0, 50.0)
    copy = openmm.XmlSerializer.deserialize(openmm.XmlSerializer.serialize(scene.system))
    assert copy.getNumConstraints() == scene.system.getNumConstraints()
    assert constraints_from_system(copy) == scene.constraints
    assert copy.getNumForces() == scene.system.getNumForces()


def test_gravity_force_in_md_units():
    scene = Scene(0.5 * D_UM)
    scene.add(rigid_dimer(D_UM))
    scene.add(rigid_quadrimer(D_UM), center=(10, 0, 0) * u.micrometer)
    k = scene.add_gravity(5.1313e-15 * u.newton)
    force = scene.system.getForce(k)
    assert isinstance(force, openmm.CustomExternalForce)
    assert force.getForceGroup() == 0 and force.getNumParticles() == 6
    _, f = energy_and_forces(scene.system, scene.positions.value_in_unit(u.nanometer),
                             groups={0})
    hand = 5.1313e-15 * 6.02214076e23 * 1e-3 * 1e-9  # N -> J/m per mol -> kJ/mol/nm
    assert hand == pytest.approx(0.0030901, rel=1e-4)
    np.testing.assert_allclose(f[:, 2], -hand, rtol=1e-12)
    np.testing.assert_allclose(f[:, :2], 0.0, atol=1e-18)


def test_tilted_gravity():
    j = 5 * u.degree
    e = tilted_gravity_direction(j)
    # J is the paper's angle between gravity and the wall plane z = 0
    np.testing.assert_allclose(e, [-math.cos(math.radians(5)), 0, -math.sin(math.radians(5))])
    assert math.degrees(math.asin(-e[2])) == pytest.approx(5.0, rel=1e-12)
    np.testing.assert_allclose(tilted_gravity_direction(90 * u.degree), [0, 0, -1], atol=1e-16)
    scene = Scene(500.0)
    scene.add(rigid_dimer(D))
    scene.add_gravity(2.0, direction=e)
    _, f = energy_and_forces(scene.system, scene.positions.value_in_unit(u.nanometer))
    np.testing.assert_allclose(f, np.tile(2.0 * e, (2, 1)), rtol=1e-12, atol=1e-15)


def test_constant_force_on_selected_beads():
    scene = Scene(500.0)
    scene.add(chain(4, D, 1.1 * D))
    scene.add_constant_force([1, 3], (1e-15, 0.0, 2e-15) * u.newton)
    _, f = energy_and_forces(scene.system, scene.positions.value_in_unit(u.nanometer))
    na = 6.02214076e23 * 1e-12
    np.testing.assert_allclose(f[[1, 3]], [[na * 1e-15, 0, na * 2e-15]] * 2, rtol=1e-9)
    np.testing.assert_allclose(f[[0, 2]], 0.0)


def test_wall_repulsion():
    eps, rho, a = 2.0, 100.0, 500.0
    scene = Scene(a)
    scene.add(rigid_dimer(D), center=(0, 0, 5000.0))
    scene.add_wall_repulsion(0.0 * u.nanometer, eps * u.kilojoule_per_mole, rho * u.nanometer)

    def bead0(z):
        x = np.array([[0.0, 0.0, z], [0.0, 0.0, z + 1001.0]])
        return energy_and_forces(scene.system, x)

    for z in (a + rho, a + rho + 1.0, 1e4):  # at and above the range: nothing
        e, f = bead0(z)
        assert e == 0.0 and np.all(f == 0.0)
    previous = 0.0
    for gap in (99.0, 80.0, 60.0, 51.0):  # below: repulsive, growing towards the wall
        e, f = bead0(a + gap)
        expected = eps * ((rho / gap) ** 12 - 2 * (rho / gap) ** 6 + 1)
        assert e == pytest.approx(expected, rel=1e-10)
        assert f[0, 2] > previous and f[1, 2] == 0.0
        np.testing.assert_allclose(f[0, :2], 0.0)
        previous = f[0, 2]
    for z in (a + 10.0, a, 0.0, -200.0):  # through contact and the wall: finite, upwards
        e, f = bead0(z)
        assert np.isfinite(e) and np.all(np.isfinite(f)) and f[0, 2] >= previous


def test_units_accepted():
    p = rigid_dimer(2.0 * u.micrometer)
    assert p.bead_radius == pytest.approx(1000.0)
    assert p.constraints[0].target == pytest.approx(2002.0)
    c = chain(3, 1.0 * u.micrometer, 1.4e-6 * u.meter)
    assert c.constraints[0].target == pytest.approx(1400.0)
    scene = Scene(0.5 * u.micrometer, bead_mass=1.0 * u.amu)
    scene.add(rigid_dimer(1.0 * u.micrometer), center=(1.0, 2.0, 3.0) * u.micrometer)
    np.testing.assert_allclose(scene.positions.value_in_unit(u.micrometer).mean(axis=0),
                               [1.0, 2.0, 3.0])
    with pytest.raises(ValueError, match="radius"):
        scene.add(rigid_dimer(2.0 * u.micrometer))
    with pytest.raises(TypeError):
        rigid_dimer(1.0 * u.second)


def test_particle_convenience():
    p = rigid_quadrimer(D_UM)
    assert isinstance(p, Particle)
    assert p.system.getNumParticles() == 4
    assert p.topology.getNumAtoms() == 4
    assert p.positions.unit == u.nanometer
    assert len(p.constraint_set) == 6
    assert isinstance(p.constraints[3], AngleConstraint)
    assert isinstance(p.constraints[5], TorsionConstraint)
