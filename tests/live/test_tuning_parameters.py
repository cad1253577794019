"""The tunable parameters beyond the gains (issue 25 item 1): the observer's c̃0 and the
chirp's amplitude, applied at a cycle boundary, logged, and (c̃0) replayed exactly."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest

from beamrig import config
from beamrig.errors import ConfigError
from beamrig.log.reader import read_log
from beamrig.observer.observer import Observer
from beamrig.replay import replay
from beamrig.rig.controller import open_controller_log
from beamrig.rig.excitation import Excitation, ExcitationSpec
from beamrig.rig.tuning import TUNABLE, offered, parse_tuned
from tests.rig.live import rig_cfg, run_pair


def test_a_tuned_c0_tilde_is_the_observer_built_with_it():
    cfg = config.load("embedded:paper-observer")
    tuned = Observer.from_config(cfg)
    tuned.set_c0_tilde(2.5)
    fresh = Observer.from_config(config.load("embedded:paper-observer", ["observer.c0_tilde=2.5"]))
    for a, b in zip(tuned.arrays, fresh.arrays):
        assert np.array_equal(a, b)
    with pytest.raises(ConfigError, match="observer.c0_tilde"):
        tuned.set_c0_tilde(0.0)


def test_the_offered_parameters_come_from_the_bounds_and_must_hold_the_start():
    cfg = config.load("embedded:paper-observer", ["rig.tuning.c0_tilde=[0.5, 2.0]", "rig.tuning.c1=[1, 3]"])
    assert offered(cfg) == (("control.c1", 1.0, 3.0, 1.75), ("observer.c0_tilde", 0.5, 2.0, 0.75))
    with pytest.raises(ConfigError, match=r"rig.tuning.c0_tilde: \[1, 2\] must be > 0 and hold observer.c0_tilde"):
        config.load("embedded:paper-observer", ["rig.tuning.c0_tilde=[1, 2]"])
    modal = config.load("embedded:paper-observer", ["observer.kind=modal", "rig.tuning.c0_tilde=[0.5, 2.0]"])
    with pytest.raises(ConfigError, match="modal observer"):
        offered(modal)
    amp = config.load("embedded:paper-observer", ["rig.tuning.excite_amplitude_N=[0, 0.5]"])
    with pytest.raises(ConfigError, match="needs control --excite chirp"):
        offered(amp)  # no excitation in this run
    chirp = ExcitationSpec.parse("chirp:2:5:2.5:0.2")
    assert offered(amp, chirp) == (("excite.amplitude_N", 0.0, 0.5, 0.2),)
    with pytest.raises(ConfigError, match="must hold excite.amplitude_N = 0.8"):
        offered(amp, ExcitationSpec.parse("chirp:2:5:2.5:0.8"))


def test_a_tuned_amplitude_scales_the_chirp():
    cfg = config.load("embedded:paper-observer", ["rig.rate_hz=100"])
    spec = ExcitationSpec.parse("chirp:2:5:2.5:0.2")
    plain, tuned = Excitation(cfg, spec), Excitation(cfg, spec)

    class Target:
        excitation = tuned

    TUNABLE["excite.amplitude_N"].set(Target, 0.4)
    assert TUNABLE["excite.amplitude_N"].get(Target) == 0.4
    for k in range(1, 50):  # the base at rest: the command is the chirp alone
        assert math.isclose(tuned(k, 0.0), 2.0 * plain(k, 0.0), rel_tol=1e-12, abs_tol=1e-15)


def test_a_c0_tilde_change_mid_run_is_logged_and_replayed_exactly(tmp_path):
    cfg = rig_cfg()
    log = open_controller_log(tmp_path / "run.mcap", cfg, "virtual")

    def tune(node, plant):
        while node.status.phase.name != "RUNNING" or node._cycle < node.sequencer.run_start_cycle + 20:
            time.sleep(0.005)
        node.request_tuning("observer.c0_tilde", 2.0, "test client")

    try:
        summary, node, _ = run_pair(cfg, duration_s=2.0, log=log, during=tune)
    finally:
        log.close()
    assert summary["fault"] is None
    [tuned] = summary["tuned"]
    assert (tuned["key"], tuned["old"], tuned["new"]) == ("observer.c0_tilde", 0.75, 2.0)
    assert node.compute.observer.c0_tilde == 2.0
    contents = read_log(tmp_path / "run.mcap")
    [event] = [e for e in contents.events if e.name == "TUNED"]
    assert parse_tuned(event.message) == ("observer.c0_tilde", 2.0, tuned["cycle"])
    exact = replay(contents)
    assert exact.consistent and exact.max_abs_command_diff == 0.0
    contents.events[:] = [e for e in contents.events if e.name != "TUNED"]
    untuned = replay(contents)  # the change mattered: to the estimate (the collocated law's
    assert not untuned.consistent  # U reads ŵ(1) = W, the measured base, whatever c̃0 is)
    assert any(m.quantity == "‖ŵ‖" for m in untuned.mismatches)


def test_a_parameter_this_run_has_not_is_refused_at_the_boundary_not_a_fault():
    """The live view offers only what the run has; should a request slip through (the
    amplitude without --excite, c̃0 of an auto-chosen modal observer) it is refused there."""
    cfg = rig_cfg()

    def tune(node, plant):
        while node.status.phase.name != "RUNNING":
            time.sleep(0.005)
        node.request_tuning("excite.amplitude_N", 0.3, "test client")

    summary, node, _ = run_pair(cfg, duration_s=1.0, during=tune)
    assert summary["fault"] is None and summary["tuned"] == []
    [refused] = [e for e in node.events if e.name == "TUNE_REFUSED"]
    assert "has no excitation" in refused.message
