"""Every registered mobility model honours the shared verbs.

Parametrised over :data:`openmm_hshake.hydro.MODELS`, so a new model
(``docs/extending.md``) is checked without edits here:

* ``matrix`` is symmetric and positive definite, translational and grand
  (``rotation=True``);
* ``apply`` equals ``matrix @ f``, and with torques the grand matrix times
  ``(f, t)``;
* ``pair_blocks`` are the matrix's 3×3 blocks;
* one sphere far from any wall has the Stokes mobilities 1/(6πηa) and
  1/(8πηa³) (an analytic limit, independent of the kernels);
* ``from_serial_parameters(…, serial_parameters())`` rebuilds the same model.

The ``check_*`` functions take a model instance; ``test_extending.py`` runs
them on a model it registers itself.  Configurations are small (4 beads,
separated by more than a diameter, above the wall at z = 0), so the
lubricated models stay fast.
"""

import math

import numpy as np
import pytest

from openmm_hshake import units
from openmm_hshake.hydro import MODELS

A = 0.5    # nm
ETA = 0.8  # MD units
#: Four beads, 2.6a to 4.3a apart, 2.5a to 4a above the wall at z = 0 (the
#: closest pairs are inside the lubricated models' default pair cutoff of 3a).
POSITIONS = A * np.array([[0.0, 0.0, 3.0], [2.6, 0.0, 3.4], [0.5, 2.7, 4.0], [3.0, 3.0, 2.5]])

#: Non-default constructor arguments of the built-in models, so that the
#: serial round trip has something to carry; models not listed use defaults.
NON_DEFAULT = {
    "rpy_wall": {"wall_z": -0.3},
    "lubricated_rpy": {"pair_cutoff": 3.5, "stresslets": False},
    "lubricated_rpy_wall": {"wall_z": -0.3, "pair_cutoff": 2.5, "stresslets": True},
}


def assert_close(got, want, rtol=1e-12):
    got = np.asarray(got)
    want = np.asarray(want)
    assert got.shape == want.shape
    scale = np.max(np.abs(want)) if want.size else 0.0
    np.testing.assert_allclose(got, want, rtol=rtol, atol=rtol * scale)


def forces_and_torques(n, seed=7):
    rng = np.random.default_rng(seed)
    return rng.normal(size=(n, 3)), rng.normal(size=(n, 3))


# --------------------------------------------------------------------------
# the checks, for any model instance


def check_matrix_spd(model, x=POSITIONS):
    n = len(x)
    for rotation, size in ((False, 3 * n), (True, 6 * n)):
        m = model.matrix(x, rotation=rotation)
        assert m.shape == (size, size)
        assert np.all(np.isfinite(m))
        assert_close(m, m.T, rtol=1e-10)
        eig = np.linalg.eigvalsh(0.5 * (m + m.T))
        assert eig.min() > 1e-8 * eig.max(), f"not positive definite (rotation={rotation})"
    # the translational matrix is the UF block of the grand one
    assert_close(model.matrix(x), model.matrix(x, rotation=True)[:3 * n, :3 * n], rtol=1e-10)


def check_apply_matches_matrix(model, x=POSITIONS):
    n = len(x)
    f, t = forces_and_torques(n)
    u = model.apply(x, f)
    assert u.shape == (n, 3)
    assert_close(u.reshape(-1), model.matrix(x) @ f.reshape(-1), rtol=1e-9)
    u, w = model.apply(x, f, t)
    assert u.shape == w.shape == (n, 3)
    want = model.matrix(x, rotation=True) @ np.concatenate([f.reshape(-1), t.reshape(-1)])
    assert_close(np.concatenate([u.reshape(-1), w.reshape(-1)]), want, rtol=1e-9)


