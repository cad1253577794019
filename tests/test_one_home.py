"""One home per rule: the CFL bound, the paper scheme's refusal, the run's Scaling."""

import ast
from pathlib import Path

import beamrig

SRC = Path(beamrig.__file__).parent


def _sources():
    for path in sorted(SRC.rglob("*.py")):
        yield path.relative_to(SRC).as_posix(), path.read_text()


def _is_sqrt_of_eps(node) -> bool:
    return (isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute)
            and node.func.attr == "sqrt" and "eps" in ast.unparse(node))


def test_the_cfl_bound_dx_sqrt_eps_is_computed_in_stability_py_only():
    found = []
    for name, text in _sources():
        for node in ast.walk(ast.parse(text)):
            if isinstance(node, ast.BinOp) and isinstance(node.op, ast.Mult):
                for root, other in ((node.left, node.right), (node.right, node.left)):
                    if _is_sqrt_of_eps(root) and "dx" in ast.unparse(other):
                        found.append(f"{name}:{node.lineno}")
    assert found and all(place.startswith("stability.py:") for place in found), found


def test_the_paper_scheme_refuses_plant_effects_in_one_place():
    places = [name for name, text in _sources() if "the paper scheme cannot represent it" in text]
    assert places == ["plant_config.py"]


def test_a_controller_computes_the_run_scaling_once(monkeypatch):
    from beamrig import config
    from beamrig.protocol.bus import open_bus
    from beamrig.rig.controller import ControllerNode
    from beamrig.units import Scaling
    from tests.rig.live import unique_bus

    cfg = config.load("embedded:paper-observer", ["rig.rate_hz=100"])
    calls = []
    original = Scaling.from_config.__func__
    monkeypatch.setattr(Scaling, "from_config", classmethod(lambda cls, c: calls.append(c) or original(cls, c)))
    with open_bus(unique_bus()) as bus:
        node = ControllerNode(cfg, bus, excitation=None)
    assert len(calls) == 1
    assert node.compute.scale is node.scale


def test_one_quantity_one_name_force_limit_N():
    """The force limit in newtons is ``force_limit_N`` (the config key's spelling, as
    ``max_force_N``); ``force_limit_n`` is left only in the CiA 402 master's ``configure`` and
    its caller, the Cia402Drive backend (another branch moves that code; rename it there)."""
    import re

    left = [name for name, text in _sources() if re.search(r"\bforce_limit_n\b", text)
            and name != "cia402/master.py" and "class Cia402Drive" not in text]
    assert left == []
