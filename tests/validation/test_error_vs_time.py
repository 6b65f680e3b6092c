"""Error against run time (accuracy.error_vs_time) on a tiny grid.

The scene is the dimensionless 5-bead RPY chain of benchmarks/bench_order.py
(smooth: constant forces, no contacts), so the orders are clean: Euler 1,
stage-projected RK4 4.  The reference combination is part of the grid at the
reference time step, so its error must vanish.  The default adaptive runs
(Heun–Euler and Bogacki–Shampine at error tolerances 1e-2 … 1e-5 bead radii,
as VariableHSHAKEIntegrator) are part of the same study.
"""

import csv
import math

import numpy as np
import openmm.unit as u
import pytest

from openmm_hshake import cli, scenes
from openmm_hshake.studies import accuracy

T_END = 4.0
TIMESTEPS = [0.8, 0.4, 0.2, 0.05]
REF = {"scheme": "rk4_projected", "solver": "hshake", "timestep": 0.05, "tolerance": 1e-12}
N_ADAPTIVE = len(accuracy.ADAPTIVE_SCHEMES) * len(accuracy.ERROR_TOLERANCES)


@pytest.fixture(scope="module")
def study():
    return accuracy.error_vs_time("rpy-chain5", schemes=["euler", "rk4_projected"],
                                  solvers=["hshake"], timesteps=TIMESTEPS,
                                  tolerances=[1e-12], t_end=T_END, reference=REF)