def check_pair_blocks_match_matrix(model, x=POSITIONS):
    n = len(x)
    pairs = np.array([(i, j) for i in range(n) for j in range(n)])
    blocks = model.pair_blocks(x, pairs)
    assert blocks.shape == (n * n, 3, 3)
    m = model.matrix(x)
    want = np.stack([m[3 * i:3 * i + 3, 3 * j:3 * j + 3] for i, j in pairs])
    assert_close(blocks, want, rtol=1e-10)
    assert model.pair_blocks(x, np.zeros((0, 2), dtype=int)).shape == (0, 3, 3)


def check_one_sphere_stokes(model, expected_scale=1.0):
    """One sphere, a million radii above any wall: the Stokes values (to O(a/h))."""
    a = model.radius.value_in_unit(units.LENGTH)
    eta = model.viscosity.value_in_unit(units.VISCOSITY)
    x = np.array([[0.0, 0.0, 1e6 * a]])
    rtol = 1e-5 if model.has_wall else 1e-12  # the wall's leading correction is 9a/16h
    mu_t = expected_scale / (6.0 * math.pi * eta * a)
    mu_r = expected_scale / (8.0 * math.pi * eta * a**3)
    assert math.isclose(model.stokes_mobility, 1.0 / (6.0 * math.pi * eta * a), rel_tol=1e-14)
    assert math.isclose(model.stokes_rotational_mobility, 1.0 / (8.0 * math.pi * eta * a**3),
                        rel_tol=1e-14)
    grand = model.matrix(x, rotation=True)
    np.testing.assert_allclose(grand[:3, :3], mu_t * np.eye(3), rtol=rtol, atol=rtol * mu_t)
    np.testing.assert_allclose(grand[3:, 3:], mu_r * np.eye(3), rtol=rtol, atol=rtol * mu_r)
    coupling = np.sqrt(mu_t * mu_r)
    np.testing.assert_allclose(grand[:3, 3:], 0.0, atol=rtol * coupling)
    np.testing.assert_allclose(model.matrix(x), mu_t * np.eye(3), rtol=rtol, atol=rtol * mu_t)


def check_serial_round_trip(model, x=POSITIONS):
    params = model.serial_parameters()
    assert all(isinstance(k, str) for k in params)
    values = {k: float(v) for k, v in params.items()}  # as the integrator stores them
    again = type(model).from_serial_parameters(model.radius.value_in_unit(units.LENGTH),
                                               model.viscosity.value_in_unit(units.VISCOSITY),
                                               values, platform=model.platform)
    assert type(again) is type(model)
    assert again.serial_parameters() == params
    assert_close(again.matrix(x, rotation=True), model.matrix(x, rotation=True), rtol=1e-14)


# --------------------------------------------------------------------------
# the tests, for every registered model

MODEL_NAMES = list(MODELS)


def make(name, **extra):
    return MODELS[name].cls(A, ETA, platform="reference", **{**NON_DEFAULT.get(name, {}),
                                                              **extra})


@pytest.fixture(params=MODEL_NAMES)
def model(request):
    return make(request.param)


def test_registry_entries():
    codes = [e.code for e in MODELS.values()]
    assert len(set(codes)) == len(codes)
    for name, entry in MODELS.items():
        assert entry.cls.model == name == entry.name


def test_matrix_symmetric_positive_definite(model):
    check_matrix_spd(model)


def test_apply_equals_matrix_product(model):
    check_apply_matches_matrix(model)


def test_pair_blocks_equal_matrix_blocks(model):
    check_pair_blocks_match_matrix(model)


@pytest.mark.parametrize("name", MODEL_NAMES)
def test_one_sphere_stokes_limit(name):
    check_one_sphere_stokes(make(name, **({"wall_z": 0.0} if MODELS[name].cls.has_wall else {})))


def test_serial_round_trip(model):
    check_serial_round_trip(model)


@pytest.mark.parametrize("name", MODEL_NAMES)
def test_serial_round_trip_defaults(name):
    check_serial_round_trip(MODELS[name].cls(A, ETA, platform="reference"))
