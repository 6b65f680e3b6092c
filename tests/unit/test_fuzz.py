"""Property-based (hypothesis) fuzzing of the constraint solvers and mobilities.

Random chains, branched trees, rings and rigid clusters of 2-12 beads, with
targets that hold, nearly hold or are far off, under the three mobility
models (beads on, near and overlapping a wall), driven by random forces and
time steps, are handed to every solver.  The properties:

* success implies that every constraint holds (relative residual below the
  tolerance) and that the returned positions are finite;
* the inputs ``x_pred`` and ``x0`` are never modified, whether the solve
  succeeds or raises;
* a failure is one of the package's own errors (:class:`HSHAKEError`), never a
  bare numpy/scipy error or a RuntimeWarning (pytest turns warnings into
  errors here, so one would fail the test);
* mobility matrices are symmetric positive definite (RPY everywhere; RPYWall
  with every centre above the wall), and ``apply`` agrees with ``matrix``;
* :func:`builders.rigid_cluster` gives full-rank (3n − 6) constraints that
  hold at the input.

Degenerate geometry (bond angles at or near 0 and 180 degrees, torsions
about straight bond angles, nearly coincident beads) is reached through
special values the strategies sample on purpose.

The examples are derandomized and the example database is off, so CI runs
are reproducible.  To hunt for bugs locally::

    HSHAKE_FUZZ_EXAMPLES=20 HSHAKE_FUZZ_RANDOM=1 pytest tests/unit/test_fuzz.py

multiplies the example counts by 20 and draws fresh random examples.
"""

from __future__ import annotations

import math
import os

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, note, settings
from hypothesis import strategies as st

from openmm_hshake import builders, dynamics, hshake
from openmm_hshake.constraints import (AngleConstraint, ConstraintSet, DistanceConstraint,
                                       TorsionConstraint)
from openmm_hshake.errors import HSHAKEError
from openmm_hshake.mobility import RPY, FreeDraining, RPYWall
from openmm_hshake.platforms import available_platforms

A, ETA = 1.0, 1.0  # bead radius and viscosity: lengths below are in units of A
PLATFORMS = tuple(available_platforms())
SOLVERS = tuple(s for s in hshake.SOLVERS if s != "direct")  # "direct" corrects nothing

_SCALE = max(float(os.environ.get("HSHAKE_FUZZ_EXAMPLES", "1")), 0.01)
_RANDOM = os.environ.get("HSHAKE_FUZZ_RANDOM", "") not in ("", "0")


def fuzz_settings(examples):
    """Reproducible settings: derandomized, no database, no deadline."""
    return settings(max_examples=max(1, int(round(examples * _SCALE))), deadline=None,
                    derandomize=not _RANDOM, database=None, print_blob=True,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much,
                                           HealthCheck.data_too_large])


# --------------------------------------------------------------------------
# strategies: numbers with special values

PI = math.pi
#: bond angles (radians) at and near the singular 0 and 180 degrees
SPECIAL_ANGLES = (0.0, 1e-12, 1e-9, 1e-7, 1e-6, 1.5e-6, 1e-5, 1e-3,
                  PI - 1e-3, PI - 1e-5, PI - 1.5e-6, PI - 1e-6, PI - 1e-7, PI - 1e-9,
                  PI - 1e-12, PI)


def bond_angles():
    return st.one_of(st.floats(0.05, PI - 0.05), st.sampled_from(SPECIAL_ANGLES),
                     st.sampled_from((PI / 2, PI / 3, 2 * PI / 3)))


def bond_lengths():
    """Bond lengths in units of A: mostly around a bead diameter, a few tiny."""
    return st.one_of(st.floats(0.5, 4.0), st.sampled_from((2.0, 2.4, 2.8)),
                     st.sampled_from((1e-9, 1e-7, 1e-6, 1e-4, 1e-2, 0.1)))


def unit(v):
    return v / np.linalg.norm(v)


