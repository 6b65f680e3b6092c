"""Unit conversion checked against hand computations in SI."""

import math

import numpy as np
import openmm.unit as u
import pytest

from openmm_hshake import RPY, FreeDraining, RPYWall, units

K_B = 1.380649e-23       # J/K, exact (SI 2019)
N_A = 6.02214076e23      # 1/mol, exact (SI 2019)
WATER = 1e-3 * u.pascal * u.second


def test_stokes_einstein_micron_sphere_in_water():
    """D = k_B T / (6 pi eta a) for a = 1 um, eta = 1 mPa s, T = 298.15 K."""
    d_si = K_B * 298.15 / (6.0 * math.pi * 1e-3 * 1e-6)          # m^2/s
    assert d_si * 1e12 == pytest.approx(0.2183, abs=1e-4)          # um^2/s
    for cls in (FreeDraining, RPY, RPYWall):
        model = cls(1.0 * u.micrometer, WATER)
        d = model.diffusion_coefficient(298.15 * u.kelvin)
        assert d.value_in_unit(u.meter**2 / u.second) == pytest.approx(d_si, rel=1e-9)
        assert d.value_in_unit(u.micrometer**2 / u.second) == pytest.approx(0.21838, abs=1e-5)


def test_diffusion_from_matrix_in_md_units(platform):
    """k_B T times the self block, in nm^2/ps, equals the SI Stokes–Einstein value."""
    model = RPY(1.0 * u.micrometer, WATER, platform=platform)
    m = model.matrix(np.zeros((1, 3)))                    # (nm/ps)/(kJ/mol/nm)
    kt_md = K_B * N_A * 298.15 / 1000.0                   # kJ/mol, by hand
    d_md = kt_md * m[0, 0]                                # nm^2/ps
    d_si = K_B * 298.15 / (6.0 * math.pi * 1e-3 * 1e-6)
    # 1 nm^2/ps = 1e-18 m^2 / 1e-12 s = 1e-6 m^2/s
    assert d_md * 1e-6 == pytest.approx(d_si, rel=1e-12)
    np.testing.assert_allclose(m, d_md / kt_md * np.eye(3), rtol=1e-15)


def test_viscosity_of_water_in_md_units():
    # Pa s = kg/(m s); x N_A per mol; kJ ps/(mol nm^3) = 1e18 kg/(m s mol)
    got = units.to_md(1e-3 * u.pascal * u.second, units.VISCOSITY)
    assert got == pytest.approx(1e-3 * N_A / 1e18, rel=1e-14)
    assert got == pytest.approx(602.214076, rel=1e-12)
    # 1 cP = 1 mPa s, given in other SI-compatible units
    centipoise = 1e-3 * u.newton * u.second / u.meter**2
    assert units.to_md(centipoise, units.VISCOSITY) == pytest.approx(602.214076, rel=1e-12)


def test_forces_in_newtons_are_made_molar():
    # 1 N = 1e-12 kJ/nm per particle, x N_A per mole
    assert units.to_md(1.0 * u.newton, units.FORCE) == pytest.approx(N_A * 1e-12, rel=1e-14)
    pico = units.to_md(1e-12 * u.newton, units.FORCE)
    assert pico == pytest.approx(0.602214076, rel=1e-12)
    molar = units.to_md(5.0 * u.kilojoule_per_mole / u.angstrom, units.FORCE)
    assert molar == pytest.approx(50.0, rel=1e-14)
    arr = units.to_md(np.array([[1.0, -2.0, 0.5]]) * u.newton, units.FORCE)
    np.testing.assert_allclose(arr, np.array([[1.0, -2.0, 0.5]]) * N_A * 1e-12, rtol=1e-14)


def test_apply_with_force_in_newtons_gives_si_velocity(platform):
    """A 1 pN force on a 1 um sphere in water: v = F/(6 pi eta a) = 5.305e-5 m/s."""
    model = FreeDraining(1.0 * u.micrometer, WATER, platform=platform)
    vel = model.apply(np.zeros((1, 3)) * u.nanometer, np.array([[1e-12, 0.0, 0.0]]) * u.newton)
    v_si = 1e-12 / (6.0 * math.pi * 1e-3 * 1e-6)           # m/s
    # 1 nm/ps = 1e-9 m / 1e-12 s = 1e3 m/s
    assert vel[0, 0] * 1e3 == pytest.approx(v_si, rel=1e-12)
    assert v_si == pytest.approx(5.305e-5, rel=1e-3)
    assert vel[0, 1] == 0.0 and vel[0, 2] == 0.0


def test_positions_in_other_length_units(platform):
    model = RPY(2.0, 1.0, platform=platform)
    x_nm = np.array([[0.0, 0.0, 0.0], [3.0, 1.0, -2.0]])
    m_nm = model.matrix(x_nm)
    m_ang = model.matrix(x_nm * 10.0 * u.angstrom)
    np.testing.assert_allclose(m_ang, m_nm, rtol=1e-14)


def test_model_properties_are_quantities():
    model = RPYWall(1.0 * u.micrometer, WATER, wall_z=2.0 * u.micrometer)
    assert model.radius.value_in_unit(u.nanometer) == pytest.approx(1000.0)
    assert model.wall_z.value_in_unit(u.nanometer) == pytest.approx(2000.0)
    assert model.viscosity.value_in_unit(units.VISCOSITY) == pytest.approx(602.214076)
    mu = units.stokes_mobility(1.0 * u.micrometer, WATER)
    assert mu.value_in_unit(units.MOBILITY) == pytest.approx(model.stokes_mobility, rel=1e-15)
    # per-particle SI mobility (m/s per N) times the molar factor: 1/(6 pi eta a N_A)
    mu_si = 1.0 / (6.0 * math.pi * 1e-3 * 1e-6)
    # 1 (nm/ps)/(kJ/mol/nm) = 1e3 m/s per (1e12 / N_A) N
    assert model.stokes_mobility * 1e3 / (1e12 / N_A) == pytest.approx(mu_si, rel=1e-12)


def test_thermal_energy_by_hand():
    kt = units.thermal_energy(300.0 * u.kelvin).value_in_unit(u.kilojoule_per_mole)
    assert kt == pytest.approx(K_B * N_A * 300.0 / 1000.0, rel=1e-12)


@pytest.mark.parametrize("value, unit", [
    (1.0 * u.kelvin, units.LENGTH),
    (1.0 * u.nanometer, units.VISCOSITY),
    (1.0 * u.pascal, units.VISCOSITY),
    (1.0 * u.joule, units.FORCE),
    (np.ones(3) * u.second, units.LENGTH),
])
def test_incompatible_units_raise_type_error(value, unit):
    with pytest.raises(TypeError):
        units.to_md(value, unit, "thing")


def test_incompatible_units_in_constructors_raise_type_error():
    with pytest.raises(TypeError):
        RPY(1.0 * u.second, WATER)
    with pytest.raises(TypeError):
        RPY(1.0 * u.nanometer, 1.0 * u.pascal)
    with pytest.raises(TypeError):
        RPYWall(1.0 * u.nanometer, WATER, wall_z=1.0 * u.kelvin)
    with pytest.raises(TypeError):
        RPY(1.0, 1.0).apply(np.zeros((1, 3)), np.ones((1, 3)) * u.kelvin)
    with pytest.raises(TypeError):
        RPY(1.0, 1.0).matrix(np.zeros((1, 3)) * u.second)


def test_bare_floats_pass_through():
    assert units.to_md(3.5, units.LENGTH) == 3.5
    np.testing.assert_array_equal(units.to_md(np.arange(3.0), units.FORCE), np.arange(3.0))
