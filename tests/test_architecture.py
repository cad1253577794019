"""docs/architecture.md's package graph is the tree's, and the tree keeps the rules it states.

The graph block is generated (``tools/package_graph.py --write``); each rule of the
"Rules the graph keeps" list has a check here that fails when the code breaks it.
"""

import ast
import importlib.util
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / "src" / "beamrig"
_spec = importlib.util.spec_from_file_location("package_graph", ROOT / "tools" / "package_graph.py")
package_graph = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(package_graph)
GRAPH = package_graph.graph()


def _imports(node: str) -> set[str]:
    return set(GRAPH.get(node, {}))


def test_the_documented_graph_is_the_tree_s():
    assert package_graph.documented() == package_graph.render(GRAPH), \
        "docs/architecture.md's package graph is stale: run tools/package_graph.py --write"


@pytest.mark.parametrize("leaf", ["control", "errors", "_numba_cache", "stability", "drives"])
def test_the_leaf_modules_import_nothing_of_beamrig(leaf):
    assert (SRC / f"{leaf}.py").exists()
    assert _imports(leaf) == set()


def test_the_observer_table_imports_only_the_drive_table_s_lazy_loader():
    assert _imports("observers") == {"drives"}


def test_log_imports_only_errors_and_lazily_the_version():
    assert _imports("log") <= {"errors", "__version__"}
    assert GRAPH["log"].get("__version__", True)  # lazy (sink.py's MCAP header) if at all


def test_protocol_imports_only_errors():
    assert _imports("protocol") <= {"errors"}


def test_rig_reaches_the_cia402_backend_only_through_the_drive_table():
    """docs/architecture.md: ``rig/`` imports nothing of ``cia402/`` (drives.py names it)."""
    assert "cia402" not in _imports("rig")


def test_plots_imports_model_only_inside_a_function_and_runs_nothing():
    assert GRAPH["plots"].get("model", True)
    text = (SRC / "plots.py").read_text()
    assert "simulate(" not in text


def test_every_consumer_but_study_imports_plots_lazily():
    eager = {node for node, edges in GRAPH.items() if edges.get("plots") is False}
    assert eager <= {"study"}


def _calls(path: Path, name: str) -> list[int]:
    return [n.lineno for n in ast.walk(ast.parse(path.read_text()))
            if isinstance(n, ast.Call) and isinstance(n.func, ast.Name) and n.func.id == name]


def test_only_the_cli_prints():
    printing = [f"{p.relative_to(SRC)}:{line}" for p in sorted(SRC.rglob("*.py"))
                if p.relative_to(SRC).parts[0] != "cli" for line in _calls(p, "print")]
    assert printing == []


def test_the_cli_imports_the_heavy_packages_only_inside_run():
    heavy = {"model", "observer", "offline", "replay", "study", "rig", "identify", "plots", "report", "cia402"}
    eager = {target for target, lazy in GRAPH["cli"].items() if not lazy}
    # cli/live.py and cli/control.py take rig/session.py's StopRequest at import: it imports no numba
    assert eager & heavy <= {"rig"}
    for path in sorted((SRC / "cli").glob("*.py")):
        for node in ast.parse(path.read_text()).body:
            if isinstance(node, ast.ImportFrom) and node.level == 2 and node.module:
                top = node.module.split(".")[0]
                if top in heavy:
                    assert node.module == "rig.session", f"cli/{path.name} imports {node.module} eagerly"


