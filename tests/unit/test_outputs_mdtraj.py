"""Output files that mdtraj and OpenMM read right: bead masses, DCD times, structures, logs."""

import math
import pickle

import mdtraj
import numpy as np
import openmm
import openmm.app as app
import openmm.unit as u
import pytest

from openmm_hshake import HSHAKEIntegrator, HSHAKEReporter, VariableHSHAKEIntegrator, analysis
from openmm_hshake import builders
from openmm_hshake.builders.scene import BEAD_ELEMENT
from openmm_hshake.mobility import RPY
from openmm_hshake.openmm import ColloidDataReporter
from openmm_hshake.openmm.reporters import exact_time

DT = 0.01 * u.second
DT_PS = 1e10
INTERVAL = 2
STEPS = 7  # 7 × 0.01 s: value_in_unit(second) gives 0.06999999999999999
WATER = 1.0e-3 * u.pascal * u.second


def dimer_scene(bead_mass=1.0):
    dimer = builders.rigid_dimer(1.0 * u.micrometer)
    scene = builders.Scene(dimer.bead_radius, bead_mass=bead_mass)
    scene.add(dimer, center=(0.0, 0.0, 5000.0) * u.nanometer, orientation=0.5, name="dimer")
    scene.add_gravity(5.1313e-15 * u.newton)
    return scene


def simulation(scene, integrator=None):
    if integrator is None:
        integrator = HSHAKEIntegrator(DT, RPY(0.5 * u.micrometer, WATER))
    sim = app.Simulation(scene.topology, scene.system, integrator,
                         openmm.Platform.getPlatformByName("Reference"))
    sim.context.setPositions(scene.positions)
    return sim


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    """A short run of a rigid dimer: DCD, ColloidDataReporter and HSHAKEReporter output."""
    out = tmp_path_factory.mktemp("run")
    scene = dimer_scene()
    sim = simulation(scene)
    state_log = ColloidDataReporter(str(out / "state.csv"), INTERVAL, step=True, time=True,
                                    potentialEnergy=True, speed=True, elapsedTime=True,
                                    progress=True, remainingTime=True, totalSteps=STEPS)
    solver_log = HSHAKEReporter(str(out / "solver.csv"), INTERVAL)
    sim.reporters.extend([app.DCDReporter(str(out / "run.dcd"), INTERVAL), state_log,
                          solver_log])
    sim.step(STEPS)
    state_log.close()
    solver_log.close()
    sim.reporters.clear()  # (DCDReporter closes its file when deleted)
    final = sim.context.getState().getTime()
    return {"dir": out, "scene": scene, "dcd": out / "run.dcd", "final_time": final,
            "steps": np.arange(INTERVAL, STEPS + 1, INTERVAL)}


def rows(path):
    lines = path.read_text().splitlines()
    header = [h.strip('"') for h in lines[0].lstrip("#").split(",")]
    return header, [line.split(",") for line in lines[1:]]


# --------------------------------------------------------------------------
# beads have an element and a mass


def test_beads_have_an_element_and_the_system_masses_are_the_bead_mass():
    scene = dimer_scene(bead_mass=3.5 * u.dalton)
    scene.add(builders.rigid_quadrimer(1.0 * u.micrometer), center=(5000.0, 0.0, 5000.0))
    atoms = list(scene.topology.atoms())
    assert [a.element for a in atoms] == [BEAD_ELEMENT] * 6
    assert [a.name for a in atoms] == ["B0", "B1", "B0", "B1", "B2", "B3"]
    assert [r.name for r in scene.topology.residues()] == ["RSD", "RSQ"]
    masses = [scene.system.getParticleMass(i).value_in_unit(u.dalton) for i in range(6)]
    assert masses == [3.5] * 6  # the element does not change the System's masses
    top = mdtraj.Topology.from_openmm(scene.topology)
    assert {a.element.symbol for a in top.atoms} == {BEAD_ELEMENT.symbol}


def test_mdtraj_center_of_mass_is_the_mean_of_the_beads(run):
    top = mdtraj.Topology.from_openmm(run["scene"].topology)
    for traj in (mdtraj.load_dcd(str(run["dcd"]), top=top),
                 analysis.load_dcd(run["dcd"], run["scene"])):
        com = mdtraj.compute_center_of_mass(traj)
        assert np.isfinite(com).all()
        np.testing.assert_allclose(com, traj.xyz.astype(np.float64).mean(axis=1),
                                   rtol=1e-13, atol=1e-9)
        np.testing.assert_allclose(com, analysis.center_of_mass(traj), rtol=1e-13, atol=1e-9)


