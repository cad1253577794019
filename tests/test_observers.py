"""The observer table (beamrig/observers.py) is where observer.kind's choices and each kind's parts come from."""

import typing

import numpy as np
import pytest

from beamrig import config, observers
from beamrig.errors import NumericsError
from beamrig.observers import OBSERVER_KINDS, OBSERVER_NAMES, ObserverKind


@pytest.mark.parametrize("name", OBSERVER_NAMES)
def test_every_reference_of_every_kind_loads(name):
    row = OBSERVER_KINDS[name]
    assert row.name == name and name != observers.AUTO
    for reference in (row.observer, row.fused_step, row.gain_kernel, row.usable):
        if reference is not None:
            assert callable(observers.load(reference)), reference
    assert row.figure_label.format(observer=config.load("embedded:paper").observer)


def test_the_config_takes_exactly_the_table_and_auto():
    hints = typing.get_type_hints(config.ObserverConfig)
    assert typing.get_args(hints["kind"]) == (observers.AUTO, *OBSERVER_NAMES)
    with pytest.raises(config.ConfigError, match="observer.kind"):
        config.load("embedded:paper", ["observer.kind=kalman"])


@pytest.mark.parametrize("name", OBSERVER_NAMES)
def test_the_control_step_runs_the_fused_kernel_of_the_observer_s_row(name):
    from beamrig.rig.control_step import ControlStep
    from beamrig.rig.loop_config import rig_config

    cfg = rig_config(config.load("embedded:paper-observer", [f"observer.kind={name}"]))
    step = ControlStep(cfg)
    assert step.kind == name and step._step is observers.load(OBSERVER_KINDS[name].fused_step)
    assert type(step.observer).kind == name and step.observer_label.startswith(name)


def test_auto_takes_the_first_usable_admissible_row_in_the_table_s_order(monkeypatch):
    from beamrig.observer import select

    cfg = config.load("embedded:paper")  # ε = 1: the backstepping observer is admissible
    assert select.observer_kind(cfg) == "backstepping"
    calls = []

    def refuse(cfg, cache_dir=None):
        calls.append("kernel")
        raise NumericsError("observer.max_gain: a test double's kernel")

    monkeypatch.setitem(OBSERVER_KINDS, "backstepping", ObserverKind(
        "backstepping", "a test double", observer="beamrig.observer.observer:build",
        fused_step="beamrig.rig.control_step:backstepping_control_kernel", figure_label="x",
        gain_kernel=f"{__name__}:_REFUSE"))
    monkeypatch.setitem(globals(), "_REFUSE", refuse)
    assert select.resolve(cfg) == ("modal", None) and calls == ["kernel"]
    with pytest.raises(NumericsError, match="test double"):  # given explicitly, the refusal stands
        select.resolve(config.replaced(cfg, {"observer.kind": "backstepping"}))


def test_a_row_that_is_not_usable_is_skipped_before_its_kernel_is_solved(monkeypatch):
    from beamrig.observer import select

    monkeypatch.setitem(globals(), "_NEVER", lambda cfg: False)
    monkeypatch.setitem(globals(), "_NO_KERNEL", lambda cfg, cache_dir=None: pytest.fail("solved"))
    monkeypatch.setitem(OBSERVER_KINDS, "backstepping", ObserverKind(
        "backstepping", "a test double", observer="beamrig.observer.observer:build",
        fused_step="beamrig.rig.control_step:backstepping_control_kernel", figure_label="x",
        gain_kernel=f"{__name__}:_NO_KERNEL", usable=f"{__name__}:_NEVER"))
    kind, kernel = select.resolve(config.load("embedded:paper"))
    assert (kind, kernel) == ("modal", None)


def test_the_observers_summary_keys_and_labels_come_from_the_observer():
    from beamrig.observer import make_observer

    cfg = config.load("embedded:paper")
    shape = np.zeros(cfg.nodes)
    backstepping = make_observer(cfg, shape)
    modal = make_observer(config.replaced(cfg, {"observer.kind": "modal", "observer.modes": 3}), shape)
    assert backstepping.summary_keys == {} and backstepping.label == "backstepping (complete)"
    assert modal.summary_keys == {"observer_modes": 3} and modal.label == "modal (K = 3)"
