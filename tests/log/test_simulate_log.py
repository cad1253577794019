"""``beamrig simulate --log``: an offline run in the live log's format."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from beamrig import config
from beamrig.cli.main import main
from beamrig.offline.log import plant_measurements, write_simulation_log
from beamrig.log.reader import read_log
from beamrig.replay import replay
from beamrig.log.schema import STEP_NAMES
from beamrig.offline import simulate_configured
from tests.conftest import CONFIGS

SHORT = ["time.duration=1.0"]
LIMIT = 0.1  #: below the paper's peak force 0.21


def _run(name: str, *overrides: str):
    cfg = config.load(CONFIGS / name, [*SHORT, *overrides])
    return simulate_configured(cfg)


@pytest.fixture(scope="module")
def observed(tmp_path_factory):
    """The paper's observer-based run (paper scheme: its first level is 1)."""
    result = _run("paper-observer.yaml")
    path = tmp_path_factory.mktemp("sim") / "observed.mcap"
    count = write_simulation_log(result, path)
    return result, path, count


@pytest.fixture(scope="module")
def collocated(tmp_path_factory):
    """The collocated law on the energy scheme (first level 0, no observer), saturating."""
    result = _run("paper.yaml", "sim.scheme=energy", "observer.tip_velocity=measured",
                  f"control.force_limit={LIMIT}")
    path = tmp_path_factory.mktemp("sim") / "collocated.mcap"
    count = write_simulation_log(result, path)
    return result, path, count


@pytest.mark.parametrize("run", ["observed", "collocated"])
def test_plant_is_stepped_again_exactly(run, request):
    result, _, _ = request.getfixturevalue(run)
    first, meas = plant_measurements(result)
    assert first == (1 if result.scheme == "paper" else 0)
    rows = result.w[first:-1]
    np.testing.assert_array_equal(meas[:, 0], rows[:, 0])
    np.testing.assert_array_equal(meas[:, 2], rows[:, -1])
    if result.scheme == "paper":  # its own tip relation φ(0) = (w_1 − w_0)/Δx
        np.testing.assert_array_equal(meas[:, 1], (rows[:, 1] - rows[:, 0]) / result.config.grid.dx)
    else:
        np.testing.assert_array_equal(meas[:, 3], result.wt[first:-1, 0])


def test_observer_run_round_trips(observed):
    result, path, count = observed
    contents = read_log(path)
    steps = contents.steps.data
    first = 1
    assert contents.clean and count == len(steps) == result.t.size - 1 - first
    assert contents.config == result.config.to_dict()
    assert set(steps.dtype.names) == set(STEP_NAMES)
    np.testing.assert_array_equal(steps["cycle"], np.arange(first, result.t.size - 1))
    np.testing.assert_array_equal(steps["t"], result.t[first:-1])  # identity scaling: s = model time
    np.testing.assert_array_equal(steps["u_n"], result.force[first:-1])
    np.testing.assert_array_equal(steps["w0_m"], result.w[first:-1, 0])
    np.testing.assert_array_equal(steps["base_w_m"], result.w[first:-1, -1])
    w_hat = result.extra["observer_w_hat"]
    np.testing.assert_array_equal(steps["w_hat_1"], w_hat[first:-1, -1])
    np.testing.assert_array_equal(steps["v_hat"], result.extra["observer_energy"][first:-1])
    np.testing.assert_array_equal(contents.shapes.data, w_hat[first:-1])
    np.testing.assert_array_equal(contents.shape_x, result.x)
    assert np.all(np.isnan(steps["wt0_mps"]))  # tip velocity estimated, not measured
    assert np.all(steps["phase"] == 1) and not steps["overrun"].any()
    for timing in ("lateness_us", "latency_us", "compute_us", "frames_ok", "frames_lost"):
        assert not steps[timing].any()
    assert contents.metadata["beamrig"]["node"] == "simulate"
    assert contents.close_reason == "closed" and contents.dropped == 0


def test_collocated_run_has_no_observer_fields(collocated):
    result, path, count = collocated
    contents = read_log(path)
    steps = contents.steps.data
    assert count == len(steps) == result.t.size - 1
    assert len(contents.shapes) == 0 and contents.counts["/observer/shape"] == 0
    assert np.all(np.isnan(steps["w_hat_1"])) and np.all(np.isnan(steps["v_hat"]))
    np.testing.assert_array_equal(steps["wt0_mps"], result.wt[:-1, 0])  # measured: logged
    np.testing.assert_array_equal(steps["u_n"], result.force[:-1])
    saturated = steps["saturated"]
    assert saturated.any() and not saturated.all()
    np.testing.assert_array_equal(np.abs(steps["u_n"][saturated]), LIMIT)
    assert np.all(np.abs(steps["u_n"][~saturated]) < LIMIT)


def test_log_info_reads_it(observed, capsys):
    _, path, count = observed
    assert main(["log", "info", str(path), "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["clean"] and info["steps"] == count and info["faults"] == 0
    topics = {c["topic"]: c["messages"] for c in info["channels"]}
    assert topics["/step"] == topics["/observer/shape"] == count and topics["/config"] == 1


def test_offline_observer_log_replays_its_commands(observed):
    """Same observer, same law (the rig's slew limit does not bind here), same measurements."""
    result, path, count = observed
    replayed = replay(path)
    assert replayed.rate_source == "time.dt" and replayed.rate_hz == 1 / result.config.time.dt
    assert replayed.steps == count and replayed.max_abs_command_diff == 0.0


def test_offline_log_in_physical_units_replays_exactly(tmp_path):
    """The strip's Δt (model units) is 0.99999 ms, not a whole number of ns: replay keeps
    the config's own step instead of re-deriving it from the rounded spacing (which gave
    a nearby observer and |ΔU| = 2.5e-7 N, reported as a mismatch)."""
    result = _run("aluminium-strip.yaml", "time.duration=0.2", "time.dt=0.011666")  # the file's dt_s is 1 ms exactly
    path = tmp_path / "strip.mcap"
    count = write_simulation_log(result, path)
    replayed = replay(path)
    assert replayed.rate_source == "time.dt"
    assert replayed.steps == count and replayed.max_abs_command_diff == 0.0
    assert not replayed.mismatches


def test_cli_simulate_log(tmp_path, capsys):
    path = tmp_path / "cli.mcap"
    assert main(["simulate", str(CONFIGS / "paper.yaml"), "--set", "time.duration=0.5",
                 "--log", str(path), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["log"] == str(path)
    contents = read_log(path)
    # the paper scheme's level 1 comes from the initial data: no command, no record
    assert len(contents.steps) == summary["log_steps"] == summary["steps"] - 1
    assert not math.isnan(contents.steps.data["phi0_rad"][-1])


def test_cli_simulate_log_energy_scheme_has_a_record_per_step(tmp_path, capsys):
    path = tmp_path / "energy.mcap"
    assert main(["simulate", str(CONFIGS / "paper.yaml"), "--set", "time.duration=0.5",
                 "--set", "sim.scheme=energy", "--log", str(path), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert len(read_log(path).steps) == summary["log_steps"] == summary["steps"]
