"""The analysis notebook executes from top to bottom in a Jupyter kernel (nbclient).

``examples/dimer_wall_analysis.ipynb`` simulates Kutteh (2004) Sec. IV B in
the notebook itself.  Two executions, each in ``tmp_path`` (nothing is written
into the repository):

* with its own parameters (about a minute on two cores): no cell fails or
  writes to stderr (an unexplained warning would), the numbers that its text
  quotes are the numbers it prints, and the trajectory file is named after
  the parameters;
* with the parameter cell edited (a short run): the edit reaches every
  section, and the trajectory file has the new name.

Needs the ``notebook`` extra (``pip install -e ".[notebook]"``: nbclient,
nbformat, ipykernel); skipped without it.
"""

import importlib.util
import re
from pathlib import Path

import pytest

pytestmark = pytest.mark.validate

try:
    import nbclient
    import nbformat
    from jupyter_client.kernelspec import KernelSpecManager, NoSuchKernel
except ImportError as exc:  # the notebook extra is not installed
    pytest.skip(f"needs nbclient and nbformat (pip install -e \".[notebook]\"): {exc}",
                allow_module_level=True)

NOTEBOOK = Path(__file__).resolve().parents[2] / "examples" / "dimer_wall_analysis.ipynb"
KERNEL = "python3"


def _kernel_or_skip():
    if importlib.util.find_spec("ipykernel") is None:
        pytest.skip("needs ipykernel, Jupyter's Python kernel "
                    "(pip install -e \".[notebook]\")")
    try:
        KernelSpecManager().get_kernel_spec(KERNEL)
    except NoSuchKernel:
        pytest.skip(f"no Jupyter kernel {KERNEL!r}: needs ipykernel "
                    "(pip install -e \".[notebook]\")")


def _execute(nb, cwd):
    """Run every cell with cwd as the working folder; a failing cell raises."""
    _kernel_or_skip()
    client = nbclient.NotebookClient(nb, timeout=600, kernel_name=KERNEL,
                                     resources={"metadata": {"path": str(cwd)}})
    client.execute()
    return nb


def _streams(nb, name):
    return "".join(out.get("text", "") for cell in nb.cells if cell.cell_type == "code"
                   for out in cell.get("outputs", [])
                   if out.output_type == "stream" and out.name == name)


def _images(nb):
    return sum("image/png" in out.get("data", {}) for cell in nb.cells
               if cell.cell_type == "code" for out in cell.get("outputs", []))


def _row(stdout, tilt):
    """The sweep table's row of one tilt, split in columns."""
    match = re.search(rf"^\s*{re.escape(tilt)}\s+(leaves|glides|hits|still sinking)\s+(.*)$",
                      stdout, flags=re.M)
    assert match, f"no sweep row for J = {tilt}° in:\n{stdout}"
    return [match.group(1)] + match.group(2).split()


def _set_parameters(nb, **values):
    cell = nb.cells[1]
    assert "TILT_DEG" in cell.source, "the parameter cell is the notebook's first code cell"
    for name, value in values.items():
        cell.source, n = re.subn(rf"^{name} = .*?(\s+#.*)?$", rf"{name} = {value}\1",
                                 cell.source, flags=re.M)
        assert n == 1, name


def test_notebook_runs_as_written(tmp_path):
    nb = _execute(nbformat.read(NOTEBOOK, as_version=4), tmp_path)
    out = _streams(nb, "stdout")
    assert _streams(nb, "stderr") == ""
    assert _images(nb) == 2
    folder = tmp_path / "dimer_wall_output"
    assert (folder / "dimer_J6deg_2000s_dt0.2s.dcd").stat().st_size > 0
    for png in ("dimer_J6deg_2000s_dt0.2s.png", "dimer_sweep_2000s_dt0.2s.png"):
        assert (folder / png).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"

    # section 1: the run at J = 6° glides, read back from its DCD
    assert "start:        Z/a = 10.360, Q = 135.0°" in out
    assert "t = 2000 s:  Z/a = 1.3360, Q = 126.22°" in out
    assert "400 frames in the DCD, t = 5 s … 2000 s" in out
    assert "sub-stepped steps: 0" in out
    # section 2: the time-step check that the text after it quotes
    assert "largest difference along the run: Z/a 0.00055 (at t = 345 s), Q 0.0013°" in out
    end = re.search(r"at t = 2000 s: Z/a ([0-9.e+-]+), Q ([0-9.e+-]+)°", out)
    assert end and float(end.group(1)) < 1e-7 and float(end.group(2)) < 1e-6, out
    # section 3: the rows that the text after the table describes
    assert _row(out, "2.5")[0] == "leaves"
    assert _row(out, "4")[0] == "still sinking"
    for tilt, z, q, v_par in (("5", "2.2073", "129.49°", "0.699"),
                              ("6", "1.3360", "126.22°", "0.617")):
        row = _row(out, tilt)
        assert row[0] == "glides" and row[2:4] == [z, q] and row[6] == v_par, row
    hits = _row(out, "7")
    assert hits[0] == "hits" and hits[1] == "430", hits
    # section 4: the warning is caught, shown, and the run stays stable
    assert "TimestepWarning: " in out and "TimestepWarnings caught: 1 " in out
    assert "steps rejected: 0" in out
    lowest = re.search(r"lowest sphere surface during these 200 s: ([0-9.]+) D", out)
    assert lowest and float(lowest.group(1)) > 0.0, "a sphere entered the wall"


def test_notebook_reruns_with_its_parameters(tmp_path):
    nb = nbformat.read(NOTEBOOK, as_version=4)
    _set_parameters(nb, TILT_DEG="5.0", DURATION_S="100.0", TIMESTEP_S="0.5",
                    SWEEP_TILTS_DEG="(5.0, 7.0)")
    out = _streams(_execute(nb, tmp_path), "stdout")
    folder = tmp_path / "dimer_wall_output"
    assert sorted(p.name for p in folder.iterdir()) == [
        "dimer_J5deg_100s_dt0.5s.dcd", "dimer_J5deg_100s_dt0.5s.png",
        "dimer_sweep_100s_dt0.5s.png"]
    assert "J = 5°, δt = 0.5 s: 200 steps" in out
    assert "20 frames in the DCD, t = 5 s … 100 s" in out
    assert "δt = 0.5 s against δt = 0.25 s" in out
    assert _row(out, "5")[1] == _row(out, "7")[1] == "100"
    assert "no run of the sweep hit the wall" in out
