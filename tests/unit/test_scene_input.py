"""Careless input to the builders: the recorded bead radius, forces added before
the particles, overlapping beads, and lengths in messages."""

import math
import warnings

import numpy as np
import openmm
import openmm.unit as u
import pytest
from scipy.spatial import cKDTree

from openmm_hshake.builders import (
    Scene,
    chain,
    rigid_cluster,
    rigid_dimer,
    rigid_quadrimer,
    sphere,
)
from openmm_hshake.builders import scene as scene_module
from openmm_hshake.builders import templates
from openmm_hshake.constraints import CARRIER_FORCE_GROUP
from openmm_hshake.errors import OverlapWarning
from openmm_hshake.openmm.carriers import (
    BEAD_RADIUS_CARRIER_NAME,
    bead_radii_from_system,
    carrier_force_groups,
    record_bead_radius,
)
from openmm_hshake.studies.scenes import SCENES

D = 1000.0  # nm
A = 0.5 * D


def round_trip(system):
    return openmm.XmlSerializer.deserialize(openmm.XmlSerializer.serialize(system))


def forces(system, positions, groups=None):
    """OpenMM forces (kJ/mol/nm) and energy of ``groups`` on the Reference platform."""
    ctx = openmm.Context(system, openmm.VerletIntegrator(1.0),
                         openmm.Platform.getPlatformByName("Reference"))
    ctx.setPositions(np.asarray(positions) * u.nanometer)
    kwargs = {} if groups is None else {"groups": groups}
    state = ctx.getState(getEnergy=True, getForces=True, **kwargs)
    f = state.getForces(asNumpy=True).value_in_unit(u.kilojoule_per_mole / u.nanometer)
    return np.asarray(f), state.getPotentialEnergy().value_in_unit(u.kilojoule_per_mole)


def positions_nm(scene):
    return scene.positions.value_in_unit(u.nanometer)


def plain_system(n):
    system = openmm.System()
    for _ in range(n):
        system.addParticle(1.0)
    return system


def overlap_messages(record):
    return [str(w.message) for w in record if issubclass(w.category, OverlapWarning)]


# --------------------------------------------------------------------------
# 1. the bead radius recorded in the System


def test_bead_radius_record_round_trips_xml():
    system = plain_system(4)
    assert bead_radii_from_system(system) is None
    record_bead_radius(system, [0, 2], 500.0)
    record_bead_radius(system, np.array([3]), 0.6 * u.micrometer)
    restored = round_trip(system)
    radii = bead_radii_from_system(restored)
    assert radii.dtype == np.float64 and radii.shape == (4,)
    np.testing.assert_array_equal(radii[[0, 2, 3]], [500.0, 500.0, 600.0])
    assert np.isnan(radii[1])
    carrier = [restored.getForce(k) for k in range(restored.getNumForces())]
    assert [f.getName() for f in carrier] == [BEAD_RADIUS_CARRIER_NAME]
    assert isinstance(carrier[0], openmm.CustomExternalForce)
    assert carrier[0].getForceGroup() == CARRIER_FORCE_GROUP
    assert carrier_force_groups(restored) == (CARRIER_FORCE_GROUP,)
    # a second record of a bead updates it instead of adding a term
    record_bead_radius(restored, [2], 450.0)
    assert carrier[0].getNumParticles() == 3
    assert bead_radii_from_system(round_trip(restored))[2] == 450.0


def test_record_bead_radius_rejects_bad_input():
    system = plain_system(2)
    with pytest.raises(IndexError, match="2 particles"):
        record_bead_radius(system, [2], 500.0)
    with pytest.raises(IndexError):
        record_bead_radius(system, [-1], 500.0)
    with pytest.raises(ValueError, match="positive"):
        record_bead_radius(system, [0], -1.0)
    with pytest.raises(TypeError):
        record_bead_radius(system, [0], 1.0 * u.second)
    with pytest.raises(TypeError, match="integer"):
        record_bead_radius(system, [0.5], 500.0)
    record_bead_radius(system, [], 500.0)  # nothing to record: no carrier either
    assert system.getNumForces() == 0 and bead_radii_from_system(system) is None


