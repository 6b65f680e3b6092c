"""The ``openmm-hshake`` command line as a user meets it.

``--json`` prints one strict JSON document and nothing else on stdout (no
C-level chatter from mdtraj's DCD plugin); mistakes in the command line are
one line on stderr and status 2, a failing run is reported in two lines with
status 1 and leaves no finished-looking output; times in the CSV files are
step · δt exactly; a run killed with SIGKILL and resumed from its checkpoint
ends bit for bit where an uninterrupted run ends.

Everything runs in ``tmp_path``.
"""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from openmm_hshake import cli
from openmm_hshake.errors import ConvergenceError
from openmm_hshake.openmm import HSHAKEIntegrator

REPO = Path(__file__).resolve().parents[2]


def _strict_json(text):
    """json.loads that refuses NaN / Infinity (which Python accepts by default)."""
    def refuse(token):
        raise ValueError(f"non-standard JSON token {token}")

    return json.loads(text, parse_constant=refuse)


def _cli(*args, timeout=120):
    return subprocess.run([sys.executable, "-m", "openmm_hshake", *args], capture_output=True,
                          text=True, timeout=timeout, cwd=REPO)


def _rows(path):
    lines = Path(path).read_text().splitlines()
    header = lines[0].lstrip("#").split(",")
    return header, [ln.split(",") for ln in lines[1:]]


# --------------------------------------------------------------------------
# stdout is one JSON document


def test_run_json_is_the_only_thing_on_stdout(tmp_path):
    steps, interval, dt_s = 12, 3, 0.01
    run = _cli("run", "dimer-wall", "--steps", str(steps), "--report-interval", str(interval),
               "--output", str(tmp_path), "--json")
    assert run.returncode == 0, run.stderr
    summary = _strict_json(run.stdout)  # the whole of stdout
    assert summary["completed"] is True and summary["steps"] == steps
    assert "dcdplugin" not in run.stdout + run.stderr
    assert "Traceback" not in run.stderr
    out = tmp_path / "dimer-wall"
    assert summary["output"] == str(out) and not (tmp_path / "dimer-wall.partial").exists()
    assert _strict_json((out / "summary.json").read_text()) == summary

    # warm-up apart from the rest
    assert summary["warmup_s"] > 0 and summary["warmup_steps"] == 1
    rest = summary["wall_time_s"] - summary["warmup_s"]
    assert summary["seconds_per_step"] == pytest.approx(rest / (steps - 1), rel=1e-9)

    # times in both CSV files: step · δt, exactly
    for name in ("observables.csv", "solver.csv"):
        header, rows = _rows(out / name)
        step = np.array([int(r[header.index("step")]) for r in rows])
        t = np.array([float(r[header.index("time_s")]) for r in rows])
        first = 0 if name == "observables.csv" else interval
        np.testing.assert_array_equal(step, np.arange(first, steps + 1, interval))
        np.testing.assert_array_equal(t, step * dt_s)
    # the residual column is that of the float64 positions, within the tolerance
    header, rows = _rows(out / "observables.csv")
    assert not any(h.startswith("dcd_") for h in header)
    residual = np.array([float(r[header.index("max_relative_residual")]) for r in rows])
    assert residual.max() < summary["tolerance"]
    assert residual[-1] == summary["final_max_relative_residual"]
    x = np.load(out / "final_positions.npy")
    assert x.dtype == np.float64 and x.shape == (2, 3)


def test_error_vs_time_json_is_strict_and_the_terminal_table_short(tmp_path, capfd):
    argv = ["error-vs-time", "rpy-chain5", "--schemes", "euler", "--timesteps", "0.5",
            "--t-end", "0.5", "--no-adaptive", "--no-reference-estimate", "--output",
            str(tmp_path), "--quiet"]
    assert cli.main(argv + ["--json"]) == 0
    out, err = capfd.readouterr()
    study = _strict_json(out)  # the reference's error estimate is NaN: null here
    assert study["reference"]["error_estimate_D"] == [None] * len(
        study["reference"]["error_estimate_D"])
    assert len(study["rows"]) == 1 and "Traceback" not in err

    assert cli.main(argv) == 0
    out, _ = capfd.readouterr()
    table = out.split("\n\n")[0].splitlines()[1:]  # after the heading line
    assert table[0].split()[:3] == ["scheme", "solver", "mode"]
    assert max(len(line) for line in table) <= 100
    full = (tmp_path / "rpy-chain5_error_vs_time.txt").read_text()
    assert "prod/st" in full and "prod/st" not in out  # the full table is in the file


