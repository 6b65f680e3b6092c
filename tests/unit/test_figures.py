"""The figures of ``openmm-hshake run`` (studies.figures), the paper figures' titles and the
default grids of ``error-vs-time``.

The run figures are drawn from tiny synthetic trajectories of every scene (a few frames of
a slow drift, a synthetic solver CSV); one test goes through the real ``run`` command with
the plot swapped for :func:`figures.plot_run`.  Matplotlib draws with Agg (no display).
"""

import dataclasses
import importlib
import json
import math
import re

import matplotlib

matplotlib.use("Agg")

import numpy as np
import openmm.unit as u
import pytest
from matplotlib.collections import LineCollection, PatchCollection

from openmm_hshake import analysis, cli
from openmm_hshake.studies import accuracy, figures, scenes
from openmm_hshake.studies.paper import chain, common, friction, pairs
from openmm_hshake.studies.paper.data import PAPER_TABLE_V

# the package exports the function tilted_wall under the module's name
tilted_wall = importlib.import_module("openmm_hshake.studies.paper.tilted_wall")

#: What an axis label's unit may be: every label ends with one in brackets.
UNIT = re.compile(r"\((?:µm|s|degrees|dimensionless|beads|number|per step|a = [\d.]+ µm)\)$")

SOLVER_HEADER = ('#"Step","Time (ps)","Iterations","Mean iterations","Mobility products",'
                 '"Max relative residual","Worst constraint","Step wall time (s)","Sub-steps",'
                 '"Step size (ps)"')


def _solver_csv(path, times_s, tolerance=1e-6):
    lines = [SOLVER_HEADER]
    for k, t in enumerate(times_s[1:], start=1):
        lines.append(f"{10 * k},{t * 1e12},{3 + k % 2},{3.4},{5},{0.5 * tolerance},"
                     f"{None if k == 1 else 0},0.001,0,{1e10}")
    path.write_text("\n".join(lines) + "\n")
    return path


def _synthetic_run(setup, n_frames=6, dt_s=0.5):
    """Frames (nm) of a slow drift along +x and −z with a slight rotation, and their times."""
    x0 = np.array(setup.scene.positions.value_in_unit(u.nanometer))
    times = np.arange(n_frames) * dt_s
    frames = []
    for k, t in enumerate(times):
        c = x0.mean(axis=0)
        ang = 0.02 * k
        rot = np.array([[math.cos(ang), 0, math.sin(ang)], [0, 1, 0],
                        [-math.sin(ang), 0, math.cos(ang)]])
        frames.append((x0 - c) @ rot.T + c + np.array([300.0, 0.0, -100.0]) * t)
    return np.array(frames), times


def _labels(fig):
    out = []
    for ax in fig.axes:
        if not ax.get_visible():
            continue
        out += [ax.get_xlabel(), ax.get_ylabel()]
    return out


def _check_units(fig):
    for ax in fig.axes:
        for label in (ax.get_xlabel(), ax.get_ylabel()):
            assert label, f"an axis without a label in {ax.get_title()!r}"
            assert UNIT.search(label), f"no unit in {label!r}"


def _side_views(fig):
    return [ax for ax in fig.axes if ax.get_xlabel() in ("x (µm)", "x − x_com (µm)")
            and ax.get_ylabel() == "z (µm)"]


EXPECTED = {
    "dimer-wall": {"x (µm)", "z (µm)", "t (s)", "Q (degrees)", "Z/a (a = 1.0005 µm)"},
    "sedimenting-pair": {"x (µm)", "z (µm)", "t (s)", "Q (degrees)", "R/a (a = 1.0005 µm)",
                         "height of the pair's centre, z − z(0) (µm)",
                         "RSD-right − RSD-left: x separation of the centres (µm)"},
    "chain32": {"t (s)", "centre-of-mass displacement (µm)", "end-to-end distance |G| (µm)",
                "x − x_com (µm)", "z (µm)"},
    "friction-chain": {"t (s)", "C = N F_s / (3πηD U_x) (dimensionless)", "x (µm)", "z (µm)"},
    "aggregation": {"x (µm)", "z (µm)", "y (µm)", "t (s)",
                    "clusters (number) / largest cluster (beads)", "cluster size (beads)",
                    "clusters of that size (number)"},
}


