"""VariableHSHAKEIntegrator: error-controlled steps, OpenMM's variable-step interface.

References: exact solutions of overdamped motion (a constant force: uniform
motion; a harmonic well: x0·exp(−μkt)), the README scene's analytic rest gap
λ_D ln(B/(λ_D F)) of a double-layer wall, and bit-for-bit equality of a
continued run with the run restored from a checkpoint.
"""

import copy
import math
import pickle

import numpy as np
import openmm as mm
import openmm.app as app
import openmm.unit as u
import pytest

from helpers import one_bead_context
from openmm_hshake import RPYWall, VariableHSHAKEIntegrator, builders, restore_integrator
from openmm_hshake.hydro import FreeDraining

A, ETA = 500.0, 1e-3 * u.pascal * u.second  # radius in nm
F_S = 5.1313e-15 * u.newton


def one_bead(expression, parameters, integrator, x0=(0.0, 0.0, 0.0)):
    return one_bead_context(expression, integrator, x0, **parameters)


def position(context):
    return np.asarray(context.getState(getPositions=True).getPositions(asNumpy=True)
                      .value_in_unit(u.nanometer))


def test_constant_force_is_exact_and_steps_grow_to_the_maximum():
    mobility = FreeDraining(A * u.nanometer, ETA)
    f = (F_S * u.AVOGADRO_CONSTANT_NA).value_in_unit(u.kilojoule_per_mole / u.nanometer)
    integ = VariableHSHAKEIntegrator(1e-3, mobility, max_step_size=0.05 * u.second)
    context = one_bead("-f*x", {"f": f}, integ)
    integ.stepTo(1.3 * u.second)
    t = context.getState().getTime()
    assert t.value_in_unit(u.picosecond) == 1.3e12  # exactly, the last step trimmed
    # uniform motion at the Stokes speed: Heun is exact for it
    speed = mobility.stokes_mobility * f  # nm/ps
    np.testing.assert_allclose(position(context)[0], [speed * 1.3e12, 0, 0], rtol=1e-12)
    assert integ.getMaximumStepSize().value_in_unit(u.second) == pytest.approx(0.05, rel=1e-15)
    assert integ.getStepSize().value_in_unit(u.second) <= 0.05 * (1 + 1e-15)
    assert integ.statistics.max_timestep_ps == pytest.approx(0.05e12, rel=1e-12)


@pytest.mark.parametrize("scheme", ["heun_euler", "bogacki_shampine"])
def test_harmonic_well_error_follows_the_tolerance(scheme):
    mobility = FreeDraining(A * u.nanometer, ETA)
    k = 1e-6  # kJ/mol/nm²
    rate = mobility.stokes_mobility * k  # 1/ps
    x0 = np.array([400.0, -300.0, 200.0])
    errors = []
    for tol in (1e-3, 1e-5):
        integ = VariableHSHAKEIntegrator(tol, mobility, scheme=scheme)
        context = one_bead("0.5*k*(x^2+y^2+z^2)", {"k": k}, integ, x0)
        t_end = 3.0 / rate
        integ.stepTo(t_end * u.picosecond)
        exact = x0 * math.exp(-rate * t_end)
        errors.append(np.abs(position(context)[0] - exact).max())
        # the global error is a modest multiple of the local tolerance
        assert errors[-1] < 20 * tol * A
    assert errors[1] < 0.05 * errors[0]


def readme_scene(height=2.0):
    scene = builders.Scene(bead_radius=0.5 * u.micrometer)
    scene.add(builders.rigid_dimer(1.0 * u.micrometer), center=(0, 0, height) * u.micrometer,
              orientation=builders.orientation_from_axis_angle(90 * u.degree))
    scene.add_gravity(F_S)
    scene.add_double_layer_wall(0 * u.micrometer, 2500 * u.kilojoule_per_mole,
                                20 * u.nanometer)
    return scene


