"""The lubricated mobilities against exact solutions (issue: lubrication near contact).

References used here, none of them the model's own code path:

* one sphere at a wall: the direct bispherical solve
  (``sphere_wall.wall_resistance_series``, not the interpolated table the
  model uses), Brenner's (1961) normal translation and the Faxén parallel
  series far away;
* an isolated pair: Stimson & Jeffery's (1926) drag of two spheres moving
  along their line of centres, computed from its series;
* symmetry and positive definiteness of the 6N grand mobility over random
  clusters with gaps down to 1e-6 a between beads and to the wall;
* the matrix-free (GMRES) product against the dense inverse.
"""

import math

import numpy as np
import openmm
import openmm.unit as u
import pytest

from openmm_hshake import HSHAKEIntegrator, builders
from openmm_hshake.hydro import lubricated as lubrication
from openmm_hshake.hydro import sphere_wall
from openmm_hshake.errors import NonFinitePositionError, OverlapError, WallPenetrationError
from openmm_hshake.integrator import restore_integrator
from openmm_hshake.mobility import RPY, LubricatedRPY, LubricatedRPYWall, RPYWall
from test_exact_two_sphere import stimson_jeffery

A, ETA = 1.0, 1.0
MU0 = 1.0 / (6.0 * math.pi * ETA * A)
MUR = 1.0 / (8.0 * math.pi * ETA * A**3)


def series_mobility(delta):
    """6×6 mobility of one sphere at gap δ from the direct series, inverted here."""
    return np.linalg.inv(sphere_wall.wall_resistance_matrix([(1.0 + delta) * A], A, ETA,
                                                            series=True)[0])


@pytest.mark.parametrize("delta", [1e-6, 1e-5, 1e-4, 1e-3, 1e-2, 0.1, 0.5, 1.0, 3.0, 10.0])
def test_single_sphere_at_a_wall_is_exact(delta):
    """Every translational and rotational mobility within 0.5 % (measured: ~1e-7)."""
    x = np.array([[0.3, -0.2, (1.0 + delta) * A]])
    m = LubricatedRPYWall(A, ETA).matrix(x, rotation=True)
    exact = series_mobility(delta)
    for k in range(6):
        assert m[k, k] == pytest.approx(exact[k, k], rel=1e-5), k
    assert m[0, 4] == pytest.approx(exact[0, 4], rel=1e-5)  # rolling coupling, sign included
    assert m[0, 4] > 0.0  # pushed along +x, it spins with Ω_y > 0 (RPYWall's convention)
    np.testing.assert_allclose(m, m.T, atol=1e-15 * np.abs(m).max())


def test_single_sphere_far_limits():
    """Brenner/Lorentz normal and Faxén parallel forms at h = 20a; RPB agrees there."""
    h = 20.0
    x = np.array([[0.0, 0.0, h * A]])
    m = LubricatedRPYWall(A, ETA).matrix(x, rotation=True)
    s = 1.0 / h
    faxen = 1 - 9 / 16 * s + 1 / 8 * s**3 - 45 / 256 * s**4 - 1 / 16 * s**5
    assert m[0, 0] / MU0 == pytest.approx(faxen, rel=2e-6)
    assert m[2, 2] / MU0 == pytest.approx(1 - 9 / 8 * s + 1 / 2 * s**3, rel=1e-5)
    rpb = RPYWall(A, ETA).matrix(x, rotation=True)
    np.testing.assert_allclose(m[:3, :3], rpb[:3, :3], rtol=2e-5, atol=1e-12 * MU0)


@pytest.mark.parametrize("s", [2.00001, 2.0001, 2.001, 2.01, 2.05, 2.2, 2.5, 2.95])
def test_isolated_pair_has_stimson_jeffery_drag(s):
    """Two spheres moving together along their line of centres: Stimson & Jeffery."""
    e = np.array([1.0, 2.0, -0.5]) / math.sqrt(5.25)
    x = np.array([[0.1, 0.2, 0.3], [0.1, 0.2, 0.3] + s * A * e])
    m = LubricatedRPY(A, ETA).matrix(x)  # torque-free: axial motion needs no torque
    u = np.concatenate([e, e])
    drag = u @ np.linalg.solve(m, u) / 2.0  # per sphere, in units of ... 6πηa U below
    lam = drag * MU0
    assert lam == pytest.approx(stimson_jeffery(s), rel=2e-4)
    # and RPY is off by the amount the table says (much more than the tolerance)
    rpy = RPY(A, ETA).matrix(x)
    assert abs(u @ np.linalg.solve(rpy, u) / 2.0 * MU0 / stimson_jeffery(s) - 1.0) > 1e-3


