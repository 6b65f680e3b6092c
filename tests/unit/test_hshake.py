"""The solver family: SHAKE limit, constraint satisfaction, failures."""

import numpy as np
import pytest

from openmm_hshake import dynamics, hshake
from openmm_hshake.constraints.solvers import base as solver_base
from openmm_hshake.constraints import (AngleConstraint, ConstraintSet, DistanceConstraint,
                                       TorsionConstraint)
from openmm_hshake.errors import ConstraintGeometryError, ConvergenceError, NonFiniteForceError
from openmm_hshake.mobility import RPY, FreeDraining, RPYWall
from openmm_hshake.platforms import available_platforms

A, ETA, D = 1.0, 1.0, 2.0


def random_chain(rng, n, bond=1.2 * D, height=None):
    x = [np.zeros(3)]
    while len(x) < n:
        step = rng.normal(size=3)
        cand = x[-1] + bond * step / np.linalg.norm(step)
        if all(np.linalg.norm(cand - y) > 1.05 * D for y in x[:-1]):
            x.append(cand)
    x = np.array(x)
    if height is not None:
        x[:, 2] += height - x[:, 2].min()
    return x


def textbook_shake(x_old, x_pred, pairs, d, tol, max_iter=10000):
    """Ryckaert–Ciccotti–Berendsen SHAKE for equal masses, written independently."""
    x = x_pred.copy()
    for _ in range(max_iter):
        done = True
        for (i, j) in pairs:
            rij = x[i] - x[j]
            diff = rij @ rij - d * d
            if abs(diff) >= tol * d * d:
                done = False
                rij0 = x_old[i] - x_old[j]
                g = diff / (2.0 * 2.0 * (rij @ rij0))
                x[i] -= g * rij0
                x[j] += g * rij0
        if done:
            return x
    raise RuntimeError("textbook SHAKE did not converge")


def test_free_draining_hshake_is_plain_shake(rng, platform):
    n = 12
    x0 = random_chain(rng, n)
    pairs = [(i, i + 1) for i in range(n - 1)]
    cs = ConstraintSet([DistanceConstraint(i, j, 1.2 * D) for i, j in pairs])
    mobility = FreeDraining(A, ETA, platform=platform)
    forces = rng.normal(size=x0.shape) * 3.0
    dt = 0.5
    x_pred = x0 + dt * mobility.apply(x0, forces)
    x, result = hshake.solve(x_pred, x0, cs, mobility, dt, tolerance=1e-12)
    expected = textbook_shake(x0, x_pred, pairs, 1.2 * D, 1e-12)
    assert result.success and result.n_mobility_products == 0
    np.testing.assert_allclose(x, expected, rtol=0, atol=1e-12)


@pytest.mark.parametrize("solver", ["hshake", "shake_star", "coupled", "newton",
                                    "direct_correction"])
def test_constraints_hold_over_1000_steps(solver, rng):
    n = 6
    x = random_chain(rng, n, height=A + 0.5 * D)
    cons = [DistanceConstraint(i, i + 1, 1.2 * D) for i in range(n - 1)]
    u = x[1] - x[2]
    v = x[3] - x[2]
    cons.append(AngleConstraint(1, 2, 3, float(np.arccos(u @ v / np.linalg.norm(u)
                                                            / np.linalg.norm(v)))))
    cs = ConstraintSet(cons)
    mobility = RPYWall(A, ETA)
    force = np.zeros_like(x)
    force[:, 0] = 1.0
    force[:, 2] = 0.2  # lift, keeps the chain off the wall
    dt = 0.05 / mobility.stokes_mobility
    tol = 1e-8
    worst = 0.0
    for _ in range(1000):
        x, report = dynamics.step(x, lambda y: force, mobility, cs, dt, solver=solver,
                                  tolerance=tol)
        worst = max(worst, cs.residuals(x).max())
    assert worst < tol


def test_plain_direct_method_drifts(rng):
    n = 6
    x = random_chain(rng, n)
    cs = ConstraintSet([DistanceConstraint(i, i + 1, 1.2 * D) for i in range(n - 1)])
    mobility = RPY(A, ETA)
    force = rng.normal(size=x.shape)
    dt = 0.05 / mobility.stokes_mobility
    for _ in range(200):
        x, report = dynamics.step(x, lambda y: force, mobility, cs, dt, solver="direct")
    # velocity-level constraints only: the bond lengths drift
    assert cs.residuals(x).max() > 1e-4
    # ... and the report says so instead of claiming convergence
    solve = report.solve
    assert solve.status == 6 and not solve.success and "drifted" in solve.message
    assert solve.residual == cs.residuals(x).max()


