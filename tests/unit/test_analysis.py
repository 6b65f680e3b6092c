"""Trajectory analysis against hand calculations."""

import math

import mdtraj
import numpy as np
import openmm.app as app
import openmm.unit as u
import pytest

from openmm_hshake import analysis
from openmm_hshake.builders import Scene, chain, rigid_dimer, rigid_quadrimer
from openmm_hshake.constraints import DistanceConstraint
from openmm_hshake.mobility import RPY, FreeDraining, RPYWall

D_UM = 1.0 * u.micrometer
WATER = 1.0e-3 * u.pascal * u.second


def dimer_frames(qs, d=1001.0, center=(10.0, -3.0, 7.0)):
    """Frames of one dimer whose axis is at angle Q from +z in the x-z plane."""
    c = np.asarray(center)
    frames = []
    for q in qs:
        e = np.array([math.sin(q), 0.0, math.cos(q)])
        frames.append([c - 0.5 * d * e, c + 0.5 * d * e])
    return np.array(frames)


def test_positions_array_accepts_arrays_quantities_and_trajectories():
    x = np.arange(12.0).reshape(2, 2, 3)
    np.testing.assert_array_equal(analysis.positions_array(x), x)
    np.testing.assert_array_equal(analysis.positions_array(x[0]), x[:1])
    np.testing.assert_allclose(analysis.positions_array(x * u.angstrom), x / 10)
    top = mdtraj.Topology()
    res = top.add_residue("RSD", top.add_chain())
    for k in range(2):
        top.add_atom(f"B{k}", mdtraj.element.virtual, res)
    traj = mdtraj.Trajectory(x.astype(np.float32), top)
    np.testing.assert_allclose(analysis.positions_array(traj), x)
    with pytest.raises(ValueError):
        analysis.positions_array(np.zeros((2, 3, 2)))


def test_center_of_mass_and_end_to_end():
    x = np.array([[[0, 0, 0], [2, 0, 0], [2, 4, 0], [0, 0, 8]],
                  [[1, 1, 1], [1, 1, 1], [3, 1, 1], [1, 1, 1]]], dtype=float)
    np.testing.assert_allclose(analysis.center_of_mass(x, [0, 1, 2]),
                               [[4 / 3, 4 / 3, 0], [5 / 3, 1, 1]])
    np.testing.assert_allclose(analysis.center_of_mass(x), [[1, 1, 2], [1.5, 1, 1]])
    np.testing.assert_allclose(analysis.center_of_mass(x, [0, 1], masses=[3, 1]),
                               [[0.5, 0, 0], [1, 1, 1]])
    np.testing.assert_allclose(analysis.end_to_end(x, [0, 1, 2]), [[2, 4, 0], [2, 0, 0]])
    np.testing.assert_allclose(analysis.end_to_end(x), [[0, 0, 8], [0, 0, 0]])
    assert analysis.center_of_mass(x, [1]).shape == (2, 3)


def test_center_of_mass_is_one_function():
    """builders.center_of_mass is analysis's row: one frame, Quantity positions and masses."""
    from openmm_hshake import builders

    x = np.array([[0.0, 0.0, 0.0], [2.0, 0.0, 0.0], [2.0, 4.0, 0.0]])
    # 0.1.0's builders signature (positions, masses) -> (3,)
    np.testing.assert_allclose(builders.center_of_mass(x, [2, 1, 1]), [1.0, 1.0, 0.0])
    np.testing.assert_allclose(builders.center_of_mass(x * u.angstrom), [0.4 / 3, 0.4 / 3, 0.0])
    np.testing.assert_allclose(analysis.center_of_mass(x * u.angstrom), [[0.4 / 3, 0.4 / 3, 0.0]])
    np.testing.assert_allclose(analysis.center_of_mass(x, masses=[2, 1, 1] * u.amu),
                               [[1.0, 1.0, 0.0]])


