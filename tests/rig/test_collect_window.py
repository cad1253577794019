"""The collect window ends the waiting, not the reading: replies already queued when a late
loop thread gets to them complete the cycle; replies that come later do not."""

import time

import pytest

from beamrig import config
from beamrig.protocol import frames as F
from beamrig.protocol.bus import frame_message, open_bus
from beamrig.protocol.codec import Encoder
from beamrig.rig.controller import ControllerNode
from tests.rig.live import RIG_CONFIG, unique_bus

pytestmark = pytest.mark.quiet  # wall-clock timing: runs alone under the default run's -n 2 (tests/conftest.py)

_ALL = 1 | 2 | 4


def _replies(sensor: Encoder, drive: Encoder, cycle: int) -> list:
    return [frame_message(F.TIP_SENSOR.can_id, sensor.encode_tip_sensor(0.001, 0.0, cycle)),
            frame_message(F.BASE_ENCODER.can_id, drive.encode_base_encoder(0.0005, 0.0, cycle)),
            frame_message(F.DRIVE_STATUS.can_id, drive.encode_drive_status(
                F.DriveState.DISABLED, F.FaultCode.NONE, 0.0, armed=True, cycle=cycle))]


def test_replies_queued_before_a_late_loop_looks_complete_the_cycle():
    cfg = config.load(RIG_CONFIG, ["rig.rate_hz=1000"])
    name = unique_bus()
    with open_bus(name) as plant, open_bus(name) as bus:
        node = ControllerNode(cfg, bus, duration_s=1.0)
        sensor, drive = Encoder(F.Node.TIP_SENSOR), Encoder(F.Node.DRIVE)
        node.intake.cycle = 7
        for msg in _replies(sensor, drive, 7):
            plant.send(msg)
        time.sleep(0.01)  # delivered, still unread
        # the loop thread comes back a whole period after its deadline: the window is over
        got, _ = node.intake.collect(time.monotonic_ns() - node.period_ns)
        assert got == _ALL
        assert node.state.w0_m == 0.001 and node.state.base_m == 0.0005
        # nothing queued and the window over: no wait, nothing taken
        node.intake.cycle = 8
        t0 = time.monotonic_ns()
        got, _ = node.intake.collect(time.monotonic_ns() - node.period_ns)
        assert got == 0 and time.monotonic_ns() - t0 < 0.5 * node.period_ns
        # a queued repeat of an earlier cycle's reply completes nothing
        plant.send(_replies(sensor, drive, 7)[0])  # cycle 7's tip again, now stale
        time.sleep(0.01)
        got, _ = node.intake.collect(time.monotonic_ns() - node.period_ns)
        assert got == 0
