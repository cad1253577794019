import time

import can
import pytest

from beamrig.errors import ConfigError
from beamrig.rig.faults import FaultInjector, FaultPlan
from beamrig.rig.scheduler import CpuLatencyHold, PeriodicTimer, RealtimeRequest, apply_realtime

pytestmark = pytest.mark.quiet  # wall-clock timing: runs alone under the default run's -n 2 (tests/conftest.py)


def test_timer_keeps_absolute_deadlines_and_skips_missed_cycles():
    """Deadlines stay on the grid t0 + k·T and a late wake-up skips, never bursts.

    Counted, not timed: a host stall (a busy CI machine) only moves cycles from "ran"
    to "skipped", so every assertion holds whatever the scheduler does.
    """
    period = 2_000_000
    timer = PeriodicTimer(period, spin_ns=200_000)
    t0 = timer.start()
    deadlines = [timer.wait()[0] for _ in range(5)]
    ks = [(d - t0) // period for d in deadlines]
    assert all((d - t0) % period == 0 for d in deadlines)  # absolute, no drift
    assert ks == sorted(set(ks)) and ks[0] >= 1  # strictly increasing: none run twice
    assert ks[-1] == 5 + timer.skipped  # each deadline either ran or was counted skipped
    before = timer.skipped
    time.sleep(0.0071)  # overrun: at least the next three deadlines are behind us
    deadline, late = timer.wait()
    assert timer.skipped - before >= 3
    assert deadline == t0 + (6 + timer.skipped) * period  # the next deadline ahead, no burst
    assert late >= 0


def test_realtime_settings_report_and_never_raise():
    report = apply_realtime(RealtimeRequest(priority=None, cpu=0, timer_slack_ns=1))
    assert any(line.startswith("timer slack") for line in report)
    assert any(line.startswith("CPU affinity 0") for line in report)


def _pm_qos_now() -> int:
    """The effective CPU latency bound (reading the device gives the aggregate, in µs)."""
    with open(CpuLatencyHold.PATH, "rb") as f:
        return int.from_bytes(f.read(4), "little", signed=True)


def test_cpu_latency_hold_sets_and_withdraws_the_pm_qos_request():
    try:
        before = _pm_qos_now()
    except OSError as exc:
        pytest.skip(f"{CpuLatencyHold.PATH} not readable here: {exc.strerror}")
    hold = CpuLatencyHold(7 if before > 7 else max(before - 1, 0))
    line = hold.open()
    if "refused" in line:
        pytest.skip(line)
    assert line.endswith(": set") and hold.held
    assert _pm_qos_now() == hold.latency_us
    hold.close()
    hold.close()  # idempotent
    assert not hold.held and _pm_qos_now() == before


def test_cpu_latency_hold_reports_a_refusal_and_never_raises(monkeypatch):
    monkeypatch.setattr(CpuLatencyHold, "PATH", "/nonexistent/cpu_dma_latency")
    with CpuLatencyHold(0) as hold:
        assert not hold.held
    assert "refused (No such file or directory)" in CpuLatencyHold(0).open()


def test_every_realtime_setting_is_reported_in_one_event():
    """The event log keeps one event of a name per second: the report must be one event."""
    from beamrig import config
    from beamrig.protocol.bus import open_bus
    from beamrig.rig.controller import ControllerNode
    from tests.rig.live import RIG_CONFIG, unique_bus

    # (no rig.cpu or lock_memory here: they would stay on the test process's thread)
    cfg = config.load(RIG_CONFIG, ["rig.rate_hz=1000", "rig.cpu_dma_latency_us=0"])
    with open_bus(unique_bus()) as bus:  # no peer: the run ends after its enable timeout
        node = ControllerNode(cfg, bus, duration_s=0.05)
        summary = node.run().to_json()
    realtime = [e.message for e in node.events if e.name == "REALTIME"]
    assert len(realtime) == 1 and realtime[0] == "; ".join(summary["realtime"])
    for setting in ("timer slack", "cpu_dma_latency 0 µs"):
        assert setting in realtime[0]


def test_fault_plan_parse_and_errors():
    plan = FaultPlan.parse("drop=0.5,seed=3,silent_after_s=2")
    assert (plan.drop, plan.seed, plan.silent_after_s) == (0.5, 3, 2.0)
    with pytest.raises(ConfigError, match="drop"):
        FaultPlan.parse("drop=2")
    with pytest.raises(ConfigError, match="expected one of"):
        FaultPlan.parse("explode=1")


def test_fault_injector_drops_corrupts_duplicates():
    with can.Bus(interface="virtual", channel="faults-test", receive_own_messages=False) as tx, \
            can.Bus(interface="virtual", channel="faults-test") as rx:
        inj = FaultInjector(tx, FaultPlan(drop=0.3, corrupt=0.3, duplicate=0.3, seed=1))
        payload = bytes(range(8))
        for _ in range(200):
            inj.send(can.Message(arbitration_id=0x10, data=payload, is_extended_id=False))
        received = []
        while (msg := rx.recv(0.0)) is not None:
            received.append(bytes(msg.data))
        c = inj.counts
        assert 30 < c["dropped"] < 90 and c["corrupted"] > 20 and c["duplicated"] > 20
        assert len(received) == c["sent"] == 200 - c["dropped"] + c["duplicated"]
        assert sum(r != payload for r in received) >= c["corrupted"]


def test_fault_injector_goes_silent():
    with can.Bus(interface="virtual", channel="silent-test") as tx:
        inj = FaultInjector(tx, FaultPlan(silent_after_s=0.0))
        inj.send(can.Message(arbitration_id=1, data=b"\x00"))
        assert inj.counts["silenced"] == 1 and inj.counts["sent"] == 0


def test_freeze_heap_makes_full_collections_cheap():
    import gc

    from beamrig.rig.scheduler import freeze_heap

    freeze_heap()
    try:
        assert gc.get_freeze_count() > 1000  # numba, numpy, python-can … are all frozen
        assert gc.isenabled()
    finally:
        gc.unfreeze()
