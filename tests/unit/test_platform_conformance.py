"""Every kernel platform agrees with the numpy ``reference`` platform.

One module for all platforms: it is parametrised over every registered
platform other than ``reference`` that loads here (:func:`available_platforms`),
and checks each kernel of :mod:`openmm_hshake.platforms.protocol` against the
reference, which is written for readability and is the independent ground
truth.  A new platform (``docs/extending.md``) is picked up without edits.

Agreement means ``|got - ref| <= 1e-12 * (|ref| + max|ref|)`` element-wise:
relative to each entry, with an absolute floor of 1e-12 of the largest entry,
because entries that vanish by symmetry come out as rounding noise in both.
Configurations are random and deliberately awkward: overlapping beads
(r < 2a), coincident beads (r = 0), beads overlapping the wall (0 < z < a,
damped) or touching it (z = 0), a pair exactly at contact (r = 2a); for the
constraint kernels, coincident beads, straight angles and torsions, and
non-finite positions.

The cpu-only checks (numba thread count) are at the end, skipped when the
cpu platform does not load.
"""

import numpy as np
import pytest

from openmm_hshake.constraints import (AngleConstraint, ConstraintSet, DistanceConstraint,
                                       TorsionConstraint)
from openmm_hshake.constraints.geometry import bond_angle, dihedral
from openmm_hshake.constraints.solvers import LocalCorrection
from openmm_hshake.constraints.solvers.base import DivergenceGuard
from openmm_hshake.hydro import RPY, FreeDraining, RPYWall
from openmm_hshake.platforms import PLATFORMS, available_platforms, get_platform
from openmm_hshake.platforms.protocol import (ANGLE, DISTANCE, KERNEL_MODELS, REGULAR,
                                              REQUIRED, TORSION, check_platform)

#: The platforms under test: every one that loads, except the reference itself.
PLATFORM_NAMES = [name for name in available_platforms() if name != "reference"]
MODELS = tuple(KERNEL_MODELS)
RTOL = 1e-12

pytestmark = pytest.mark.skipif(not PLATFORM_NAMES,
                                reason="no platform other than reference loads here")


def assert_agree(got, want, rtol=RTOL):
    got = np.asarray(got)
    want = np.asarray(want)
    assert got.shape == want.shape
    assert np.all(np.isfinite(got))
    scale = np.max(np.abs(want)) if want.size else 0.0
    np.testing.assert_allclose(got, want, rtol=rtol, atol=rtol * scale)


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


@pytest.fixture(scope="module", params=PLATFORM_NAMES)
def name(request):
    return request.param


@pytest.fixture(scope="module")
def kernels(name):
    return get_platform(name), get_platform("reference")


def test_platform_implements_protocol(name):
    module = get_platform(name)
    assert check_platform(module) is module
    assert module.PLATFORM_NAME == name
    assert PLATFORMS[name].code not in (0, PLATFORMS["reference"].code)
    for kernel in REQUIRED:
        assert callable(getattr(module, kernel))


# --------------------------------------------------------------------------
# mobility kernels

CASES = [(1, 0), (2, 1), (3, 2), (5, 3), (7, 4), (16, 5), (40, 6)]