@pytest.fixture(scope="module")
def setups():
    return {name: scenes.make_scene(name, platform="reference") for name in scenes.SCENES}


@pytest.mark.parametrize("name", sorted(scenes.SCENES))
def test_scene_figure_axes_and_units(name, setups, tmp_path):
    setup = setups[name]
    frames, times = _synthetic_run(setup)
    log = _solver_csv(tmp_path / "solver.csv", times, setup.tolerance)
    out = figures.plot_run(None, setup, {"time_s": times}, log, frames)  # no PNG: fast
    fig = out["scene"]
    assert EXPECTED[name] <= set(_labels(fig)), sorted(set(_labels(fig)))
    _check_units(fig)
    _check_units(out["solver"])
    assert type(setup.mobility).__name__ in fig.get_suptitle()
    # no top view of a wall scene where y is 0 (only aggregation has one: its y is not)
    ys = [ax for ax in fig.axes if ax.get_ylabel() == "y (µm)"]
    assert (name == "aggregation") == bool(ys)
    # beads are circles of the true radius (1 µm diameter) in the side views
    diameter = 2 * setup.mobility.radius.value_in_unit(u.micrometer)
    views = _side_views(fig)
    assert views
    for ax in views:
        colls = [c for c in ax.collections if isinstance(c, PatchCollection)]
        assert colls
        for path in colls[0].get_paths():
            ext = path.get_extents()
            assert ext.width == pytest.approx(diameter, rel=1e-6)
            assert ext.height == pytest.approx(diameter, rel=1e-6)


@pytest.mark.parametrize("name, drawn", [("dimer-wall", True), ("aggregation", True),
                                         ("sedimenting-pair", False), ("chain32", False),
                                         ("friction-chain", False)])
def test_wall_drawn_where_near(name, drawn, setups, tmp_path):
    """The wall (z = 0) is drawn in the side views of the scenes near it; the far one is a
    note; the unbounded scenes have none."""
    setup = setups[name]
    frames, times = _synthetic_run(setup)
    fig = figures.plot_run(None, setup, {"time_s": times}, None, frames)["scene"]
    lines = [ln for ax in _side_views(fig) for ln in ax.lines
             if np.allclose(ln.get_ydata(), 0.0) and len(ln.get_ydata()) == 2]
    assert bool(lines) == drawn
    notes = [t.get_text() for ax in _side_views(fig) for t in ax.texts]
    assert any("wall at z = 0 µm" in t for t in notes) == (name == "friction-chain")


def test_bonds_only_inside_particles(setups):
    pair = setups["sedimenting-pair"]
    assert sorted(figures.scene_bonds(pair)) == [(0, 1), (2, 3)]
    assert figures.scene_bonds(setups["chain32"]) == [(i, i + 1) for i in range(31)]
    assert figures.scene_bonds(setups["aggregation"]) == []
    quad = scenes.sedimenting_pair(particle="rsq")
    bonds = figures.scene_bonds(quad)
    assert len(bonds) == 6 and all((i < 4) == (j < 4) for i, j in bonds)


def test_pair_figure_bonds_and_observables(setups, tmp_path):
    setup = setups["sedimenting-pair"]
    frames, times = _synthetic_run(setup)
    fig = figures.plot_run(None, setup, {"time_s": times}, None, frames)["scene"]
    (view,) = _side_views(fig)
    segs = [s for c in view.collections if isinstance(c, LineCollection) for s in c.get_segments()]
    assert len(segs) == 2 * len(figures._snapshots(len(frames)))  # one bond per dimer
    x = frames / 1000.0
    for seg in segs:  # each joins bead 0-1 or 2-3 of one frame
        ends = np.array(seg)
        assert any(np.allclose(ends, x[k][[i, j]][:, [0, 2]]) for k in range(len(x))
                   for i, j in ((0, 1), (2, 3)))
    r_ax = next(ax for ax in fig.axes if ax.get_ylabel().startswith("R/a"))
    a_nm = setup.scene.template(next(iter(setup.groups))).analytical_properties[
        "major_semi_axis"].value_in_unit(u.nanometer)
    ia, ib = list(setup.groups.values())
    np.testing.assert_allclose(r_ax.lines[0].get_ydata(),
                               analysis.pair_separation(frames, ia, ib, scale=a_nm))


