"""The example script, the analysis notebook and the ``openmm-hshake`` command line.

Everything runs in ``tmp_path``: nothing is written into the repository.
Expected values are computed independently of the code under test (frame
counts from steps and report intervals, times from k · interval · δt, the
paper's time steps and starting geometry).
"""

import json
import math
import re
import subprocess
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import mdtraj  # noqa: E402
import numpy as np  # noqa: E402
import openmm.app as app  # noqa: E402
import openmm.unit as u  # noqa: E402
import pytest  # noqa: E402

from openmm_hshake import analysis, cli, hshake  # noqa: E402

REPO = Path(__file__).resolve().parents[2]
EXAMPLES = REPO / "examples"
SCRIPT = EXAMPLES / "sedimenting_dimer_wall.py"
NOTEBOOK = EXAMPLES / "dimer_wall_analysis.ipynb"

D_NM = 1000.0                       # sphere diameter, 1 µm
A_NM = 0.5 * (1.001 * D_NM + D_NM)  # major semi-axis of the dimer, (d + D)/2
PS_PER_S = 1e12

# the paper's time steps of each scene (Sec. IV A-C), seconds
PAPER_TIMESTEP_S = {"chain32": 0.01, "sedimenting-pair": 0.005, "dimer-wall": 0.01}
PAPER_MOBILITY = {"chain32": "RPY", "sedimenting-pair": "RPY", "dimer-wall": "RPYWall"}
CLI_FILES = {"trajectory.dcd", "topology.cif", "observables.csv", "solver.csv",
             "final_positions.npy", "summary.json", "summary.png", "solver.png"}


def _data_rows(path):
    """Non-empty lines of a CSV file that are not a header or a comment."""
    lines = [ln for ln in Path(path).read_text().splitlines() if ln.strip()]
    return [ln for ln in lines if not ln.startswith("#") and not ln[0].isalpha()]


# --------------------------------------------------------------------------
# the example script


def test_example_script_writes_a_loadable_trajectory(tmp_path):
    steps, interval, dt_s = 50, 10, 0.01
    out = tmp_path / "dimer"
    run = subprocess.run(
        [sys.executable, str(SCRIPT), "--steps", str(steps), "--tilt", "4",
         "--output", str(out), "--report-interval", str(interval)],
        capture_output=True, text=True, timeout=120, cwd=tmp_path)
    assert run.returncode == 0, run.stderr
    for name in ("dimer.dcd", "dimer.cif", "state.csv", "solver.csv"):
        assert (out / name).is_file(), name
        assert (out / name).stat().st_size > 0, name

    n_frames = steps // interval
    assert len(_data_rows(out / "state.csv")) == n_frames
    assert len(_data_rows(out / "solver.csv")) == n_frames

    # mdtraj alone: the right number of frames and beads
    plain = mdtraj.load_dcd(str(out / "dimer.dcd"), top=str(out / "dimer.cif"))
    assert plain.n_frames == n_frames and plain.n_atoms == 2

    # frame k (k = 1 … n) is written after k · interval steps: t = k · interval · δt
    expected_ps = np.arange(1, n_frames + 1) * interval * dt_s * PS_PER_S
    top = app.PDBxFile(str(out / "dimer.cif")).topology
    from_header = analysis.load_dcd(out / "dimer.dcd", top)
    np.testing.assert_allclose(from_header.time, expected_ps, rtol=1e-6)  # float32 header
    exact = analysis.load_dcd(out / "dimer.dcd", top, timestep=dt_s * u.second)
    np.testing.assert_allclose(exact.time, expected_ps, rtol=1e-12)

    # the start: Z/a = 10.36 and Q = 135° (from the mmCIF starting coordinates)
    x0 = app.PDBxFile(str(out / "dimer.cif")).getPositions(asNumpy=True).value_in_unit(
        u.nanometer)
    axis = x0[1] - x0[0]
    assert x0[:, 2].mean() / A_NM == pytest.approx(10.36, abs=1e-4)
    assert math.degrees(math.atan2(axis[0], axis[2])) == pytest.approx(135.0, abs=1e-3)
    assert np.linalg.norm(axis) == pytest.approx(1.001 * D_NM, rel=1e-6)

    # the printed final Z/a and Q agree with the last DCD frame
    final = re.search(r"after .*Z/a = ([-\d.]+), Q = ([-\d.]+)", run.stdout)
    assert final, run.stdout
    x = exact.xyz[-1].astype(float)
    axis = x[1] - x[0]
    assert float(final.group(1)) == pytest.approx(x[:, 2].mean() / A_NM, abs=2e-4)
    assert float(final.group(2)) == pytest.approx(
        math.degrees(math.atan2(axis[0], axis[2])), abs=0.01)
    # the dimer sinks, glides downhill along -x (gravity at J = 4° to the wall plane) and
    # stays rigid; it moves far more along the wall than towards it
    z = exact.xyz[:, :, 2].mean(axis=1) / A_NM
    assert z[-1] < z[0] < 10.36
    glide = -exact.xyz[-1, :, 0].mean() / A_NM
    assert glide > 3.0 * (10.36 - z[-1]) > 0.0
    bond = np.linalg.norm(exact.xyz[:, 1] - exact.xyz[:, 0], axis=1)
    np.testing.assert_allclose(bond, 1.001 * D_NM, rtol=1e-5)