def test_mdtraj_topology_gives_beads_the_bead_mass(tmp_path):
    scene = dimer_scene(bead_mass=2.5 * u.dalton)
    top = analysis.mdtraj_topology(scene)
    assert [a.element.mass for a in top.atoms] == [2.5, 2.5]
    assert all(a.element.symbol == BEAD_ELEMENT.symbol for a in top.atoms)
    element = pickle.loads(pickle.dumps(top.atom(0).element))
    assert element.mass == 2.5 and element.symbol == BEAD_ELEMENT.symbol
    # an explicit mass; a plain Topology keeps the stand-in's own mass
    assert analysis.mdtraj_topology(scene.topology, bead_mass=7.0).atom(1).element.mass == 7.0
    assert analysis.mdtraj_topology(scene.topology).atom(0).element is \
        mdtraj.element.get_by_symbol(BEAD_ELEMENT.symbol)
    # element-less beads (older topologies) become beads; the caller's Topology is not changed
    old = mdtraj.Topology()
    res = old.add_residue("RSD", old.add_chain())
    for k in range(2):
        old.add_atom(f"B{k}", mdtraj.element.virtual, res)
    new = analysis.mdtraj_topology(old, bead_mass=1.0)
    assert [a.element.mass for a in new.atoms] == [1.0, 1.0]
    assert all(a.element is mdtraj.element.virtual for a in old.atoms)
    traj = mdtraj.Trajectory(np.array([[[0, 0, 0], [3, 0, 0]]], dtype=np.float32), new)
    np.testing.assert_allclose(mdtraj.compute_center_of_mass(traj), [[1.5, 0, 0]])


# --------------------------------------------------------------------------
# DCD times


def test_load_dcd_times_are_step_times_dt_and_quiet(run, capfd):
    steps = run["steps"]
    header = analysis.read_dcd_header(run["dcd"])
    # OpenMM's header: first step = interval, δt in float32 AKMA units (9999999884 ps)
    assert header["first_step"] == INTERVAL and header["interval"] == INTERVAL
    assert header["timestep_float32"] == pytest.approx(DT_PS, rel=2e-8)
    assert header["timestep_float32"] != DT_PS and header["timestep"] == DT_PS

    plain = mdtraj.load_dcd(str(run["dcd"]), top=mdtraj.Topology.from_openmm(
        run["scene"].topology))
    analysis._LIBC.fflush(None)
    assert "dcdplugin" in capfd.readouterr().out  # mdtraj's C reader talks ...
    np.testing.assert_array_equal(plain.time, np.arange(len(steps)))  # ... and counts frames

    traj = analysis.load_dcd(run["dcd"], run["scene"])
    analysis._LIBC.fflush(None)
    captured = capfd.readouterr()
    assert "dcdplugin" not in captured.out + captured.err
    np.testing.assert_array_equal(traj.time, steps * DT_PS)  # ps, exactly step × δt
    seconds = traj.time / analysis.PS_PER_SECOND
    assert seconds.tolist() == [0.02, 0.04, 0.06]
    assert traj.time[-1] + (STEPS - steps[-1]) * DT_PS == run["final_time"].value_in_unit(
        u.picosecond)
    explicit = analysis.load_dcd(run["dcd"], run["scene"], timestep=DT, first_step=0)
    np.testing.assert_array_equal(explicit.time, (steps - INTERVAL) * DT_PS)


@pytest.mark.parametrize("dt_ps", [1e10, 5e9, 1e9, 2.5e10, 1.23e10, 0.002, 1.0, 123456.0])
def test_header_time_step_read_back_exactly(dt_ps):
    stored = np.float32(dt_ps / analysis.AKMA_TIME_PS)  # as openmm.app.DCDFile writes it
    assert analysis._timestep_from_float32(stored) == dt_ps


def test_header_time_step_never_worse_than_float32():
    dt_ps = 1.234567891e10
    stored = np.float32(dt_ps / analysis.AKMA_TIME_PS)
    got = analysis._timestep_from_float32(stored)
    assert np.float32(got / analysis.AKMA_TIME_PS) == stored
    assert got == pytest.approx(dt_ps, rel=1e-7)


# --------------------------------------------------------------------------
# structures: PDB refused when it cannot hold the coordinates, PDBx/mmCIF


def test_pdb_refused_for_micron_coordinates(tmp_path):
    scene = dimer_scene()
    path = tmp_path / "dimer.pdb"
    with pytest.raises(ValueError) as info:
        analysis.save_structure(path, scene)
    message = str(info.value)
    z = scene.positions.value_in_unit(u.nanometer)[:, 2].max()
    assert f"{z:.6g} nm" in message and f"{z / 1000:.6g} µm" in message
    assert "%8.3f" in message and "dimer.cif" in message and "PDBxFile" in message
    assert not path.exists()
    # negative coordinates overflow sooner: -1000 Å needs 9 characters
    with pytest.raises(ValueError, match=r"x = -100 nm = -0.1 µm"):
        analysis.save_structure(path, scene.topology, [[-100.0, 0, 0], [10.0, 0, 0]])
    with pytest.raises(ValueError, match="writes .cif"):
        analysis.save_structure(tmp_path / "dimer.xyz", scene)


