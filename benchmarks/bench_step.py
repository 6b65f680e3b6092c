"""Cost of one HSHAKEIntegrator step inside OpenMM, and what it is made of.

For the chain32 scene (Sec. IV C) and for 100 rigid quadrimers above a wall it
prints the median step time (solvers hshake, newton, particle_newton) with and
without the constraints (the same beads
and forces, constraints removed), their ratio (the constraint overhead), and
the share of the step spent in the OpenMM round trip (getState for forces and
positions, setPositions, time and step-count updates).

    python benchmarks/bench_step.py
"""


import numpy as np
import openmm
import openmm.app as app
import openmm.unit as u

from common import Benchmark, machine_info, make_parser

from openmm_hshake import HSHAKEIntegrator, RPYWall, builders, scenes
from openmm_hshake.constraints import CARRIER_FORCE_GROUP


def quadrimer_suspension(n_particles=100, seed=0):
    rng = np.random.default_rng(seed)
    rsq = builders.rigid_quadrimer(scenes.DIAMETER)
    scene = builders.Scene(rsq.bead_radius)
    d = scenes.DIAMETER.value_in_unit(u.nanometer)
    side = int(np.ceil(np.sqrt(n_particles)))
    for k in range(n_particles):
        cx, cy = (k % side) * 4.0 * d, (k // side) * 4.0 * d
        q = rng.uniform(0, np.pi)
        scene.add(rsq, center=(cx, cy, 2.5 * d), orientation=q)
    scene.add_gravity(scenes.SEDIMENTATION_FORCE)
    scene.add_wall_repulsion(0.0, 10.0 * scenes.TEMPERATURE, 0.05 * scenes.DIAMETER)
    mobility = RPYWall(0.5 * scenes.DIAMETER, scenes.VISCOSITY)
    return scene, mobility, 0.01 * u.second


def chain32_scene():
    setup = scenes.chain32()
    return setup.scene, setup.mobility, setup.timestep


def strip_constraints(system):
    """A copy of ``system`` without distance constraints and carriers."""
    copy = openmm.XmlSerializer.deserialize(openmm.XmlSerializer.serialize(system))
    for k in reversed(range(copy.getNumConstraints())):
        copy.removeConstraint(k)
    for k in reversed(range(copy.getNumForces())):
        if copy.getForce(k).getForceGroup() == CARRIER_FORCE_GROUP:
            copy.removeForce(k)
    return copy


def make_sim(system, scene, mobility, dt, solver):
    integ = HSHAKEIntegrator(dt, mobility, solver=solver, tolerance=1e-6)
    sim = app.Simulation(scene.topology, system, integ, openmm.Platform.getPlatformByName("CPU"))
    sim.context.setPositions(scene.positions)
    sim.step(2)  # bind, compile
    return sim


def round_trip(sim):
    ctx = sim.context
    groups = sim.integrator._scene["groups"]
    st = ctx.getState(getPositions=True, getForces=True, groups=groups)
    x = st.getPositions(asNumpy=True).value_in_unit(u.nanometer)
    st.getForces(asNumpy=True)
    ctx.setPositions(x)
    ctx.setTime(st.getTime())
    ctx.setStepCount(ctx.getStepCount())


def main():
    parser = make_parser(__doc__.splitlines()[0])
    parser.set_defaults(repeat=5)
    args = parser.parse_args()
    bench = Benchmark(warmup=1, repeat=args.repeat)
    bench.note(f"machine: {machine_info()}")
    steps = 20
    for name, build in (("chain32", chain32_scene), ("100 quadrimers near wall",
                                                      quadrimer_suspension)):
        scene, mobility, dt = build()
        times = {}
        for solver in ("hshake", "newton", "particle_newton"):
            sim = make_sim(scene.system, scene, mobility, dt, solver)
            res = bench.run(f"{name} {solver} ({steps} steps)", lambda: sim.step(steps),
                            solver=solver)
            times[solver] = res["median_ms"] / steps
            stats = sim.integrator.statistics
            bench.note(f"    {times[solver]:.3f} ms/step, mean iterations "
                       f"{stats.mean_iterations:.1f}, mean products "
                       f"{stats.mean_mobility_products:.1f}")
        free = make_sim(strip_constraints(scene.system), scene, mobility, dt, "hshake")
        res = bench.run(f"{name} without constraints ({steps} steps)",
                        lambda: free.step(steps), solver="none")
        t_free = res["median_ms"] / steps
        trip = bench.run(f"{name} OpenMM round trip", lambda: round_trip(free))
        bench.note(f"    constraint overhead: hshake {times['hshake'] / t_free:.2f}x, newton "
                   f"{times['newton'] / t_free:.2f}x, particle_newton "
                   f"{times['particle_newton'] / t_free:.2f}x (target <= 1.5); OpenMM round trip "
                   f"{trip['median_ms']:.3f} ms = {trip['median_ms'] / t_free:.0%} of an "
                   f"unconstrained step, {trip['median_ms'] / times['hshake']:.0%} of an "
                   f"hshake step")


if __name__ == "__main__":
    main()