def test_example_script_rejects_bad_arguments(tmp_path):
    run = subprocess.run([sys.executable, str(SCRIPT), "--steps", "0", "--output",
                          str(tmp_path / "x")], capture_output=True, text=True, timeout=60)
    assert run.returncode == 2
    assert "--steps" in run.stderr
    assert not (tmp_path / "x").exists()


# --------------------------------------------------------------------------
# the notebook


def _notebook():
    with open(NOTEBOOK, encoding="utf-8") as fh:
        return json.load(fh)


def test_notebook_is_valid_nbformat_v4():
    nb = _notebook()
    assert nb["nbformat"] == 4 and isinstance(nb["nbformat_minor"], int)
    assert isinstance(nb["metadata"], dict)
    kinds = [c["cell_type"] for c in nb["cells"]]
    assert set(kinds) <= {"code", "markdown", "raw"} and kinds.count("code") >= 3
    for cell in nb["cells"]:
        assert isinstance(cell["source"], (str, list)) and isinstance(cell["metadata"], dict)
        if cell["cell_type"] == "code":
            assert cell["outputs"] == [] and "execution_count" in cell
            src = "".join(cell["source"])
            compile(src, "<cell>", "exec")  # plain Python: no IPython magics
            assert not re.search(r"^\s*[%!]", src, flags=re.M)