def test_readme_scene_lands_without_bouncing():
    scene = readme_scene()
    mobility = RPYWall(0.5 * u.micrometer, ETA, wall_z=0 * u.micrometer)
    integ = VariableHSHAKEIntegrator(1e-3, mobility)
    sim = app.Simulation(scene.topology, scene.system, integ,
                         mm.Platform.getPlatformByName("Reference"))
    sim.context.setPositions(scene.positions)
    heights = []
    for t in np.arange(0.5, 25.01, 0.5):
        integ.stepTo(t * u.second)
        heights.append(position(sim.context)[:, 2].min())
    heights = np.array(heights)
    # it only ever goes down (to the jitter of the error tolerance at rest): no bounce
    assert np.all(np.diff(heights) <= 1e-4 * A)
    weight = (F_S * u.AVOGADRO_CONSTANT_NA).value_in_unit(u.kilojoule_per_mole / u.nanometer)
    rest_gap = 20.0 * math.log(2500.0 / (20.0 * weight))  # λ_D ln(B/(λ_D F))
    assert heights[-1] - A == pytest.approx(rest_gap, rel=0.02)
    assert integ.statistics.n_steps < 400


def test_checkpoint_continues_bit_for_bit_and_xml_restores_the_class():
    scene = readme_scene(1.0)
    mobility = RPYWall(0.5 * u.micrometer, ETA, wall_z=0 * u.micrometer)
    integ = VariableHSHAKEIntegrator(1e-4, mobility, max_step_size=0.2 * u.second)
    context = mm.Context(scene.system, integ, mm.Platform.getPlatformByName("Reference"))
    context.setPositions(scene.positions)
    integ.step(7)
    checkpoint = context.createCheckpoint()
    integ.step(5)
    expected, t_expected = position(context), context.getState().getTime()
    context.loadCheckpoint(checkpoint)
    integ.step(5)
    np.testing.assert_array_equal(position(context), expected)
    assert context.getState().getTime() == t_expected
    # XML round trip: the same kind of integrator, with its tolerance and bounds
    plain = mm.XmlSerializer.deserialize(mm.XmlSerializer.serialize(integ))
    restored = restore_integrator(plain)
    assert isinstance(restored, VariableHSHAKEIntegrator)
    assert restored.getErrorTolerance() == 1e-4
    assert restored.getMaximumStepSize().value_in_unit(u.second) == pytest.approx(0.2, rel=1e-15)
    assert restored.getGlobalVariableByName("hshake_next_step") == \
        integ.getGlobalVariableByName("hshake_next_step")
    for clone in (copy.deepcopy(integ), pickle.loads(pickle.dumps(integ))):
        assert isinstance(clone, VariableHSHAKEIntegrator)
        assert clone.getErrorTolerance() == 1e-4 and clone.scheme == "heun_euler"


def test_bad_arguments_are_refused():
    mobility = FreeDraining(A * u.nanometer, ETA)
    with pytest.raises(ValueError, match="embedded"):
        VariableHSHAKEIntegrator(1e-3, mobility, scheme="euler")
    with pytest.raises(ValueError, match="error_tolerance"):
        VariableHSHAKEIntegrator(0.0, mobility)
    integ = VariableHSHAKEIntegrator(1e-3, mobility)
    with pytest.raises(ValueError, match="maximum step size"):
        integ.setMaximumStepSize(-1.0)
    integ.setMaximumStepSize(None)
    assert math.isinf(integ.getMaximumStepSize().value_in_unit(u.picosecond))


def test_reporters_see_the_variable_steps(tmp_path):
    from openmm_hshake import HSHAKEReporter

    scene = readme_scene(1.0)
    mobility = RPYWall(0.5 * u.micrometer, ETA, wall_z=0 * u.micrometer)
    integ = VariableHSHAKEIntegrator(1e-3, mobility)
    sim = app.Simulation(scene.topology, scene.system, integ,
                         mm.Platform.getPlatformByName("Reference"))
    sim.context.setPositions(scene.positions)
    sim.reporters.append(HSHAKEReporter(str(tmp_path / "solver.csv"), 2))
    sim.reporters.append(app.DCDReporter(str(tmp_path / "run.dcd"), 2))
    sim.step(10)
    del sim.reporters[:]
    rows = (tmp_path / "solver.csv").read_text().splitlines()
    header = rows[0].lstrip("#").split(",")
    sizes = [float(r.split(",")[header.index('"Step size (ps)"')]) for r in rows[1:]]
    times = [float(r.split(",")[header.index('"Time (ps)"')]) for r in rows[1:]]
    assert len(rows) == 6 and len(set(sizes)) > 1  # the steps vary
    assert times[-1] == pytest.approx(
        sim.context.getState().getTime().value_in_unit(u.picosecond), rel=1e-12)
    assert (tmp_path / "run.dcd").stat().st_size > 0