def test_hshake_interactions_matter(rng):
    """With HI the second part moves unconstrained particles; SHAKE* leaves them."""
    x = np.vstack([random_chain(rng, 4), [[10.0, 0.0, 0.0]]])
    cs = ConstraintSet([DistanceConstraint(i, i + 1, 1.2 * D) for i in range(3)])
    mobility = RPY(A, ETA)
    f = rng.normal(size=x.shape)
    dt = 0.2 / mobility.stokes_mobility
    x_pred = x + dt * mobility.apply(x, f)
    xh, rh = hshake.solve(x_pred, x, cs, mobility, dt, solver="hshake", tolerance=1e-12)
    xs, rs = hshake.solve(x_pred, x, cs, mobility, dt, solver="shake_star", tolerance=1e-12)
    np.testing.assert_array_equal(xs[4], x_pred[4])
    assert np.linalg.norm(xh[4] - x_pred[4]) > 1e-6
    # Eq. 12 holds for every particle: r = r' + Σ_k Γ_k g_ik
    corr = hshake.LocalCorrection(x, cs, mobility, dt)
    np.testing.assert_allclose(xh, x_pred + corr.full_displacement(rh.multipliers),
                               rtol=0, atol=1e-10)


def test_convergence_error_leaves_input_untouched(rng):
    x0 = random_chain(rng, 10)
    cs = ConstraintSet([DistanceConstraint(i, i + 1, 1.2 * D) for i in range(9)])
    mobility = RPY(A, ETA)
    dt = 5.0 / mobility.stokes_mobility
    x_pred = x0 + dt * mobility.apply(x0, rng.normal(size=x0.shape))
    before = x_pred.copy()
    with pytest.raises(ConvergenceError, match=r"constraint \d+") as info:
        hshake.solve(x_pred, x0, cs, mobility, dt, tolerance=1e-12, max_iterations=2)
    np.testing.assert_array_equal(x_pred, before)
    err = info.value
    assert err.result.nit == 2 and not err.result.success
    assert err.residual > 1e-12 and err.constraint_index == err.result.worst_constraint


def test_nan_force_raises(rng):
    x0 = random_chain(rng, 4)
    cs = ConstraintSet([DistanceConstraint(i, i + 1, 1.2 * D) for i in range(3)])
    f = np.zeros_like(x0)
    f[2, 1] = np.nan
    with pytest.raises(NonFiniteForceError, match=r"\[2\]"):
        dynamics.step(x0, lambda y: f, RPY(A, ETA), cs, 1.0)


def test_result_fields(rng):
    x0 = random_chain(rng, 5)
    cons = [DistanceConstraint(i, i + 1, 1.2 * D) for i in range(4)]
    tau = ConstraintSet([TorsionConstraint(0, 1, 2, 3, 0.0)]).values(x0)[0]
    cons.append(TorsionConstraint(0, 1, 2, 3, tau))
    cs = ConstraintSet(cons)
    mobility = RPY(A, ETA)
    x, report = dynamics.step(x0, lambda y: np.ones_like(y), mobility, cs,
                              0.1 / mobility.stokes_mobility, scheme="rk4")
    r = report.solve
    for name in ("success", "status", "message", "nit", "residual", "worst_constraint",
                 "worst_particles", "n_mobility_products", "multipliers"):
        assert hasattr(r, name)
    assert r.success and r.nit >= 1 and report.n_force_evaluations == 4
    assert r.n_mobility_products <= r.nit  # one stage II product per iteration at most
    assert report.n_mobility_products == 4 + r.n_mobility_products


@pytest.mark.parametrize("matrix_free", [False, True], ids=["assembled", "krylov"])
def test_newton_matches_tight_solution(matrix_free, rng, monkeypatch):
    """Newton converges in a few iterations to the solution of Eq. 12."""
    if matrix_free:
        monkeypatch.setattr(solver_base, "GLOBAL_DENSE_LIMIT", 0)
    n = 40
    x0 = random_chain(rng, n, height=A + 0.3 * D)
    cs = ConstraintSet([DistanceConstraint(i, i + 1, 1.2 * D) for i in range(n - 1)])
    mobility = RPYWall(A, ETA)
    dt = 0.2 / mobility.stokes_mobility
    x_pred = x0 + dt * mobility.apply(x0, rng.normal(size=x0.shape))
    x_n, r_n = hshake.solve(x_pred, x0, cs, mobility, dt, solver="newton", tolerance=1e-10)
    x_h, r_h = hshake.solve(x_pred, x0, cs, mobility, dt, solver="hshake", tolerance=1e-13,
                            max_iterations=100000)
    assert r_n.nit <= 5 < r_h.nit
    assert r_n.residual < 1e-10
    assert (r_n.krylov_iterations > 0) == matrix_free
    step = np.abs(x_pred - x0).max()
    assert np.abs(x_n - x_h).max() < 1e-7 * step