def test_friction_figure_has_eq62_line(setups):
    setup = setups["friction-chain"]
    frames, times = _synthetic_run(setup, dt_s=1e-3)
    fig = figures.plot_run(None, setup, {"time_s": times}, None, frames)["scene"]
    ax = next(a for a in fig.axes if a.get_ylabel().startswith("C = "))
    eq62 = analysis.friction_eq62(setup.mobility, frames[0])
    assert any(ln.get_label().startswith("Eq. 62") and np.allclose(ln.get_ydata(), eq62)
               for ln in ax.lines)
    c = next(ln for ln in ax.lines if "mean U_x" in ln.get_label()).get_ydata()
    assert np.all(np.isfinite(c)) and np.all(c > 0)


def test_aggregation_clusters_from_the_bond_log(setups, tmp_path):
    setup = setups["aggregation"]
    frames, times = _synthetic_run(setup)
    old = {"step": 900, "time_ps": 0.1e12, "beads": [5, 6], "distance_nm": 1100.0,
           "constraints": [["distance", [5, 6], 1100.0]]}
    events = [{"step": 50, "time_ps": 0.6e12, "beads": [0, 1], "distance_nm": 1100.0,
               "constraints": [["distance", [0, 1], 1100.0]]},
              {"step": 150, "time_ps": 1.6e12, "beads": [1, 2], "distance_nm": 1100.0,
               "constraints": [["distance", [1, 2], 1100.0], ["angle", [0, 1, 2], 2.0]]}]
    # the log is appended to: a former run's event comes first and is ignored
    (tmp_path / "bonds.jsonl").write_text("\n".join(json.dumps(e) for e in [old, *events]))
    log = _solver_csv(tmp_path / "solver.csv", times)
    fig = figures.plot_run(None, setup, {"time_s": times}, log, frames)["scene"]
    ax = next(a for a in fig.axes if a.get_ylabel().startswith("clusters (number)"))
    n = ax.lines[0].get_ydata()
    assert n.tolist() == [36, 36, 35, 35, 34, 34]
    assert ax.lines[1].get_ydata().tolist() == [1, 1, 2, 2, 3, 3]
    (side,) = _side_views(fig)
    segs = [s for c in side.collections if isinstance(c, LineCollection) for s in c.get_segments()]
    assert len(segs) == 2  # the two distance bonds, not the angle
    # without the log: clusters of beads closer than the contact distance
    labels = figures.clusters_over_time(frames, times, contact_nm=1150.0)
    assert (labels == np.arange(36)).all()
    moved = frames.copy()
    moved[:, 1] = moved[:, 0] + [1100.0, 0.0, 0.0]
    labels = figures.clusters_over_time(moved, times, contact_nm=1150.0)
    assert labels[0, 1] == 0 and len(np.unique(labels[0])) == 35


def test_plot_solver(tmp_path):
    times = np.arange(5) * 0.01
    log = _solver_csv(tmp_path / "solver.csv", times, 1e-6)
    fig = figures.plot_solver(tmp_path / "s.png", log, tolerance=1e-6)
    assert (tmp_path / "s.png").stat().st_size > 1000
    assert set(_labels(fig)) == {"t (s)", "constraint-solver iterations (per step)",
                                 "largest relative constraint residual (dimensionless)"}
    _check_units(fig)
    it_ax, res_ax = fig.axes
    np.testing.assert_allclose(it_ax.lines[0].get_xdata(), times[1:])
    assert any(np.allclose(ln.get_ydata(), 1e-6) for ln in res_ax.lines)
    # the run command's own solver CSV
    run_log = tmp_path / "run_solver.csv"
    run_log.write_text("#step,time_s,iterations,mean_iterations,mobility_products,"
                       "max_relative_residual,worst_constraint,step_wall_time_s,substeps\n"
                       + "".join(f"{10 * k},{float(t)!r},{2 + k},2.5,3,1e-7,,0.001,0\n"
                                 for k, t in enumerate(times[1:], start=1)))
    fig = figures.plot_solver(None, run_log)
    np.testing.assert_allclose(fig.axes[0].lines[0].get_xdata(), times[1:])
    np.testing.assert_allclose(fig.axes[0].lines[0].get_ydata(), np.arange(3, 7))
    np.testing.assert_allclose(fig.axes[1].lines[0].get_ydata(), 1e-7)
    empty = tmp_path / "empty.csv"
    empty.write_text(SOLVER_HEADER + "\n")
    assert figures.plot_solver(None, empty).axes