def test_aggregation_reports_no_end_to_end_distance():
    setup = cli.scenes.make_scene("aggregation", n_spheres=4)
    kinds = {name: kind for name, _, kind, _ in cli._group_kinds(setup)}
    assert kinds == {"suspension": "com"}
    assert not any("end_to_end" in c for c in cli._observable_columns(cli._group_kinds(setup)))
    assert [k for _, _, k, _ in cli._group_kinds(cli.scenes.make_scene("chain32"))] == ["chain"]
    pair = cli._group_kinds(cli.scenes.make_scene("sedimenting-pair", particle="rsq"))
    assert [(k, a) for _, _, k, a in pair] == [("axis", (1, 3))] * 2  # the quadrimer's axis


def test_json_safe_writes_no_nan_or_infinity():
    text = cli._dumps({"a": float("nan"), "b": [np.float64("inf"), -np.inf, 1.5],
                       "c": np.arange(2), "d": np.int64(3)})
    assert _strict_json(text) == {"a": None, "b": [None, None, 1.5], "c": [0, 1], "d": 3}


# --------------------------------------------------------------------------
# mistakes in the command line: one line, status 2, no traceback


def test_unknown_openmm_platform_is_a_usage_error(tmp_path):
    run = _cli("run", "chain32", "--openmm-platform", "NoSuchGPU", "--steps", "2",
               "--output", str(tmp_path))
    assert run.returncode == 2
    assert run.stdout == ""
    lines = run.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in run.stderr
    assert "NoSuchGPU" in lines[0] and "Reference" in lines[0]  # the problem and the choices
    assert not any(tmp_path.iterdir())


@pytest.mark.parametrize("argv, words", [
    (["run", "chain32", "--timestep", "-0.01"], ["--timestep", "positive"]),
    (["run", "chain32", "--timestep", "nan"], ["--timestep", "positive"]),
    (["run", "chain32", "--timestep", "1e300"], ["--timestep"]),
    (["run", "chain32", "--tolerance", "0"], ["--tolerance"]),
    (["run", "chain32", "--openmm-platform", "CUDA-not-here"], ["CUDA-not-here", "CPU"]),
    (["error-vs-time", "rpy-chain5", "--timesteps", "0"], ["--timesteps"]),
])
def test_bad_values_are_rejected_in_one_line(argv, words, tmp_path, capfd):
    with pytest.raises(SystemExit) as exc:
        cli.main(argv + ["--output", str(tmp_path)])
    assert exc.value.code == 2
    out, err = capfd.readouterr()
    assert out == "" and len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert all(w in err for w in words), err
    assert not any(tmp_path.iterdir())


@pytest.mark.parametrize("argv, words", [
    (["run", "dimer-wall", "--steps", "5", "--report-interval", "6"], ["--report-interval"]),
    (["run", "dimer-wall", "--steps", "5", "--resume"], ["nothing to resume"]),
    (["sweep", "dimer-wall", "--param", "no_such_parameter=1,2"], ["no_such_parameter"]),
    (["sweep", "dimer-wall", "--param", "tilt_deg"], ["NAME=v1,v2"]),
    (["error-vs-time", "rpy-chain5", "--timesteps", "0.3", "--t-end", "1"],
     ["integer multiple"]),
])
def test_impossible_requests_are_usage_errors(argv, words, tmp_path, capfd):
    assert cli.main(argv + ["--output", str(tmp_path)]) == 2
    out, err = capfd.readouterr()
    assert out == "" and len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert all(w in err for w in words), err
    assert not (tmp_path / "dimer-wall").exists()