@pytest.mark.parametrize("scene, steps, interval", [
    ("chain32", 40, None),
    ("sedimenting-pair", 30, None),
    ("dimer-wall", 40, 8),
])
def test_cli_run(scene, steps, interval, tmp_path, capsys):
    argv = ["run", scene, "--steps", str(steps), "--output", str(tmp_path), "--quiet"]
    if interval is not None:
        argv += ["--report-interval", str(interval)]
    assert cli.main(argv) == 0
    printed = capsys.readouterr().out
    assert scene in printed

    out = tmp_path / scene
    assert CLI_FILES <= {p.name for p in out.iterdir()}
    summary = json.loads((out / "summary.json").read_text())
    dt_s = PAPER_TIMESTEP_S[scene]
    assert summary["scene"] == scene
    assert summary["steps"] == steps
    assert summary["scheme"] == "euler"
    assert summary["solver"] == "hshake"
    assert summary["mobility"] == PAPER_MOBILITY[scene]
    assert summary["tolerance"] == 1e-6
    assert summary["timestep_s"] == pytest.approx(dt_s, rel=1e-12)
    assert summary["simulated_time_s"] == pytest.approx(steps * dt_s, rel=1e-12)
    assert 0.0 <= summary["final_max_relative_residual"] < summary["tolerance"]
    stats = summary["solver_statistics"]
    assert stats["n_steps"] == steps
    assert 1.0 <= stats["mean_iterations"] and stats["max_residual"] < summary["tolerance"]
    assert summary["wall_time_s"] > summary["warmup_s"] > 0  # the first step, timed apart
    assert summary["seconds_per_step"] == pytest.approx(
        (summary["wall_time_s"] - summary["warmup_s"]) / (steps - 1))
    assert set(summary["files"]) == CLI_FILES

    # the default interval is steps // 200, at least 1; the initial frame comes first
    every = interval if interval is not None else max(1, steps // 200)
    n_frames = steps // every
    assert summary["frames"] == n_frames + 1
    assert len(_data_rows(out / "solver.csv")) == n_frames
    traj = mdtraj.load_dcd(str(out / "trajectory.dcd"), top=str(out / "topology.cif"))
    assert traj.n_frames == n_frames

    with open(out / "observables.csv") as fh:
        header = fh.readline().strip().split(",")
    obs = np.atleast_2d(np.loadtxt(out / "observables.csv", delimiter=",", skiprows=1))
    assert obs.shape == (n_frames + 1, len(header))
    # times from the step count (not from the float32 DCD), residuals of the float64 state
    np.testing.assert_array_equal(obs[:, header.index("time_s")],
                                  np.arange(n_frames + 1) * every * dt_s)
    assert obs[:, header.index("max_relative_residual")].max() < summary["tolerance"]
    assert (out / "summary.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"

    col = {name: obs[:, header.index(name)] for name in header}
    if scene == "chain32":
        # pushed along +x from a chain centred at the origin
        assert col["chain_com_x_um"][0] == pytest.approx(0.0, abs=1e-9)
        assert np.all(np.diff(col["chain_com_x_um"]) > 0)
    elif scene == "sedimenting-pair":
        # two dimers at R = 3a, axes vertical, sinking side by side, mirror images
        left = [k for k in header if k.endswith("left_com_x_um")][0].replace("_com_x_um", "")
        right = left.replace("left", "right")
        sep = col[f"{right}_com_x_um"] - col[f"{left}_com_x_um"]
        assert sep[0] == pytest.approx(3 * A_NM / 1000.0, rel=1e-9)
        assert np.all(np.diff(col[f"{left}_com_z_um"]) < 0)
        np.testing.assert_allclose(col[f"{left}_com_z_um"], col[f"{right}_com_z_um"],
                                   atol=1e-6)
        assert col[f"{left}_Q_deg"][0] == pytest.approx(0.0, abs=1e-9)
    else:
        assert col["dimer_com_z_um"][0] * 1000.0 / A_NM == pytest.approx(10.36, rel=1e-9)
        assert col["dimer_Q_deg"][0] == pytest.approx(135.0, abs=1e-9)
        assert np.all(np.diff(col["dimer_com_z_um"]) < 0)


def test_cli_scenes_and_check(capsys):
    assert cli.main(["scenes"]) == 0
    listed = capsys.readouterr().out
    for name in PAPER_TIMESTEP_S:
        assert re.search(rf"^{re.escape(name)}\s+Sec\. IV", listed, flags=re.M), listed

    assert cli.main(["check"]) == 0
    report = capsys.readouterr().out
    assert report.startswith("platforms:") and "reference" in report.splitlines()[0]
    diffs = [float(v) for v in re.findall(r"relative difference (\S+)", report)]
    assert diffs and max(diffs) < 1e-10


def test_cli_rejects_unknown_scene_and_solver(capsys):
    with pytest.raises(SystemExit):
        cli.main(["run", "no-such-scene"])
    with pytest.raises(SystemExit):
        cli.main(["run", "chain32", "--solver", "no-such-solver"])
    assert "invalid choice" in capsys.readouterr().err
    assert "hshake" in hshake.SOLVERS


def test_python_dash_m_lists_scenes():
    run = subprocess.run([sys.executable, "-m", "openmm_hshake", "scenes"],
                         capture_output=True, text=True, timeout=120, cwd=REPO)
    assert run.returncode == 0, run.stderr
    assert all(name in run.stdout for name in PAPER_TIMESTEP_S)