@pytest.mark.parametrize("model", MODELS)
@pytest.mark.parametrize("n,seed", CASES)
def test_mobility_kernels_agree(kernels, model, n, seed):
    fast, ref = kernels
    rng = np.random.default_rng(1000 + seed)
    a = float(rng.uniform(0.5, 2.0))
    eta = float(rng.uniform(0.2, 3.0))
    x = awkward_configuration(rng, n, a)
    f = rng.normal(size=(n, 3))
    t = rng.normal(size=(n, 3))
    x0, f0, t0 = x.copy(), f.copy(), t.copy()

    for rotation in (False, True):
        assert_agree(fast.mobility_matrix(x, a, eta, model, rotation),
                     ref.mobility_matrix(x, a, eta, model, rotation))

    u, w = fast.mobility_apply(x, a, eta, model, f, None)
    ur, _ = ref.mobility_apply(x, a, eta, model, f, None)
    assert w is None
    assert_agree(u, ur)

    u, w = fast.mobility_apply(x, a, eta, model, f, t)
    ur, wr = ref.mobility_apply(x, a, eta, model, f, t)
    assert_agree(u, ur)
    assert_agree(w, wr)

    i = rng.integers(0, n, size=25)
    j = rng.integers(0, n, size=25)
    j[:5] = i[:5]                        # self blocks
    assert_agree(fast.mobility_pair_blocks(x, a, eta, model, i, j),
                 ref.mobility_pair_blocks(x, a, eta, model, i, j))

    # inputs are left alone
    np.testing.assert_array_equal(x, x0)
    np.testing.assert_array_equal(f, f0)
    np.testing.assert_array_equal(t, t0)


@pytest.mark.parametrize("model", ("rpy", "rpy_wall"))
def test_far_and_high_configurations(kernels, model, rng):
    """Widely spread beads high above the wall: far-field branches only."""
    fast, ref = kernels
    n = 30
    x = rng.uniform(0.0, 500.0, size=(n, 3))
    x[:, 2] = 10.0 ** rng.uniform(0.0, 2.5, size=n)
    f = rng.normal(size=(n, 3))
    t = rng.normal(size=(n, 3))
    assert_agree(fast.mobility_matrix(x, 1.3, 0.7, model, True),
                 ref.mobility_matrix(x, 1.3, 0.7, model, True))
    assert_agree(fast.mobility_apply(x, 1.3, 0.7, model, f)[0],
                 ref.mobility_apply(x, 1.3, 0.7, model, f)[0])
    u, w = fast.mobility_apply(x, 1.3, 0.7, model, f, t)
    ur, wr = ref.mobility_apply(x, 1.3, 0.7, model, f, t)
    assert_agree(u, ur)
    assert_agree(w, wr)


@pytest.mark.parametrize("model", MODELS)
def test_empty_pair_list(kernels, model):
    fast, _ = kernels
    x = np.zeros((3, 3)) + 2.0
    out = fast.mobility_pair_blocks(x, 1.0, 1.0, model, np.zeros(0, np.int64),
                                    np.zeros(0, np.int64))
    assert out.shape == (0, 3, 3)


@pytest.mark.parametrize("cls,kwargs", [(FreeDraining, {}), (RPY, {}),
                                        (RPYWall, {"wall_z": -0.4})])
def test_public_classes_agree(name, cls, kwargs, rng):
    a, eta = 0.8, 1.1
    fast = cls(a, eta, platform=name, **kwargs)
    ref = cls(a, eta, platform="reference", **kwargs)
    assert fast.platform == name
    x = awkward_configuration(rng, 12, a)
    x[:, 2] -= 0.4                       # wall at z = -0.4; heights as before
    f = rng.normal(size=(12, 3))
    t = rng.normal(size=(12, 3))
    assert_agree(fast.matrix(x), ref.matrix(x))
    assert_agree(fast.matrix(x, rotation=True), ref.matrix(x, rotation=True))
    assert_agree(fast.apply(x, f), ref.apply(x, f))
    for got, want in zip(fast.apply(x, f, t), ref.apply(x, f, t)):
        assert_agree(got, want)
    pairs = [(0, 0), (0, 1), (1, 0), (3, 4), (11, 2), (5, 5)]
    assert_agree(fast.pair_blocks(x, pairs), ref.pair_blocks(x, pairs))