# --------------------------------------------------------------------------
# a failed run: two lines, status 1, output marked unfinished


def test_failed_run_is_reported_and_leaves_no_finished_output(tmp_path, capfd, monkeypatch):
    one_step = HSHAKEIntegrator._one_step

    def failing(self, context):
        if context.getStepCount() >= 4:
            raise ConvergenceError("the constraint solve did not converge (test)")
        one_step(self, context)

    monkeypatch.setattr(HSHAKEIntegrator, "_one_step", failing)
    argv = ["run", "dimer-wall", "--steps", "10", "--report-interval", "2", "--output",
            str(tmp_path), "--quiet", "--json"]
    assert cli.main(argv) == 1
    out, err = capfd.readouterr()
    lines = err.strip().splitlines()
    assert 1 <= len(lines) <= 2 and "Traceback" not in err
    assert "ConvergenceError" in lines[0] and "step 4 of 10" in lines[0]
    printed = _strict_json(out)
    assert printed["completed"] is False and "ConvergenceError" in printed["reason"]
    assert not (tmp_path / "dimer-wall").exists()  # nothing that looks finished
    partial = tmp_path / "dimer-wall.partial"
    assert _strict_json((partial / "summary.json").read_text()) == printed
    assert not (partial / "summary.png").exists()

    # --debug shows the traceback; a new run replaces the failed one
    assert cli.main(argv + ["--debug"]) == 1
    assert "Traceback" in capfd.readouterr().err
    monkeypatch.setattr(HSHAKEIntegrator, "_one_step", one_step)
    assert cli.main(argv) == 0
    assert _strict_json(capfd.readouterr().out)["completed"] is True
    assert (tmp_path / "dimer-wall" / "summary.png").is_file() and not partial.exists()


# --------------------------------------------------------------------------
# kill -9 and --resume


