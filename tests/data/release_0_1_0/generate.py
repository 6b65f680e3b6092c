"""Write the files of release 0.1.0 that ``tests/unit/test_compatibility.py`` restores.

Run once with openmm-hshake 0.1.0 installed (it was, for the files kept
here: commit a70a58a, OpenMM 8.6.1, Reference platform):

    python3 tests/data/release_0_1_0/generate.py

For each case it writes the System, the integrator and a State (all
``XmlSerializer`` XML), a binary checkpoint of the Reference platform, and
``continued.npz``: the positions after ``STEPS`` further steps taken by the
0.1.0 integrator from that State, which the new release must reproduce.
The cases span every mobility model, scheme, solver and platform code that
0.1.0 serialised, and the optional settings (step halving, energy check,
run-time constraints).
"""

import json
from pathlib import Path

import numpy as np
import openmm
import openmm.unit as u

import openmm_hshake as oh
from openmm_hshake import builders
from openmm_hshake.constraints import DistanceConstraint

HERE = Path(__file__).parent
STEPS = 5
D = 1.0 * u.micrometer
A = 0.5 * u.micrometer
ETA = 1e-3 * u.pascal * u.second
FS = 5.1313e-15 * u.newton


def dimers(n=2, height=3.0):
    scene = builders.Scene(A)
    for k in range(n):
        scene.add(builders.rigid_dimer(D), center=(2500.0 * k, 0.0, height * 1000.0),
                  orientation=(110 + 20 * k) * u.degree)
    scene.add_gravity(FS)
    scene.add_wall_repulsion(0.0, 25 * u.kilojoule_per_mole, 0.1 * u.micrometer)
    return scene


def quadrimer_and_chain():
    scene = builders.Scene(A)
    scene.add(builders.rigid_quadrimer(D), center=(0.0, 0.0, 4000.0), orientation=40 * u.degree)
    scene.add(builders.chain(5, D, 1.1 * D, shape="random", seed=3), center=(4000.0, 0.0, 4000.0))
    scene.add_gravity(FS, direction=(0.3, 0.0, -1.0))
    scene.add_wall_repulsion(0.0, 25 * u.kilojoule_per_mole, 0.1 * u.micrometer)
    return scene


def spheres():
    scene = builders.Scene(A)
    for k, p in enumerate([(0, 0, 3000), (1200, 0, 3000), (0, 1300, 3500), (2600, 200, 3000)]):
        scene.add(builders.sphere(D), center=p)
    scene.add_gravity(FS)
    return scene


CASES = {
    "rpy_wall_euler_hshake": dict(
        scene=dimers, mobility=lambda: oh.RPYWall(A, ETA, wall_z=0 * u.micrometer),
        kw=dict(timestep=0.01 * u.second, scheme="euler", solver="hshake", tolerance=1e-8)),
    "rpy_rk4proj_newton_ref": dict(
        scene=quadrimer_and_chain, mobility=lambda: oh.RPY(A, ETA),
        kw=dict(timestep=0.005 * u.second, scheme="rk4_projected", solver="newton",
                tolerance=1e-10, platform="reference")),
    "free_rk4_shake_star_cpu": dict(
        scene=quadrimer_and_chain, mobility=lambda: oh.FreeDraining(A, ETA),
        kw=dict(timestep=0.005 * u.second, scheme="rk4", solver="shake_star", tolerance=1e-9,
                platform="cpu", max_iterations=5000)),
    "rpy_wall_coupled_halving_energy": dict(
        scene=quadrimer_and_chain, mobility=lambda: oh.RPYWall(A, ETA, wall_z=0 * u.micrometer),
        kw=dict(timestep=0.01 * u.second, scheme="euler", solver="coupled", tolerance=1e-9,
                step_halving=3, energy_tolerance=1e-3 * u.kilojoule_per_mole)),
    "rpy_direct_correction": dict(
        scene=dimers, mobility=lambda: oh.RPY(A, ETA),
        kw=dict(timestep=0.01 * u.second, scheme="euler", solver="direct_correction",
                tolerance=1e-8)),
    "rpy_wall_direct": dict(
        scene=dimers, mobility=lambda: oh.RPYWall(A, ETA, wall_z=0 * u.micrometer),
        kw=dict(timestep=0.01 * u.second, scheme="rk4", solver="direct", tolerance=1e-8)),
    "lub_wall_particle_newton": dict(
        scene=lambda: dimers(2, height=1.6),
        mobility=lambda: oh.LubricatedRPYWall(A, ETA, wall_z=0 * u.micrometer),
        kw=dict(timestep=0.01 * u.second, scheme="euler", solver="particle_newton",
                tolerance=1e-8)),
    "lub_rpy_nostresslet_hshake": dict(
        scene=dimers, mobility=lambda: oh.LubricatedRPY(A, ETA, stresslets=False,
                                                        pair_cutoff=2.5),
        kw=dict(timestep=0.01 * u.second, scheme="euler", solver="hshake", tolerance=1e-8)),
    "runtime_constraints": dict(
        scene=spheres, mobility=lambda: oh.RPY(A, ETA),
        kw=dict(timestep=0.01 * u.second, scheme="euler", solver="hshake", tolerance=1e-8,
                runtime_constraints=True),
        runtime=[DistanceConstraint(0, 1, 1200.0), DistanceConstraint(1, 3, 1403.56688476182)]),
}


def make_context(system, integrator):
    return openmm.Context(system, integrator, openmm.Platform.getPlatformByName("Reference"))


def main():
    meta = {"openmm_hshake": oh.__version__, "openmm": openmm.__version__, "steps": STEPS,
            "cases": {}}
    for name, case in CASES.items():
        out = HERE / name
        out.mkdir(exist_ok=True)
        scene = case["scene"]()
        integrator = oh.HSHAKEIntegrator(mobility=case["mobility"](), **case["kw"])
        context = make_context(scene.system, integrator)
        context.setPositions(scene.positions)
        integrator.bind(context)
        if "runtime" in case:
            x = context.getState(getPositions=True).getPositions(asNumpy=True)
            x = x.value_in_unit(u.nanometer)
            runtime = []
            for c in case["runtime"]:
                i, j = c.particles
                runtime.append(DistanceConstraint(i, j, float(np.linalg.norm(x[i] - x[j]))))
            integrator.add_constraints(runtime)
        integrator.step(3)
        (out / "system.xml").write_text(openmm.XmlSerializer.serialize(scene.system))
        (out / "integrator.xml").write_text(openmm.XmlSerializer.serialize(integrator))
        state = context.getState(getPositions=True, getParameters=True,
                                 getIntegratorParameters=True)
        (out / "state.xml").write_text(openmm.XmlSerializer.serialize(state))
        (out / "checkpoint.chk").write_bytes(context.createCheckpoint())
        integrator.step(STEPS)
        x = context.getState(getPositions=True).getPositions(asNumpy=True)
        np.savez(out / "continued.npz", positions=np.asarray(x.value_in_unit(u.nanometer)),
                 time_ps=context.getState().getTime().value_in_unit(u.picosecond),
                 step=context.getStepCount())
        meta["cases"][name] = {"solver": case["kw"]["solver"], "scheme": case["kw"]["scheme"],
                               "model": integrator.mobility.model}
        print(name, "ok")
    (HERE / "release.json").write_text(json.dumps(meta, indent=1) + "\n")


if __name__ == "__main__":
    main()