def test_csv_columns(study, tmp_path):
    path = study.to_csv(tmp_path / "study.csv")
    with open(path, newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 2 * len(TIMESTEPS) + N_ADAPTIVE
    required = {"scene", "scheme", "solver", "timestep", "tolerance", "n_steps", "t_end",
                "status", "rms_error", "rms_error_max", "observable", "observable_reference",
                "observable_error", "wall_time_s", "wall_per_sim_time",
                "mobility_products_per_step", "force_evaluations_per_step",
                "apply_per_step", "matrix_per_step", "iterations_per_step", "resolved",
                "pareto", "mode", "error_tolerance", "rejections", "mean_timestep",
                "min_timestep", "max_timestep", "force_evaluations_total"}
    assert required <= set(rows[0])
    assert any(c.startswith("rms_error_at_") for c in rows[0])
    assert all(r["status"] == "ok" for r in rows)
    fixed = [r for r in rows if r["mode"] == "fixed"]
    adaptive = [r for r in rows if r["mode"] == "adaptive"]
    assert len(fixed) == 2 * len(TIMESTEPS) and len(adaptive) == N_ADAPTIVE
    for r in fixed:
        assert int(r["n_steps"]) == round(T_END / float(r["timestep"]))
        assert float(r["wall_time_s"]) > 0
        expected_forces = 1.0 if r["scheme"] == "euler" else 4.0
        assert float(r["force_evaluations_per_step"]) == expected_forces
        assert math.isnan(float(r["error_tolerance"])) and int(r["rejections"]) == 0
        assert float(r["mean_timestep"]) == float(r["timestep"]) == float(r["max_timestep"])
    for r in adaptive:
        assert float(r["error_tolerance"]) in accuracy.ERROR_TOLERANCES
        assert r["tolerance"] == "1e-12"  # the main constraint tolerance
        n = int(r["n_steps"])
        assert float(r["mean_timestep"]) == pytest.approx(T_END / n)
        assert float(r["max_timestep"]) >= float(r["mean_timestep"]) * (1 - 1e-12)
        assert float(r["wall_time_s"]) > 0
        # every stage, and the forces at each accepted step's start
        stages = len(accuracy.dynamics.get_scheme(r["scheme"]).weights)
        assert float(r["force_evaluations_per_step"]) >= stages


def test_reference_combination_has_zero_error(study):
    (row,) = [r for r in study.rows if r["scheme"] == REF["scheme"]
              and r["solver"] == REF["solver"] and r["timestep"] == REF["timestep"]]
    assert row["rms_error"] < 1e-14
    assert row["observable_error"] < 1e-14
    # the reference is converged far below the errors being measured
    assert study.reference.error_estimate[-1] < 1e-12


def test_adaptive_error_falls_with_the_tolerance(study):
    rows = sorted([r for r in study.adaptive_rows if r["scheme"] == "heun_euler"],
                  key=lambda r: -r["error_tolerance"])
    errors = [r["rms_error"] for r in rows]
    steps = [r["n_steps"] for r in rows]
    assert len(rows) == len(accuracy.ERROR_TOLERANCES)
    assert all(b < a for a, b in zip(errors, errors[1:])), errors
    assert all(b > a for a, b in zip(steps, steps[1:])), steps
    assert all(r["resolved"] for r in rows)
    slope = study.tolerance_slopes()[("heun_euler", "hshake", 1e-12)]
    assert 0.8 < slope["slope"] < 1.15, slope


@pytest.fixture(scope="module")
def tight():
    """Bogacki–Shampine at tight tolerances, and Heun with fixed steps next to adaptive ones."""
    return accuracy.error_vs_time("rpy-chain5", schemes=["heun_euler"], solvers=["hshake"],
                                  timesteps=TIMESTEPS, tolerances=[1e-12], t_end=T_END,
                                  reference=REF, error_tolerances=[1e-5, 1e-6, 1e-7],
                                  adaptive_schemes=["bogacki_shampine"])


def test_bogacki_shampine_error_falls_with_the_tolerance(tight):
    rows = sorted(tight.adaptive_rows, key=lambda r: -r["error_tolerance"])
    errors = [r["rms_error"] for r in rows]
    assert [r["scheme"] for r in rows] == ["bogacki_shampine"] * 3
    assert all(b < a for a, b in zip(errors, errors[1:])), errors
    slope = tight.tolerance_slopes()[("bogacki_shampine", "hshake", 1e-12)]
    assert 0.8 < slope["slope"] < 1.15, slope


def test_fixed_step_embedded_pair_has_its_order(tight):
    # heun_euler with fixed steps: second order, fitted from the fixed rows only
    (key,) = tight.orders()
    assert key == ("heun_euler", "hshake", 1e-12)
    assert abs(tight.orders()[key]["order"] - 2.0) < 0.2
    assert tight.orders()[key]["n_fitted"] == len(TIMESTEPS)


def test_observed_orders(study):
    orders = study.orders()
    euler = orders[("euler", "hshake", 1e-12)]
    projected = orders[("rk4_projected", "hshake", 1e-12)]
    assert abs(euler["order"] - 1.0) < 0.1
    assert euler["n_fitted"] == len(TIMESTEPS)
    assert abs(projected["order"] - 4.0) < 0.3
    assert projected["n_fitted"] >= 2  # the reference point itself is not resolved
    assert set(orders) == {("euler", "hshake", 1e-12), ("rk4_projected", "hshake", 1e-12)}


def test_pareto_front_is_non_dominated(study):
    cost = study.column("wall_time_s")
    err = study.column("rms_error")
    front = study.column("pareto").astype(bool)
    assert front.any()
    assert len(front) == 2 * len(TIMESTEPS) + N_ADAPTIVE  # adaptive rows compete too
    n = len(cost)
    for i in range(n):
        dominated = any(cost[j] <= cost[i] and err[j] <= err[i]
                        and (cost[j] < cost[i] or err[j] < err[i]) for j in range(n))
        if front[i]:
            # no point, on or off the front, is both cheaper and more accurate
            assert not dominated
        else:
            # every point off the front is beaten by (or duplicates) a front point
            assert any(cost[j] <= cost[i] and err[j] <= err[i] for j in np.flatnonzero(front))


def test_pareto_mask_independent_cases():
    cost = [1.0, 2.0, 3.0, 0.5, 2.0]
    err = [1.0, 0.5, 0.6, 2.0, 0.5]
    assert accuracy.pareto_mask(cost, err).tolist() == [True, True, False, True, False]
    assert not accuracy.pareto_mask([1.0, math.nan], [1.0, 0.1])[1]


def test_plot_and_json(study, tmp_path):
    png = study.plot(tmp_path / "study.png")
    assert png.stat().st_size > 10_000
    js = study.to_json(tmp_path / "study.json")
    assert js.stat().st_size > 0


def test_grid_validation():
    with pytest.raises(ValueError, match="integer multiple"):
        accuracy.error_vs_time("rpy-chain5", schemes=["euler"], timesteps=[0.3],
                               t_end=1.0, reference={"estimate_error": False})


def test_cli(tmp_path, capsys):
    rc = cli.main(["error-vs-time", "rpy-chain5", "--schemes", "euler", "--timesteps", "0.5",
                   "0.25", "--t-end", "1", "--tolerances", "1e-10", "--solvers", "hshake",
                   "newton", "--output", str(tmp_path), "--quiet"])
    assert rc == 0
    out = capsys.readouterr().out
    assert "observed orders" in out
    assert out.count(" adaptive ") == len(accuracy.ADAPTIVE_SCHEMES) * len(
        accuracy.ERROR_TOLERANCES) * 2  # two solvers
    for ext in ("csv", "png", "json"):
        assert (tmp_path / f"rpy-chain5_error_vs_time.{ext}").exists()


def test_friction_chain_scene():
    setup = scenes.make_scene("friction-chain", n_beads=5)
    x = setup.scene.positions.value_in_unit(u.micrometer)
    assert x.shape == (5, 3)
    assert np.allclose(np.diff(x[:, 0]), 1.1)
    assert np.allclose(x[:, 2], 10 * (5 + 0.1 * 4))
    assert len(setup.scene.constraints) == 4
    assert setup.scheme == "rk4" and setup.tolerance == 1e-10
    assert setup.timestep.value_in_unit(u.second) == pytest.approx(1e-4)
