"""A new user's mistakes: a named error or warning, lengths in nm and µm, the state kept.

Each case is a mistake a user makes with their own scene (a radius in the
wrong unit, positions off the constraints, a bead inside the wall, bare
floats taken for seconds); the reference is the scene's own numbers, which
the message must repeat, and the Context, which must be as it was.
"""

import math
import re
import warnings

import numpy as np
import openmm as mm
import openmm.unit as u
import pytest

from openmm_hshake import (RPY, HSHAKEIntegrator, RPYWall, builders)
from openmm_hshake.errors import (ConstraintViolationError, RadiusMismatchError,
                                  TimestepWarning, UnitsWarning, WallOverlapWarning,
                                  WallPenetrationError)
from helpers import one_bead_context
from openmm_hshake.hydro import FreeDraining

ETA = 1e-3 * u.pascal * u.second
F_S = 5.1313e-15 * u.newton
RADIUS = 0.5 * u.micrometer


def dimer_scene(center=(0.0, 0.0, 5.0), angle=90.0):
    scene = builders.Scene(bead_radius=RADIUS)
    scene.add(builders.rigid_dimer(1.0 * u.micrometer), center=center * u.micrometer,
              orientation=builders.orientation_from_axis_angle(angle * u.degree))
    scene.add_gravity(F_S)
    return scene


def state(context):
    s = context.getState(getPositions=True)
    return (np.asarray(s.getPositions(asNumpy=True).value_in_unit(u.nanometer)),
            s.getTime().value_in_unit(u.picosecond), context.getStepCount())


def assert_same(after, before):
    np.testing.assert_array_equal(after[0], before[0])
    assert after[1:] == before[1:]


def make_context(scene, integrator, positions=None):
    context = mm.Context(scene.system, integrator, mm.Platform.getPlatformByName("Reference"))
    context.setPositions(scene.positions if positions is None else positions)
    return context


def test_mobility_radius_that_differs_from_the_scene_raises_naming_both():
    scene = dimer_scene()
    # the user meant 0.5 µm but passed a bare float, which is nm
    integ = HSHAKEIntegrator(0.01 * u.second, RPY(0.5, ETA))
    context = make_context(scene, integ)
    before = state(context)
    with pytest.raises(RadiusMismatchError) as err:
        integ.step(1)
    message = str(err.value)
    assert "0.5 nm (0.0005 µm)" in message and "500 nm (0.5 µm)" in message
    assert err.value.mobility_radius == 0.5 and err.value.system_radius == 500.0
    assert_same(state(context), before)


def test_positions_off_a_constraint_raise_naming_it_and_apply_constraints_fixes_them():
    scene = dimer_scene()
    x = np.asarray(scene.positions.value_in_unit(u.nanometer)).copy()
    target = np.linalg.norm(x[1] - x[0])
    x[1] += 0.05 * (x[1] - x[0])  # the bond 5 % too long
    integ = HSHAKEIntegrator(0.01 * u.second, RPY(RADIUS, ETA))
    context = make_context(scene, integ, x)
    before = state(context)
    with pytest.raises(ConstraintViolationError) as err:
        integ.step(1)
    e = err.value
    assert e.constraint_index == 0 and e.particle_indices == (0, 1)
    assert e.target == pytest.approx(target) and e.value == pytest.approx(1.05 * target)
    assert "distance 0-1" in str(e) and "µm" in str(e) and "apply_constraints" in str(e)
    assert_same(state(context), before)
    # projecting on purpose, then stepping, works; the bond has its length again
    result = integ.apply_constraints()
    assert result.success
    integ.step(2)
    x1 = state(context)[0]
    assert np.linalg.norm(x1[1] - x1[0]) == pytest.approx(target, rel=1e-6)


def test_small_rounding_of_positions_is_not_a_violation():
    scene = dimer_scene(center=(40.0, -30.0, 20.0))
    x = np.asarray(scene.positions.value_in_unit(u.nanometer)).astype(np.float32)
    integ = HSHAKEIntegrator(0.01 * u.second, RPY(RADIUS, ETA))
    context = make_context(scene, integ, x.astype(np.float64))  # as if read from a DCD
    integ.step(1)
    assert context.getStepCount() == 1


