"""Error against run time (accuracy.error_vs_time) on a tiny grid.

The scene is the dimensionless 5-bead RPY chain of benchmarks/bench_order.py
(smooth: constant forces, no contacts), so the orders are clean: Euler 1,
stage-projected RK4 4.  The reference combination is part of the grid at the
reference time step, so its error must vanish.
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


@pytest.fixture(scope="module")
def study():
    return accuracy.error_vs_time("rpy-chain5", schemes=["euler", "rk4_projected"],
                                  solvers=["hshake"], timesteps=TIMESTEPS,
                                  tolerances=[1e-12], t_end=T_END, reference=REF)


def test_csv_columns(study, tmp_path):
    path = study.to_csv(tmp_path / "study.csv")
    with open(path, newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 2 * len(TIMESTEPS)
    required = {"scene", "scheme", "solver", "timestep", "tolerance", "n_steps", "t_end",
                "status", "rms_error", "rms_error_max", "observable", "observable_reference",
                "observable_error", "wall_time_s", "wall_per_sim_time",
                "mobility_products_per_step", "force_evaluations_per_step",
                "apply_per_step", "matrix_per_step", "iterations_per_step", "resolved",
                "pareto"}
    assert required <= set(rows[0])
    assert any(c.startswith("rms_error_at_") for c in rows[0])
    assert all(r["status"] == "ok" for r in rows)
    for r in rows:
        assert int(r["n_steps"]) == round(T_END / float(r["timestep"]))
        assert float(r["wall_time_s"]) > 0
        expected_forces = 1.0 if r["scheme"] == "euler" else 4.0
        assert float(r["force_evaluations_per_step"]) == expected_forces


def test_reference_combination_has_zero_error(study):
    (row,) = [r for r in study.rows if r["scheme"] == REF["scheme"]
              and r["solver"] == REF["solver"] and r["timestep"] == REF["timestep"]]
    assert row["rms_error"] < 1e-14
    assert row["observable_error"] < 1e-14
    # the reference is converged far below the errors being measured
    assert study.reference.error_estimate[-1] < 1e-12


def test_observed_orders(study):
    orders = study.orders()
    euler = orders[("euler", "hshake", 1e-12)]
    projected = orders[("rk4_projected", "hshake", 1e-12)]
    assert abs(euler["order"] - 1.0) < 0.1
    assert euler["n_fitted"] == len(TIMESTEPS)
    assert abs(projected["order"] - 4.0) < 0.3
    assert projected["n_fitted"] >= 2  # the reference point itself is not resolved


def test_pareto_front_is_non_dominated(study):
    cost = study.column("wall_time_s")
    err = study.column("rms_error")
    front = study.column("pareto").astype(bool)
    assert front.any()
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