def test_bead_radius_carrier_energy_is_exactly_zero():
    scene = Scene(A)
    scene.add(rigid_quadrimer(D), center=(0.0, 0.0, 3000.0), orientation=0.4)
    scene.add(chain(3, D, 1.4 * D), center=(8000.0, 0.0, 3000.0))
    scene.add_gravity(5.1313e-15 * u.newton)
    f, e = forces(scene.system, positions_nm(scene), groups={CARRIER_FORCE_GROUP})
    assert e == 0.0
    assert np.all(f == 0.0)


def test_scene_system_carries_its_radius():
    scene = Scene(0.5 * u.micrometer)
    scene.add(rigid_dimer(1.0 * u.micrometer))
    scene.add(rigid_quadrimer(D), center=(1e4, 0.0, 0.0))
    radii = bead_radii_from_system(round_trip(scene.system))
    np.testing.assert_array_equal(radii, np.full(6, 500.0))
    # the radius taken from the first particle; Particle.system too
    free = Scene()
    free.add(sphere(2.0 * u.micrometer))
    np.testing.assert_array_equal(bead_radii_from_system(free.system), [1000.0])
    np.testing.assert_array_equal(bead_radii_from_system(chain(4, D, 1.1 * D).system),
                                  np.full(4, 500.0))
    assert CARRIER_FORCE_GROUP in carrier_force_groups(scene.system)


# --------------------------------------------------------------------------
# 2. forces added before the particles


def two_dimers(scene):
    scene.add(rigid_dimer(D), center=(0.0, 0.0, 1000.0), orientation=0.3)
    scene.add(rigid_dimer(D), center=(5000.0, 0.0, 1200.0), orientation=-0.2)


def test_gravity_added_before_particles_acts_on_every_bead():
    early = Scene(A)
    k = early.add_gravity(2.0, direction=(1.0, 0.0, -1.0))
    two_dimers(early)
    assert early.system.getForce(k).getNumParticles() == 4
    f, _ = forces(early.system, positions_nm(early), groups={0})
    e = np.array([1.0, 0.0, -1.0]) / math.sqrt(2.0)
    np.testing.assert_allclose(f, np.tile(2.0 * e, (4, 1)), rtol=1e-12, atol=1e-15)
    # the same forces as gravity added afterwards
    late = Scene(A)
    two_dimers(late)
    late.add_gravity(2.0, direction=(1.0, 0.0, -1.0))
    np.testing.assert_array_equal(positions_nm(late), positions_nm(early))
    np.testing.assert_array_equal(forces(late.system, positions_nm(late), groups={0})[0], f)


def test_wall_added_before_particles_acts_on_every_bead():
    def wall(scene):
        return scene.add_wall_repulsion(0.0, 2.0, 400.0)

    early = Scene(A)
    k = wall(early)
    two_dimers(early)
    late = Scene(A)
    two_dimers(late)
    wall(late)
    assert early.system.getForce(k).getNumParticles() == 4
    x = positions_nm(early)
    f_early, e_early = forces(early.system, x, groups={0})
    f_late, e_late = forces(late.system, x, groups={0})
    assert e_early == e_late and e_early > 0.0
    np.testing.assert_array_equal(f_early, f_late)
    # every bead within the range is pushed up, those of the second dimer included
    near = x[:, 2] - A < 400.0
    assert near[:2].any() and near[2:].any()
    assert np.all(f_early[near, 2] > 0.0)


def test_constant_force_before_particles_and_its_shape():
    scene = Scene(A)
    scene.add_constant_force(None, (1.0, 2.0, 3.0))
    two_dimers(scene)
    f, _ = forces(scene.system, positions_nm(scene), groups={0})
    np.testing.assert_array_equal(f, np.tile([1.0, 2.0, 3.0], (4, 1)))
    with pytest.raises(ValueError, match="one 3-vector"):
        scene.add_constant_force(None, np.ones((4, 3)))


def test_explicit_indices_keep_their_meaning():
    scene = Scene(A)
    scene.add(rigid_dimer(D), center=(0.0, 0.0, 1000.0))
    k = scene.add_gravity(1.0, indices=[0, 1])
    scene.add(rigid_dimer(D), center=(5000.0, 0.0, 1000.0))
    assert scene.system.getForce(k).getNumParticles() == 2
    f, _ = forces(scene.system, positions_nm(scene), groups={0})
    np.testing.assert_allclose(f[:2], [[0.0, 0.0, -1.0]] * 2, atol=1e-15)
    np.testing.assert_array_equal(f[2:], 0.0)