def test_plot_run_checks_its_input(setups):
    setup = setups["dimer-wall"]
    frames, times = _synthetic_run(setup)
    with pytest.raises(ValueError, match="times for"):
        figures.plot_run(None, setup, {"time_s": times[:-1]}, None, frames)
    with pytest.raises(ValueError, match="shape"):
        figures.plot_run(None, setup, {"time_s": times}, None, frames[:, :, :2])
    out = figures.plot_run(None, setup, {"time_s": times[:1]}, None, frames[:1])
    assert out["solver"] is None and out["scene"].axes
    # a scene of its own: side view and heights
    other = dataclasses.replace(setups["sedimenting-pair"], name="my-scene")
    fig = figures.plot_run(None, other, {"time_s": times}, None,
                           _synthetic_run(other)[0])["scene"]
    assert {"x (µm)", "z (µm)", "t (s)", "centre-of-mass height z (µm)"} == set(_labels(fig))
    _check_units(fig)


def test_cli_run_writes_the_physics_and_solver_figures(tmp_path, capsys):
    """The run command draws its figures with figures.plot_run."""
    assert cli.main(["run", "dimer-wall", "--steps", "20", "--report-interval", "5",
                     "--output", str(tmp_path), "--quiet"]) == 0
    capsys.readouterr()
    out = tmp_path / "dimer-wall"
    for png in ("summary.png", "solver.png"):
        assert (out / png).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


# --------------------------------------------------------------------------
# the paper's figures name the mobility that ran


def _titles(figs):
    return [ax.get_title() for fig in figs for ax in fig.axes] + [
        fig.get_suptitle() for fig in figs]


@pytest.mark.parametrize("kind", ["rpy_wall", "lubricated_rpy_wall"])
def test_friction_figure_names_the_model(kind, tmp_path):
    rows = [{"N": n, "C63": 2.0 + n / 10, "eq62": 2.0 + n / 10, "eq58": 2.1 + n / 10,
             "C63_star": 1.9 + n / 10, "dev_63_projection": 1e-9, "dev_63_62": 1e-8,
             "U_z_over_U_x": 1e-5} for n in (5, 10)]
    model = common._mobility(kind)
    figs = friction._plot_friction(None, rows, PAPER_TABLE_V, "v", None, model)
    assert figs == []
    result = common.Reproduction("table-v", "t", True)
    figs = friction._plot_friction(result, rows, PAPER_TABLE_V, "v", tmp_path, model)
    titles = _titles(figs)
    name = type(model).__name__
    assert any(f"{name} (ours)" in t for t in titles), titles
    assert not any("RPB" in t for t in titles)
    assert result.figures == [str(tmp_path / "table_v.png")]


def test_friction_table_names_the_lubricated_model(tmp_path, monkeypatch):
    """End to end: the lubricated model's table is titled with it, not with "RPB"."""
    figs = []
    monkeypatch.setattr(friction, "_save", lambda fig, *a: figs.append(fig))
    friction.friction_table("iv", sizes=(5,), mobility="lubricated_rpy_wall", output=tmp_path)
    titles = _titles(figs)
    assert any("LubricatedRPYWall (ours)" in t for t in titles), titles
    assert not any("RPB" in t for t in titles)


@pytest.fixture
def no_png(monkeypatch):
    """The paper modules' figures are built but not written (faster)."""
    def save(fig, result, output, name):
        result.figures.append(name)
    for module in (chain, pairs, tilted_wall):
        monkeypatch.setattr(module, "_save", save)


