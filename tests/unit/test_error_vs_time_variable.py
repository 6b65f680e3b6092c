"""The adaptive (VariableHSHAKEIntegrator) runs of accuracy.error_vs_time, on exact solutions.

Two dimensionless problems with free-draining beads (a = η = 1, μ0 = 1/6π)
whose trajectories are known in closed form, so the reference is the exact
solution, not a converged run:

* a rigid dimer (one distance constraint) pushed by equal constant forces:
  uniform translation, which every scheme integrates exactly; an adaptive
  run is exact at the sample times only if it lands on them;
* three free beads on a linear spring to the origin, F = −k x: exponential
  decay x0 exp(−μ0 k t), where the error falls with the error tolerance.
"""

import json
import math

import numpy as np
import pytest

from openmm_hshake import cli, dynamics
from openmm_hshake.constraints import ConstraintSet, DistanceConstraint
from openmm_hshake.hydro import FreeDraining
from openmm_hshake.studies import accuracy

MU0 = 1.0 / (6.0 * math.pi)


def _exact_reference(problem, t_end, sample_times, exact):
    frames = np.array([exact(t) for t in sample_times])
    zeros = np.zeros(len(sample_times))
    obs = np.asarray(problem.observable(frames, np.asarray(sample_times)), dtype=float)
    return accuracy.ReferenceRun("exact", "exact", 0.0, 0.0, t_end, np.asarray(sample_times),
                                 frames, obs, 0.0, zeros, {}, zeros)


def _translating_dimer():
    x0 = np.array([[0.0, 0.0, 0.0], [2.5, 0.0, 0.0]])
    f = np.array([[0.3, 1.0, -0.5], [0.3, 1.0, -0.5]])
    problem = accuracy.Problem(
        "translating-dimer", "rigid dimer, constant forces", x0, lambda x: f,
        FreeDraining(1.0, 1.0), ConstraintSet([DistanceConstraint(0, 1, 2.5)]),
        length_scale=2.0, observable=lambda frames, times: frames[:, 0, 1],
        observable_name="y of bead 0", observable_relative=False)
    return problem, lambda t: x0 + MU0 * f * t


def _decay(k=3.0):
    x0 = np.array([[1.0, 0.0, 0.0], [0.0, 2.0, 0.0], [0.0, 0.5, -1.5]])
    problem = accuracy.Problem(
        "spring-decay", "free beads on a linear spring", x0, lambda x: -k * x,
        FreeDraining(1.0, 1.0), ConstraintSet([]), length_scale=2.0,
        observable=lambda frames, times: np.linalg.norm(frames[:, 1], axis=1),
        observable_name="|r_1|")
    return problem, lambda t: x0 * math.exp(-MU0 * k * t)


def test_adaptive_runs_land_on_the_sample_times():
    problem, exact = _translating_dimer()
    t_end = 2.0
    samples = [0.3, 0.7, 1.3, 2.0]  # uneven: the step before each is trimmed
    ref = _exact_reference(problem, t_end, samples, exact)
    study = accuracy.error_vs_time(problem, schemes=["euler"], timesteps=[0.1], t_end=t_end,
                                   sample_times=samples, reference=ref, tolerances=[1e-10],
                                   error_tolerances=[1e-2, 1e-4])
    rows = study.adaptive_rows
    assert len(rows) == 4 and all(r["status"] == "ok" for r in rows)
    for r in rows:
        # uniform translation is integrated exactly: any miss of a sample time
        # would show as |v| × (the miss), v ≈ 0.06
        for col in study.sample_columns:
            assert r[col] < 1e-13, (r["scheme"], r["error_tolerance"], col, r[col])
        assert r["n_steps"] >= len(samples)
        assert r["mean_timestep"] == pytest.approx(t_end / r["n_steps"])
        assert r["timestep"] == r["mean_timestep"]
        assert 0 < r["min_timestep"] <= r["max_timestep"]
        assert r["rejections"] == 0  # the error estimate of a translation is 0


