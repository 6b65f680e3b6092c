"""Files written by release 0.1.0 restore and continue identically.

``tests/data/release_0_1_0`` holds, for cases that span every mobility model,
scheme, solver and platform code that 0.1.0 serialised, the System, the
integrator and a State as XML, a Reference-platform checkpoint, and the
positions that the 0.1.0 integrator reached after a few more steps
(``generate.py`` there says how they were made).  The independent reference
is that earlier release's own trajectory: a serialised code that changed
meaning (a model, scheme, solver or platform renumbered) restores another
integrator, which takes different steps.
"""

import json
from pathlib import Path

import numpy as np
import openmm
import openmm.unit as u
import pytest

from openmm_hshake import HSHAKEIntegrator, restore_integrator

# Some 0.1.0 cases pair an unbounded mobility with a wall force, which now warns
# (WallMismatchWarning) once at bind: expected here, and not what these tests test.
pytestmark = pytest.mark.filterwarnings("ignore::openmm_hshake.errors.WallMismatchWarning")

DATA = Path(__file__).resolve().parents[1] / "data" / "release_0_1_0"
META = json.loads((DATA / "release.json").read_text())
CASES = sorted(META["cases"])


def _load(name):
    folder = DATA / name
    system = openmm.XmlSerializer.deserialize((folder / "system.xml").read_text())
    plain = openmm.XmlSerializer.deserialize((folder / "integrator.xml").read_text())
    integrator = restore_integrator(plain)
    context = openmm.Context(system, integrator, openmm.Platform.getPlatformByName("Reference"))
    return folder, integrator, context


def _check_continuation(folder, integrator, context):
    expected = np.load(folder / "continued.npz")
    integrator.step(META["steps"])
    state = context.getState(getPositions=True)
    x = np.asarray(state.getPositions(asNumpy=True).value_in_unit(u.nanometer))
    # same operations in the same order: equal to rounding
    np.testing.assert_allclose(x, expected["positions"], rtol=1e-12, atol=1e-9)
    assert context.getStepCount() == int(expected["step"])
    assert state.getTime().value_in_unit(u.picosecond) == pytest.approx(
        float(expected["time_ps"]), rel=1e-14)


@pytest.mark.parametrize("name", CASES)
def test_xml_restores_the_same_integrator(name):
    _, integrator, _ = _load(name)
    case = META["cases"][name]
    assert isinstance(integrator, HSHAKEIntegrator)
    assert (integrator.solver, integrator.scheme, integrator.mobility.model) == (
        case["solver"], case["scheme"], case["model"])


@pytest.mark.parametrize("name", CASES)
def test_saved_state_continues_identically(name):
    folder, integrator, context = _load(name)
    state = openmm.XmlSerializer.deserialize((folder / "state.xml").read_text())
    context.setState(state)
    _check_continuation(folder, integrator, context)


@pytest.mark.skipif(openmm.__version__ != META["openmm"],
                    reason=f"OpenMM checkpoints are specific to the OpenMM version; these were "
                           f"written by OpenMM {META['openmm']} (the State XML test covers "
                           "the rest)")
@pytest.mark.parametrize("name", CASES)
def test_checkpoint_continues_identically(name):
    folder, integrator, context = _load(name)
    context.loadCheckpoint((folder / "checkpoint.chk").read_bytes())
    _check_continuation(folder, integrator, context)


def test_runtime_constraints_come_back_from_the_state():
    folder, integrator, context = _load("runtime_constraints")
    context.setState(openmm.XmlSerializer.deserialize((folder / "state.xml").read_text()))
    integrator.step(1)
    assert len(integrator.runtime_constraints) == 2


# The codes of release 0.1.0, as its integrator wrote them: models from its
# _MODEL_CODES table, schemes and solvers by position in its SCHEMES and
# SOLVERS tuples, platforms from its _PLATFORM_CODES table.
RELEASE_0_1_0_CODES = {
    "model": {"free_draining": 0, "rpy": 1, "rpy_wall": 2, "lubricated_rpy": 3,
              "lubricated_rpy_wall": 4},
    "scheme": {"euler": 0, "rk4": 1, "rk4_projected": 2},
    "solver": {"hshake": 0, "shake_star": 1, "coupled": 2, "newton": 3, "direct": 4,
               "direct_correction": 5, "particle_newton": 6},
    "platform": {"reference": 1, "cpu": 2},
}


def test_registries_keep_the_codes_of_release_0_1_0():
    from openmm_hshake import dynamics, hydro, platforms
    from openmm_hshake.constraints import solvers

    registries = {"model": hydro.MODELS, "scheme": dynamics.SCHEME_REGISTRY,
                  "solver": solvers.REGISTRY, "platform": platforms.PLATFORMS}
    for kind, codes in RELEASE_0_1_0_CODES.items():
        for name, code in codes.items():
            assert registries[kind][name].code == code, (kind, name)
            assert registries[kind].by_code(code).name == name, (kind, code)
    assert platforms.platform_code(None) == 0 and platforms.platform_from_code(0) is None


def test_solve_status_compares_equal_to_the_integers_of_release_0_1_0():
    from openmm_hshake import SolveStatus

    # 0.1.0's ConstraintSolveResult documented: 0 converged, 1 iteration limit,
    # 2 singular, 3 non-finite, 4 nothing to solve, 5 diverged, 6 drifted
    names = ["CONVERGED", "NOT_CONVERGED", "SINGULAR", "NON_FINITE", "NOTHING_TO_SOLVE",
             "DIVERGED", "DRIFTED"]
    assert [SolveStatus[n] for n in names] == list(range(7))
    assert {s for s in SolveStatus if s.success} == {0, 4}
    assert isinstance(SolveStatus.DIVERGED, int) and SolveStatus(5) is SolveStatus.DIVERGED


# Every module of release 0.1.0 and the names of its __all__ (read from its
# source at commit a70a58a): all still importable under the old path.
RELEASE_0_1_0_API = json.loads((DATA / "api.json").read_text())


@pytest.mark.parametrize("module", sorted(RELEASE_0_1_0_API))
def test_the_public_names_of_release_0_1_0_import(module):
    import importlib

    mod = importlib.import_module(module)
    missing = [name for name in RELEASE_0_1_0_API[module] if not hasattr(mod, name)]
    assert not missing, f"{module} lost {missing}"


def test_an_object_pickled_under_a_0_1_0_module_path_loads():
    import pickle

    from openmm_hshake import RPYWall

    # protocol 0 is text: the class path can be written as 0.1.0 wrote it
    data = pickle.dumps(RPYWall(500.0, 6e2, wall_z=-3.0), protocol=0)
    data = data.replace(b"openmm_hshake.hydro.farfield", b"openmm_hshake.mobility")
    assert b"openmm_hshake.mobility\nRPYWall" in data
    model = pickle.loads(data)
    assert type(model) is RPYWall and model.wall_z.value_in_unit(u.nanometer) == -3.0


def test_a_0_1_0_path_is_the_module_itself_and_keeps_its_spec():
    import importlib
    import importlib.resources

    import openmm_hshake.hydro as hydro
    import openmm_hshake.mobility as old

    assert old is hydro and importlib.import_module("openmm_hshake.mobility") is hydro
    assert hydro.__spec__.name == "openmm_hshake.hydro"
    table = importlib.resources.files("openmm_hshake.hydro") / "data" / \
        "two_sphere_resistance" / "equal_spheres.txt"
    assert table.is_file()