def test_tilted_wall_figures_name_the_models(tmp_path, no_png):
    t = np.linspace(0.0, 100.0, 11)
    runs = {j: {"regime": "glides", "t": t, "Z": 3 + 0.01 * t, "S": -0.1 * t,
                "Q": 60 + 0.1 * t, "mobility": "lubricated_rpy_wall",
                "scheme": "rk4_projected"} for j in (2.5, 5.0)}
    drift = (np.linspace(0, 180, 7), np.sin(np.radians(np.linspace(0, 180, 7))))
    result = common.Reproduction("tilted-wall-rsd", "t", True)
    figs = tilted_wall._plot_wall(result, "rsd", runs, drift, tmp_path,
                                  common._mobility("lubricated_rpy_wall"),
                                  common._mobility("lubricated_rpy"))
    titles = _titles(figs)
    assert any("RSD, LubricatedRPYWall, rk4_projected" in x for x in titles), titles
    assert any("isolated RSD (LubricatedRPY)" in x for x in titles), titles
    assert not any("RPYWall," in x and "Lubricated" not in x for x in titles)


def test_pair_and_chain_figures_name_the_models(tmp_path, no_png):
    t = np.linspace(0.0, 100.0, 21)
    traj = {"t": t, "R": 3 + 0.01 * t, "Q": 1.8 * t, "Z": -0.5 * t,
            "mobility": "lubricated_rpy", "scheme": "rk4_projected"}
    wall = {"t": t, "R": 3 + 0.01 * t, "Q": 1.8 * t, "Z": 800 - 0.5 * t,
            "mobility": "lubricated_rpy_wall"}
    rc = {20.0: {"runs": [{"separation": 3.0, "periodic": True, "R_max": 5.0},
                          {"separation": 8.0, "periodic": False}], "extrapolated": None}}
    result = common.Reproduction("pair-rsd", "t", True)
    result.summary["bounded"] = {"T_u": 1.0, "W_u": 1.0}
    figs = pairs._plot_pair(result, "rsd", {3.0: traj}, wall, [], rc, tmp_path, 2.0)
    titles = _titles(figs)
    assert any("RSD pair, LubricatedRPY, rk4_projected" in x for x in titles), titles
    assert any("(LubricatedRPYWall)" in x for x in titles), titles

    trajs = {s: np.zeros((3, 32, 3)) + np.arange(32)[None, :, None] * 1000.0
             for s in ("hshake", "shake_star")}
    tt = np.array([0.0, 0.1, 0.2])
    result = common.Reproduction("chain32", "t", True)
    figs = chain._plot_chain(result, tt, tt, tt + 1, tt + 1, (1.0, 0.0, 1.0), trajs, 0.1,
                             tmp_path, common._mobility("rpy_wall"), 0.01)
    titles = _titles(figs)
    assert any("32-sphere chain, RPYWall, Euler δt = 0.01 s" in x for x in titles), titles
    assert not any(", RPY," in x for x in titles)


def test_model_label():
    assert common._model_label("lubricated_rpy_wall") == "LubricatedRPYWall"
    assert common._model_label(common._mobility("rpy")) == "RPY"
    assert common._model_label("something") == "something"


# --------------------------------------------------------------------------
# error-vs-time: one list of scenes, a default grid for each


def test_one_list_of_scenes():
    names = scenes.all_scene_names()
    assert names[:len(scenes.SCENES)] == list(scenes.SCENES)
    assert set(names) == set(scenes.SCENES) | set(accuracy.PROBLEMS)
    assert len(names) == len(set(names))
    assert list(scenes.describe()) == names
    assert "rpy-chain5" in names and "error-vs-time only" in scenes.describe()["rpy-chain5"]
    assert set(accuracy.DEFAULT_GRIDS) == set(names)
    with pytest.raises(ValueError, match="rpy-chain5"):
        accuracy.make_problem("no-such-scene")


def test_cli_scenes_lists_every_scene(capsys):
    assert cli.main(["scenes"]) == 0
    listed = capsys.readouterr().out
    for name in scenes.all_scene_names():
        assert re.search(rf"^{re.escape(name)}\s+\S", listed, flags=re.M), listed