def test_orientation_angle_of_rotated_dimer():
    qs = np.array([0.0, 0.3, 1.2, math.pi / 2, 2.0, 3.0, -0.5, -2.9, math.pi])
    x = dimer_frames(qs)
    np.testing.assert_allclose(analysis.orientation_angle(x, [0, 1]), qs, atol=1e-13)
    np.testing.assert_allclose(analysis.orientation_angle(x, [0, 1], signed=False),
                               np.abs(qs), atol=1e-13)
    # reading the axis backwards turns it by π
    back = analysis.orientation_angle(x, [1, 0])
    np.testing.assert_allclose(np.cos(back), -np.cos(qs), atol=1e-13)


def test_orientation_angle_matches_builder_convention():
    rsd, rsq = rigid_dimer(D_UM), rigid_quadrimer(D_UM)
    scene = Scene(rsd.bead_radius)
    i = scene.add(rsd, orientation=135 * u.degree)
    j = scene.add(rsq, center=(1e4, 0, 0), orientation=60 * u.degree)
    k = scene.add(rsq, center=(2e4, 0, 0), orientation=-0.4)
    x = scene.positions.value_in_unit(u.nanometer)
    assert analysis.orientation_angle(x, i)[0] == pytest.approx(math.radians(135))
    assert analysis.orientation_angle(x, j, axis_beads=rsq.axis_beads)[0] == pytest.approx(
        math.radians(60))
    assert analysis.orientation_angle(x, k, axis_beads=(1, 3))[0] == pytest.approx(-0.4)


def test_pair_separation():
    x = np.array([[[0, 0, 0], [0, 0, 2], [6, 8, 0], [6, 8, 2]],
                  [[0, 0, 0], [0, 0, 2], [3, 0, 4], [3, 0, 6]]], dtype=float)
    np.testing.assert_allclose(analysis.pair_separation(x, [0, 1], [2, 3]), [10, 5])
    np.testing.assert_allclose(analysis.pair_separation(x, [0, 1], [2, 3], horizontal=True),
                               [10, 3])
    np.testing.assert_allclose(
        analysis.pair_separation(x, [0, 1], [2, 3], scale=0.5 * u.nanometer), [20, 10])
    np.testing.assert_allclose(
        analysis.pair_separation(x, [0, 1], [2, 3], scale=2.0), [5, 2.5])


def test_rms_difference():
    rng = np.random.default_rng(3)
    a = rng.normal(size=(4, 5, 3))
    b = a.copy()
    b[1] += [3.0, 0.0, 4.0]  # every bead shifted by 5
    b[2, 0] += [0.0, 2.0, 0.0]  # one bead of five shifted by 2
    k = analysis.rms_difference(a, b)
    np.testing.assert_allclose(k, [0.0, 5.0, math.sqrt(4.0 / 5.0), 0.0], atol=1e-14)
    np.testing.assert_allclose(analysis.rms_difference(a, b, indices=[0])[2], 2.0)
    with pytest.raises(ValueError):
        analysis.rms_difference(a, b[:2])


def test_constraint_violations():
    scene = Scene(500.0)
    scene.add(rigid_quadrimer(1000.0))
    scene.add(chain(3, 1000.0, 1400.0), center=(1e4, 0, 0))
    x0 = scene.positions.value_in_unit(u.nanometer)
    x1 = x0.copy()
    x1[4] = x1[5] + (x1[4] - x1[5]) * 1.01  # stretch the chain's end bond 4-5 by 1 %
    out = analysis.compute_constraint_violations(np.array([x0, x1]), scene.system)
    cs = scene.constraints
    assert out.shape == (2, len(cs))
    assert out[0].max() < 1e-12
    k = [n for n, c in enumerate(cs) if c.particles == (4, 5)][0]
    assert out[1, k] == pytest.approx(1.01**2 - 1, rel=1e-10)
    assert np.delete(out[1], k).max() < 1e-12
    same = analysis.compute_constraint_violations(np.array([x0, x1]), cs)
    np.testing.assert_array_equal(same, out)
    listed = analysis.compute_constraint_violations(x1, [DistanceConstraint(4, 5, 1400.0)])
    assert listed.shape == (1, 1) and listed[0, 0] == pytest.approx(1.01**2 - 1)