def perpendicular_frame(e):
    """Two unit vectors completing e to an orthonormal frame."""
    trial = np.array([1.0, 0.0, 0.0]) if abs(e[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    u = unit(np.cross(e, trial))
    return u, np.cross(e, u)


def measure(kind, x, particles):
    """Value of a distance (|r_ij|), bond angle or signed dihedral at x."""
    if kind == "distance":
        i, j = particles
        return float(np.linalg.norm(x[i] - x[j]))
    if kind == "angle":
        a, b, c = particles
        u, v = x[a] - x[b], x[c] - x[b]
        return float(math.atan2(np.linalg.norm(np.cross(u, v)), u @ v))
    a, b, c, d = particles
    b1, b2, b3 = x[b] - x[a], x[c] - x[b], x[d] - x[c]
    n1, n2 = np.cross(b1, b2), np.cross(b2, b3)
    return float(math.atan2(np.linalg.norm(b2) * (b1 @ n2), n1 @ n2))


@st.composite
def targets_for(draw, kind, value):
    """A target for a coordinate whose value at x0 is ``value``.

    Modes: exact, near (relative perturbation 1e-12 .. 1e-2) and far off.
    Angle targets are kept in the range the constructor accepts, so a
    straight angle at x0 becomes a (valid) target at a singular geometry.
    """
    mode = draw(st.sampled_from(("exact", "exact", "near", "near", "far")))
    if kind == "distance":
        if mode == "exact":
            d = value
        elif mode == "near":
            eps = draw(st.sampled_from((1e-12, 1e-9, 1e-6, 1e-4, 1e-2)))
            d = value * (1.0 + draw(st.sampled_from((-1.0, 1.0))) * eps)
        else:
            d = draw(st.one_of(st.floats(0.3, 3.0).map(lambda f: f * max(value, 1e-3)),
                               st.floats(0.5, 6.0)))
        return max(d, 1e-9)
    if kind == "angle":
        if mode == "exact":
            alpha = value
        elif mode == "near":
            alpha = value + draw(st.sampled_from((-1.0, 1.0))) * draw(
                st.sampled_from((1e-12, 1e-9, 1e-6, 1e-4, 1e-2)))
        else:
            alpha = draw(st.one_of(st.floats(0.01, PI - 0.01), st.sampled_from((1e-5, PI - 1e-5))))
        return min(max(alpha, 1e-5), PI - 1e-5)
    if mode == "exact":
        return value
    if mode == "near":
        return value + draw(st.sampled_from((-1.0, 1.0))) * draw(
            st.sampled_from((1e-12, 1e-9, 1e-6, 1e-4, 1e-2)))
    return draw(st.one_of(st.floats(-PI, PI), st.sampled_from((0.0, PI, -PI + 1e-9))))


@st.composite
def trees(draw, min_beads=2, max_beads=12):
    """(x0, constraints) of a random chain, branched tree or ring.

    Every bead p > 0 hangs off a parent i by a bond of random length at a
    random bond angle p-i-j to a reference neighbour j of i, and carries a
    distance p-i, optionally the angle p-i-j and optionally the torsion
    p-i-j-k (k the reference of i): a Z-matrix, so the constraints are
    independent at regular geometry whatever subset is kept.  A ring closes
    a chain of distances.
    """
    n = draw(st.integers(min_beads, max_beads))
    shape = draw(st.sampled_from(("chain", "chain", "tree", "ring")))
    x = np.zeros((n, 3))
    parent, ref = [-1] * n, [-1] * n
    children = [[] for _ in range(n)]
    first = unit(np.array(draw(st.tuples(*[st.floats(-1, 1)] * 3).filter(
        lambda v: sum(c * c for c in v) > 1e-2))))
    x[1] = x[0] + draw(bond_lengths()) * A * first
    parent[1] = 0
    children[0].append(1)
    for p in range(2, n):
        i = p - 1 if shape in ("chain", "ring") else draw(st.integers(0, p - 1))
        j = parent[i] if parent[i] >= 0 else children[i][0]
        e = unit(x[j] - x[i]) if np.linalg.norm(x[j] - x[i]) > 0 else np.array([0.0, 0.0, 1.0])
        u, v = perpendicular_frame(e)
        theta = draw(bond_angles())
        phi = draw(st.one_of(st.floats(-PI, PI), st.sampled_from((0.0, PI / 2, PI))))
        direction = math.cos(theta) * e + math.sin(theta) * (math.cos(phi) * u
                                                             + math.sin(phi) * v)
        x[p] = x[i] + draw(bond_lengths()) * A * direction
        parent[p], ref[p] = i, j
        children[i].append(p)
    cons = []
    for p in range(1, n):
        i = parent[p]
        cons.append(("distance", (p, i)))
        if shape == "ring":
            continue
        j = ref[p]
        if j >= 0 and draw(st.booleans()):
            cons.append(("angle", (p, i, j)))
        k = ref[i] if ref[i] >= 0 else (parent[j] if j >= 0 and parent[j] >= 0 else -1)
        if j >= 0 and k >= 0 and len({p, i, j, k}) == 4 and draw(st.booleans()):
            cons.append(("torsion", (p, i, j, k)))
    if shape == "ring" and n >= 3:
        cons.append(("distance", (n - 1, 0)))
    return x, cons


def rigid_point_sets(min_points=2, max_points=12):
    """Random point sets for rigid clusters (units of A), some nearly degenerate."""
    @st.composite
    def points(draw):
        n = draw(st.integers(min_points, max_points))
        seed = draw(st.integers(0, 2**32 - 1))
        rng = np.random.default_rng(seed)
        x = rng.normal(size=(n, 3)) * draw(st.sampled_from((1.0, 2.0, 5.0)))
        squash = draw(st.sampled_from((1.0, 1.0, 1.0, 0.1, 1e-3, 0.0)))
        x[:, 2] *= squash  # flat (planar) clusters
        if draw(st.booleans()) and n >= 3:
            # nearly collinear: squash y too
            x[:, 1] *= draw(st.sampled_from((1e-2, 1e-4, 1e-8)))
        return x
    return points()


@st.composite
def constraint_systems(draw):
    """(x0, ConstraintSet) from trees, rings, rigid clusters or the quadrimer."""
    source = draw(st.sampled_from(("tree", "tree", "tree", "cluster", "quadrimer")))
    if source == "tree":
        x, items = draw(trees())
        cons = []
        for kind, particles in items:
            target = draw(targets_for(kind, measure(kind, x, particles)))
            cls = {"distance": DistanceConstraint, "angle": AngleConstraint,
                   "torsion": TorsionConstraint}[kind]
            cons.append(cls(*particles, target))
    else:
        if source == "cluster":
            pts = draw(rigid_point_sets(min_points=2))
            try:
                particle = builders.rigid_cluster(pts, 2 * A, validate=False)
            except HSHAKEError:
                assume(False)
        else:
            particle = builders.rigid_quadrimer(2 * A)
        x = np.array(particle.coordinates)
        cons = []
        for c in particle.constraints:
            value = measure(c.kind, x, c.particles)
            cons.append(type(c)(*c.particles, draw(targets_for(c.kind, value))))
    n_free = draw(st.sampled_from((0, 0, 1, 2)))  # unconstrained beads: the second part
    if n_free:
        far = x.max(axis=0) + np.array([3.0, 0.0, 0.0]) * A
        extra = far + np.arange(n_free)[:, None] * np.array([2.5 * A, 0.3 * A, 0.0])
        x = np.vstack([x, extra])
    return x, ConstraintSet(cons, len(x))


@st.composite
def mobilities(draw, x):
    """(mobility, x shifted above its wall where there is one)."""
    model = draw(st.sampled_from(("free", "rpy", "wall")))
    platform = draw(st.sampled_from(PLATFORMS))
    if model == "free":
        return FreeDraining(A, ETA, platform=platform), x
    if model == "rpy":
        return RPY(A, ETA, platform=platform), x
    wall_z = draw(st.sampled_from((0.0, -3.7, 12.25)))
    gap = draw(st.one_of(st.sampled_from((1e-3, 0.01, 0.5, 0.999, 1.0, 1.001, 2.0)),
                         st.floats(1e-3, 4.0)))
    x = x.copy()
    x[:, 2] += wall_z + gap * A - x[:, 2].min()
    return RPYWall(A, ETA, wall_z=wall_z, platform=platform), x


def displacements():
    """Largest displacement of a step, in units of A: from tiny to a bead size."""
    return st.one_of(st.sampled_from((0.0, 1e-12, 1e-8, 1e-4, 1e-2, 0.1, 0.5, 1.0, 2.0)),
                     st.floats(1e-6, 1.0))


def prediction(draw, x0, mobility):
    """(x_pred, dt, forces): an Euler step of random forces, scaled to a drawn size."""
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    forces = rng.normal(size=x0.shape) * draw(st.sampled_from((0.0, 1.0, 1.0, 1e3)))
    u = mobility.apply(x0, forces)
    size = draw(displacements()) * A
    speed = float(np.abs(u).max())
    dt = size / speed if speed > 0 and size > 0 else draw(st.sampled_from((1.0, 1e-3)))
    dt = dt if dt > 0 and math.isfinite(dt) else 1.0
    return x0 + dt * u, dt, forces


def describe(x_pred, x0, cs, mobility, dt, solver, tolerance):
    with np.printoptions(precision=17, floatmode="unique", threshold=10**6):
        note(f"x0 = np.{x0!r}")
        note(f"x_pred = np.{x_pred!r}")
        note(f"constraints = {list(cs)!r}")
        note(f"mobility = {mobility!r}; dt = {dt!r}; solver = {solver!r}; "
             f"tolerance = {tolerance!r}")


# --------------------------------------------------------------------------
# the solvers


def check_solve(x_pred, x0, cs, mobility, dt, solver, tolerance, max_iterations):
    """Run one solve and check every property; returns the result or the error."""
    describe(x_pred, x0, cs, mobility, dt, solver, tolerance)
    x_pred_copy, x0_copy = x_pred.copy(), x0.copy()
    try:
        x, result = hshake.solve(x_pred, x0, cs, mobility, dt, solver=solver,
                                 tolerance=tolerance, max_iterations=max_iterations)
    except HSHAKEError as exc:
        note(f"raised {type(exc).__name__}: {exc}")
        np.testing.assert_array_equal(x_pred, x_pred_copy)
        np.testing.assert_array_equal(x0, x0_copy)
        return exc
    np.testing.assert_array_equal(x_pred, x_pred_copy)
    np.testing.assert_array_equal(x0, x0_copy)
    assert result.success
    assert x.shape == x_pred.shape and np.isfinite(x).all()
    assert np.isfinite(result.multipliers).all() and math.isfinite(result.residual)
    residuals = cs.residuals(x)
    note(f"residuals = {residuals!r}")
    # |σ| < χ·scale is tested as a product in the solver, here as a quotient
    assert residuals.max(initial=0.0) < tolerance * (1.0 + 1e-12)
    assert result.residual == pytest.approx(residuals.max(initial=0.0), rel=1e-12, abs=0.0)
    if solver == "shake_star" or not mobility.has_hydrodynamic_interactions:
        free = cs.unconstrained_particles(len(x))
        np.testing.assert_array_equal(x[free], x_pred[free])
    return result


@fuzz_settings(400)
@given(data=st.data())
def test_success_means_constraints_hold(data):
    x0, cs = data.draw(constraint_systems(), label="system")
    mobility, x0 = data.draw(mobilities(x0), label="mobility")
    x_pred, dt, _ = prediction(data.draw, x0, mobility)
    solver = data.draw(st.sampled_from(SOLVERS), label="solver")
    tolerance = data.draw(st.sampled_from((1e-4, 1e-6, 1e-8, 1e-10, 1e-12)), label="tol")
    check_solve(x_pred, x0, cs, mobility, dt, solver, tolerance, max_iterations=200)


@fuzz_settings(60)
@given(data=st.data())
def test_all_solvers_agree_on_what_they_accept(data):
    """Every solver on the same problem: each ends in success or a package error."""
    x0, cs = data.draw(constraint_systems(), label="system")
    mobility, x0 = data.draw(mobilities(x0), label="mobility")
    x_pred, dt, _ = prediction(data.draw, x0, mobility)
    outcomes = {}
    for solver in SOLVERS:
        outcomes[solver] = check_solve(x_pred, x0, cs, mobility, dt, solver, 1e-8, 300)
    # two converged solves of the same equations end near each other
    # unless one is SHAKE* (deliberately wrong with HI); not asserted: a far-off
    # set can have several solutions.  Recorded for the report only.
    note({s: type(o).__name__ for s, o in outcomes.items()})


@fuzz_settings(60)
@given(data=st.data())
def test_direct_solver_returns_the_prediction(data):
    """``direct`` applies no correction: x_pred back, unchanged, inputs untouched."""
    x0, cs = data.draw(constraint_systems(), label="system")
    mobility, x0 = data.draw(mobilities(x0), label="mobility")
    x_pred, dt, _ = prediction(data.draw, x0, mobility)
    before = x_pred.copy()
    try:
        x, result = hshake.solve(x_pred, x0, cs, mobility, dt, solver="direct")
    except HSHAKEError:
        np.testing.assert_array_equal(x_pred, before)
        return
    np.testing.assert_array_equal(x_pred, before)
    np.testing.assert_array_equal(x, x_pred)
    assert x is not x_pred
    assert result.nit == 0


@fuzz_settings(60)
@given(data=st.data())
def test_non_finite_prediction_is_an_error(data):
    """A NaN/inf in x_pred is reported by a package error, never returned."""
    x0, cs = data.draw(constraint_systems(), label="system")
    mobility, x0 = data.draw(mobilities(x0), label="mobility")
    x_pred, dt, _ = prediction(data.draw, x0, mobility)
    bad = data.draw(st.integers(0, len(x0) - 1), label="bad particle")
    x_pred = x_pred.copy()
    x_pred[bad, data.draw(st.integers(0, 2))] = data.draw(st.sampled_from((np.nan, np.inf,
                                                                          -np.inf)))
    solver = data.draw(st.sampled_from(SOLVERS), label="solver")
    describe(x_pred, x0, cs, mobility, dt, solver, 1e-8)
    before = x_pred.copy()
    with pytest.raises(HSHAKEError):
        hshake.solve(x_pred, x0, cs, mobility, dt, solver=solver, tolerance=1e-8)
    np.testing.assert_array_equal(x_pred, before)


@fuzz_settings(80)
@given(data=st.data())
def test_step_is_finite_or_a_package_error(data):
    """dynamics.step with every scheme: finite positions or an HSHAKEError."""
    x0, cs = data.draw(constraint_systems(), label="system")
    mobility, x0 = data.draw(mobilities(x0), label="mobility")
    _, dt, forces = prediction(data.draw, x0, mobility)
    scheme = data.draw(st.sampled_from(dynamics.SCHEMES), label="scheme")
    solver = data.draw(st.sampled_from(hshake.SOLVERS), label="solver")
    describe(x0, x0, cs, mobility, dt, solver, 1e-8)
    note(f"scheme = {scheme!r}; forces = np.{forces!r}")
    before = x0.copy()
    try:
        x, report = dynamics.step(x0, lambda y: forces, mobility, cs, dt, scheme=scheme,
                                  solver=solver, tolerance=1e-8, max_iterations=200)
    except HSHAKEError:
        np.testing.assert_array_equal(x0, before)
        return
    np.testing.assert_array_equal(x0, before)
    assert np.isfinite(x).all()
    if solver != "direct" and len(cs):
        assert cs.residuals(x).max() < 1e-8 * (1.0 + 1e-12)


# --------------------------------------------------------------------------
# mobility matrices


@st.composite
def bead_configurations(draw, min_beads=1, max_beads=12):
    """Random bead centres (units of A), with overlapping and nearly touching pairs."""
    n = draw(st.integers(min_beads, max_beads))
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    spread = draw(st.sampled_from((0.5, 2.0, 5.0, 20.0)))
    x = rng.uniform(-spread, spread, size=(n, 3)) * A
    if n >= 2 and draw(st.booleans()):
        # a close pair: overlapping, touching or nearly coincident
        sep = draw(st.sampled_from((1e-6, 1e-4, 1e-2, 0.5, 1.0, 1.999, 2.0, 2.001)))
        x[1] = x[0] + sep * A * unit(rng.normal(size=3))
    return x


def spd_check(m, what):
    assert np.isfinite(m).all(), what
    scale = np.abs(m).max()
    np.testing.assert_allclose(m, m.T, rtol=0, atol=1e-13 * scale, err_msg=what)
    w = np.linalg.eigvalsh(0.5 * (m + m.T))
    note(f"{what}: eigenvalues {w[:3]!r} ... {w[-1]!r}")
    assert w[0] > 0.0, f"{what} is not positive definite: smallest eigenvalue {w[0]:g}"
    np.linalg.cholesky(0.5 * (m + m.T))


@pytest.mark.parametrize("platform", PLATFORMS)
@fuzz_settings(80)
@given(x=bead_configurations(), rotation=st.booleans())
def test_rpy_is_symmetric_positive_definite(platform, x, rotation):
    with np.printoptions(precision=17, floatmode="unique"):
        note(f"x = np.{x!r}")
    mob = RPY(A, ETA, platform=platform)
    spd_check(mob.matrix(x, rotation=rotation), "RPY matrix")
    f = np.random.default_rng(len(x)).normal(size=x.shape)
    np.testing.assert_allclose(mob.apply(x, f), (mob.matrix(x) @ f.ravel()).reshape(-1, 3),
                               rtol=1e-10, atol=1e-12 * mob.stokes_mobility * np.abs(f).max())


@pytest.mark.parametrize("platform", PLATFORMS)
@fuzz_settings(80)
@given(x=bead_configurations(),
       wall_z=st.sampled_from((0.0, -2.5, 7.125)),
       lowest=st.one_of(st.sampled_from((1e-3, 0.01, 0.5, 0.999999, 1.0, 1.000001, 1.5)),
                        st.floats(1e-3, 5.0)),
       rotation=st.booleans(), stack=st.booleans())
def test_rpy_wall_is_symmetric_positive_definite(platform, x, wall_z, lowest, rotation,
                                                 stack):
    """Every centre above the wall (some beads overlapping it): SPD."""
    x = x.copy()
    if stack:
        # a tower straight above the lowest bead: every height from `lowest` up
        x[:, :2] = x[:1, :2] + 1e-3 * np.arange(len(x))[:, None]
        x[:, 2] = np.sort(x[:, 2] - x[:, 2].min())
    x[:, 2] += wall_z + lowest * A - x[:, 2].min()
    with np.printoptions(precision=17, floatmode="unique"):
        note(f"x = np.{x!r}; wall_z = {wall_z!r}")
    mob = RPYWall(A, ETA, wall_z=wall_z, platform=platform)
    spd_check(mob.matrix(x, rotation=rotation), "RPYWall matrix")
    f = np.random.default_rng(len(x)).normal(size=x.shape)
    np.testing.assert_allclose(mob.apply(x, f), (mob.matrix(x) @ f.ravel()).reshape(-1, 3),
                               rtol=1e-10, atol=1e-12 * mob.stokes_mobility * np.abs(f).max())


@fuzz_settings(40)
@given(x=bead_configurations(min_beads=2))
def test_platforms_agree_on_the_mobility(x):
    if len(PLATFORMS) < 2:
        pytest.skip("one platform only")
    for make in (lambda p: RPY(A, ETA, platform=p),
                 lambda p: RPYWall(A, ETA, wall_z=x[:, 2].min() - 0.7 * A, platform=p)):
        mats = [make(p).matrix(x, rotation=True) for p in PLATFORMS]
        for m in mats[1:]:
            np.testing.assert_allclose(m, mats[0], rtol=1e-10,
                                       atol=1e-13 * np.abs(mats[0]).max())


# --------------------------------------------------------------------------
# rigid clusters


def _well_conditioned(x):
    """Independent test: no near-coincident beads and clearly not collinear."""
    d = np.linalg.norm(x[:, None] - x[None], axis=-1)
    off = d[~np.eye(len(x), dtype=bool)]
    if off.min() < 1e-3 * off.max():
        return False
    if len(x) >= 3:
        sv = np.linalg.svd(x - x.mean(axis=0), compute_uv=False)
        if sv[1] < 0.05 * sv[0]:
            return False
    return True


@fuzz_settings(120)
@given(pts=rigid_point_sets(), shift=st.sampled_from((0.0, 1e3, -37.5)))
def test_rigid_cluster_has_full_rank_and_holds(pts, shift):
    pts = pts + shift
    with np.printoptions(precision=17, floatmode="unique"):
        note(f"points = np.{pts!r}")
    try:
        particle = builders.rigid_cluster(pts, 2 * A)
    except HSHAKEError as exc:
        note(f"raised {type(exc).__name__}: {exc}")
        assert not _well_conditioned(pts), "a well-conditioned point set was rejected"
        return
    n = len(pts)
    cs = particle.constraints
    assert len(cs) == (1 if n == 2 else 3 * n - 6)
    x = np.array(particle.coordinates)
    np.testing.assert_allclose(x, pts - pts.mean(axis=0), rtol=0,
                               atol=1e-12 * max(1.0, np.abs(pts).max()))
    assert cs.residuals(x).max() < 1e-10
    # the constraints are translation invariant: they hold at the input too
    assert cs.residuals(pts).max() < 1e-8
    jac = cs.jacobian(x)
    jac /= np.linalg.norm(jac, axis=1, keepdims=True)
    sv = np.linalg.svd(jac, compute_uv=False)
    assert int(np.sum(sv > 1e-8 * sv[0])) == len(cs)
    # rigid motions keep every constraint
    rng = np.random.default_rng(n)
    q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    moved = x @ q.T + rng.normal(size=3)
    assert cs.residuals(moved).max() < 1e-8
