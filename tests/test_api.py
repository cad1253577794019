"""``beamrig.api``: the documented Python entry points (the notebook runs them end to end)."""

from __future__ import annotations

import importlib.util

import numpy as np
import pytest

import beamrig.api as br
from beamrig.errors import BeamrigError, ConfigError
from beamrig.offline.log import write_simulation_log


def test_load_config_from_a_source_or_a_config_with_sets_and_overrides():
    cfg = br.load_config("embedded:paper", sets=["control.c1=2.5"], overrides={"rig.rate_hz": 200.0})
    assert cfg.control.c1 == 2.5 and cfg.rig.rate_hz == 200.0
    again = br.load_config(cfg, sets=["control.c0=0.5"])
    assert again.control.c0 == 0.5 and again.control.c1 == 2.5
    with pytest.raises(ConfigError, match="control.c9"):
        br.load_config("embedded:paper", sets=["control.c9=1"])


def test_log_arrays_and_replay_of_a_simulation_log(tmp_path):
    cfg = br.load_config("embedded:paper-observer", sets=["time.duration=0.5"])
    result = br.simulate(cfg)
    write_simulation_log(result, tmp_path / "sim.mcap")
    arrays = br.log_arrays(tmp_path / "sim.mcap")
    contents = br.read_log(tmp_path / "sim.mcap")
    np.testing.assert_array_equal(arrays["u_model"], contents.steps.data["u"])
    assert arrays["t_s"].size == len(contents.steps) > 0
    assert br.replay(contents).max_abs_command_diff == 0.0
    assert br.replay(contents, sets=["control.c1=3.0"]).changed == {"control.c1": (1.75, 3.0)}


@pytest.mark.skipif(importlib.util.find_spec("pandas") is not None, reason="pandas is installed")
def test_log_dataframe_without_pandas_says_what_to_install(tmp_path):
    cfg = br.load_config("embedded:paper", sets=["time.duration=0.1"])
    write_simulation_log(br.simulate(cfg), tmp_path / "s.mcap")
    with pytest.raises(BeamrigError, match="pandas"):
        br.log_dataframe(tmp_path / "s.mcap")
