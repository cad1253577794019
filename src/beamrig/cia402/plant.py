"""The simulated plant with a CiA 402 drive: ``beamrig plant --drive cia402``.

The same beam model, tip sensor and node guard as :class:`~beamrig.rig.plant_node.PlantNode`;
the stage drive is :class:`~beamrig.cia402.sim_drive.SimulatedDrive` on CANopen instead
of beamrig's DRIVE_STATUS / BASE_ENCODER / FORCE_COMMAND.  Per cycle:

* CANopen SYNC (0x080): the drive latches the RPDO (controlword, 0x6071); in lockstep
  mode the model then steps one period with the force of the previous cycle's RPDO
  (exactly the native plant's timing: a command applies from the SYNC after it), and
  the TPDOs carry W (0x6064), W_t (0x606C), the statusword and the applied force;
* beamrig SYNC (0x010, sent after the CANopen one): TIP_SENSOR of the same state.

The lockstep step is the 0x1006 period the master wrote (rebuilt before the first step,
as the native plant adopts the SYNC's period).  ESTOP and the stage's travel limit are
drive faults (EMCY 0xFF01, 0x7300); an internal error of the node faults it (0x6100).
"""

from __future__ import annotations

import can

from ..protocol import frames as F
from ..rig.plant_node import PlantNode
from . import objects as O
from .sim_drive import SimulatedDrive
from .state import State

_TO_NATIVE = {State.OPERATION_ENABLED: F.DriveState.ENABLED, State.FAULT: F.DriveState.FAULT,
              State.FAULT_REACTION_ACTIVE: F.DriveState.FAULT}
_EMCY_OF = {F.FaultCode.TRAVEL_LIMIT: O.EMCY_TRAVEL, F.FaultCode.INTERNAL: O.EMCY_INTERNAL,
            F.FaultCode.EMERGENCY_STOP: O.EMCY_ESTOP, F.FaultCode.PERIOD_MISMATCH: O.EMCY_SYNC}


class _DriveSeam:
    """What :class:`PlantNode` asks of its drive, answered by the CiA 402 drive.

    beamrig's own drive frames (FORCE_COMMAND, DRIVE_CONTROL) are not this drive's
    protocol and are ignored; the controller's heartbeat (CiA 301, 1 byte) goes straight
    to the drive's consumer.
    """

    def __init__(self, sim: SimulatedDrive) -> None:
        self.sim = sim
        self.events: list = []  # the drive sends its own EMCY frames
        self.fault = F.FaultCode.NONE
        self.cycle = 0

    @property
    def force_n(self) -> float:
        return self.sim.force_n

    @force_n.setter
    def force_n(self, value: float) -> None:
        self.sim.force_n = value

    @property
    def state(self) -> F.DriveState:
        return _TO_NATIVE.get(self.sim.state, F.DriveState.DISABLED)

    def poll(self, now: float) -> None:
        self.sim.poll(now)

    def raise_fault(self, fault: F.FaultCode, detail: int = 0) -> None:
        if self.sim.state not in (State.FAULT, State.FAULT_REACTION_ACTIVE):
            self.fault = fault
        self.sim.fault(_EMCY_OF.get(fault, 0xFF00), f"{fault.name} (detail {detail})")

    def on_estop(self, now: float) -> None:
        self.raise_fault(F.FaultCode.EMERGENCY_STOP)

    def on_controller_heartbeat(self, now: float, status, version: int) -> None:
        """Not called: 0x701 goes to the drive's CiA 301 consumer (:meth:`SimulatedDrive.handle`)."""

    def on_sync(self, now: float, cycle: int, period_us: int) -> None:
        self.cycle = cycle

    def on_command(self, now, status, force_n) -> None:
        pass

    def on_control(self, now, status, request) -> None:
        pass