def random_cluster(rng, n, min_gap):
    """n beads near the wall, some at bead–bead and bead–wall gaps down to ``min_gap`` a."""
    x = [np.array([0.0, 0.0, (1.0 + min_gap) * A])]
    while len(x) < n:
        base = x[rng.integers(len(x))]
        d = rng.normal(size=3)
        d /= np.linalg.norm(d)
        gap = min_gap if rng.random() < 0.5 else rng.uniform(0.01, 1.5)
        cand = base + (2.0 + gap) * A * d
        if cand[2] <= A * (1.0 + min_gap):
            cand[2] = A * (1.0 + (min_gap if rng.random() < 0.5 else rng.uniform(1e-3, 1.0)))
        if all(np.linalg.norm(cand - y) > 2.0 * A * (1 + 0.5 * min_gap) for y in x):
            x.append(cand)
    return np.array(x)


@pytest.mark.parametrize("min_gap", [1e-6, 1e-4, 1e-2])
def test_positive_definite_near_contact_and_wall(rng, min_gap):
    for _ in range(6):
        x = random_cluster(rng, int(rng.integers(3, 10)), min_gap)
        for model in (LubricatedRPYWall(A, ETA), LubricatedRPY(A, ETA)):
            m = model.matrix(x, rotation=True)
            scale = np.abs(m).max()
            np.testing.assert_allclose(m, m.T, atol=1e-12 * scale)
            w = np.linalg.eigvalsh(0.5 * (m + m.T))
            assert w[0] > 0.0
            # the correction only adds resistance: ΔR positive semi-definite
            dr = model.resistance_correction(x).toarray()
            wd = np.linalg.eigvalsh(0.5 * (dr + dr.T))
            assert wd[0] >= -1e-9 * max(wd[-1], 1.0 / MU0)


def test_lubrication_slows_approach_to_the_wall():
    """Normal mobility near contact: Cox & Brenner, not RPB's finite value."""
    delta = 1e-4
    x = np.array([[0.0, 0.0, (1.0 + delta) * A]])
    m = LubricatedRPYWall(A, ETA).matrix(x)
    f = 1 / delta - 0.2 * math.log(delta) + 0.971280
    assert m[2, 2] / MU0 == pytest.approx(1.0 / f, rel=1e-3)
    assert RPYWall(A, ETA).matrix(x)[2, 2] / MU0 > 100.0 / f


def test_bad_input_raises_a_specific_error():
    mob = LubricatedRPYWall(A, ETA)
    with pytest.raises(OverlapError) as err:
        mob.matrix(np.array([[0, 0, 3.0], [1.9, 0, 3.0], [10, 0, 3]]))
    assert err.value.particle_indices == (0, 1)
    with pytest.raises(WallPenetrationError) as err:
        mob.apply(np.array([[0, 0, 3.0], [5, 0, 1.0]]), np.zeros((2, 3)))
    assert err.value.particle_indices == (1,)
    with pytest.raises(NonFinitePositionError):
        mob.matrix(np.array([[0, 0, np.nan]]))
    with pytest.raises(ValueError, match="pair_cutoff"):
        LubricatedRPY(A, ETA, pair_cutoff=1.5)


def test_matrix_free_apply_matches_the_dense_inverse(rng, monkeypatch):
    x = random_cluster(rng, 14, 1e-3)
    mob = LubricatedRPYWall(A, ETA, stresslets=False)
    f, t = rng.normal(size=x.shape), rng.normal(size=x.shape)
    u_dense, w_dense = mob.apply(x, f, t)
    np.testing.assert_allclose(mob.matrix(x, rotation=True) @ np.concatenate(
        [f.ravel(), t.ravel()]), np.concatenate([u_dense.ravel(), w_dense.ravel()]),
        rtol=1e-9, atol=1e-12 * np.abs(u_dense).max())
    monkeypatch.setattr(lubrication, "DENSE_BEAD_LIMIT", 4)
    u_it, w_it = LubricatedRPYWall(A, ETA, stresslets=False).apply(x, f, t)
    np.testing.assert_allclose(u_it, u_dense, rtol=1e-7, atol=1e-9 * np.abs(u_dense).max())
    np.testing.assert_allclose(w_it, w_dense, rtol=1e-7, atol=1e-9 * np.abs(w_dense).max())


def test_integrator_with_lubrication_survives_serialization():
    """A dimer settling on the wall under the lubricated model, through OpenMM."""
    dimer = builders.rigid_dimer(1.0 * u.micrometer)
    scene = builders.Scene(dimer.bead_radius)
    scene.add(dimer, center=(0.0, 0.0, 1.2) * u.micrometer, orientation=60 * u.degree)
    scene.add_gravity(5.1313e-15 * u.newton)
    mob = LubricatedRPYWall(0.5 * u.micrometer, 1e-3 * u.pascal * u.second,
                            pair_cutoff=2.05)
    integ = HSHAKEIntegrator(0.01 * u.second, mob, solver="newton", tolerance=1e-10)
    ctx = openmm.Context(scene.system, integ, openmm.Platform.getPlatformByName("Reference"))
    ctx.setPositions(scene.positions)
    integ.step(20)
    x = ctx.getState(getPositions=True).getPositions(asNumpy=True).value_in_unit(u.nanometer)
    assert np.all(x[:, 2] > 500.0)  # lubrication keeps both beads off the wall
    assert scene.constraints.residuals(x).max() < 1e-10
    restored = restore_integrator(openmm.XmlSerializer.deserialize(
        openmm.XmlSerializer.serialize(integ)))
    assert isinstance(restored.mobility, LubricatedRPYWall)
    assert restored.mobility.pair_cutoff == 2.05 and restored.mobility.stresslets