def test_max_timestep_bounds_the_steps():
    problem, exact = _translating_dimer()
    ref = _exact_reference(problem, 2.0, [2.0], exact)
    study = accuracy.error_vs_time(problem, schemes=[], timesteps=[0.1], t_end=2.0,
                                   sample_times=[2.0], reference=ref, tolerances=[1e-10],
                                   adaptive_schemes=["heun_euler"], error_tolerances=[1e-2],
                                   max_timestep=0.25)
    (row,) = study.rows
    assert row["max_timestep"] <= 0.25 * (1 + 1e-12)
    assert row["n_steps"] >= 8
    assert study.metadata["max_timestep"] == 0.25


@pytest.fixture(scope="module")
def decay_study():
    problem, exact = _decay()
    t_end, samples = 8.0, [2.0, 4.0, 6.0, 8.0]
    ref = _exact_reference(problem, t_end, samples, exact)
    return accuracy.error_vs_time(problem, schemes=["euler", "rk4"], timesteps=[1.0, 0.5, 0.25],
                                  t_end=t_end, reference=ref, tolerances=[1e-12],
                                  error_tolerances=[1e-3, 1e-4, 1e-5, 1e-6])


@pytest.mark.parametrize("scheme", ["heun_euler", "bogacki_shampine"])
def test_error_falls_as_the_tolerance_tightens(decay_study, scheme):
    rows = sorted([r for r in decay_study.adaptive_rows if r["scheme"] == scheme],
                  key=lambda r: -r["error_tolerance"])
    assert [r["error_tolerance"] for r in rows] == [1e-3, 1e-4, 1e-5, 1e-6]
    errors = [r["rms_error"] for r in rows]
    steps = [r["n_steps"] for r in rows]
    assert all(b < a for a, b in zip(errors, errors[1:])), errors
    assert all(b > a for a, b in zip(steps, steps[1:])), steps
    # the local error estimate bounds the global error well enough here
    for r in rows:
        assert r["rms_error"] < 10 * r["error_tolerance"]
    slope = decay_study.tolerance_slopes()[(scheme, "hshake", 1e-12)]
    assert 0.6 < slope["slope"] < 1.3, slope
    assert slope["n_steps"] == steps[::-1]  # by increasing error tolerance


def test_orders_are_of_fixed_steps_only(decay_study):
    orders = decay_study.orders()
    assert set(orders) == {("euler", "hshake", 1e-12), ("rk4", "hshake", 1e-12)}
    assert abs(orders[("euler", "hshake", 1e-12)]["order"] - 1.0) < 0.15
    # no constraints: RK4 is fourth order
    assert abs(orders[("rk4", "hshake", 1e-12)]["order"] - 4.0) < 0.3
    assert set(decay_study.tolerance_slopes()) == {("heun_euler", "hshake", 1e-12),
                                                   ("bogacki_shampine", "hshake", 1e-12)}


def test_pareto_front_covers_both_modes(decay_study):
    cost = decay_study.column("wall_time_s")
    err = decay_study.column("rms_error")
    mask = accuracy.pareto_mask(cost, err)
    assert [r["pareto"] for r in decay_study.rows] == mask.tolist()
    # an adaptive row that is cheaper than everything joins the front
    rows = [dict(r) for r in decay_study.rows]
    fastest = min(r["wall_time_s"] for r in rows)
    best = min(r["rms_error"] for r in rows if r["mode"] == "adaptive")
    (tight,) = [r for r in rows if r["mode"] == "adaptive" and r["rms_error"] == best]
    tight["wall_time_s"] = 0.5 * fastest
    marked = accuracy.ErrorStudy(accuracy.Problem("x", "", None, None, None, None), rows,
                                 decay_study.reference, decay_study.sample_times,
                                 decay_study.metadata)
    assert tight["pareto"]
    assert sum(r["pareto"] for r in marked.rows) >= 1