@pytest.mark.parametrize("model", ("rpy", "rpy_wall"))
def test_large_n_matrix_free(kernels, model, rng):
    """n = 10⁴ + 1 (odd, many chunks of work): a few rows against the reference
    pair blocks.  Only O(n) memory is needed; the dense matrix would be 7 GB."""
    fast, ref = kernels
    n = 10_001
    a = 1.0
    side = (n * 4.19 / 0.05) ** (1.0 / 3.0)
    x = rng.uniform(0.0, side, size=(n, 3))
    x[:, 2] = rng.uniform(0.3, side, size=n)
    f = rng.normal(size=(n, 3))
    u, _ = fast.mobility_apply(x, a, 1.0, model, f)
    assert u.shape == (n, 3)
    for i in (0, 1, n // 2, n - 1):
        blocks = ref.mobility_pair_blocks(x, a, 1.0, model, np.full(n, i), np.arange(n))
        want = np.einsum("jpq,jq->p", blocks, f)
        np.testing.assert_allclose(u[i], want, rtol=1e-11, atol=1e-11 * np.abs(want).max())


# --------------------------------------------------------------------------
# constraint kernels


def constraint_arrays(rng, n, n_dist, n_ang, n_tor):
    """Random distance, angle and torsion constraints on n beads (kernel encoding)."""
    kinds, indices, targets = [], [], []
    for kind, count, width in ((DISTANCE, n_dist, 2), (ANGLE, n_ang, 3), (TORSION, n_tor, 4)):
        for _ in range(count):
            p = rng.choice(n, size=width, replace=False)
            kinds.append(kind)
            indices.append(list(p) + [-1] * (4 - width))
            targets.append({DISTANCE: rng.uniform(0.5, 2.0), ANGLE: rng.uniform(0.3, 2.8),
                            TORSION: rng.uniform(-3.0, 3.0)}[kind])
    order = rng.permutation(len(kinds))  # kinds interleaved
    return (np.ascontiguousarray(np.array(kinds, dtype=np.int64)[order]),
            np.ascontiguousarray(np.array(indices, dtype=np.int64)[order]),
            np.ascontiguousarray(np.array(targets, dtype=np.float64)[order]))


def singular_cases():
    """Positions and constraints hitting every singularity code."""
    x = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [2.0, 0.0, 0.0], [2.0, 1.0, 0.0],
                  [0.0, 0.0, 0.0], [3.0, 1.0, 1.0], [np.nan, 0.0, 0.0], [1.0, 2.0, 3.0]])
    kinds = np.array([DISTANCE, ANGLE, TORSION, TORSION, DISTANCE, ANGLE, TORSION,
                      DISTANCE, ANGLE], dtype=np.int64)
    indices = np.array([[0, 4, -1, -1],   # coincident beads
                        [0, 1, 2, -1],    # straight angle
                        [0, 1, 2, 3],     # torsion with a-b-c straight
                        [3, 0, 1, 2],     # torsion with b-c-d straight
                        [0, 6, -1, -1],   # non-finite bead
                        [1, 6, 7, -1],    # non-finite bead
                        [6, 1, 3, 5],     # non-finite bead
                        [0, 7, -1, -1],   # regular
                        [3, 5, 7, -1]],   # regular
                       dtype=np.int64)
    targets = np.array([1.0, 1.0, 0.5, -0.5, 1.0, 1.0, 0.5, 2.0, 1.2])
    return x, kinds, indices, targets


@pytest.mark.parametrize("seed", range(6))
def test_constraint_kernels_agree(kernels, seed):
    fast, ref = kernels
    rng = np.random.default_rng(300 + seed)
    n = 4 + 3 * seed
    x = rng.normal(scale=1.5, size=(n, 3))
    kinds, indices, targets = constraint_arrays(rng, n, 2 + seed, 1 + seed, 1 + seed)
    x0 = x.copy()
    codes = fast.constraint_singularities(x, kinds, indices, targets)
    np.testing.assert_array_equal(codes, ref.constraint_singularities(x, kinds, indices, targets))
    assert np.all(codes == REGULAR)
    assert_agree(fast.constraint_values(x, kinds, indices, targets),
                 ref.constraint_values(x, kinds, indices, targets), rtol=1e-11)
    grad = fast.constraint_gradients(x, kinds, indices, targets)
    want = ref.constraint_gradients(x, kinds, indices, targets)
    assert grad.shape == (len(kinds), 4, 3)
    assert_agree(grad, want, rtol=1e-11)
    np.testing.assert_array_equal(x, x0)