def test_pdb_written_when_it_fits(tmp_path):
    scene = builders.Scene(0.5)
    scene.add(builders.rigid_dimer(1.0), center=(999.0, -99.0, 3.0))  # 9990 Å, -990 Å
    path = tmp_path / "small.pdb"
    analysis.save_structure(path, scene)
    pdb = app.PDBFile(str(path))
    np.testing.assert_allclose(pdb.getPositions(asNumpy=True).value_in_unit(u.nanometer),
                               scene.positions.value_in_unit(u.nanometer), atol=1e-4)
    assert [a.element for a in pdb.topology.atoms()] == [BEAD_ELEMENT] * 2
    # an mdtraj Topology and bare nm positions
    analysis.save_structure(tmp_path / "small.cif", analysis.mdtraj_topology(scene),
                            scene.positions.value_in_unit(u.nanometer))
    assert app.PDBxFile(str(tmp_path / "small.cif")).topology.getNumAtoms() == 2


def test_mmcif_round_trip(tmp_path, run):
    scene = run["scene"]
    path = tmp_path / "dimer.cif"
    analysis.save_structure(path, scene)
    cif = app.PDBxFile(str(path))
    np.testing.assert_allclose(cif.getPositions(asNumpy=True).value_in_unit(u.nanometer),
                               scene.positions.value_in_unit(u.nanometer), atol=1e-5)
    assert [a.element for a in cif.topology.atoms()] == [BEAD_ELEMENT] * 2
    assert [a.name for a in cif.topology.atoms()] == ["B0", "B1"]
    assert [r.name for r in cif.topology.residues()] == ["RSD"]
    # mdtraj reads the file alone, masses included
    traj = mdtraj.load(str(path))
    np.testing.assert_allclose(mdtraj.compute_center_of_mass(traj)[0],
                               scene.positions.value_in_unit(u.nanometer).mean(axis=0),
                               rtol=1e-6)
    # ... and as the topology of the DCD
    times = analysis.load_dcd(run["dcd"], str(path)).time
    np.testing.assert_array_equal(times, run["steps"] * DT_PS)


# --------------------------------------------------------------------------
# reporters in seconds


def test_colloid_data_reporter_header_units_and_exact_times(run):
    header, data = rows(run["dir"] / "state.csv")
    assert header == ["Progress (%)", "Step", "Time (s)", "Potential Energy (kJ/mole)",
                      "Speed (simulated s per wall-clock hour)", "Elapsed Wall Time (s)",
                      "Wall Time Remaining"]
    assert [int(r[1]) for r in data] == run["steps"].tolist()
    assert [r[2] for r in data] == ["0.02", "0.04", "0.06"]  # printed exactly
    assert [r[0] for r in data] == ["28.6%", "57.1%", "85.7%"]
    assert all(math.isfinite(float(r[3])) for r in data)
    assert data[0][4] == "--" and float(data[-1][4]) > 0.0


def test_hshake_reporter_keeps_its_columns_and_adds_seconds(run):
    header, data = rows(run["dir"] / "solver.csv")
    assert header == ["Step", "Time (ps)", "Iterations", "Mean iterations",
                      "Mobility products", "Max relative residual", "Worst constraint",
                      "Step wall time (s)", "Sub-steps", "Step size (ps)", "Time (s)"]
    assert [float(r[1]) for r in data] == (run["steps"] * DT_PS).tolist()
    assert [r[-1] for r in data] == ["0.02", "0.04", "0.06"]


def test_exact_time_follows_the_context_when_the_step_varies(tmp_path):
    scene = dimer_scene()
    sim = simulation(scene)
    sim.step(STEPS)
    assert sim.context.getState().getTime().value_in_unit(u.second) != 0.07
    assert exact_time(sim) == 0.07
    sim.integrator.setStepSize(2 * DT)  # n δt is no longer the time: the Context's is
    sim.step(1)
    assert exact_time(sim) == pytest.approx(0.09, rel=1e-15)
    variable = simulation(dimer_scene(), VariableHSHAKEIntegrator(
        1e-3, RPY(0.5 * u.micrometer, WATER)))
    variable.step(2)
    t = variable.context.getState().getTime().value_in_unit(u.picosecond)
    assert exact_time(variable) == t / 1e12


def test_colloid_data_reporter_options(tmp_path):
    with pytest.raises(ValueError, match="totalSteps"):
        ColloidDataReporter(str(tmp_path / "x.csv"), 1, progress=True)
    with pytest.raises(TypeError):
        ColloidDataReporter(str(tmp_path / "x.csv"), 1, temperature=True)
    sim = simulation(dimer_scene())
    path = tmp_path / "log.txt"
    rep = ColloidDataReporter(str(path), 3, time=True, step=True, separator="\t", append=True)
    sim.reporters.append(rep)
    sim.step(3)
    rep.close()
    assert path.read_text() == "3\t0.03\n"  # appended: no header
