#!/usr/bin/env python3
"""A rigid dimer sedimenting next to a tilted no-slip wall (Kutteh 2004, Sec. IV B).

A teaching example: a plain OpenMM script, with openmm-hshake supplying the
particle builder, the hydrodynamic mobility and the integrator.

The physical picture
--------------------
Two spheres of diameter D = 1 µm, held at a centre distance d = 1.001 D by
one rigid distance constraint (the paper's "RSD"), sink through water
(viscosity η = 1e-3 Pa·s) under gravity (F_s = 5.1313e-15 N per sphere, net
of buoyancy).  A glass wall lies below them.  The wall is tilted by a small
angle J relative to gravity, so gravity has a component along the wall and
the dimer glides sideways as it sinks.  Depending on J the dimer leaves the
wall, glides at a steady height, or hits the wall.

In the simulation the wall stays the plane z = 0 (fluid above it) and gravity
is tilted instead: J is the angle between gravity and the wall plane, so
gravity points along (−cos J, 0, −sin J): "downhill" is −x and only sin J of
it pushes the dimer towards the wall.

Lengths are scaled by a, the major semi-axis of the dimer, a = (d + D)/2 ≈ D.
The dimer starts with its centre of mass at Z/a = 10.36 and its axis at
Q = 135° from the wall normal +z (tilted towards +x, uphill).

Units
-----
OpenMM works in MD units: nanometres (nm), picoseconds (ps) and kJ/mol.  We
give every physical value as an ``openmm.unit`` Quantity (µm, s, Pa·s, N)
and openmm-hshake converts it:

* 1 µm = 1000 nm and 1 s = 1e12 ps, so the time step δt = 0.01 s is 1e10 ps
  inside OpenMM.  OpenMM's ``StateDataReporter`` would print "Time (ps)" as
  1e11 and its speed in ns/day; openmm-hshake's ``ColloidDataReporter``, the
  same reporter in seconds, writes the log here;
* a force in newtons is per particle and is multiplied by Avogadro's number
  to become kJ/mol/nm (OpenMM's energies are molar).

Run it
------
    python examples/sedimenting_dimer_wall.py --steps 3000 --tilt 4 --output out/dimer

It writes, into the output folder:

* ``dimer.dcd``: the trajectory (OpenMM's DCDReporter; DCD stores Å);
* ``dimer.cif``: the topology and the starting positions (PDBx/mmCIF, since
  a PDB file's fixed-width columns cannot hold coordinates of 10⁵ Å:
  ``analysis.save_structure`` refuses a ``.pdb`` name for them);
* ``state.csv``: the ColloidDataReporter log (step, time in s, energy);
* ``solver.csv``: HSHAKE's per-step diagnostics (iterations, residual).

At the end it reads the trajectory back with ``analysis.load_dcd``, which
gives mdtraj the frames' real times (``mdtraj.load_dcd`` alone numbers them
0, 1, 2, …) and the beads a mass (so ``mdtraj.compute_center_of_mass``
works).  ``examples/dimer_wall_analysis.ipynb`` runs the same scene itself,
longer, and tells its story (the glide, the tilt sweep, the landing).
"""

import argparse
import math
import sys
from pathlib import Path

import mdtraj
import numpy as np
import openmm
import openmm.app as app
import openmm.unit as u

import openmm_hshake
from openmm_hshake import HSHAKEIntegrator, RPYWall, analysis, builders
from openmm_hshake.openmm import ColloidDataReporter

# --------------------------------------------------------------------------
# The paper's physical parameters, with their units spelled out.

DIAMETER = 1.0 * u.micrometer                  # sphere diameter D
VISCOSITY = 1.0e-3 * u.pascal * u.second       # water, η
GRAVITY = 5.1313e-15 * u.newton                # sedimentation force F_s per sphere
TIMESTEP = 0.01 * u.second                     # δt of Sec. IV B
START_HEIGHT = 10.36                           # Z/a of the centre of mass at t = 0
START_ANGLE = 135.0 * u.degree                 # axis angle Q at t = 0
TOLERANCE = 1e-6                               # relative constraint tolerance χ

# A short-ranged repulsive wall: without lubrication forces (the RPY mobility
# does not have them) nothing else stops a bead from crossing z = 0.  It acts
# only when a sphere's surface comes within 0.05 D of the wall.
WALL_STRENGTH = 10.0 * 300.0 * u.kelvin        # ε = 10 k_B T at 300 K
WALL_RANGE = 0.05 * DIAMETER                   # ρ, the gap below which it pushes


def parse_args(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=3000,
                        help="number of time steps of 0.01 s (default 3000, i.e. 30 s)")
    parser.add_argument("--tilt", type=float, default=4.0,
                        help="wall tilt J relative to gravity, in degrees (default 4)")
    parser.add_argument("--output", default="dimer_wall_output",
                        help="output folder (created if missing)")
    parser.add_argument("--report-interval", type=int, default=10,
                        help="steps between trajectory frames and log lines (default 10)")
    args = parser.parse_args(argv)
    if args.steps < 1:
        parser.error("--steps must be at least 1")
    if args.report_interval < 1:
        parser.error("--report-interval must be at least 1")
    return args