def test_singularities_agree(kernels):
    fast, ref = kernels
    x, kinds, indices, targets = singular_cases()
    codes = ref.constraint_singularities(x, kinds, indices, targets)
    np.testing.assert_array_equal(fast.constraint_singularities(x, kinds, indices, targets),
                                  codes)
    assert len(set(codes.tolist())) >= 5  # regular and at least four singular kinds
    regular = codes == REGULAR
    values = fast.constraint_values(x, kinds, indices, targets)
    want = ref.constraint_values(x, kinds, indices, targets)
    np.testing.assert_allclose(values[regular], want[regular], rtol=1e-11)
    grad = fast.constraint_gradients(x, kinds, indices, targets)
    want = ref.constraint_gradients(x, kinds, indices, targets)
    np.testing.assert_allclose(grad[regular], want[regular], rtol=1e-11, atol=1e-12)


def sweep_problem(rng, n, mixed=True):
    """A chain (and, when ``mixed``, its angles and torsions) slightly off its constraints."""
    steps = rng.normal(size=(n, 3))
    steps /= np.linalg.norm(steps, axis=1)[:, None]
    x0 = np.cumsum(steps, axis=0)
    items = [DistanceConstraint(i, i + 1, 1.0) for i in range(n - 1)]
    if mixed:
        alpha = float(bond_angle(x0, 0, 1, 2))
        beta = float(dihedral(x0, 1, 2, 3, 4))
        items += [AngleConstraint(0, 1, 2, alpha), TorsionConstraint(1, 2, 3, 4, beta)]
    cs = ConstraintSet(items, n + 2, platform="reference")
    x0 = np.vstack([x0, x0[-1] + [3.0, 0, 0], x0[0] - [3.0, 0, 0]])  # two free beads
    x_pred = x0 + 0.02 * rng.normal(size=x0.shape)
    return cs, x0, x_pred


@pytest.mark.parametrize("seed,mixed", [(0, False), (1, True), (2, True)])
def test_stage_one_sweep_agrees(kernels, seed, mixed):
    fast, ref = kernels
    rng = np.random.default_rng(500 + seed)
    cs, x0, x_pred = sweep_problem(rng, 6 + seed, mixed)
    mobility = RPY(0.3, 1.0, platform="reference")
    g = LocalCorrection(x0, cs, mobility, 0.1).g_local
    tol = 1e-9 * cs.scales
    results = []
    for kern in (fast, ref):
        x = np.ascontiguousarray(x_pred.copy())
        for _ in range(4):  # several sweeps: the iterates stay together
            gamma = np.zeros(len(cs))
            n_out = kern.stage_one_sweep(x, cs.kinds, cs.indices, cs.targets, g, tol, gamma)
            results.append((n_out, x.copy(), gamma))
    half = len(results) // 2
    for (n_got, x_got, g_got), (n_want, x_want, g_want) in zip(results[:half], results[half:]):
        assert n_got == n_want
        assert_agree(x_got, x_want, rtol=1e-11)
        assert_agree(g_got, g_want, rtol=1e-9)
    assert results[0][0] > 0  # the first sweep had work to do


def test_stage_one_sweep_reports_singular(kernels):
    fast, ref = kernels
    x, kinds, indices, targets = singular_cases()
    keep = [7, 1, 8]  # regular, straight angle, regular: stops at slot 1
    kinds, indices, targets = kinds[keep], indices[keep], targets[keep]
    g = np.ones((3, 4, 3)) * 0.01
    tol = np.full(3, 1e-12)
    out = []
    for kern in (fast, ref):
        xx = np.ascontiguousarray(x.copy())
        gamma = np.zeros(3)
        out.append((kern.stage_one_sweep(xx, kinds, indices, targets, g, tol, gamma), xx, gamma))
    assert out[0][0] == out[1][0] == -2
    np.testing.assert_allclose(out[0][1], out[1][1], rtol=1e-12, equal_nan=True)
    np.testing.assert_allclose(out[0][2], out[1][2], rtol=1e-12)


