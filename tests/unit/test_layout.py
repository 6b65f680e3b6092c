"""The package's layering, read from the source: no import cycles, layers in order.

The rules (``docs/extending.md``): the core (``hydro``, ``constraints``,
``dynamics``, ``openmm``, ``builders``, ``analysis``) never imports
``studies`` or the CLI; nothing outside ``platforms/`` imports a platform's
modules (only the registry and the protocol); platforms never import each
other; and no two modules import each other, directly or through others,
at import time (imports inside functions are lazy and not counted).
"""

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
PACKAGE = ROOT / "openmm_hshake"
PLATFORMS = ROOT / "platforms"


def _module_name(path):
    if path.is_relative_to(PLATFORMS):
        parts = ("openmm_hshake", "platforms") + path.relative_to(PLATFORMS).with_suffix("").parts
    else:
        parts = ("openmm_hshake",) + path.relative_to(PACKAGE).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _sources():
    files = [p for p in list(PACKAGE.rglob("*.py")) + list(PLATFORMS.rglob("*.py"))
             if "__pycache__" not in p.parts]
    return {_module_name(p): p for p in files}


MODULES = _sources()


def _resolve(module, node, is_package):
    if node.level == 0:
        return node.module or ""
    base = module.split(".")
    if not is_package:
        base = base[:-1]
    base = base[:len(base) - (node.level - 1)]
    return ".".join(base + ([node.module] if node.module else []))


def _imports(module):
    """Modules of the package that ``module`` imports at import time."""
    path = MODULES[module]
    tree = ast.parse(path.read_text())
    is_package = path.name == "__init__.py"
    out = set()
    for node in tree.body:  # module level only: imports in functions are lazy
        nodes = [node]
        if isinstance(node, (ast.If, ast.Try)):
            nodes = list(ast.walk(node))
        for n in nodes:
            if isinstance(n, ast.Import):
                names = [a.name for a in n.names]
            elif isinstance(n, ast.ImportFrom):
                target = _resolve(module, n, is_package)
                names = [target] + [f"{target}.{a.name}" for a in n.names]
            else:
                continue
            for name in names:
                while name and name not in MODULES:
                    name = name.rpartition(".")[0]
                if name and name.startswith("openmm_hshake") and name != module:
                    out.add(name)
    return out


GRAPH = {m: _imports(m) for m in MODULES}


def _is_parent(a, b):
    return b.startswith(a + ".")


def test_no_import_cycles():
    # a package importing its own submodules (its __init__) is not a cycle
    edges = {m: {t for t in ts if not _is_parent(m, t) and not _is_parent(t, m)}
             for m, ts in GRAPH.items()}
    state, stack, cycles = {}, [], []

    def visit(m):
        state[m] = 1
        stack.append(m)
        for t in sorted(edges[m]):
            if state.get(t) == 1:
                cycles.append(stack[stack.index(t):] + [t])
            elif t not in state:
                visit(t)
        stack.pop()
        state[m] = 2

    for m in sorted(edges):
        if m not in state:
            visit(m)
    assert not cycles, "import cycles: " + "; ".join(" -> ".join(c) for c in cycles)


CORE = ("hydro", "constraints", "dynamics", "openmm", "builders", "analysis", "errors",
        "results", "units", "_linalg")


@pytest.mark.parametrize("layer", CORE)
def test_core_never_imports_studies_or_cli(layer):
    prefix = f"openmm_hshake.{layer}"
    bad = {(m, t) for m, ts in GRAPH.items() if m == prefix or m.startswith(prefix + ".")
           for t in ts if t.startswith(("openmm_hshake.studies", "openmm_hshake.cli"))}
    assert not bad


def test_only_the_registry_imports_platform_modules():
    inside = ("openmm_hshake.platforms.reference", "openmm_hshake.platforms.cpu")
    bad = {(m, t) for m, ts in GRAPH.items() if not m.startswith("openmm_hshake.platforms")
           for t in ts if t.startswith(inside)}
    assert not bad


def test_platforms_do_not_import_each_other():
    names = {m.split(".")[2] for m in MODULES if m.count(".") >= 2
             and m.startswith("openmm_hshake.platforms.") and m.split(".")[2] != "protocol"}
    bad = {(m, t) for m, ts in GRAPH.items() for t in ts
           if m.startswith("openmm_hshake.platforms.") and t.startswith("openmm_hshake.platforms.")
           and m.split(".")[2] in names and t.split(".")[2] in names
           and m.split(".")[2] != t.split(".")[2]}
    assert not bad


def test_the_graph_is_read():
    # the rules above mean something only if the imports were found
    assert "openmm_hshake.hydro.base" in GRAPH["openmm_hshake.hydro.farfield"]
    assert "openmm_hshake.platforms.protocol" in GRAPH["openmm_hshake.platforms.cpu.constraints"]


def test_kernels_never_see_units():
    """Platforms work on bare float64 arrays: they import neither OpenMM nor the unit layer."""
    for module, path in MODULES.items():
        if not module.startswith("openmm_hshake.platforms."):
            continue
        tree = ast.parse(path.read_text())
        names = {a.name for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names}
        names |= {n.module or "" for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)}
        assert not {n for n in names if n == "openmm" or n.startswith("openmm.")}, module
        assert "openmm_hshake.units" not in GRAPH[module], module
