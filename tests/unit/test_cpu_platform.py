"""The numba ``cpu`` platform agrees with the numpy ``reference`` to 1e-12.

Agreement means ``|cpu - ref| <= 1e-12 * (|ref| + max|ref|)`` element-wise:
relative to each entry, with an absolute floor of 1e-12 of the largest entry,
because entries that vanish by symmetry come out as rounding noise in both.
Configurations are random and deliberately awkward: overlapping beads
(r < 2a), coincident beads (r = 0), beads overlapping the wall (0 < z < a,
damped) or touching it (z = 0), a pair exactly at contact (r = 2a).
"""

import numba
import numpy as np
import pytest

from openmm_hshake.mobility import RPY, FreeDraining, RPYWall
from openmm_hshake.platforms import available_platforms, get_platform

pytestmark = pytest.mark.skipif("cpu" not in available_platforms(),
                                reason="cpu platform (numba) not available")

MODELS = ("free_draining", "rpy", "rpy_wall")
RTOL = 1e-12


def assert_agree(got, want):
    got = np.asarray(got)
    want = np.asarray(want)
    assert got.shape == want.shape
    assert np.all(np.isfinite(got))
    scale = np.max(np.abs(want)) if want.size else 0.0
    np.testing.assert_allclose(got, want, rtol=RTOL, atol=RTOL * scale)


def awkward_configuration(rng, n, a):
    """Beads packed densely enough to overlap, some overlapping the wall."""
    side = 2.2 * a * max(n, 1) ** (1.0 / 3.0)
    x = rng.uniform(0.0, side, size=(n, 3))
    x[:, 2] = rng.uniform(0.05 * a, 3.0 * a, size=n)
    if n >= 3:
        x[2] = x[1]                      # coincident beads: r = 0, i != j
    if n >= 5:
        x[4] = x[3] + [2.0 * a, 0, 0]    # exactly at contact, r = 2a
        x[3, 2] = x[4, 2] = 1.5 * a
    if n >= 6:
        x[5, 2] = 0.0                    # on the wall: b = 0, immobile
    if n >= 7:
        x[6, 2] = a                      # exactly one radius above the wall
    return x


@pytest.fixture(scope="module")
def kernels():
    return get_platform("cpu"), get_platform("reference")


CASES = [(1, 0), (2, 1), (3, 2), (5, 3), (7, 4), (16, 5), (40, 6)]


@pytest.mark.parametrize("model", MODELS)
@pytest.mark.parametrize("n,seed", CASES)
def test_kernels_agree(kernels, model, n, seed):
    cpu, ref = kernels
    rng = np.random.default_rng(1000 + seed)
    a = float(rng.uniform(0.5, 2.0))
    eta = float(rng.uniform(0.2, 3.0))
    x = awkward_configuration(rng, n, a)
    f = rng.normal(size=(n, 3))
    t = rng.normal(size=(n, 3))
    x0, f0, t0 = x.copy(), f.copy(), t.copy()

    for rotation in (False, True):
        assert_agree(cpu.mobility_matrix(x, a, eta, model, rotation),
                     ref.mobility_matrix(x, a, eta, model, rotation))

    u, w = cpu.mobility_apply(x, a, eta, model, f, None)
    ur, _ = ref.mobility_apply(x, a, eta, model, f, None)
    assert w is None
    assert_agree(u, ur)

    u, w = cpu.mobility_apply(x, a, eta, model, f, t)
    ur, wr = ref.mobility_apply(x, a, eta, model, f, t)
    assert_agree(u, ur)
    assert_agree(w, wr)

    i = rng.integers(0, n, size=25)
    j = rng.integers(0, n, size=25)
    j[:5] = i[:5]                        # self blocks
    assert_agree(cpu.mobility_pair_blocks(x, a, eta, model, i, j),
                 ref.mobility_pair_blocks(x, a, eta, model, i, j))

    # inputs are left alone
    np.testing.assert_array_equal(x, x0)
    np.testing.assert_array_equal(f, f0)
    np.testing.assert_array_equal(t, t0)