def reference_dense_iterations(ref, x, kinds, indices, targets, g, tol, g_far, constrained,
                               max_iterations, weight, bound, total):
    """The readable Python form of the optional ``hshake_dense_iterations`` kernel."""
    l = len(kinds)
    stage_two = g_far.shape[0] > 0
    for nit in range(1, max_iterations + 1):
        gamma = np.zeros(l)
        n_out = ref.stage_one_sweep(x, kinds, indices, targets, g, tol, gamma)
        if n_out < 0:
            return nit, 2, -n_out - 1
        if n_out == 0:
            return nit, 0, -1
        total += gamma
        if not stage_two and nit % 8 != 0:
            continue
        if stage_two:
            x[constrained] += (g_far @ gamma).reshape(-1, 3)
        sigma = ref.constraint_values(x, kinds, indices, targets)
        if not np.isfinite(sigma).all():
            return nit, 5, int(np.flatnonzero(~np.isfinite(sigma))[0])
        if not np.max(np.abs(sigma) * weight, initial=0.0) <= bound:
            return nit, 5, -1
        if stage_two and np.all(np.abs(sigma) < tol):
            return nit, 0, -1
    return max_iterations, 1, -1


@pytest.mark.parametrize("stage_two", (True, False))
@pytest.mark.parametrize("seed,mixed", [(0, False), (1, True)])
def test_hshake_dense_iterations_agree(kernels, stage_two, seed, mixed):
    fast, ref = kernels
    if not hasattr(fast, "hshake_dense_iterations"):
        pytest.skip("optional kernel hshake_dense_iterations not provided")
    rng = np.random.default_rng(700 + seed)
    cs, x0, x_pred = sweep_problem(rng, 7, mixed)
    corr = LocalCorrection(x0, cs, RPY(0.3, 1.0, platform="reference"), 0.1, dense=True)
    guard = DivergenceGuard(cs, x_pred, "hshake", 1e-10)
    tol = 1e-10 * cs.scales
    g_far = corr.g_far if stage_two else np.zeros((0, len(cs)))
    out = []
    for run in (fast.hshake_dense_iterations,
                lambda *args: reference_dense_iterations(ref, *args)):
        x = np.ascontiguousarray(x_pred.copy())
        total = np.zeros(len(cs))
        nit, status, k = run(x, cs.kinds, cs.indices, cs.targets, corr.g_local, tol, g_far,
                             cs.constrained_particles, 500, guard.weight, guard.bound, total)
        out.append((nit, status, k, x, total))
    (nit, status, k, x, total), (nit_r, status_r, k_r, x_r, total_r) = out
    assert (nit, status, k) == (nit_r, status_r, k_r)
    assert status == 0 and nit > 1
    assert_agree(x, x_r, rtol=1e-10)
    assert_agree(total, total_r, rtol=1e-8)
    assert np.all(np.abs(cs.values(x)) < tol)


# --------------------------------------------------------------------------
# cpu only


@pytest.fixture
def cpu():
    if "cpu" not in PLATFORM_NAMES:
        pytest.skip("cpu platform (numba) not available")
    return get_platform("cpu")


@pytest.mark.parametrize("torques", (False, True))
def test_cpu_result_independent_of_thread_count(cpu, torques, rng):
    import numba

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
    assert numba.get_num_threads() == threads
    many = cpu.mobility_apply(x, 1.0, 1.0, "rpy_wall", f, t)
    for got, want in zip(many, one):
        if want is None:
            assert got is None
        else:
            assert_agree(got, want)