def test_bead_inside_the_wall_warns_once_and_strict_raises():
    scene = dimer_scene(center=(0.0, 0.0, 0.3))  # centres 300 nm above the wall, a = 500 nm
    scene.add_double_layer_wall(0 * u.micrometer, 2500 * u.kilojoule_per_mole,
                                20 * u.nanometer)
    mobility = RPYWall(RADIUS, ETA, wall_z=0 * u.micrometer)
    integ = HSHAKEIntegrator(1e-4 * u.second, mobility)
    context = make_context(scene, integ)
    with warnings.catch_warnings(record=True) as record:
        warnings.simplefilter("always")
        integ.step(3)  # (the wall pushes the beads out, in sub-steps: TimestepWarning)
    inside = [w for w in record if issubclass(w.category, WallOverlapWarning)]
    assert len(inside) == 1 and "300 nm (0.3 µm)" in str(inside[0].message)
    strict = HSHAKEIntegrator(1e-4 * u.second, mobility, strict=True)
    context = make_context(scene, strict)
    before = state(context)
    with pytest.raises(WallPenetrationError, match="inside the wall"):
        strict.step(1)
    assert_same(state(context), before)


def test_bare_float_time_step_warns_that_units_are_probably_wrong():
    scene = dimer_scene()
    integ = HSHAKEIntegrator(0.01, RPY(RADIUS, ETA))  # 0.01 ps, not 0.01 s
    context = make_context(scene, integ)  # noqa: F841 (the integrator needs its Context)
    with pytest.warns(UnitsWarning, match="bare floats are MD units|Bare floats are MD units"):
        integ.step(1)


def test_bare_float_radius_with_micron_positions_warns():
    system = mm.System()
    for _ in range(2):
        system.addParticle(1.0)
    integ = HSHAKEIntegrator(0.01 * u.second, RPY(0.5, ETA))  # 0.5 nm
    context = mm.Context(system, integ, mm.Platform.getPlatformByName("Reference"))
    context.setPositions(np.array([[0.0, 0.0, 0.0], [3000.0, 0.0, 0.0]]))
    with warnings.catch_warnings(record=True) as record:
        warnings.simplefilter("always")
        integ.step(1)
    messages = [str(w.message) for w in record if issubclass(w.category, UnitsWarning)]
    assert any("0.5 nm (0.0005 µm)" in m and "span 3000 nm (3 µm)" in m for m in messages)


def test_stable_timestep_is_the_analytic_limit_of_a_harmonic_well():
    """Euler in a well of stiffness k is stable for δt < 2/(μ k), exactly."""
    mobility = FreeDraining(RADIUS, ETA)
    k = 1e-4
    well = "0.5*k*(x^2 + 2*y^2 + 0.5*z^2)"  # stiffest along y
    dt = 0.5 * 2.0 / (mobility.stokes_mobility * 2 * k)
    integ = HSHAKEIntegrator(dt, mobility)
    context = one_bead_context(well, integ, (30.0, -20.0, 10.0), k=k)
    before = state(context)
    estimate = integ.stable_timestep().value_in_unit(u.picosecond)
    assert estimate == pytest.approx(2.0 / (mobility.stokes_mobility * 2 * k), rel=0.03)
    assert_same(state(context), before)  # the probes leave the Context as it was
    # RK4's interval is 2.785 / λ
    rk4 = HSHAKEIntegrator(dt, mobility, scheme="rk4")
    context = one_bead_context(well, rk4, (30.0, -20.0, 10.0), k=k)  # noqa: F841
    assert rk4.stable_timestep().value_in_unit(u.picosecond) == pytest.approx(
        2.785293563 / (mobility.stokes_mobility * 2 * k), rel=0.03)


def test_time_step_above_the_stable_step_warns_at_bind_in_seconds():
    mobility = FreeDraining(RADIUS, ETA)
    k = 1e-4
    limit_s = 2.0 / (mobility.stokes_mobility * k) * 1e-12
    integ = HSHAKEIntegrator(3.0 * limit_s * u.second, mobility)
    context = one_bead_context("0.5*k*(x^2+y^2+z^2)", integ, (30.0, -20.0, 10.0), k=k)
    with pytest.warns(TimestepWarning) as record:
        integ.step(1)
    text = str(record[0].message)
    assert f"{3 * limit_s:.4g} s" in text and f"{limit_s:.3g} s" in text
    # the step was integrated as sub-steps and is stable: the energy fell
    x = state(context)[0][0]
    assert np.linalg.norm(x) < np.linalg.norm([30.0, -20.0, 10.0])
    assert integ.last_report.n_substeps >= 2


