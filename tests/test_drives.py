"""The drive table (beamrig/drives.py) is where rig.drive's choices and each drive's parts come from."""

import argparse
import typing

import pytest

from beamrig import config, drives
from beamrig.drives import DRIVE_KINDS, DRIVE_NAMES
from beamrig.protocol import frames as F


@pytest.mark.parametrize("name", DRIVE_NAMES)
def test_every_reference_of_every_drive_loads(name):
    kind = DRIVE_KINDS[name]
    assert kind.name == name
    for reference in (kind.backend, kind.plant_drive, kind.controller_filters, kind.plant_filters, kind.master_ids):
        if reference is not None:
            assert callable(drives.load(reference)), reference


def test_the_config_and_the_cli_take_exactly_the_table():
    hints = typing.get_type_hints(config.RigConfig)
    assert typing.get_args(hints["drive"]) == DRIVE_NAMES
    from beamrig.cli.live import add_drive_argument

    parser = argparse.ArgumentParser()
    add_drive_argument(parser)
    action = next(a for a in parser._actions if a.dest == "drive")
    assert tuple(action.choices) == DRIVE_NAMES


def test_the_controller_backend_and_filters_come_from_the_table(monkeypatch):
    from beamrig.rig import drive_backend

    made = []

    class Fake:
        def __init__(self, node, clear_fault):
            made.append((node, clear_fault))

    monkeypatch.setitem(DRIVE_KINDS, "beamrig", drives.DriveKind(
        "beamrig", "a test double", backend=f"{__name__}:_FAKE",
        plant_drive="beamrig.rig.native_drive:NativePlantDrive",
        controller_filters=f"{__name__}:_fake_filters"))
    monkeypatch.setitem(globals(), "_FAKE", Fake)
    cfg = config.load("embedded:paper-observer")
    node = type("Node", (), {"cfg": cfg})()
    assert isinstance(drive_backend.make_drive(node, True), Fake) and made == [(node, True)]
    assert drive_backend.drive_filters(cfg) == [{"can_id": 1, "can_mask": 0x7FF}]


def _fake_filters(cfg):
    return [{"can_id": 1, "can_mask": 0x7FF}]


def test_the_native_drive_needs_no_filters_and_cia402_its_own():
    native, cia402 = config.load("embedded:paper-observer"), config.load("embedded:paper-observer",
                                                                       ["rig.drive=cia402"])
    from beamrig.rig.drive_backend import drive_filters

    assert drive_filters(native) == [] and len(drive_filters(cia402)) >= 1
    assert not DRIVE_KINDS["beamrig"].needs_every_id and DRIVE_KINDS["cia402"].needs_every_id


def test_the_master_ids_come_from_the_table():
    from beamrig.protocol import frames as F
    from beamrig.rig.drive_backend import master_ids

    native, cia402 = config.load("embedded:paper-observer"), config.load("embedded:paper-observer",
                                                                       ["rig.drive=cia402"])
    assert master_ids(native) == {F.SYNC.can_id, F.FORCE_COMMAND.can_id, F.DRIVE_CONTROL.can_id}
    assert master_ids(cia402) == {F.SYNC.can_id, 0x200 + cia402.rig.cia402.node_id}  # RPDO1


def test_a_backend_without_command_and_request_cannot_be_built():
    from beamrig.rig.drive_backend import DriveBackend

    class Incomplete(DriveBackend):
        def command(self, force_n, cycle):
            pass

    with pytest.raises(TypeError, match="request"):
        Incomplete(node=None)


@pytest.mark.parametrize("name", DRIVE_NAMES)
def test_the_plant_node_composes_the_drive_of_the_table_behind_its_protocol(name):
    """Each drive's plant side is a PlantDrive built by its row; the node is the one PlantHost."""
    from beamrig.protocol.bus import open_bus
    from beamrig.rig.plant_drive import PlantDrive, PlantHost
    from beamrig.rig.plant_node import PlantNode
    from tests.rig.live import rig_cfg, unique_bus

    with open_bus(unique_bus(), filters=None) as bus:
        node = PlantNode(rig_cfg(f"rig.drive={name}"), bus)
    assert isinstance(node, PlantHost) and isinstance(node.drive, PlantDrive)
    assert type(node.drive) is drives.load(DRIVE_KINDS[name].plant_drive)
    assert node.drive.own_ids <= node._consumed  # its own frames pass the node's intake
    assert node.drive.state is F.DriveState.DISABLED and node.drive.force_n == 0.0



def test_the_tip_sensor_is_the_node_s_whatever_the_drive():
    """TIP_SENSOR comes from the node (plant.sensor chain, --noise) with either drive: the same
    bytes for the same state; only the native drive adds BASE_ENCODER and DRIVE_STATUS."""
    from beamrig.protocol.bus import open_bus
    from beamrig.rig.plant_node import PlantNode
    from tests.rig.live import rig_cfg, unique_bus

    sent = {}
    for name in (*DRIVE_NAMES, "ideal"):
        sensor = ["plant.sensor.bias.w0=0.001", "plant.sensor.noise.phi0=0.0001"] if name != "ideal" else []
        cfg = rig_cfg(f"rig.drive={'beamrig' if name == 'ideal' else name}", *sensor)
        with open_bus(unique_bus(), filters=None) as bus:
            node = PlantNode(cfg, bus, noise=(1e-5, 0.0, 1e-5))
            frames = []
            node._transmit = lambda msg, frames=frames: frames.append((msg.arbitration_id, bytes(msg.data)))
            node._sample(3)
        sent[name] = frames
    tip = [f for f in sent["beamrig"] if f[0] in (F.TIP_SENSOR.can_id, F.TIP_RATE.can_id)]
    assert tip and sent["cia402"] == tip
    assert sent["ideal"][0] != tip[0]  # the chain is applied (a 1 mm bias)
    assert {can_id for can_id, _ in sent["beamrig"]} == {F.TIP_SENSOR.can_id, F.BASE_ENCODER.can_id,
                                                        F.DRIVE_STATUS.can_id}
