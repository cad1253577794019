"""Heartbeat loss: the simulated drive's 0x6007 reaction, within the consumer time, counted
in lockstep cycles (the drive's clock is SYNC × 0x1006, not the host's).

The controller's heartbeat (CiA 301's on 0x701, every 100 ms = 5 cycles at 50 Hz) stops
mid-run; the drive's consumer (0x1016: node 1, heartbeat_ms) must react in the first
cycle whose clock exceeds heartbeat_ms since the last heartbeat — ⌈heartbeat_ms/T⌉ cycles
(+1: a time exactly on the limit is not yet beyond it) — and not before; the controller
then sees the drive leave OPERATION ENABLED (or FAULT) and stops the run.
"""

import math

import pytest

from beamrig.cia402 import objects as O
from tests.cia402.helpers import run_loop
from tests.rig.live import rig_cfg

SILENT_AFTER = 20  #: running cycles before the controller's heartbeat stops
EXPECTED = {"fault": ("FAULT_REACTION_ACTIVE", "FAULT"),
            "quick_stop": ("QUICK_STOP_ACTIVE", "SWITCH_ON_DISABLED"),  # 0x605A = 2: then disabled
            "disable_voltage": ("SWITCH_ON_DISABLED",)}


@pytest.mark.parametrize("heartbeat_ms", [250, 400])
@pytest.mark.parametrize("option", ["fault", "quick_stop", "disable_voltage"])
def test_heartbeat_loss_triggers_the_configured_reaction_in_time(option, heartbeat_ms):
    cfg = rig_cfg("rig.drive=cia402", f"rig.cia402.abort_connection={option}",
                  f"rig.cia402.heartbeat_ms={heartbeat_ms}")
    period_s = 1.0 / cfg.rig.rate_hz
    heard, states = [], []

    def before(node, plant):
        sim, send, hear, sync, poll = (plant.drive.sim, node._send, plant.drive.sim.controller_heartbeat,
                                       plant.drive.sim.on_sync, plant.drive.sim.poll)

        def silent_send(can_id, data):
            running_for = node._cycle - node.run_start_cycle
            if can_id == 0x701 and node.status.phase.name == "RUNNING" and running_for >= SILENT_AFTER:
                return True  # the controller's heartbeat stops; everything else goes on
            return send(can_id, data)

        def record_heartbeat(now):
            heard.append(sim.syncs)
            hear(now)

        def record(state_change, *args):
            state_change(*args)
            if not states or states[-1][1] != sim.state.name:
                states.append((sim.syncs, sim.state.name))  # each state, and the cycle it came in

        node._send, sim.controller_heartbeat = silent_send, record_heartbeat
        sim.on_sync = lambda *args: record(sync, *args)
        sim.poll = lambda *args: record(poll, *args)

    summary, node, plant, _ = run_loop(cfg, duration_s=3.0, before=before)
    enabled = next(i for i, (_, state) in enumerate(states) if state == "OPERATION_ENABLED")
    reacted, state = states[enabled + 1]  # the state the drive left OPERATION ENABLED for
    assert state == EXPECTED[option][0]
    last = max(cycle for cycle in heard if cycle < reacted)  # (the stopping controller beats again)
    bound = math.ceil(heartbeat_ms * 1e-3 / period_s - 1e-9) + 1
    assert heartbeat_ms * 1e-3 / period_s <= reacted - last <= bound
    assert any(code == O.EMCY_HEARTBEAT for code, _ in plant.drive.sim.faults)
    # the controller stops: the drive is not enabled any more and the loop did not ask for it
    assert summary["fault"] in ("DRIVE_FAULT", "HEARTBEAT_LOST")
    assert "HEARTBEAT_LOST" in summary["fault_message"]
    assert summary["cycles"] < 3.0 * cfg.rig.rate_hz
    assert [state for _, state in states[enabled + 1:enabled + 1 + len(EXPECTED[option])]] == list(EXPECTED[option])
    assert plant.drive.sim.force_n == 0.0
    assert "EMCY" in summary["event_counts"]
