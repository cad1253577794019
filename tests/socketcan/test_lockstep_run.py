"""A lockstep run over SocketCAN: ``beamrig plant`` and ``beamrig control`` as two processes.

One run (module fixture) is shared by the checks below.  While the law runs, the
test process adds bus traffic the controller must shrug off: frames with foreign
IDs (removed by the kernel filters) and, on vcan, error frames (CAN_ERR_FLAG;
python-can's SocketCAN bus enables their delivery, the controller counts them as
bad frames).  Neither may change the trajectory: the run must still be the
offline simulation, frame for frame.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from .rig_processes import Finished, assert_no_fault_but_timing, raw_bus, started_rig, wait_until_enabled

pytestmark = [pytest.mark.socketcan, pytest.mark.slow]

RATE_HZ = 50.0  #: low enough for QEMU/TCG; lockstep makes the result independent of it
DURATION_S = 10.0  #: after enabling: the paper's beam settles in ≈ 6.5 s
CONFIG = "embedded:paper-observer"  #: both CLIs' default
ERROR_FRAMES = 5
#: Not in the protocol (PROTOCOL.md): standard 0x555/0x7FF, and extended 0x100, whose
#: number is TIP_SENSOR's; the filters match standard IDs only.
FOREIGN = ((0x555, False), (0x7FF, False), (0x100, True))
CAN_ERR_CRTL = 0x004  # linux/can/error.h: controller problems (data[1] says which)
CAN_ERR_CRTL_RX_WARNING = 0x04
LENGTH_LSB_M = 1e-6  #: TIP_SENSOR/BASE_ENCODER resolution


@dataclass
class LockstepRun:
    control: Finished
    plant: Finished
    log: Path
    error_frames_sent: int
    foreign_frames_sent: int


def _disturb(iface: str, with_error_frames: bool) -> tuple[int, int]:
    import can

    errors = foreign = 0
    with raw_bus(iface) as bus:
        for i in range(ERROR_FRAMES):
            for can_id, extended in FOREIGN:
                bus.send(can.Message(arbitration_id=can_id, is_extended_id=extended,
                                     data=bytes([i] * 8)))
                foreign += 1
            if with_error_frames:
                bus.send(can.Message(arbitration_id=CAN_ERR_CRTL, is_error_frame=True,
                                     is_extended_id=False,
                                     data=bytes([0, CAN_ERR_CRTL_RX_WARNING, 0, 0, 0, 0, 0, 0])))
                errors += 1
            time.sleep(0.2)
    return errors, foreign


@pytest.fixture(scope="module")
def lockstep_run(can_interface, is_virtual, tmp_path_factory) -> LockstepRun:
    log = tmp_path_factory.mktemp("lockstep") / "run.mcap"
    with started_rig(can_interface, RATE_HZ, DURATION_S, log) as (plant, control):
        try:
            wait_until_enabled(can_interface)
            errors, foreign = _disturb(can_interface, with_error_frames=is_virtual)
        finally:
            finished = control.wait(timeout=DURATION_S * 10 + 120)
        plant_result = plant.stop()
    return LockstepRun(finished, plant_result, log, errors, foreign)


def _summary(finished: Finished) -> dict:
    assert finished.summary is not None, finished.describe()
    return finished.summary


def test_run_completes_without_fault(lockstep_run):
    control = assert_no_fault_but_timing(lockstep_run.control)
    assert any("ENABLED" in e for e in control["events"]) and any("DONE" in e for e in control["events"])
    plant = _summary(lockstep_run.plant)
    assert lockstep_run.plant.returncode == 0, lockstep_run.plant.describe()
    # the controller's stop handshake disabled the drive: no fault, no command timeout
    assert (plant["drive_state"], plant["drive_fault"]) == ("DISABLED", "NONE"), plant["events"]


def test_log_is_complete(lockstep_run):
    from beamrig.log.reader import read_log

    control = _summary(lockstep_run.control)
    contents = read_log(lockstep_run.log)
    assert contents.clean and contents.dropped == 0
    cycles = contents.steps.data["cycle"]
    # one /step per cycle, none missing, none repeated
    assert len(cycles) == control["cycles"]
    np.testing.assert_array_equal(cycles, np.arange(1, control["cycles"] + 1))
    names = [e.name for e in contents.events]
    assert "ENABLED" in names and "DONE" in names
    # the plant advanced once per SYNC but the first (it samples the initial state)
    assert _summary(lockstep_run.plant)["cycles"] == control["cycles"] - 1


def _logged_steps(lockstep_run) -> np.ndarray:
    from beamrig.log.reader import read_log

    return read_log(lockstep_run.log).steps.data


def _closed_loop_reference(steps: np.ndarray, through_codec: bool):
    from beamrig import config
    from beamrig.rig.phase import Phase

    from .offline_reference import offline_reference

    active = steps["phase"] == Phase.RUNNING
    return offline_reference(config.load(CONFIG), RATE_HZ, active, through_codec=through_codec,
                             references=steps["reference_m"])  # the loop's W_ref (rig.reference)


@pytest.fixture(scope="module")
def replayed_plant(lockstep_run):
    """The offline plant under the run's logged commands: the run's plant, if the bus was exact."""
    from beamrig import config

    from .offline_reference import replay_commands

    return replay_commands(config.load(CONFIG), RATE_HZ, _logged_steps(lockstep_run)["u_n"])


def _fresh(steps: np.ndarray) -> np.ndarray:
    """Cycles whose tip-sensor and encoder frames both arrived in time (else values held)."""
    return (steps["tip_status"] == 0) & (steps["encoder_status"] == 0)


def _sample_lags(steps: np.ndarray, logged: np.ndarray, plant: np.ndarray) -> np.ndarray:
    """Per fresh cycle k: the L for which ``logged[k]`` is the plant's ``plant[k-1-L]``.

    -1 where no earlier state matches within half the 1 µm LSB (or the cycle held
    its samples).  The model length unit is 1 m in this config.
    """
    lags = np.full(steps.size, -1)
    for k in np.nonzero(_fresh(steps))[0]:
        close = np.abs(plant[:k + 1][::-1] - logged[k]) <= 0.5 * LENGTH_LSB_M * (1 + 1e-6)
        if close.any():
            lags[k] = int(np.argmax(close))
    return lags


def _lag_history(steps: np.ndarray, lags: np.ndarray) -> list[tuple[int, int]]:
    """(cycle, cycles behind) wherever the lag changes, for failure messages."""
    changes = np.concatenate(([0], np.nonzero(np.diff(lags))[0] + 1))
    return [(int(steps["cycle"][k]), int(lags[k])) for k in changes[:20]]


def test_plant_is_the_offline_plant_under_the_logged_commands(lockstep_run, replayed_plant):
    """Every command reached the drive in order, quantised as on the wire and nothing else.

    Lockstep makes the plant a function of the command sequence alone, so the
    plant process's final norm and energy must equal the replay's to rounding.
    """
    plant = _summary(lockstep_run.plant)
    assert plant["final_l2_norm"] == pytest.approx(float(replayed_plant.norm[-1]), rel=1e-9)
    assert plant["energy_final"] == pytest.approx(float(replayed_plant.storage[-1]), rel=1e-9)


def test_every_sample_is_a_state_of_that_plant(lockstep_run, replayed_plant):
    """No corrupted or invented measurement: each fresh w(0) and W is the plant's at some
    earlier step, within half the 1 µm LSB (the frames' quantisation)."""
    steps = _logged_steps(lockstep_run)
    fresh = _fresh(steps)
    assert fresh.sum() >= 0.9 * steps.size
    for logged, plant in ((steps["w0_m"], replayed_plant.tip),
                          (steps["base_w_m"], replayed_plant.base_position)):
        lags = _sample_lags(steps, logged, plant)
        assert (lags[fresh] >= 0).all(), np.nonzero(fresh & (lags < 0))[0][:10] + 1


def test_each_cycle_uses_the_samples_of_its_own_sync(lockstep_run, replayed_plant):
    steps = _logged_steps(lockstep_run)
    fresh = _fresh(steps)
    for name, logged, plant in (("w(0)", steps["w0_m"], replayed_plant.tip),
                                ("W", steps["base_w_m"], replayed_plant.base_position)):
        lags = _sample_lags(steps, logged, plant)
        assert (lags[fresh] == 0).all(), f"{name}: (cycle, cycles behind) {_lag_history(steps, lags)}"


def _skip_unless_every_cycle_was_fresh(lockstep_run) -> None:
    """The ideal offline loop has a fresh sample every cycle.  When a reply missed its
    collect window (under QEMU/TCG a few per run), the loop held the previous sample
    for that cycle and the ideal comparison does not apply; the run is then covered
    exactly by three tests together: every fresh sample is the plant's state of that
    SYNC (``test_each_cycle_uses_the_samples_of_its_own_sync``), the commands are
    ControlStep's on the logged samples (replay), and the plant is the offline plant
    under the logged commands."""
    from beamrig.rig.phase import Phase

    steps = _logged_steps(lockstep_run)
    # U uses only the last two W samples (ŵ(1) ≡ W, ŵ_t(1) a backward difference), so a
    # miss matters only in a running cycle or the one before it (the guest's first
    # reply is always slow, but it falls in the arming phase)
    running = steps["phase"] == Phase.RUNNING
    matters = running | np.append(running[1:], False)
    missed = int((~_fresh(steps) & matters).sum())
    if missed:
        pytest.skip(f"{missed} running cycles missed their collect window "
                    "(slow guest); the ideal loop has none")


def test_run_is_the_offline_simulation_through_the_codec(lockstep_run, replayed_plant):
    """Lockstep + the wire's quantisation reproduced offline → the same trajectory.

    Bound: the offline closed loop passes every measurement and command through
    the frame codec, as the nodes do, so nothing but floating-point rounding may
    differ: the plant's tip within 1 nm at every step (10⁻³ LSB) and the final
    norm to 10⁻⁹.  Checked on udp_multicast on the host: identical to the bit.
    """
    _skip_unless_every_cycle_was_fresh(lockstep_run)
    reference = _closed_loop_reference(_logged_steps(lockstep_run), through_codec=True)
    assert np.max(np.abs(replayed_plant.tip - reference.tip)) <= 1e-9
    plant = _summary(lockstep_run.plant)
    assert plant["final_l2_norm"] == pytest.approx(float(reference.norm[-1]), rel=1e-9)


def test_run_matches_the_unquantised_simulation(lockstep_run, replayed_plant):
    """Against the plain offline simulation (no codec) the gap is the quantisation.

    The 1 mN command resolution dominates (the sensors' 1 µm is 10⁻⁵ of the tip
    amplitude).  Measured at 50 Hz (udp_multicast, host): tip ≤ 0.1 % of its
    amplitude, final norm 7 % lower (the norm is 2 % of its maximum by then, where
    1 mN matters).  Bounds, with margin: tip within 1 % of max |w(0)| at every step,
    settling time within 0.3 s, final norm within 25 %.  The settling time is the
    last crossing of 2 % of the maximum by a norm that decays slowly there, so a
    few-% change of the norm moves it by several periods (seen in the guest:
    8.54 s against 8.42 s).
    """
    _skip_unless_every_cycle_was_fresh(lockstep_run)
    reference = _closed_loop_reference(_logged_steps(lockstep_run), through_codec=False)
    amplitude = np.max(np.abs(reference.tip))
    assert np.max(np.abs(replayed_plant.tip - reference.tip)) <= 0.01 * amplitude
    plant = _summary(lockstep_run.plant)
    assert plant["settling_time_s"] is not None, "the live run did not settle"
    assert plant["settling_time_s"] == pytest.approx(reference.settling_time, abs=0.3)
    assert plant["final_l2_norm"] == pytest.approx(float(reference.norm[-1]), rel=0.25)


def test_error_frames_are_counted_and_not_fatal(lockstep_run, is_virtual):
    if not is_virtual:
        pytest.skip("error frames are injected on vcan only (a real controller makes its own)")
    control = _summary(lockstep_run.control)
    assert lockstep_run.error_frames_sent == ERROR_FRAMES
    # every error frame reached the loop (filters do not block them) and was counted as bad
    assert control["frames_bad"] == ERROR_FRAMES
    # events are rate-limited per name (rig/events.py); event_counts counts every one
    assert control["event_counts"]["ERROR_FRAME"] == ERROR_FRAMES
    assert any("ERROR_FRAME" in e for e in control["events"])
    assert control["fault"] is None


def test_foreign_frames_never_reach_the_log(lockstep_run):
    from beamrig.log.reader import read_log
    from beamrig.protocol import frames as F

    assert lockstep_run.foreign_frames_sent == ERROR_FRAMES * len(FOREIGN)
    rx = read_log(lockstep_run.log).frames["rx"].data
    assert len(rx) > 0 and not rx["is_extended"].any() and not rx["is_error"].any()
    assert set(np.unique(rx["id"]).tolist()) <= set(F.consumed_ids(F.Node.CONTROLLER))