def test_step_plan_skips_what_the_scene_does_not_need(rng):
    """Kernel-call counts prove which work each scene skipped."""
    x0 = random_chain(rng, 6)
    cs = ConstraintSet([DistanceConstraint(i, i + 1, 1.2 * D) for i in range(5)])
    f = rng.normal(size=x0.shape)
    fd = FreeDraining(A, ETA)
    _, rep = dynamics.step(x0, lambda y: f, fd, cs, 0.1 / fd.stokes_mobility, tolerance=1e-10)
    # free draining: the predictor's product only, no stage II, no second part
    assert rep.kernel_calls["apply"] == 1 and rep.solve.n_mobility_products == 0
    assert rep.kernel_calls["stage_one_sweep"] == rep.solve.nit
    rpy = RPY(A, ETA)
    _, rep = dynamics.step(x0, lambda y: f, rpy, cs, 0.1 / rpy.stokes_mobility, tolerance=1e-10)
    # every bead constrained: one dense μ (all beads: the matrix kernel) serves stages
    # I and II; no product beyond the predictor's, no second part
    assert rep.kernel_calls["apply"] == 1 and rep.solve.n_mobility_products == 0
    assert rep.kernel_calls["matrix"] == 1 and rep.kernel_calls["pair_blocks"] == 0
    assert rep.solve.n_block_evaluations == 1
    x1 = np.vstack([x0, [[30.0, 0.0, 0.0]]])
    f1 = np.vstack([f, [[1.0, 0.0, 0.0]]])
    _, rep1 = dynamics.step(x1, lambda y: f1, rpy, cs, 0.1 / rpy.stokes_mobility,
                            tolerance=1e-10)
    # one unconstrained bead: the blocks on P_c only, and exactly one more product, the
    # second part
    assert rep1.kernel_calls["pair_blocks"] == 1 and rep1.kernel_calls["matrix"] == 0
    assert rep1.kernel_calls["apply"] == 2 and rep1.solve.n_mobility_products == 1


@pytest.mark.parametrize("solver", ["hshake", "coupled", "newton"])
def test_dense_and_matrix_free_plans_agree(rng, solver, monkeypatch):
    """Stage II from the dense μ on P_c equals one matrix-free product per iteration."""
    x0 = np.vstack([random_chain(rng, 12), [[0.0, 0.0, 30.0], [5.0, 40.0, 0.0]]])
    cs = ConstraintSet([DistanceConstraint(i, i + 1, 1.2 * D) for i in range(11)])
    mobility = RPY(A, ETA)
    f = rng.normal(size=x0.shape)
    dt = 0.3 / mobility.stokes_mobility
    x_pred = x0 + dt * mobility.apply(x0, f)
    dense_x, dense = hshake.solve(x_pred, x0, cs, mobility, dt, solver=solver, tolerance=1e-12)
    monkeypatch.setattr(solver_base, "GLOBAL_DENSE_LIMIT", 0)
    monkeypatch.setattr(solver_base, "STAGE_TWO_DENSE_LIMIT", 0)
    free_x, free = hshake.solve(x_pred, x0, cs, mobility, dt, solver=solver, tolerance=1e-12)
    np.testing.assert_allclose(dense_x, free_x, rtol=0, atol=1e-11 * D)
    assert dense.nit == free.nit
    assert dense.n_mobility_products == 1  # the second part only
    if solver == "hshake":
        assert free.n_mobility_products == free.nit + 1  # one per stage II


def test_step_halving_rescues_a_hard_step(rng):
    x0 = random_chain(rng, 10)
    cs = ConstraintSet([DistanceConstraint(i, i + 1, 1.2 * D) for i in range(9)])
    mobility = RPY(A, ETA)
    f = rng.normal(size=x0.shape)
    dt = 2.0 / mobility.stokes_mobility  # a displacement of about one bead radius
    kw = dict(tolerance=1e-10, max_iterations=40)
    with pytest.raises((ConvergenceError, ConstraintGeometryError)):
        dynamics.advance(x0, lambda y: f, mobility, cs, dt, max_halvings=0, **kw)
    x, report = dynamics.advance(x0, lambda y: f, mobility, cs, dt, max_halvings=6, **kw)
    assert report.halvings >= 1 and report.n_substeps >= 2
    assert cs.residuals(x).max() < 1e-10