class Cia402PlantNode(PlantNode):
    """:class:`PlantNode` whose drive is the simulated CiA 402 drive (``rig.cia402``)."""

    def __init__(self, cfg, bus: can.BusABC, **options) -> None:
        super().__init__(cfg, bus, **options)
        self.sim = SimulatedDrive(self.cfg.rig.cia402, self._send)
        self.drive = _DriveSeam(self.sim)
        ids = O.drive_ids(self.sim.node_id)
        # the controller's heartbeat is CiA 301's here (PROTOCOL.md §12): the drive's consumer
        # judges it, not beamrig's decoder (to which a 1-byte 0x701 is WRONG_DLC)
        self._canopen = frozenset((ids["NMT"], ids["SYNC"], ids["SDO_RX"], ids["RPDO1"],
                                   O.RPDO1_BASE + 0x100 + self.sim.node_id, O.CONTROLLER_HEARTBEAT))
        self._consumed = self._consumed | self._canopen
        self._reported = 0
        self._step_credit = False  #: a followed beamrig SYNC came since the last model step

    def _handle(self, msg: can.Message, wall_s: float) -> None:
        can_id = msg.arbitration_id
        if can_id not in self._canopen or msg.is_error_frame:
            return super()._handle(msg, wall_s)
        if msg.is_extended_id or msg.is_remote_frame or msg.is_fd:
            self.stats.frames_bad += 1
            return
        if can_id == O.SYNC_ID:
            self._on_canopen_sync(self._drive_time(wall_s, self.sim.period_us * 1e-6, canopen=True))
        else:
            self.sim.handle(can_id, bytes(msg.data), self._drive_time(wall_s))

    def _drive_time(self, wall_s: float, sync_period_s: float = 0.0, canopen: bool = False) -> float:
        """Lockstep: the CANopen SYNC advances the drive's clock by 0x1006, beamrig's does not
        (one cycle, one advance: the drive's heartbeat supervision counts cycles)."""
        return super()._drive_time(wall_s, sync_period_s if canopen else 0.0)

    def _on_canopen_sync(self, now: float) -> None:
        step = False
        if self.mode == "lockstep":
            period_us = self.sim.period_us
            if period_us and period_us != self.period_us and not self._adopt_period(period_us):
                self.sim.on_sync(now)
                return
            # one model step per SYNC of the master this plant follows (rig/masters.py): a
            # second master's CANopen SYNC (it has no counter) finds no credit and is not stepped
            step = self._synced and self._step_credit
            self._synced, self._step_credit = True, False
        self.sim.on_sync(now, lambda: self._stage(step))
        self._check_travel()
        self.stats.commands_ok += 1 if self.sim.table.enabled else 0

    def _disable_drive(self) -> None:
        self.sim.power_off()

    def _stage(self, step: bool) -> tuple[float, float]:
        """Lockstep: one period with the force the drive latched at this SYNC; then W, W_t."""
        if step:
            self._advance()
        with self._lock:
            return (self.scale.length_to_si(self.plant.base_position),
                    self.scale.velocity_to_si(self.plant.base_velocity))

    def _on_sync(self, now: float, cycle: int, period_us: int) -> None:
        """beamrig SYNC: the tip sensor samples the state the CANopen SYNC stepped to."""
        self._step_credit = True  # the next CANopen SYNC steps the model
        self.drive.cycle = cycle
        self._sample(cycle)

    def _sample(self, cycle: int) -> None:
        s = self.scale
        with self._lock:
            w0, phi0, wt0 = self.plant.tip_displacement, self.plant.tip_rotation, self.plant.tip_velocity
        sw, sp, _ = self.noise
        if sw or sp:
            dw, dp, _ = self._rng.normal(size=3)
            w0 += s.length_from_si(sw * dw)
            phi0 += sp * dp
        self._send(F.TIP_SENSOR.can_id, self.tip_encoder.encode_tip_sensor(s.length_to_si(w0), phi0, cycle))
        if self.send_tip_rate:
            self._send(F.TIP_RATE.can_id, self.tip_encoder.encode_tip_rate(s.velocity_to_si(wt0), cycle))

    def _send_status(self, cycle: int) -> None:
        """No DRIVE_STATUS: the statusword travels in TPDO1."""

    def _heartbeats(self, now: float) -> None:
        """The tip sensor's beamrig heartbeat; the drive's is CANopen's (SimulatedDrive.poll)."""
        if now < self._next_heartbeat_s:
            return
        self._next_heartbeat_s = now + F.HEARTBEAT_PERIOD_S
        self._send(self.tip_encoder.heartbeat_id, self.tip_encoder.encode_heartbeat(F.NmtState.OPERATIONAL))
        if self._parent is not None and not self._parent.alive():
            self.event("warning", "ORPHANED", f"parent process {self._parent.pid} is gone: stopping")
            self._stop.set()

    def _supervise(self, now: float) -> None:
        super()._supervise(now)
        for code, text in self.sim.faults[self._reported:]:
            self.event("info" if code == 0 else "error", f"CIA402_EMCY_{code:04X}",
                       f"drive EMCY 0x{code:04X} {O.EMCY_DESCRIPTIONS.get(code, '')}: {text}")
        self._reported = len(self.sim.faults)

    def summary(self) -> dict:
        out = super().summary()
        out["cia402_state"] = self.sim.state.name
        out["cia402_nmt"] = self.sim.node.nmt.state
        return out


def plant_filters(cfg) -> list:
    """Receive filters of the CiA 402 drive's frames (NMT, SYNC, SDO, RPDOs)."""
    from ..protocol.bus import filters_for

    n = cfg.rig.cia402.node_id
    ids = O.drive_ids(n)
    return filters_for((ids["NMT"], ids["SYNC"], ids["SDO_RX"], ids["RPDO1"], O.RPDO1_BASE + 0x100 + n))