@pytest.mark.parametrize("name", scenes.all_scene_names())
def test_default_grid_is_well_formed(name):
    grid = accuracy.default_grid(name)
    steps, t_end = grid["timesteps"], grid["t_end"]
    assert len(steps) == 4 and len(set(steps)) == 4
    assert steps == sorted(steps, reverse=True) and all(s > 0 for s in steps)
    assert t_end == pytest.approx(10 * steps[0])  # the CLI's "10 x the largest step"
    for dt in steps:
        accuracy._steps(t_end, dt)  # t_end is a whole number of every step
    # at least the half-way sample time besides t_end, for a check of the order over time
    assert all(accuracy._steps(0.5 * t_end, dt) for dt in steps)
    problem = accuracy.make_problem(name)
    assert accuracy.default_grid(problem) == grid


def test_default_grid_of_other_problems():
    setup = scenes.make_scene("chain32")
    setup.name = "my-chain"
    grid = accuracy.default_grid(setup)
    assert grid["timesteps"] == pytest.approx([0.04, 0.02, 0.01, 0.005])
    assert grid["t_end"] == pytest.approx(0.4)
    problem = accuracy.rpy_chain5()
    problem.name = "my-problem"
    assert accuracy.default_grid(problem) is None
    with pytest.raises(ValueError, match="give the time steps"):
        accuracy.error_vs_time(problem, schemes=["euler"], error_tolerances=[])
    with pytest.raises(ValueError, match="unknown scene"):
        accuracy.default_grid("no-such-scene")


def test_error_vs_time_uses_the_default_grid():
    study = accuracy.error_vs_time("rpy-chain5", schemes=["euler"], error_tolerances=[],
                                   reference={"estimate_error": False})
    grid = accuracy.DEFAULT_GRIDS["rpy-chain5"]
    assert [r["timestep"] for r in study.rows] == list(grid["timesteps"])
    assert study.rows[0]["t_end"] == grid["t_end"]
    order = study.orders()[("euler", "hshake", 1e-10)]["order"]
    assert order == pytest.approx(1.0, abs=0.05)


def test_cli_error_vs_time_rpy_chain5_without_timesteps(tmp_path, capsys):
    assert cli.main(["error-vs-time", "rpy-chain5", "--schemes", "euler", "--no-adaptive",
                     "--no-reference-estimate", "--output", str(tmp_path), "--quiet",
                     "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert sorted({r["timestep"] for r in data["rows"]}, reverse=True) == list(
        accuracy.DEFAULT_GRIDS["rpy-chain5"]["timesteps"])


@pytest.mark.validate
def test_default_study_of_the_sedimenting_pair_has_orders():
    """``openmm-hshake error-vs-time sedimenting-pair`` with its defaults (≈ 15 s)."""
    tol = scenes.make_scene("sedimenting-pair").tolerance
    study = accuracy.error_vs_time("sedimenting-pair", tolerances=[tol])
    assert study.rows[0]["t_end"] == accuracy.DEFAULT_GRIDS["sedimenting-pair"]["t_end"]
    assert all(r["status"] == "ok" for r in study.rows)
    orders = {k[0]: v["order"] for k, v in study.orders().items()}
    assert set(orders) == set(accuracy.FIXED_SCHEMES)
    assert all(math.isfinite(o) and o > 0 for o in orders.values()), orders
    assert orders["euler"] == pytest.approx(1.0, abs=0.2)
    assert orders["rk4"] == pytest.approx(1.0, abs=0.2)  # unprojected stages: first order
    assert orders["rk4_projected"] == pytest.approx(4.0, abs=0.4)


@pytest.mark.validate
@pytest.mark.parametrize("name", scenes.all_scene_names())
def test_default_grid_gives_positive_orders(name):
    """Every scene's default grid, fixed steps only, at the CLI's tolerance."""
    tol = (1e-10 if name in accuracy.PROBLEMS else scenes.make_scene(name).tolerance)
    study = accuracy.error_vs_time(name, tolerances=[tol], error_tolerances=[])
    orders = {k[0]: v["order"] for k, v in study.orders().items()}
    assert set(orders) == set(accuracy.FIXED_SCHEMES)
    assert all(math.isfinite(o) and o > 0.5 for o in orders.values()), orders
    assert orders["rk4_projected"] == pytest.approx(4.0, abs=0.4)