@pytest.mark.parametrize("with_wall", [False, True])
def test_compiled_iteration_matches_the_python_loop(rng, with_wall):
    """The cpu platform's compiled HSHAKE loop against the reference platform's Python loop."""
    if "cpu" not in available_platforms():
        pytest.skip("needs the cpu platform")
    x0 = random_chain(rng, 10) + np.array([0.0, 0.0, 8.0 * A])
    items = [DistanceConstraint(i, i + 1, 1.2 * D) for i in range(9)]
    trial = ConstraintSet([AngleConstraint(2, 3, 4, 2.0), TorsionConstraint(5, 6, 7, 8, 0.7)])
    phi, tau = trial.values(x0) + trial.targets  # the angle and torsion as they are at t0
    items += [AngleConstraint(2, 3, 4, phi), TorsionConstraint(5, 6, 7, 8, tau)]
    mobility = RPYWall(A, ETA) if with_wall else RPY(A, ETA)
    f = rng.normal(size=x0.shape)
    dt = 0.2 / mobility.stokes_mobility
    x_pred = x0 + dt * mobility.apply(x0, f)
    out = {}
    for platform in ("reference", "cpu"):
        cs = ConstraintSet(items, 10, platform=platform)
        for solver in ("hshake", "shake_star"):
            out[platform, solver] = hshake.solve(x_pred, x0, cs, mobility, dt, solver=solver,
                                                 tolerance=1e-12)
    for solver in ("hshake", "shake_star"):
        (xr, rr), (xc, rc) = out["reference", solver], out["cpu", solver]
        np.testing.assert_allclose(xc, xr, rtol=0, atol=1e-12 * D)
        assert rr.nit == rc.nit and rr.status == rc.status == 0


def test_particles_are_the_connected_components(rng):
    """constrained_particle_groups against scipy's connected components."""
    import scipy.sparse
    import scipy.sparse.csgraph

    items = [DistanceConstraint(0, 1, 1.0), DistanceConstraint(1, 2, 1.0),
             AngleConstraint(0, 1, 2, 2.0), DistanceConstraint(5, 6, 1.0),
             DistanceConstraint(8, 9, 1.0), DistanceConstraint(3, 4, 1.0),
             TorsionConstraint(10, 11, 12, 13, 1.0), DistanceConstraint(11, 14, 1.0)]
    cs = ConstraintSet(items, 16)
    rows, cols = [], []
    for row in cs.indices:
        p = row[row >= 0]
        rows += [p[0]] * len(p)
        cols += list(p)
    graph = scipy.sparse.coo_matrix((np.ones(len(rows)), (rows, cols)), shape=(16, 16))
    _, labels = scipy.sparse.csgraph.connected_components(graph, directed=False)
    seen = []
    for beads, cons in cs.particle_groups:
        assert beads.shape[0] == cons.shape[0]
        for b, k in zip(beads, cons):
            assert len(set(labels[b])) == 1  # one component
            assert set(np.flatnonzero(labels == labels[b[0]])) == set(b)  # all of it
            assert set(cs.indices[k][cs.indices[k] >= 0]) <= set(b)
            seen += list(k)
    assert sorted(seen) == list(range(len(cs)))
    shapes = {(b.shape[1], k.shape[1]) for b, k in cs.particle_groups}
    assert shapes == {(3, 3), (2, 1), (5, 2)}


@pytest.mark.parametrize("wall", [False, True])
def test_particle_newton_solves_eq12_for_many_rigid_bodies(rng, wall, monkeypatch):
    """Rigid quadrimers and dimers plus free beads: the same positions as Newton, in a
    few outer cycles where HSHAKE's constraint-by-constraint sweep needs many."""
    from openmm_hshake import builders

    scene = builders.Scene(A)
    quad = builders.rigid_quadrimer(D)
    dimer = builders.rigid_dimer(D)
    for k in range(6):
        scene.add(quad if k % 2 else dimer, center=(5.0 * D * k, 0.0, 3.0 * D),
                  orientation=rng.uniform(0, np.pi))
    x0 = np.asarray(scene.positions._value)
    x0 = np.vstack([x0, [[0.0, 4.0 * D, 3.0 * D], [9.0 * D, -4.0 * D, 5.0 * D]]])
    cs = ConstraintSet(list(scene.constraints), len(x0))
    mobility = RPYWall(A, ETA) if wall else RPY(A, ETA)
    f = rng.normal(size=x0.shape)
    dt = 0.05 * D / (mobility.stokes_mobility * np.abs(f).max())
    x_pred = x0 + dt * mobility.apply(x0, f)
    out = {}
    for limit in (128, 0):  # the dense plan and the matrix-free one
        monkeypatch.setattr(solver_base, "STAGE_TWO_DENSE_LIMIT", limit)
        for solver in ("particle_newton", "newton", "hshake"):
            out[solver, limit] = hshake.solve(x_pred, x0, cs, mobility, dt, solver=solver,
                                              tolerance=1e-12, max_iterations=5000)
    for limit in (128, 0):
        x, r = out["particle_newton", limit]
        assert cs.residuals(x).max() < 1e-12
        np.testing.assert_allclose(x, out["newton", limit][0], rtol=0, atol=1e-9 * D)
        assert r.nit <= 8 and 3 * r.nit < out["hshake", limit][1].nit
    assert out["particle_newton", 0][1].n_mobility_products == out["particle_newton", 0][1].nit + 1
