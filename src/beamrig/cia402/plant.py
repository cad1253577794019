"""The simulated CiA 402 stage drive of the plant node: ``beamrig plant --drive cia402``.

:class:`Cia402PlantDrive` is the :class:`~beamrig.rig.plant_drive.PlantDrive` of
:class:`~beamrig.rig.plant_node.PlantNode` when ``rig.drive: cia402``: the same beam
model, tip sensor and node guard; the stage drive is
:class:`~beamrig.cia402.sim_drive.SimulatedDrive` on CANopen instead of beamrig's
DRIVE_STATUS / BASE_ENCODER / FORCE_COMMAND.  Per cycle:

* CANopen SYNC (0x080): the drive latches the RPDO (controlword, 0x6071); in lockstep
  mode the model then steps one period with the force of the previous cycle's RPDO
  (exactly the native plant's timing: a command applies from the SYNC after it), and
  the TPDOs carry W (0x6064), W_t (0x606C), the statusword and the applied force;
* beamrig SYNC (0x010, sent after the CANopen one): TIP_SENSOR of the same state.

The lockstep step is the 0x1006 period the master wrote (rebuilt before the first step,
as the native plant adopts the SYNC's period).  ESTOP and the stage's travel limit are
drive faults (EMCY 0xFF01, 0x7300); an internal error of the node faults it (0x6100).
beamrig's own drive frames (FORCE_COMMAND, DRIVE_CONTROL) are not this drive's protocol
and are ignored; the controller's heartbeat (CiA 301, 1 byte on 0x701) goes straight to
the drive's consumer.
"""

from __future__ import annotations

from typing import Any

from can.typechecking import CanFilter

from ..config import resolved
from ..log.event import EventName
from ..protocol import frames as F
from ..protocol.e2e import FrameStatus
from ..rig.plant_drive import PlantHost
from . import objects as O
from .sim_drive import SimulatedDrive
from .state import State

__all__ = ["Cia402PlantDrive", "plant_filters"]

_TO_NATIVE = {State.OPERATION_ENABLED: F.DriveState.ENABLED, State.FAULT: F.DriveState.FAULT,
              State.FAULT_REACTION_ACTIVE: F.DriveState.FAULT}
_EMCY_OF = {F.FaultCode.TRAVEL_LIMIT: O.EMCY_TRAVEL, F.FaultCode.INTERNAL: O.EMCY_INTERNAL,
            F.FaultCode.EMERGENCY_STOP: O.EMCY_ESTOP, F.FaultCode.PERIOD_MISMATCH: O.EMCY_SYNC,
            F.FaultCode.SECOND_MASTER: O.EMCY_SECOND_MASTER}


def _own_ids(node_id: int) -> frozenset[int]:
    """The CANopen frames the drive takes: NMT, SYNC, SDO, RPDO1–2 and the controller's
    CiA 301 heartbeat (PROTOCOL.md §12: its consumer judges it, not beamrig's decoder, to
    which a 1-byte 0x701 is WRONG_DLC)."""
    ids = O.drive_ids(node_id)
    return frozenset((ids["NMT"], ids["SYNC"], ids["SDO_RX"], ids["RPDO1"],
                      O.RPDO1_BASE + 0x100 + node_id, O.CONTROLLER_HEARTBEAT))