@pytest.mark.parametrize("model", ("rpy", "rpy_wall"))
def test_far_and_high_configurations(kernels, model, rng):
    """Widely spread beads high above the wall: far-field branches only."""
    cpu, ref = kernels
    n = 30
    x = rng.uniform(0.0, 500.0, size=(n, 3))
    x[:, 2] = 10.0 ** rng.uniform(0.0, 2.5, size=n)
    f = rng.normal(size=(n, 3))
    t = rng.normal(size=(n, 3))
    assert_agree(cpu.mobility_matrix(x, 1.3, 0.7, model, True),
                 ref.mobility_matrix(x, 1.3, 0.7, model, True))
    assert_agree(cpu.mobility_apply(x, 1.3, 0.7, model, f)[0],
                 ref.mobility_apply(x, 1.3, 0.7, model, f)[0])
    u, w = cpu.mobility_apply(x, 1.3, 0.7, model, f, t)
    ur, wr = ref.mobility_apply(x, 1.3, 0.7, model, f, t)
    assert_agree(u, ur)
    assert_agree(w, wr)


def test_empty_pair_list(kernels):
    cpu, _ = kernels
    x = np.zeros((3, 3)) + 2.0
    out = cpu.mobility_pair_blocks(x, 1.0, 1.0, "rpy", np.zeros(0, np.int64),
                                   np.zeros(0, np.int64))
    assert out.shape == (0, 3, 3)


@pytest.mark.parametrize("cls,kwargs", [(FreeDraining, {}), (RPY, {}),
                                        (RPYWall, {"wall_z": -0.4})])
def test_public_classes_agree(cls, kwargs, rng):
    a, eta = 0.8, 1.1
    cpu = cls(a, eta, platform="cpu", **kwargs)
    ref = cls(a, eta, platform="reference", **kwargs)
    assert cpu.platform == "cpu"
    x = awkward_configuration(rng, 12, a)
    x[:, 2] -= 0.4                       # wall at z = -0.4; heights as before
    f = rng.normal(size=(12, 3))
    t = rng.normal(size=(12, 3))
    assert_agree(cpu.matrix(x), ref.matrix(x))
    assert_agree(cpu.matrix(x, rotation=True), ref.matrix(x, rotation=True))
    assert_agree(cpu.apply(x, f), ref.apply(x, f))
    for got, want in zip(cpu.apply(x, f, t), ref.apply(x, f, t)):
        assert_agree(got, want)
    pairs = [(0, 0), (0, 1), (1, 0), (3, 4), (11, 2), (5, 5)]
    assert_agree(cpu.pair_blocks(x, pairs), ref.pair_blocks(x, pairs))


def test_platform_fixture_runs_cpu(platform, rng):
    """Every platform that loads gives the reference result for one case."""
    x = awkward_configuration(rng, 9, 1.0)
    f = rng.normal(size=(9, 3))
    want = RPYWall(1.0, 1.0, platform="reference").apply(x, f)
    assert_agree(RPYWall(1.0, 1.0, platform=platform).apply(x, f), want)


@pytest.mark.parametrize("model", ("rpy", "rpy_wall"))
def test_large_n_matrix_free(kernels, model, rng):
    """n = 10⁴ + 1 (odd, many chunks of work): a few rows against the reference
    pair blocks.  Only O(n) memory is needed; the dense matrix would be 7 GB."""
    cpu, ref = kernels
    n = 10_001
    a = 1.0
    side = (n * 4.19 / 0.05) ** (1.0 / 3.0)
    x = rng.uniform(0.0, side, size=(n, 3))
    x[:, 2] = rng.uniform(0.3, side, size=n)
    f = rng.normal(size=(n, 3))
    u, _ = cpu.mobility_apply(x, a, 1.0, model, f)
    assert u.shape == (n, 3)
    for i in (0, 1, n // 2, n - 1):
        blocks = ref.mobility_pair_blocks(x, a, 1.0, model, np.full(n, i), np.arange(n))
        want = np.einsum("jpq,jq->p", blocks, f)
        np.testing.assert_allclose(u[i], want, rtol=1e-11, atol=1e-11 * np.abs(want).max())


@pytest.mark.parametrize("torques", (False, True))
def test_result_independent_of_thread_count(kernels, torques, rng):
    cpu, _ = kernels
    n = 700  # above the serial threshold
    x = rng.uniform(0.0, 20.0, size=(n, 3))
    f = rng.normal(size=(n, 3))
    t = rng.normal(size=(n, 3)) if torques else None
    threads = numba.get_num_threads()
    try:
        numba.set_num_threads(1)
        one = cpu.mobility_apply(x, 1.0, 1.0, "rpy_wall", f, t)
    finally:
        numba.set_num_threads(threads)
    many = cpu.mobility_apply(x, 1.0, 1.0, "rpy_wall", f, t)
    for got, want in zip(many, one):
        if want is None:
            assert got is None
        else:
            assert_agree(got, want)
