"""Fuzz: random frames into the controller and the plant (issue 10's guard rail).

Any ID (protocol, foreign 11-bit, 29-bit), DLC 0–8 (FD: up to 64), random payloads,
payloads with a valid E2E CRC and a random counter, remote, error, FD and extended
frames, and floods.  Properties: a node never raises on a frame; a running pair of
nodes always ends its run (``DONE``), and when it ends in a fault the drive is made
safe (not ENABLED, zero force) within its own watchdog; events stay bounded.
Deterministic (``derandomize``), a few seconds per test.
"""

from __future__ import annotations

import functools
import time

import can
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from beamrig.protocol import frames as F
from beamrig.protocol.e2e import E2EProtector
from beamrig.rig.events import MAX_EVENTS
from beamrig.rig.phase import Phase
from tests.rig.live import rig_cfg, run_pair, unique_bus

pytestmark = pytest.mark.long  # fuzzing: out of the default run, in .ci/run's -m long

_PROTOCOL_IDS = sorted(F.BY_ID)
_IDS = st.one_of(st.sampled_from(_PROTOCOL_IDS), st.integers(0, 0x7FF))
_FAST = settings(derandomize=True, deadline=None, max_examples=300,
                 suppress_health_check=[HealthCheck.too_slow])
_RUNS = settings(derandomize=True, deadline=None, max_examples=4,
                 suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])


@st.composite
def frames(draw, *, fd_and_extended: bool = True) -> can.Message:
    can_id = draw(_IDS)
    shape = draw(st.sampled_from(["random", "well-sized", "sealed", "remote", "error"]
                                 + (["fd", "extended"] if fd_and_extended else [])))
    frame = F.BY_ID.get(can_id)
    data = draw(st.binary(max_size=8))
    extended = fd = remote = error = False
    if shape == "well-sized" and frame is not None:
        data = draw(st.binary(min_size=frame.dlc, max_size=frame.dlc))
    elif shape == "sealed" and frame is not None and frame.protected:
        counter = draw(st.integers(0, 15))
        body = bytes([counter | (draw(st.integers(0, 15)) << 4)]) + draw(st.binary(min_size=6, max_size=6))
        data = E2EProtector(frame.data_ids).seal(body, counter)
    elif shape == "remote":
        remote, data = True, b""
    elif shape == "error":
        error = True
    elif shape == "fd":
        fd, data = True, draw(st.binary(max_size=64))
    elif shape == "extended":
        extended, can_id = True, draw(st.one_of(st.sampled_from(_PROTOCOL_IDS), st.integers(0, 0x1FFFFFFF)))
    return can.Message(arbitration_id=can_id, data=data, is_extended_id=extended, is_fd=fd,
                       is_remote_frame=remote, is_error_frame=error,
                       dlc=draw(st.integers(0, 8)) if remote else None)


@functools.lru_cache(maxsize=1)
def _nodes():
    """One controller and one plant, fed directly (no bus traffic: ``send`` goes nowhere)."""
    from beamrig.protocol.bus import open_bus
    from beamrig.rig.controller import ControllerNode
    from beamrig.rig.plant_node import PlantNode

    cfg = rig_cfg()
    return ControllerNode(cfg, open_bus(unique_bus())), PlantNode(cfg, open_bus(unique_bus()))


@_FAST
@given(st.lists(frames(), min_size=1, max_size=20))
def test_no_frame_makes_a_node_raise(batch):
    controller, plant = _nodes()
    for msg in batch:
        assert 0 <= controller.intake.dispatch(msg) <= 7
        plant._handle(msg, time.monotonic())
    controller.intake.close_cycle(0)
    controller._supervise()
    plant._supervise(time.monotonic())
    assert len(controller.events) <= MAX_EVENTS and len(plant.events) <= MAX_EVENTS


def _assert_ended_safe(summary, node, plant) -> None:
    assert node.status.phase is Phase.DONE
    assert node.compute.u_n == 0.0  # the last command sent was zero force
    # a fault may leave the drive in FAULT; it is never left enabled once its watchdog ran
    t_end = time.monotonic() + 1.0
    while plant.drive.state == F.DriveState.ENABLED and time.monotonic() < t_end:
        plant.drive.poll(time.monotonic())
        time.sleep(0.01)
    assert plant.drive.state != F.DriveState.ENABLED and plant.drive.force_n == 0.0
    if summary["fault"] is None:
        assert plant.drive.state == F.DriveState.DISABLED  # the controller's DISABLE arrived
    assert len(node.events) <= MAX_EVENTS + len(summary["event_counts"])
    assert len(plant.events) <= MAX_EVENTS + len(plant.eventlog.counts())


@_RUNS
@given(st.lists(frames(fd_and_extended=False), min_size=20, max_size=150), st.booleans())
def test_a_running_pair_under_random_frames_ends_done_and_safe(batch, flood):
    bus = unique_bus()

    def intruder(node, plant):
        time.sleep(0.4)
        with can.Bus(interface="virtual", channel=bus.partition(":")[2], protocol=can.CanProtocol.CAN_FD) as tx:
            for msg in batch * (10 if flood else 1):
                if node.status.phase is Phase.DONE:
                    return
                tx.send(msg)
                if not flood:
                    time.sleep(0.002)

    summary, node, plant = run_pair(rig_cfg(), duration_s=1.0, bus=bus, during=intruder)
    _assert_ended_safe(summary, node, plant)


def test_a_flood_of_every_frame_shape_ends_done_and_safe():
    """A fixed stress case beside the random ones: 20 000 frames as fast as they go."""
    bus = unique_bus()
    shapes = [can.Message(arbitration_id=i, data=bytes([i & 0xFF] * (i % 9)), is_extended_id=False)
              for i in _PROTOCOL_IDS] + [can.Message(arbitration_id=0x100, is_error_frame=True)]

    def intruder(node, plant):
        time.sleep(0.4)
        with can.Bus(interface="virtual", channel=bus.partition(":")[2]) as tx:
            for k in range(20_000):
                if node.status.phase is Phase.DONE:
                    return
                tx.send(shapes[k % len(shapes)])

    summary, node, plant = run_pair(rig_cfg(), duration_s=1.0, bus=bus, during=intruder)
    _assert_ended_safe(summary, node, plant)
