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


def test_a_run_computes_its_scaling_once_and_every_part_takes_it(monkeypatch):
    """The controller's config (rig_config's) is the only one its construction builds, so
    ``model.physical``'s Scaling is computed once; the control step, the excitation and the
    recorder take that very object (``cfg.scaling``)."""
    from beamrig import config
    from beamrig.protocol.bus import open_bus
    from beamrig.rig.controller import ControllerNode
    from beamrig.rig.excitation import ExcitationSpec
    from beamrig.units import Scaling
    from tests.rig.live import unique_bus

    cfg = config.load("embedded:bench", ["rig.rate_hz=100"])
    assert cfg.model.physical is not None and cfg.scaling is cfg.scaling
    calls = []
    original = Scaling.from_physical.__func__
    monkeypatch.setattr(Scaling, "from_physical", classmethod(lambda cls, p: calls.append(p) or original(cls, p)))
    with open_bus(unique_bus()) as bus:
        node = ControllerNode(cfg, bus, excitation=ExcitationSpec.parse("chirp:1:20:1:0.1"))
    assert len(calls) == 1
    assert node.scale is node.cfg.scaling
    assert node.compute.scale is node.scale
    assert node.excitation.scale is node.scale
    assert node.recorder.scale is node.scale
    assert node.scale == cfg.scaling  # the same units as the config it was given


def test_a_config_without_physical_data_runs_in_model_units():
    from beamrig import config
    from beamrig.units import MODEL_UNITS

    cfg = config.load("embedded:paper-observer")
    assert cfg.model.physical is None and cfg.scaling is MODEL_UNITS
    assert (MODEL_UNITS.length_m, MODEL_UNITS.time_s, MODEL_UNITS.force_N) == (1.0, 1.0, 1.0)


def test_a_plant_node_takes_its_config_s_scaling():
    from beamrig import config
    from beamrig.protocol.bus import open_bus
    from beamrig.rig.plant_node import PlantNode
    from tests.rig.live import unique_bus

    with open_bus(unique_bus()) as bus:
        plant = PlantNode(config.load("embedded:bench", ["rig.rate_hz=100"]), bus)
        assert plant.scale is plant.cfg.scaling and plant.cfg.model.physical is not None


def test_one_quantity_one_name_force_limit_N():
    """The force limit in newtons is ``force_limit_N`` (the config key's spelling, as
    ``max_force_N``), also ``Master.configure``'s keyword; ``force_limit_n`` is nowhere."""
    import inspect
    import re

    from beamrig.cia402.master import Master

    assert "force_limit_N" in inspect.signature(Master.configure).parameters
    left = [name for name, text in _sources() if re.search(r"\bforce_limit_n\b", text)]
    assert left == []