class Cia402PlantDrive:
    """The simulated CiA 402 drive (``rig.cia402``) as the plant node's stage drive.

    :attr:`sim` is the drive itself (its dictionary, state table, EMCY history).
    """

    def __init__(self, host: PlantHost) -> None:
        self._host = host
        self.sim = SimulatedDrive(resolved(host.cfg.rig.cia402, "rig.cia402"), host.send)
        self.sim.read_stage = host.stage_si  # homing at start-up reads the stage before any SYNC
        self.own_ids = _own_ids(self.sim.node_id)
        self._fault = F.FaultCode.NONE
        self._reported = 0  #: EMCYs of ``sim.faults`` already recorded as node events
        self._synced = False  #: lockstep: a CANopen SYNC came, so a later one steps the model
        self._step_credit = False  #: a followed beamrig SYNC came since the last model step

    @property
    def state(self) -> F.DriveState:
        return _TO_NATIVE.get(self.sim.state, F.DriveState.DISABLED)

    @property
    def fault(self) -> F.FaultCode:
        return self._fault

    @property
    def force_n(self) -> float:
        return self.sim.force_n

    def on_frame(self, kind: F.FrameKind, values: Any, status: FrameStatus, now: float) -> None:
        # beamrig's ESTOP (0x001) means nothing to a CANopen drive, as on a real bench: the
        # controller stops this one the CiA 402 way (Cia402Drive.estop; PROTOCOL.md §12)
        return None

    def on_raw(self, can_id: int, data: bytes, wall_s: float) -> None:
        host = self._host
        if can_id != O.SYNC_ID:
            self.sim.handle(can_id, data, host.drive_time(wall_s))
            return
        # lockstep: the CANopen SYNC advances the drive's clock by 0x1006, beamrig's does not
        # (one cycle, one advance: the drive's heartbeat supervision counts cycles)
        now = host.drive_time(wall_s, self.sim.period_us * 1e-6)
        step = False
        if host.mode == "lockstep":
            period_us = self.sim.period_us
            if period_us and not host.accepts_period(period_us):
                self.sim.on_sync(now)
                return
            # one model step per SYNC of the master this plant follows (rig/masters.py): a
            # second master's CANopen SYNC (it has no counter) finds no credit and is not stepped
            step = self._synced and self._step_credit
            self._synced, self._step_credit = True, False
        self.sim.on_sync(now, lambda: self._stage(step))
        host.check_travel()
        if self.sim.table.enabled:
            host.count_command(True)

    def _stage(self, step: bool) -> tuple[float, float]:
        """Lockstep: one period with the force the drive latched at this SYNC; then W, W_t."""
        if step:
            self._host.step_model()
        return self._host.stage_si()

    def on_sync(self, wall_s: float, cycle: int, period_us: int) -> bool:
        """beamrig SYNC: the tip sensor samples the state the CANopen SYNC stepped to."""
        self._step_credit = True  # the next CANopen SYNC steps the model
        return True

    def sync_reply(self, cycle: int, encoder: tuple[float, float] | None) -> None:
        """Nothing in beamrig frames: W, W_t and the statusword travel in the TPDOs."""

    def heartbeat(self) -> None:
        """Nothing: the drive's heartbeat is CANopen's (0x1017, sent by ``SimulatedDrive.poll``)."""

    def poll(self, now: float) -> None:
        self.sim.poll(now)

    def raise_fault(self, fault: F.FaultCode, detail: int = 0) -> None:
        if self.sim.state not in (State.FAULT, State.FAULT_REACTION_ACTIVE):
            self._fault = fault
        self.sim.fault(_EMCY_OF.get(fault, 0xFF00), f"{fault.name} (detail {detail})")

    def flush(self) -> None:
        """The drive sent its EMCY frames itself; the node's events get one line each."""
        for code, text in self.sim.faults[self._reported:]:
            self._host.event("info" if code == 0 else "error", EventName.cia402_emcy(code),
                             f"drive EMCY 0x{code:04X} {O.EMCY_DESCRIPTIONS.get(code, '')}: {text}")
        self._reported = len(self.sim.faults)

    def disable(self) -> None:
        self.sim.power_off()

    def summary(self) -> dict[str, Any]:
        return {"cia402_state": self.sim.state.name, "cia402_nmt": self.sim.node.nmt.state}


def plant_filters(cfg: Any) -> list[CanFilter]:
    """Receive filters of the CiA 402 drive's frames (NMT, SYNC, SDO, RPDOs)."""
    from ..protocol.bus import filters_for

    n = cfg.rig.cia402.node_id
    ids = O.drive_ids(n)
    return filters_for((ids["NMT"], ids["SYNC"], ids["SDO_RX"], ids["RPDO1"], O.RPDO1_BASE + 0x100 + n))

