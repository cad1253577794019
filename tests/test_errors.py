"""ConfigError carries the key it names: callers ask ``exc.key``, never the text."""

import pytest

from beamrig import config
from beamrig.errors import ConfigError


def test_key_and_message_make_the_text():
    exc = ConfigError("time.dt", "must be > 0, got 0")
    assert (exc.key, exc.message, str(exc)) == ("time.dt", "must be > 0, got 0", "time.dt: must be > 0, got 0")
    assert isinstance(exc, ValueError)


def test_the_one_text_form_is_read_as_key_and_message():
    exc = ConfigError("--faults drop: a probability in [0, 1], got 2")
    assert exc.key == "--faults drop" and exc.message == "a probability in [0, 1], got 2"
    plain = ConfigError("no key here")
    assert plain.key == "" and str(plain) == "no key here"


def test_a_block_key_is_prefixed_once():
    exc = ConfigError("cpu", "must be >= 0").within("rig")
    assert exc.key == "rig.cpu" and str(exc) == "rig.cpu: must be >= 0"


def test_a_loaded_file_names_the_file_and_keeps_the_key():
    with pytest.raises(ConfigError) as info:
        config.load("embedded:paper-observer", ["rig.cpu=-5"])
    assert info.value.key == "rig.cpu" and info.value.where == "embedded:paper-observer"
    assert str(info.value).startswith("embedded:paper-observer: rig.cpu: ")


def test_a_loop_rate_the_time_step_refuses_is_an_error_of_the_rate():
    from beamrig.rig.loop_config import rig_config

    cfg = config.load("embedded:paper-observer", ["sim.scheme=paper"])
    with pytest.raises(ConfigError) as info:
        rig_config(cfg, 1.0)
    assert info.value.key == "rig.rate_hz"
    assert "time.dt: " in info.value.message and "raise the rate or coarsen grid.dx" in info.value.message