def test_readme_numbers_land_through_sub_steps():
    """The old README recipe (a stiff LJ wall, δt = 0.01 s) lands, sub-stepped, never bouncing."""
    scene = dimer_scene(center=(0.0, 0.0, 0.6))
    scene.add_wall_repulsion(0 * u.micrometer, 25 * u.kilojoule_per_mole, 0.05 * u.micrometer)
    mobility = RPYWall(RADIUS, ETA, wall_z=0 * u.micrometer)
    integ = HSHAKEIntegrator(0.01 * u.second, mobility)
    context = make_context(scene, integ)
    gaps = []
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", TimestepWarning)
        for _ in range(40):
            integ.step(1)
            gaps.append(state(context)[0][:, 2].min() - 500.0)
    gaps = np.array(gaps)
    assert gaps.min() > 0.0 and gaps[-5:].max() <= 50.0 + 0.1  # resting inside the range
    assert np.all(np.diff(gaps) <= 0.1)  # no bounce (0.1 nm of jitter at rest)
    assert integ.statistics.halved_steps > 0


def test_bead_20nm_from_the_stiff_wall_is_not_launched():
    scene = builders.Scene(bead_radius=RADIUS)
    scene.add(builders.sphere(1.0 * u.micrometer), center=(0.0, 0.0, 0.52) * u.micrometer)
    scene.add_gravity(F_S)
    scene.add_wall_repulsion(0 * u.micrometer, 25 * u.kilojoule_per_mole, 0.05 * u.micrometer)
    mobility = RPYWall(RADIUS, ETA, wall_z=0 * u.micrometer)
    integ = HSHAKEIntegrator(0.01 * u.second, mobility)
    context = make_context(scene, integ)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", TimestepWarning)
        integ.step(2)
    gap = state(context)[0][0, 2] - 500.0
    # pushed out past the edge of the wall's range by less than one sub-step's
    # largest displacement (0.5 a), where 0.1.0 launched it millimetres
    assert 50.0 < gap <= 50.0 + 250.0
    assert math.isfinite(integ.last_report.energy)


def test_a_step_before_set_positions_says_so_and_binds_later():
    scene = dimer_scene()
    integ = HSHAKEIntegrator(0.01 * u.second, RPY(RADIUS, ETA))
    context = mm.Context(scene.system, integ, mm.Platform.getPlatformByName("Reference"))
    with pytest.raises(ValueError, match="positions have not been set"):
        integ.step(1)
    context.setPositions(scene.positions)  # the mistake corrected, the same integrator steps
    integ.step(2)
    assert context.getStepCount() == 2


def test_bare_float_viscosity_warns():
    scene = dimer_scene()
    integ = HSHAKEIntegrator(0.01 * u.second, RPY(RADIUS, 1e-3), displacement_limit=None,
                             energy_tolerance=None)  # meant Pa·s; 1e-3 is MD units
    context = make_context(scene, integ)  # noqa: F841 (the integrator needs its Context)
    with warnings.catch_warnings(record=True) as record:
        warnings.simplefilter("always")
        integ.step(1)
    messages = [str(w.message) for w in record if issubclass(w.category, UnitsWarning)]
    assert any("Pa·s, below that of any fluid" in m for m in messages)


def test_error_tolerance_is_a_number_of_radii():
    from openmm_hshake import VariableHSHAKEIntegrator

    with pytest.raises(TypeError, match="bead radii"):
        VariableHSHAKEIntegrator(1e-3 * u.micrometer, RPY(RADIUS, ETA))
    integ = VariableHSHAKEIntegrator(1e-3, RPY(RADIUS, ETA))
    with pytest.raises(TypeError, match="bead radii"):
        integ.setErrorTolerance(1e-3 * u.micrometer)


@pytest.mark.parametrize("mobility, text", [
    (RPY(RADIUS, ETA), "has no wall"),
    (RPYWall(RADIUS, ETA, wall_z=-1 * u.micrometer), "-1000 nm (-1 µm)"),
])
def test_wall_force_without_the_same_hydrodynamic_wall_warns(mobility, text):
    from openmm_hshake.errors import WallMismatchWarning

    scene = dimer_scene()
    scene.add_double_layer_wall(0 * u.micrometer, 2500 * u.kilojoule_per_mole,
                                20 * u.nanometer)
    integ = HSHAKEIntegrator(0.01 * u.second, mobility)
    context = make_context(scene, integ)  # noqa: F841 (the integrator needs its Context)
    with pytest.warns(WallMismatchWarning, match=re.escape(text)):
        integ.step(1)


def test_matching_walls_and_free_draining_do_not_warn():
    for mobility in (RPYWall(RADIUS, ETA, wall_z=0 * u.micrometer), FreeDraining(RADIUS, ETA)):
        scene = dimer_scene()
        scene.add_double_layer_wall(0 * u.micrometer, 2500 * u.kilojoule_per_mole,
                                    20 * u.nanometer)
        integ = HSHAKEIntegrator(0.01 * u.second, mobility)
        context = make_context(scene, integ)  # noqa: F841
        integ.step(1)  # (warnings are errors in the test suite)