def test_no_module_imports_a_private_name_of_another():
    """Kernels used across modules have public names (``…_kernel``); ``_x`` stays in its module."""
    found = []
    for path in sorted(SRC.rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and (node.level or (node.module or "").startswith("beamrig")):
                for alias in node.names:
                    if alias.name.startswith("_") and not alias.name.startswith("__"):
                        found.append(f"{path.relative_to(SRC)}: {alias.name}")
    assert found == []


def _offsets(path: Path) -> dict[str, int]:
    """A module's index constants: ``NAME = <int>`` and ``A, B, … = range(…)`` at its top level."""
    found: dict[str, int] = {}
    for node in ast.parse(path.read_text()).body:
        if not isinstance(node, ast.Assign) or len(node.targets) != 1:
            continue
        target, value = node.targets[0], node.value
        if isinstance(target, ast.Name) and target.id.isupper() and isinstance(value, ast.Constant) \
                and type(value.value) is int:
            found[target.id] = value.value
        elif isinstance(target, ast.Tuple) and isinstance(value, ast.Call) \
                and getattr(value.func, "id", "") == "range" and all(isinstance(a, ast.Constant) for a in value.args):
            found.update(zip((e.id for e in target.elts), range(*(a.value for a in value.args))))
    return found


def test_every_kernel_array_offset_has_one_name_in_one_module():
    """No two numba modules define an index name (``LOAD``, ``DT`` …): one meaning, one home."""
    homes: dict[str, list[str]] = {}
    for path in sorted(SRC.rglob("*.py")):
        if "numba" in path.read_text():
            for name in _offsets(path):
                homes.setdefault(name, []).append(str(path.relative_to(SRC)))
    assert {name: where for name, where in homes.items() if len(where) > 1} == {}


def test_kernel_parameters_are_read_by_their_names():
    """``par[P_H]``, not ``par[0]``, beside the ``P_*`` constants (model/plant.py's kernel)."""
    tree = ast.parse((SRC / "model" / "plant.py").read_text())
    literal = [n.lineno for n in ast.walk(tree) if isinstance(n, ast.Subscript)
               and getattr(n.value, "id", "") == "par" and isinstance(n.slice, ast.Constant)]
    assert literal == []


def test_no_module_subclasses_the_plant_node():
    """A stage drive is composed (``rig/plant_drive.PlantDrive``), never an override of PlantNode."""
    found = [f"{path.relative_to(SRC)}:{node.name}" for path in sorted(SRC.rglob("*.py"))
             for node in ast.walk(ast.parse(path.read_text())) if isinstance(node, ast.ClassDef)
             and any(getattr(base, "id", getattr(base, "attr", None)) == "PlantNode" for base in node.bases)]
    assert found == []


def test_mypy_checks_every_module_of_rig_protocol_log_and_cia402():
    """pyproject.toml's [tool.mypy] lists each module of the four packages (a new one too),
    strict, with codes on every ignore (.ci/run runs it)."""
    text = (ROOT / "pyproject.toml").read_text()
    block = re.search(r"(?ms)^\[tool\.mypy\]\n(.*?)(?=^\[|\Z)", text).group(1)
    listed = set(re.findall(r'"(src/beamrig/[^"]+\.py)"', block))
    modules = {path.relative_to(ROOT).as_posix() for package in ("rig", "protocol", "log", "cia402")
               for path in (SRC / package).glob("*.py")}
    assert sorted(modules - listed) == []
    assert re.search(r"(?m)^strict = true$", block) and "ignore-without-code" in block


#: how each bullet of "Rules the graph keeps" starts → the tests above that check it
RULE_TESTS = {
    "`log/`": [test_log_imports_only_errors_and_lazily_the_version],
    "`protocol/`": [test_protocol_imports_only_errors],
    "`plots.py`": [test_plots_imports_model_only_inside_a_function_and_runs_nothing,
                   test_every_consumer_but_study_imports_plots_lazily],
    "`cli/`": [test_only_the_cli_prints, test_the_cli_imports_the_heavy_packages_only_inside_run],
    "numba kernels": [test_no_module_imports_a_private_name_of_another],
    "`control.py`": [test_the_leaf_modules_import_nothing_of_beamrig],
    "`observers.py`": [test_the_observer_table_imports_only_the_drive_table_s_lazy_loader],
    "`mypy --strict`": [test_mypy_checks_every_module_of_rig_protocol_log_and_cia402],
    "`PlantNode`": [test_no_module_subclasses_the_plant_node],
    "kernel arrays": [test_every_kernel_array_offset_has_one_name_in_one_module,
                      test_kernel_parameters_are_read_by_their_names],
}


def test_each_rule_of_the_document_has_its_tests_here():
    doc = (ROOT / "docs" / "architecture.md").read_text()
    rules = re.search(r"(?ms)^Rules the graph keeps:\n\n(.*?)\n\n(?!- )", doc).group(1)
    bullets = [b.strip() for b in re.split(r"(?m)^- ", rules) if b.strip()]
    untested = [b[:60] for b in bullets if not any(b.startswith(key) for key in RULE_TESTS)]
    assert untested == [] and len(bullets) == len(RULE_TESTS)
