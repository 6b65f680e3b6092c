"""Long chains (N = 256, 1000) and large displacements per step (10 %, 50 %, 100 % of D)."""

import numpy as np
import pytest

import stress_cases as sc
from openmm_hshake import dynamics
from openmm_hshake.errors import ConvergenceError

pytestmark = pytest.mark.stress


@pytest.mark.parametrize("n", [256, 1000])
@pytest.mark.parametrize("solver", ["hshake", "newton"])
def test_long_chain(n, solver):
    problem = sc.long_chain(n)
    n_steps = 3 if (n == 1000 and solver == "newton") else 8
    trial = sc.run_trial(problem, sc.stokes_dt(0.1), n_steps, solver=solver)
    assert trial.ok, trial.describe()
    # the iteration counts do not blow up with the chain length
    assert trial.nit_max <= (40 if solver == "hshake" else 6), trial.iterations


@pytest.mark.parametrize("n", [256, 1000])
def test_long_chain_hshake_and_newton_agree(n):
    """Both solve Eq. (12) with σ = 0: the same positions to well within the tolerance."""
    problem = sc.long_chain(n)
    dt = sc.stokes_dt(0.1)
    out = {}
    for solver in ("hshake", "newton"):
        out[solver], _ = dynamics.step(problem.x0, problem.forces, problem.mobility,
                                       problem.constraints, dt, solver=solver,
                                       tolerance=1e-10)
    diff = np.abs(out["hshake"] - out["newton"]).max() / sc.DIAMETER
    assert diff < 1e-7


@pytest.mark.parametrize("fraction", [0.1, 0.5, 1.0])
@pytest.mark.parametrize("solver", ["hshake", "newton"])
def test_large_displacement_per_step(fraction, solver):
    """10 % and 50 % of D per step run; at 100 % (the limit): runs, or a clear error."""
    problem = sc.random_force_chain()
    trial = sc.run_trial(problem, sc.stokes_dt(fraction), 20, solver=solver)
    assert not trial.silent, trial.describe()
    if fraction < 1.0:
        assert trial.ok, trial.describe()
        assert trial.max_disp == pytest.approx(fraction, rel=0.1)


@pytest.mark.parametrize("solver", ["hshake", "newton"])
def test_twice_the_limit_fails_clearly_and_fast(solver):
    """2 D per step: a ConvergenceError, and a diverging HSHAKE says so within a few sweeps."""
    problem = sc.random_force_chain()
    x = problem.x0
    with pytest.raises(ConvergenceError) as info:
        for _ in range(20):
            x, _ = dynamics.step(x, problem.forces, problem.mobility, problem.constraints,
                                 sc.stokes_dt(2.0), solver=solver)
    err = info.value
    assert err.result is not None and not err.result.success
    assert err.constraint_index is not None and len(err.particle_indices) == 2
    if solver == "hshake":
        assert err.result.status == 5 and "diverged" in str(err)
        assert err.result.nit < 50
    assert "singular linearisation" not in str(err)


def test_diverging_solve_does_not_overflow_or_warn():
    """The divergence guard stops before any overflow (warnings are errors here)."""
    problem = sc.random_force_chain()
    for fraction in (2.0, 5.0, 20.0, 100.0):
        for solver in ("hshake", "shake_star", "coupled", "newton", "direct_correction"):
            try:
                x, _ = dynamics.step(problem.x0, problem.forces, problem.mobility,
                                     problem.constraints, sc.stokes_dt(fraction),
                                     solver=solver, max_iterations=300)
            except ConvergenceError as exc:
                assert np.isfinite(exc.result.multipliers).all()
                continue
            assert np.isfinite(x).all()
            assert problem.constraints.residuals(x).max() < 1e-6