def test_table_plot_and_json(decay_study, tmp_path):
    table = decay_study.table()
    assert table.count("adaptive") == 8 and table.count("fixed") == 6
    assert "bogacki_shampine" in decay_study.tolerance_slopes_table()
    assert decay_study.plot(tmp_path / "s.png").stat().st_size > 10_000
    path = decay_study.to_json(tmp_path / "s.json")
    back = accuracy.ErrorStudy.from_json(path)
    assert [r["mode"] for r in back.rows] == [r["mode"] for r in decay_study.rows]
    assert back.tolerance_slopes().keys() == decay_study.tolerance_slopes().keys()
    data = json.loads(path.read_text())
    assert {d["scheme"] for d in data["tolerance_slopes"]} == {"heun_euler", "bogacki_shampine"}
    # a study written before the adaptive runs reads back as fixed-step rows
    for row in data["rows"]:
        for key in ("mode", "error_tolerance", "rejections", "mean_timestep", "min_timestep",
                    "max_timestep", "force_evaluations_total"):
            row.pop(key)
    data["rows"] = data["rows"][:6]
    (tmp_path / "old.json").write_text(json.dumps(data))
    old = accuracy.ErrorStudy.from_json(tmp_path / "old.json")
    assert all(r["mode"] == "fixed" and r["rejections"] == 0 for r in old.rows)
    assert old.orders().keys() == decay_study.orders().keys()
    assert old.plot(tmp_path / "old.png").exists()


def test_grid_defaults_and_validation():
    import inspect

    params = inspect.signature(accuracy.error_vs_time).parameters
    # the fixed grid does not grow with the registered schemes
    assert params["schemes"].default == ("euler", "rk4", "rk4_projected")
    assert params["error_tolerances"].default == accuracy.ERROR_TOLERANCES
    assert all(dynamics.get_scheme(s).adaptive for s in accuracy.ADAPTIVE_SCHEMES)
    problem, exact = _translating_dimer()
    ref = _exact_reference(problem, 1.0, [1.0], exact)
    kw = dict(schemes=[], timesteps=[0.5], t_end=1.0, sample_times=[1.0], reference=ref)
    with pytest.raises(ValueError, match="embedded error estimate"):
        accuracy.error_vs_time(problem, adaptive_schemes=["rk4"], **kw)
    with pytest.raises(ValueError, match="positive"):
        accuracy.error_vs_time(problem, error_tolerances=[0.0], **kw)
    study = accuracy.error_vs_time(problem, error_tolerances=[], **kw)
    assert study.rows == []


def test_cli_adaptive_options(tmp_path, capsys):
    argv = ["error-vs-time", "rpy-chain5", "--schemes", "euler", "--timesteps", "0.5", "0.25",
            "--t-end", "1", "--tolerances", "1e-10", "--output", str(tmp_path), "--quiet"]
    assert cli.main(argv + ["--adaptive-schemes", "heun_euler", "--error-tolerances", "1e-2",
                            "1e-3"]) == 0
    out = capsys.readouterr().out
    assert out.count("adaptive ") >= 2
    assert "slope of log RMS error against log error tolerance" in out
    data = json.loads((tmp_path / "rpy-chain5_error_vs_time.json").read_text())
    assert sorted(r["mode"] for r in data["rows"]) == ["adaptive", "adaptive", "fixed", "fixed"]
    assert cli.main(argv + ["--no-adaptive", "--name", "plain"]) == 0
    data = json.loads((tmp_path / "plain_error_vs_time.json").read_text())
    assert [r["mode"] for r in data["rows"]] == ["fixed", "fixed"]
    assert "error tolerance" not in capsys.readouterr().out
    # the default: the three fixed-step schemes and both embedded pairs
    assert cli.main(["error-vs-time", "rpy-chain5", "--timesteps", "0.5", "--t-end", "0.5",
                     "--error-tolerances", "1e-2", "--output", str(tmp_path), "--name",
                     "default", "--quiet", "--json"]) == 0
    printed = json.loads(capsys.readouterr().out)
    data = json.loads((tmp_path / "default_error_vs_time.json").read_text())
    assert len(printed["rows"]) == len(data["rows"])
    schemes = [(r["mode"], r["scheme"]) for r in data["rows"]]
    assert schemes == [("fixed", "euler"), ("fixed", "rk4"), ("fixed", "rk4_projected"),
                       ("adaptive", "heun_euler"), ("adaptive", "bogacki_shampine")]
