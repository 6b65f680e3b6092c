"""Parameter sweeps on a local Dask cluster."""

import csv

import pytest

from openmm_hshake.studies.sweep import parse_grid, run_member, sweep


def test_parse_grid():
    assert parse_grid(["separation=3,3.5", "solver=hshake,newton", "steps=10"]) == {
        "separation": [3, 3.5], "solver": ["hshake", "newton"], "steps": [10]}
    with pytest.raises(ValueError, match="NAME=v1,v2"):
        parse_grid(["separation"])


def test_unknown_parameter_is_refused_before_anything_runs():
    with pytest.raises(ValueError, match="no parameter"):
        sweep("sedimenting-pair", {"tilt": [1.0]}, steps=2)


def test_local_cluster_sweep_reports_and_retries_failures(tmp_path):
    grid = {"separation": [3.0, 8.0], "solver": ["hshake", "no-such-solver"]}
    result = sweep("sedimenting-pair", grid, steps=6, n_workers=2)
    assert len(result.rows) == 4  # every member is in the table, in grid order
    assert [(r["separation"], r["solver"]) for r in result.rows] == [
        (3.0, "hshake"), (3.0, "no-such-solver"), (8.0, "hshake"), (8.0, "no-such-solver")]
    ok = [r for r in result.rows if r["status"] == "ok"]
    failed = result.failed
    assert len(ok) == 2 and all(r["attempts"] == 1 for r in ok)
    assert len(failed) == 2 and all(r["attempts"] == 2 for r in failed)  # retried once
    assert all("unknown solver" in r["error"] for r in failed)
    # the distributed members give exactly what the same member gives in-process
    local = run_member("sedimenting-pair", {"separation": 8.0, "solver": "hshake"}, steps=6)
    for key in ("RSD-left_com_x_um", "RSD-left_com_z_um", "RSD-right_Q_deg"):
        assert result.rows[2][key] == local[key]
    # the pair sinks (gravity −z) and the closer pair sinks faster: hydrodynamic coupling
    assert ok[0]["RSD-left_com_z_um"] < ok[1]["RSD-left_com_z_um"] < 0
    path = result.to_csv(tmp_path / "sweep.csv")
    with open(path) as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 4 and rows[1]["status"] == "failed"