# --------------------------------------------------------------------------
# friction coefficients


@pytest.mark.parametrize("model", [FreeDraining, RPY])
def test_friction_of_one_and_two_far_spheres(model):
    mob = model(0.5 * D_UM, WATER)
    one = np.zeros((1, 3))
    assert analysis.friction_eq62(mob, one) == pytest.approx(1.0, rel=1e-12)
    assert analysis.friction_eq58(mob, one) == pytest.approx(1.0, rel=1e-12)
    assert analysis.friction_eq62(mob, one, viscosity=WATER, diameter=D_UM) == pytest.approx(1.0)
    far = np.array([[0.0, 0.0, 0.0], [1e12, 0.0, 0.0]])
    assert analysis.friction_eq62(mob, far) == pytest.approx(2.0, rel=1e-9)
    assert analysis.friction_eq58(mob, far) == pytest.approx(2.0, rel=1e-9)


def test_free_draining_chain_friction_is_n():
    mob = FreeDraining(500.0, 1.0)
    x = chain(7, 1000.0, 1100.0).coordinates
    assert analysis.friction_eq62(mob, x) == pytest.approx(7.0, rel=1e-12)


def test_friction_eq58_is_the_schur_complement_form():
    """Eq. 58 via the grand friction matrix equals Eq. 61 (a Schur complement)."""
    mob = RPYWall(500.0, 1.0, wall_z=0.0)
    x = chain(5, 1000.0, 1100.0).coordinates + [0.0, 0.0, 700.0]
    m = mob.matrix(x, rotation=True)
    n = 5
    tt, tr, rt, rr = m[:3 * n, :3 * n], m[:3 * n, 3 * n:], m[3 * n:, :3 * n], m[3 * n:, 3 * n:]
    schur = np.linalg.inv(tt - tr @ np.linalg.inv(rr) @ rt)
    hand = schur[0::3, 0::3].sum() / (3 * math.pi * 1.0 * 1000.0)
    assert analysis.friction_eq58(mob, x) == pytest.approx(hand, rel=1e-10)
    hand62 = np.linalg.inv(tt)[0::3, 0::3].sum() / (3 * math.pi * 1000.0)
    assert analysis.friction_eq62(mob, x) == pytest.approx(hand62, rel=1e-10)
    # a rotationally rigid chain near a wall has more friction (Table IV)
    assert analysis.friction_eq58(mob, x) > analysis.friction_eq62(mob, x)


def test_friction_eq63_table_v_numbers():
    """N = 5, F_s = 5.1313e-15 N, U_x = 1.3062 D/s gives C = 2.0840 (Table V)."""
    fs = 5.1313e-15 * u.newton
    ux = 1.3062 * u.micrometer / u.second
    c = analysis.friction_eq63(5 * fs, ux, WATER, D_UM)
    assert c == pytest.approx(2.0840, abs=2e-4)
    hand = 5 * 5.1313e-15 / (3 * math.pi * 1e-3 * 1e-6 * 1.3062e-6)
    assert c == pytest.approx(hand, rel=1e-10)
    arr = analysis.friction_eq63(1.0, np.array([1.0, 2.0]), 1.0, 1.0)
    np.testing.assert_allclose(arr, [1 / (3 * math.pi), 1 / (6 * math.pi)])


def test_central_difference_velocity():
    t = np.arange(5.0)
    x = np.zeros((5, 2, 3))
    x[:, 0, 0] = 3.0 * t
    x[:, 1, 2] = t**2
    v = analysis.central_difference_velocity(x, 1.0 * u.picosecond)
    assert v.shape == (3, 2, 3)
    np.testing.assert_allclose(v[:, 0, 0], 3.0)
    np.testing.assert_allclose(v[:, 1, 2], 2 * t[1:-1])


# --------------------------------------------------------------------------
# DCD input