def test_explicit_indices_into_an_empty_scene_name_the_fix():
    with pytest.raises(IndexError, match="no beads yet.*indices=None"):
        Scene(A).add_gravity(1.0, indices=[0])
    scene = Scene(A)
    scene.add(rigid_dimer(D))
    with pytest.raises(IndexError, match=r"\[0, 2\)"):
        scene.add_gravity(1.0, indices=[2])


def test_wall_contact_before_the_radius_is_known_names_the_fix():
    with pytest.raises(ValueError, match=r"Scene\(bead_radius=...\).*contact="):
        Scene().add_wall_repulsion(0.0, 1.0, 50.0)
    scene = Scene()
    scene.add_wall_repulsion(0.0, 1.0, 50.0, contact=A)  # explicit contact: fine
    known = Scene(A)
    known.add_wall_repulsion(0.0, 1.0, 50.0)  # radius given: fine
    known.add(sphere(D), center=(0.0, 0.0, A + 10.0))
    f, _ = forces(known.system, positions_nm(known), groups={0})
    assert f[0, 2] > 0.0


# --------------------------------------------------------------------------
# 3. overlapping beads


def test_overlap_warning_names_beads_particles_and_lengths():
    scene = Scene(A)
    scene.add(rigid_dimer(D), name="first")
    with pytest.warns(OverlapWarning) as record:
        idx = scene.add(rigid_dimer(D), center=(300.0, 0.0, 0.0), name="second")
    (message,) = overlap_messages(record)
    assert "bead 0 (particle 'first')" in message
    assert "bead 2 (particle 'second'" in message
    assert "300 nm (0.3 µm)" in message
    assert "1000 nm (1 µm)" in message
    assert "2 overlapping pairs" in message and "allow_overlap=True" in message
    # a warning, not an error: the particle is in the scene
    assert idx.tolist() == [2, 3] and scene.system.getNumParticles() == 4


def test_overlap_within_the_particle_being_added():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", OverlapWarning)
        squeezed = chain(3, D, 0.9 * D)
    scene = Scene(A)
    scene.add(sphere(D), center=(0.0, 5000.0, 0.0))
    with pytest.warns(OverlapWarning, match=r"beads 1 and 2 of particle 'CHN-1'.*900 nm"):
        scene.add(squeezed)


def test_touching_beads_do_not_warn():
    e = np.array([1.0, 1.0, 1.0]) / math.sqrt(3.0)  # rounding in every coordinate
    scene = Scene(A)
    with warnings.catch_warnings():
        warnings.simplefilter("error", OverlapWarning)
        scene.add(sphere(D))
        scene.add(sphere(D), center=tuple(D * e))
        scene.add(sphere(D), center=(-D, 0.0, 0.0))
        scene.add(rigid_dimer(D, gap_factor=1.0), center=(0.0, 0.0, 5.0 * D))
        scene.add(chain(5, D, D), center=(0.0, 0.0, -5.0 * D), orientation=0.7)
    assert scene.n_beads == 10


def test_allow_overlap_silences_the_warning():
    scene = Scene(A)
    scene.add(rigid_dimer(D))
    with warnings.catch_warnings():
        warnings.simplefilter("error", OverlapWarning)
        scene.add(rigid_dimer(D), allow_overlap=True)
    assert scene.n_beads == 4


@pytest.mark.parametrize("name", sorted(SCENES))
def test_paper_scenes_do_not_overlap(name):
    with warnings.catch_warnings():
        warnings.simplefilter("error", OverlapWarning)
        setup = SCENES[name]()
    x = positions_nm(setup.scene)
    d = np.linalg.norm(x[:, None] - x[None], axis=-1) + np.eye(len(x)) * 1e9
    assert d.min() >= D * (1 - 1e-9)