def test_stresslets_need_the_dense_path(monkeypatch):
    monkeypatch.setattr(lubrication, "DENSE_BEAD_LIMIT", 2)
    x = np.array([[0.0, 0, 3], [5, 0, 3], [10, 0, 3]])
    with pytest.raises(NotImplementedError, match="stresslets=False"):
        LubricatedRPYWall(A, ETA).apply(x, np.ones((3, 3)))


@pytest.mark.parametrize("gap", [0.001, 0.2])
@pytest.mark.parametrize("n", [3, 5, 10])
def test_axial_chain_never_worse_than_rpy(n, gap):
    """Rigid straight chains moving along their axis against the exact collocation oracle:
    the lubricated model (FTS far field, nearest-neighbour pair terms) beats RPY, and the
    FT-level pair terms alone overshoot (the non-superposition the stresslets cure)."""
    from axisymmetric_oracle import axial_chain_friction

    x = np.zeros((n, 3))
    x[:, 2] = 2.0 * (1.0 + gap) * A * np.arange(n)
    e = np.zeros(3 * n)
    e[2::3] = 1.0
    exact = axial_chain_friction(n, gap)

    def error(model):
        return (e @ np.linalg.solve(model.matrix(x), e) / n * MU0) / exact - 1.0

    rpy, lub = error(RPY(A, ETA)), error(LubricatedRPY(A, ETA))
    assert abs(lub) < abs(rpy) and abs(lub) < 0.005
    assert error(LubricatedRPY(A, ETA, stresslets=False)) > 0.02


@pytest.mark.parametrize("n", [5, 10, 15, 20, 25, 30])
def test_paper_table_v_is_the_exact_chain_with_one_wall_reflection(n):
    """Kutteh's Table V (H = 10 L) is the exact unbounded chain friction (the collocation
    oracle) times the one-reflection wall factor of a point force parallel to a wall:
    U = U∞ − 3F_tot/(32πηH), i.e. C = C∞/(1 − (9/32)(D/H) C∞)."""
    from axisymmetric_oracle import axial_chain_friction

    from openmm_hshake.studies.paper import PAPER_TABLE_V

    c_inf = n * axial_chain_friction(n, 0.1)  # spacing 1.1 D: surface gap 0.1 D
    height = 10.0 * (n + 0.1 * (n - 1))  # H/D
    c_wall = c_inf / (1.0 - 9.0 / 32.0 / height * c_inf)
    assert c_wall == pytest.approx(PAPER_TABLE_V[n]["C"], rel=5e-4)  # measured ≤ 0.034 %


def test_sphere_pushed_into_the_wall_never_touches_it():
    """Stiff case: lubrication makes the gap decay geometrically under Euler,
    δ_{n+1} = δ_n − c δ_n/(δ_n f_perp(δ_n)) with c = F δt μ0 / a, so
    δ_n ≈ δ_0 (1 − c)^n near contact (Cox–Brenner f_perp ≈ 1/δ); a step with c > 2
    would cross the wall and stops with WallPenetrationError instead."""
    from openmm_hshake import dynamics
    from openmm_hshake.constraints import ConstraintSet

    mob = LubricatedRPYWall(A, ETA)
    f = np.array([[0.0, 0.0, -1.0]])
    delta0 = 1e-4
    x = np.array([[0.0, 0.0, (1.0 + delta0) * A]])
    dt = 0.5 * A / MU0  # c = 0.5
    gaps = [delta0]
    for _ in range(10):
        x, _ = dynamics.step(x, lambda y: f, mob, ConstraintSet([], 1), dt)
        gaps.append(x[0, 2] / A - 1.0)
    gaps = np.array(gaps)
    assert np.all(gaps > 0)
    # each step removes the fraction c/(δ f_perp(δ)) of the gap: exact from Brenner's series
    r = sphere_wall.wall_resistance_series(gaps[:-1])
    np.testing.assert_allclose(gaps[1:], gaps[:-1] * (1 - 0.5 / (gaps[:-1] * r.f_perp)),
                               rtol=1e-6)
    assert gaps[-1] / delta0 == pytest.approx(0.5**10, rel=0.02)
    with pytest.raises(WallPenetrationError):
        dynamics.step(x, lambda y: f, mob, ConstraintSet([], 1), 2.5 * A / MU0)
