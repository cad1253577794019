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
    """``par[P_H]``, not ``par[0]``, beside the ``P_*`` constants (model/energy_scheme.py's kernel)."""
    tree = ast.parse((SRC / "model" / "energy_scheme.py").read_text())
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


#: Scaling's unit sizes and model.physical's SI data: another module that reads one converts
#: by hand (an attribute read of any kind; identify's dicts of the SI data are copied and
#: printed freely, so a key counts where it is an operand of arithmetic)
_UNIT_FIELDS = {"length_m", "time_s", "force_N", "rho_A", "EI", "kappa_G_A"}
#: reads that convert nothing: (module, function, field) → why
_NOT_CONVERSIONS = {
    # the unit sizes go into the compiled step's io array, whose kernel converts with
    # units.py's own functions (length_from_si, velocity_from_si, force_to_si)
    ("rig/control_step.py", "__init__", "length_m"): "kernel input",
    ("rig/control_step.py", "__init__", "time_s"): "kernel input",
    ("rig/control_step.py", "__init__", "force_N"): "kernel input",
}


def _unit_reads(tree: ast.AST):
    """(function, field, line) of each read of a :data:`_UNIT_FIELDS` name in ``tree``."""
    def walk(node: ast.AST, function: str):
        for child in ast.iter_child_nodes(node):
            inner = child.name if isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef)) else function
            if isinstance(child, ast.Attribute) and isinstance(child.ctx, ast.Load) and child.attr in _UNIT_FIELDS:
                yield function, child.attr, child.lineno
            elif isinstance(node, (ast.BinOp, ast.AugAssign)) and isinstance(child, ast.Subscript) \
                    and isinstance(child.slice, ast.Constant) and child.slice.value in _UNIT_FIELDS:
                yield function, child.slice.value, child.lineno
            yield from walk(child, inner)
    yield from walk(tree, "<module>")


def test_units_py_is_the_only_place_that_converts():
    """No module but units.py reads Scaling's ``length_m``/``time_s``/``force_N`` or
    ``model.physical``'s ``rho_A``/``EI``/``kappa_G_A``: each conversion is a named
    function or Scaling method there, called where it is needed."""
    found, allowed = [], set()
    for path in sorted(SRC.rglob("*.py")):
        name = path.relative_to(SRC).as_posix()
        if name == "units.py":
            continue
        for function, attr, line in _unit_reads(ast.parse(path.read_text())):
            if (name, function, attr) in _NOT_CONVERSIONS:
                allowed.add((name, function, attr))
            else:
                found.append(f"{name}:{line} {function}: {attr}")
    assert found == []
    assert allowed == set(_NOT_CONVERSIONS), "an allowed read is gone: drop it from the list"


def test_the_conversion_check_sees_a_hand_conversion():
    """The check above finds the forms a hand conversion takes (attribute or dict key)."""
    tree = ast.parse("def f(cfg, p, d):\n    e = cfg.scaling.force_N\n"
                     "    return cfg.scaling.time_s * 2, p.rho_A * p.length, d['EI'] / 2, d['kappa_G_A']\n")
    assert sorted(attr for _, attr, _ in _unit_reads(tree)) == ["EI", "force_N", "rho_A", "time_s"]


def test_only_config_py_builds_a_scaling():
    """A run's Scaling is its config's ``cfg.scaling`` (computed once, with the config):
    no module calls ``Scaling(…)`` but units.py (``MODEL_UNITS``), and none but config.py
    its constructor from ``model.physical``."""
    found = []
    for path in sorted(SRC.rglob("*.py")):
        name = path.relative_to(SRC).as_posix()
        for node in ast.walk(ast.parse(path.read_text())):
            if not isinstance(node, ast.Call):
                continue
            func = node.func
            called = func.id if isinstance(func, ast.Name) else \
                f"{getattr(func.value, 'id', '?')}.{func.attr}" if isinstance(func, ast.Attribute) else ""
            if called == "Scaling" or called.startswith("Scaling.from_"):
                found.append(f"{name}:{node.lineno} {called}")
    assert sorted(f.split(":")[0] + " " + f.split(" ")[1] for f in found) == \
        ["config.py Scaling.from_physical", "units.py Scaling"], found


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
    "`units.py`": [test_units_py_is_the_only_place_that_converts, test_only_config_py_builds_a_scaling],
}


def test_each_rule_of_the_document_has_its_tests_here():
    doc = (ROOT / "docs" / "architecture.md").read_text()
    rules = re.search(r"(?ms)^Rules the graph keeps:\n\n(.*?)\n\n(?!- )", doc).group(1)
    bullets = [b.strip() for b in re.split(r"(?m)^- ", rules) if b.strip()]
    untested = [b[:60] for b in bullets if not any(b.startswith(key) for key in RULE_TESTS)]
    assert untested == [] and len(bullets) == len(RULE_TESTS)