def write_dcd(path, topology, frames, dt, first_step, interval):
    with open(path, "wb") as fh:
        dcd = app.DCDFile(fh, topology, dt, firstStep=first_step, interval=interval)
        for x in frames:
            dcd.writeModel(x * u.nanometer)


def test_load_dcd_round_trip(tmp_path):
    scene = Scene(500.0)
    scene.add(rigid_dimer(1000.0), center=(1000.0, 2000.0, 3000.0))
    scene.add(rigid_quadrimer(1000.0), center=(-500.0, 0.0, 100.0), orientation=0.3)
    x0 = scene.positions.value_in_unit(u.nanometer)
    frames = np.array([x0 + [0.0, 0.0, -10.0 * k] for k in range(4)])
    path = tmp_path / "scene.dcd"
    dt = 5e9 * u.picosecond  # the paper's δt = 0.005 s
    write_dcd(path, scene.topology, frames, dt, first_step=20, interval=20)
    header = analysis.read_dcd_header(path)
    assert header["n_frames"] == 4 and header["first_step"] == 20 and header["interval"] == 20
    traj = analysis.load_dcd(path, scene.topology)
    assert traj.n_frames == 4 and traj.n_atoms == 6
    # positions come back in nm (the file holds float32 Å)
    np.testing.assert_allclose(traj.xyz, frames, rtol=1e-6)
    # times from the header (float32 time step): (20 + 20 k) δt
    np.testing.assert_allclose(traj.time, (20 + 20 * np.arange(4)) * 5e9, rtol=1e-6)
    # exact times from the given parameters, Quantities or ps floats
    traj = analysis.load_dcd(path, scene, timestep=0.005 * u.second, report_interval=20,
                             first_step=0)
    np.testing.assert_allclose(traj.time, 20 * np.arange(4) * 5e9, rtol=1e-15)
    traj = analysis.load_dcd(str(path), mdtraj.Topology.from_openmm(scene.topology),
                             timestep=2.0, report_interval=3, first_step=1)
    np.testing.assert_allclose(traj.time, [2.0, 8.0, 14.0, 20.0])
    # the analysis functions accept the trajectory itself
    np.testing.assert_allclose(analysis.center_of_mass(traj, [0, 1])[:, 2],
                               3000.0 - 10.0 * np.arange(4), rtol=1e-6)
    q = analysis.orientation_angle(traj, [2, 3, 4, 5], axis_beads=(1, 3))
    np.testing.assert_allclose(q, 0.3, atol=1e-5)


def test_load_dcd_from_dcd_reporter_times(tmp_path):
    """DCDReporter records first_step = report_interval; load_dcd follows the header."""
    scene = Scene(500.0)
    scene.add(rigid_dimer(1000.0))
    frames = np.array([scene.positions.value_in_unit(u.nanometer)] * 3)
    path = tmp_path / "rep.dcd"
    write_dcd(path, scene.topology, frames, 0.01 * u.second, first_step=50, interval=50)
    traj = analysis.load_dcd(path, scene.topology, timestep=0.01 * u.second)
    np.testing.assert_allclose(traj.time, [50 * 1e10, 100 * 1e10, 150 * 1e10], rtol=1e-15)
    garbage = tmp_path / "garbage.dcd"
    garbage.write_bytes(b"\x00" * 100)
    with pytest.raises(ValueError, match="CORD"):
        analysis.read_dcd_header(garbage)


def test_old_builders_pair_name_warns_and_delegates():
    from openmm_hshake import builders

    rsd = builders.rigid_dimer(1000.0)
    with pytest.warns(DeprecationWarning, match="pair_placements"):
        old = builders.sedimenting_pair(rsd, 3000.0)
    new = builders.pair_placements(rsd, 3000.0)
    assert len(old) == len(new) == 2
    for a, b in zip(old, new):
        assert a.keys() == b.keys()
        np.testing.assert_array_equal(np.asarray(a["center"]), np.asarray(b["center"]))