def _kill_mid_run(cmd, partial, min_checkpoints=2, timeout=120):
    """Start ``cmd``; SIGKILL it once ``min_checkpoints`` checkpoints are on disk and
    frames have been written after the last one.  Returns the steps of the entries."""
    proc = subprocess.Popen(cmd, cwd=REPO, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    meta = partial / "checkpoint.json"
    deadline = time.monotonic() + timeout
    try:
        while time.monotonic() < deadline:
            assert proc.poll() is None, f"the run ended before the kill: {proc.stderr.read()}"
            try:
                entries = json.loads(meta.read_text())["entries"]
                size = (partial / "observables.csv").stat().st_size
            except (OSError, ValueError, KeyError):
                entries, size = [], 0
            if len(entries) >= min_checkpoints and \
                    size > entries[-1]["files"]["observables.csv"]:
                break
            time.sleep(0.002)
        else:
            pytest.fail("no checkpoint appeared")
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            os.kill(proc.pid, signal.SIGKILL)
            proc.wait()
        proc.stderr.close()
    assert proc.returncode == -signal.SIGKILL
    return [e["step"] for e in entries]


def _same_run(a, b, skip_columns=("step_wall_time_s",)):
    """The two finished run folders hold the same trajectory, CSV rows and final state."""
    np.testing.assert_array_equal(np.load(a / "final_positions.npy"),
                                  np.load(b / "final_positions.npy"))  # bit for bit
    assert (a / "observables.csv").read_text() == (b / "observables.csv").read_text()
    ha, ra = _rows(a / "solver.csv")
    hb, rb = _rows(b / "solver.csv")
    keep = [k for k, h in enumerate(ha) if h not in skip_columns]
    assert ha == hb and len(ra) == len(rb)
    assert [[r[k] for k in keep] for r in ra] == [[r[k] for k in keep] for r in rb]
    # the DCD files: the header differs only in its creation date (bytes 180-260)
    da, db = (a / "trajectory.dcd").read_bytes(), (b / "trajectory.dcd").read_bytes()
    assert len(da) == len(db) and da[:180] == db[:180] and da[260:] == db[260:]


def test_killed_run_resumes_bit_for_bit(tmp_path, capfd):
    steps, every, interval = 900, 150, 7
    options = ["--steps", str(steps), "--report-interval", str(interval), "--quiet"]
    # uninterrupted, without checkpoints
    assert cli.main(["run", "chain32", *options, "--output", str(tmp_path / "a")]) == 0
    capfd.readouterr()

    out = tmp_path / "b"
    cmd = [sys.executable, "-m", "openmm_hshake", "run", "chain32", *options,
           "--checkpoint-interval", str(every), "--output", str(out)]
    partial = out / "chain32.partial"
    entries = _kill_mid_run(cmd, partial)
    assert not (out / "chain32").exists() and (partial / "checkpoint.chk").is_file()
    assert entries[-1] < steps

    # a plain rerun refuses to throw the checkpointed run away
    assert cli.main(["run", "chain32", *options, "--output", str(out)]) == 2
    assert "--resume" in capfd.readouterr().err
    # --resume with other options is refused too
    assert cli.main(["run", "chain32", *options[:-1], "--timestep", "0.005", "--resume",
                     "--output", str(out)]) == 2
    assert "--timestep" in capfd.readouterr().err

    # resumed in this process (the killed one was another)
    assert cli.main(cmd[3:] + ["--resume", "--json"]) == 0
    summary = _strict_json(capfd.readouterr().out)
    assert summary["completed"] and summary["resumed_at_steps"][0] in entries
    assert summary["solver_statistics"]["n_steps"] == steps
    assert summary["warmup_steps"] == 2  # one per process; the steps lost to the kill not counted
    assert summary["seconds_per_step"] == pytest.approx(
        (summary["wall_time_s"] - summary["warmup_s"]) / (steps - 2), rel=1e-9)
    assert summary["frames"] == steps // interval + 1
    assert not partial.exists() and not (out / "chain32" / "checkpoint.json").exists()
    _same_run(tmp_path / "a" / "chain32", out / "chain32")
    reference = _strict_json((tmp_path / "a" / "chain32" / "summary.json").read_text())
    for key in ("mean_iterations", "max_iterations", "max_residual", "total_substeps"):
        assert summary["solver_statistics"][key] == reference["solver_statistics"][key]

    # nothing left to resume
    assert cli.main(["run", "chain32", *options, "--resume", "--output", str(out)]) == 2
    assert "finished run" in capfd.readouterr().err


@pytest.mark.validate
def test_killed_aggregation_resumes_with_its_bonds(tmp_path, capfd):
    """Run-time constraints (bonds formed on contact) survive the kill (about 30 s)."""
    steps, every = 300, 50
    options = ["--steps", str(steps), "--report-interval", "5", "--quiet"]
    assert cli.main(["run", "aggregation", *options, "--output", str(tmp_path / "a")]) == 0
    out = tmp_path / "b"
    cmd = [sys.executable, "-m", "openmm_hshake", "run", "aggregation", *options,
           "--checkpoint-interval", str(every), "--output", str(out)]
    entries = _kill_mid_run(cmd, out / "aggregation.partial", min_checkpoints=2)
    assert entries[-1] >= 2 * every
    resumed = subprocess.run(cmd + ["--resume", "--json"], capture_output=True, text=True,
                             timeout=300, cwd=REPO)
    assert resumed.returncode == 0, resumed.stderr
    a, b = tmp_path / "a" / "aggregation", out / "aggregation"
    _same_run(a, b)
    assert (a / "clusters.csv").read_text() == (b / "clusters.csv").read_text()
    events = [json.loads(line)["beads"] for line in (a / "bonds.jsonl").read_text().split("\n")
              if line]
    assert events and events == [json.loads(line)["beads"] for line in
                                 (b / "bonds.jsonl").read_text().split("\n") if line]
    summary = _strict_json(resumed.stdout)
    reference = _strict_json((a / "summary.json").read_text())
    assert summary["bonding_events"] == reference["bonding_events"] == len(events)
    assert summary["final_cluster_sizes"] == reference["final_cluster_sizes"]