def build_scene(tilt):
    """The OpenMM System, Topology and positions of one dimer above the wall."""
    # The particle template: two beads on the local z axis, bead 0 below
    # bead 1, joined by the distance constraint d = 1.001 D.
    dimer = builders.rigid_dimer(DIAMETER)
    a = dimer.analytical_properties["major_semi_axis"]        # a Quantity in nm

    # A Scene collects the System (particles, constraints, forces), the
    # Topology and the positions.  add() rotates the template by the axis
    # angle Q (about the y axis) and puts its centre of mass at `center`.
    scene = builders.Scene(dimer.bead_radius)
    z0 = START_HEIGHT * a.value_in_unit(u.nanometer)
    indices = scene.add(dimer, center=(0.0, 0.0, z0) * u.nanometer,
                        orientation=START_ANGLE, name="dimer")

    # Gravity on every sphere, tilted by J in the x-z plane.
    scene.add_gravity(GRAVITY, direction=builders.tilted_gravity_direction(tilt))
    # The repulsive wall at z = 0 (measured from each sphere's surface).
    scene.add_wall_repulsion(0.0 * u.nanometer, WALL_STRENGTH, WALL_RANGE)
    return scene, indices, a


def height_and_angle(positions_nm, indices, a):
    """Z/a of the centre of mass and the axis angle Q in degrees."""
    x = np.asarray(positions_nm, dtype=float)[None]          # one frame
    z = analysis.center_of_mass(x, indices)[0, 2]
    q = analysis.orientation_angle(x, indices)[0]
    return z / a.value_in_unit(u.nanometer), math.degrees(q)


def main(argv=None):
    args = parse_args(argv)
    out = Path(args.output)
    out.mkdir(parents=True, exist_ok=True)
    tilt = args.tilt * u.degree

    scene, indices, a = build_scene(tilt)

    # The hydrodynamics: Rotne-Prager-Blake mobility of spheres of radius
    # D/2 above a no-slip wall at z = 0.
    mobility = RPYWall(0.5 * DIAMETER, VISCOSITY, wall_z=0.0 * u.micrometer)

    # Overdamped dynamics: dx = M·F δt (Euler), then HSHAKE restores the
    # constraint in the mobility metric, so the dimer moves as a rigid body.
    integrator = HSHAKEIntegrator(TIMESTEP, mobility, scheme="euler", solver="hshake",
                                  tolerance=TOLERANCE)

    # OpenMM's CPU platform computes the forces (gravity and the wall).
    platform = openmm.Platform.getPlatformByName("CPU")
    simulation = app.Simulation(scene.topology, scene.system, integrator, platform)
    simulation.context.setPositions(scene.positions)

    # The topology (and starting coordinates) as mmCIF, for mdtraj and viewers.
    analysis.save_structure(out / "dimer.cif", scene)

    every = args.report_interval
    dcd = app.DCDReporter(str(out / "dimer.dcd"), every)
    # OpenMM's StateDataReporter, in seconds: "Time (s)" is step × δt exactly.
    state_log = ColloidDataReporter(str(out / "state.csv"), every, step=True, time=True,
                                    potentialEnergy=True)
    solver_log = openmm_hshake.HSHAKEReporter(str(out / "solver.csv"), every)
    simulation.reporters.extend([dcd, state_log, solver_log])

    z_start, q_start = height_and_angle(scene.positions.value_in_unit(u.nanometer),
                                        indices, a)
    print(f"J = {args.tilt:g}°, start: Z/a = {z_start:.4f}, Q = {q_start:.2f}°")

    simulation.step(args.steps)

    # Close the files before anybody reads them.  OpenMM's DCDReporter has no
    # close() method: it closes its file when it is deleted, so drop every
    # reference to it.
    solver_log.close()
    state_log.close()
    simulation.reporters.clear()
    del dcd, state_log, solver_log

    state = simulation.context.getState(getPositions=True)
    z_end, q_end = height_and_angle(state.getPositions(asNumpy=True)
                                    .value_in_unit(u.nanometer), indices, a)
    seconds = state.getTime().value_in_unit(u.picosecond) / analysis.PS_PER_SECOND
    print(f"after {args.steps} steps ({seconds:g} s): Z/a = {z_end:.4f}, Q = {q_end:.2f}°")

    # The trajectory, read back for analysis: an mdtraj Trajectory whose
    # times are right (in ps, as mdtraj keeps them) and whose beads have the
    # scene's bead mass.
    traj = analysis.load_dcd(out / "dimer.dcd", scene, timestep=TIMESTEP)
    times = traj.time / analysis.PS_PER_SECOND                # ps -> s
    z_traj = mdtraj.compute_center_of_mass(traj)[:, 2] / a.value_in_unit(u.nanometer)
    print(f"dimer.dcd: {traj.n_frames} frames at t = {times[0]:g} s ... {times[-1]:g} s, "
          f"Z/a from {z_traj[0]:.4f} to {z_traj[-1]:.4f}")
    stats = integrator.statistics
    print(f"HSHAKE: {stats.mean_iterations:.2f} iterations per step, "
          f"largest relative residual {stats.max_residual:.2e}")
    print(f"output in {out}/")
    return 0


if __name__ == "__main__":
    sys.exit(main())