@pytest.mark.parametrize("make, overlapping", [
    (lambda **kw: chain(4, D, 0.9 * D, **kw), "900 nm (0.9 µm)"),
    (lambda **kw: chain(6, D, 0.8 * D, shape="random", seed=1, **kw), "800 nm (0.8 µm)"),
    (lambda **kw: rigid_dimer(D, gap_factor=0.95, **kw), "950 nm (0.95 µm)"),
    (lambda **kw: rigid_quadrimer(D, gap_factor=0.95, **kw), "950 nm (0.95 µm)"),
    (lambda **kw: rigid_cluster([[0, 0, 0], [700, 0, 0], [0, 1500, 0]], D, **kw),
     "700 nm (0.7 µm)"),
])
def test_overlapping_templates_warn_unless_allowed(make, overlapping):
    with pytest.warns(OverlapWarning, match="allow_overlap=True") as record:
        make()
    (message,) = overlap_messages(record)
    assert overlapping in message and "1000 nm (1 µm)" in message
    with warnings.catch_warnings():
        warnings.simplefilter("error", OverlapWarning)
        particle = make(allow_overlap=True)
        assert particle.allow_overlap
        # the template's own overlap is intended: Scene.add checks only the others
        Scene(A).add(particle)


def test_paper_templates_do_not_warn():
    with warnings.catch_warnings():
        warnings.simplefilter("error", OverlapWarning)
        for p in (rigid_dimer(D), rigid_quadrimer(D), chain(5, D, 1.1 * D),
                  chain(32, D, 1.4 * D, shape="random", seed=2004), sphere(D)):
            assert not p.allow_overlap


def test_overlap_search_large_scene_uses_the_tree(monkeypatch):
    monkeypatch.setattr(scene_module, "_KDTREE_MIN", 8)
    grid = np.array([(i, j, k) for i in range(4) for j in range(4) for k in range(4)]) * 1100.0
    scene = Scene(A)
    with warnings.catch_warnings():
        warnings.simplefilter("error", OverlapWarning)
        for p in grid:  # rebuilds the tree as the scene grows
            scene.add(sphere(D), center=tuple(p))
    assert scene._tree is not None
    for target in (3, 40, 63):  # covered by the tree, or in the part not yet in it
        with pytest.warns(OverlapWarning) as record:
            scene.add(sphere(D), center=tuple(grid[target] + [0.0, 0.0, 420.0]),
                      name=f"probe-{target}")
        (message,) = overlap_messages(record)
        assert f"bead {target} (particle 'SPH-{target}')" in message
        assert "420 nm (0.42 µm)" in message


def test_overlap_searches_agree(rng):
    x = rng.uniform(0.0, 2e4, size=(300, 3))
    y = rng.uniform(0.0, 2e4, size=(3000, 3))
    cutoff = templates._overlap_cutoff(A)
    brute = templates._overlaps_between(x, y, cutoff)
    tree = templates._overlaps_between(x, y, cutoff, tree=cKDTree(y))
    d = np.linalg.norm(x[:, None] - y[None], axis=-1)
    assert brute == tree
    assert brute[0] == int(np.sum(d < cutoff)) and brute[3] == d.min()
    z = rng.uniform(0.0, 3e4, size=(1000, 3))  # large enough for the tree
    count, i, j, dmin = templates._overlaps_within(z, cutoff)
    dz = np.linalg.norm(z[:, None] - z[None], axis=-1)[np.triu_indices(1000, 1)]
    assert count == int(np.sum(dz < cutoff)) and dmin == pytest.approx(dz.min(), rel=1e-15)
    assert np.linalg.norm(z[i] - z[j]) == pytest.approx(dmin, rel=1e-15)


# --------------------------------------------------------------------------
# 4. lengths in messages: nm and µm


def test_radius_mismatch_message_in_nm_and_um():
    scene = Scene(A)
    with pytest.raises(ValueError, match=r"1000 nm \(1 µm\).*500 nm \(0\.5 µm\)"):
        scene.add(rigid_dimer(2.0 * D))


def test_lennard_jones_cutoff_mismatch_message_in_nm_and_um():
    scene = Scene(A)
    scene.add(sphere(D, lennard_jones=dict(sigma=D, epsilon=1.0, cutoff=1122.0)))
    with pytest.raises(ValueError, match=r"no cutoff after 1122 nm \(1\.122 µm\)"):
        scene.add(sphere(D, lennard_jones=dict(sigma=D, epsilon=1.0)),
                  center=(0.0, 0.0, 5000.0))


def test_random_chain_failure_message_in_nm_and_um():
    with pytest.raises(RuntimeError, match=r"1000 nm \(1 µm\).*1e\+05 nm \(100 µm\)"):
        chain(4, D, D, shape="random", seed=0, min_separation=100 * D)
