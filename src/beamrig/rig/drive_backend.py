"""The controller's drive seam: beamrig's native drive frames or a CiA 402 drive.

:class:`~beamrig.rig.controller.ControllerNode` talks to the stage drive only through a
backend (``rig.drive``):

* start-up configuration (:meth:`start`; CiA 402: SDO, may block — before the loop);
* per-cycle dispatch of the backend's received frames (:meth:`dispatch`, returning which
  of the cycle's frames they completed: ``STATUS``, and ``BASE`` when the drive supplies
  W, as a CiA 402 drive does from 0x6064);
* :meth:`sync` at the start of each cycle (CANopen SYNC 0x080), :meth:`command` with the
  force, :meth:`request` for ENABLE / DISABLE, :meth:`safe_stop` from the loop's guard;
* the supervised state: :attr:`state` (a :class:`~beamrig.protocol.frames.DriveState`),
  :attr:`fault`, :attr:`armed`, and :attr:`base_m`, :attr:`base_mps`.

:class:`BeamrigDrive` is the native protocol (PROTOCOL.md §3–7: its DRIVE_STATUS and
BASE_ENCODER stay on the controller's E2E-checked decoder path); :class:`Cia402Drive`
drives a CiA 402 drive in cyclic synchronous torque mode (:mod:`beamrig.cia402`).
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod

from ..drives import drive_kind, load
from ..protocol import frames as F
from ..protocol.bus import filters_for
from .intake import BASE, STATUS
from .summary import Cia402DriveSummary, DriveSummary

__all__ = ["BeamrigDrive", "Cia402Drive", "DriveBackend", "drive_filters", "make_drive", "STATUS", "BASE"]

_ENABLED, _DISABLED, _FAULT = F.DriveState.ENABLED, F.DriveState.DISABLED, F.DriveState.FAULT


class DriveBackend(ABC):
    """The interface (and the native defaults) of a drive backend: a backend implements
    :meth:`command` and :meth:`request` at least (an abstract base: one that does not
    cannot be built)."""

    ids: frozenset[int] = frozenset()  #: frames :meth:`dispatch` takes (beyond the native table)
    #: frames only the master sends to the drive (beyond beamrig's SYNC): one it did not
    #: send is a second master's (rig/masters.py)
    master_ids: frozenset[int] = frozenset((F.FORCE_COMMAND.can_id, F.DRIVE_CONTROL.can_id))
    state: F.DriveState | None = None  #: None: nothing heard yet
    fault: F.FaultCode = F.FaultCode.NONE
    armed: bool = False
    base_m: float = 0.0
    base_mps: float = math.nan

    def __init__(self, node) -> None:
        self.node = node

    def start(self) -> list[str]:
        """Configure the drive before the loop; return report lines."""
        return []

    def dispatch(self, can_id: int, data: bytes | bytearray, timestamp: float) -> int:
        return 0

    def sync(self, cycle: int) -> None:
        """Start of a cycle, before beamrig's SYNC."""
        return None  # a hook: the native drive has no SYNC of its own

    def heartbeat(self) -> None:
        """The controller's heartbeat (every HEARTBEAT_PERIOD_S): beamrig's own, 3 bytes
        (NMT state, protocol version, counter: PROTOCOL.md §4), which the native drive consumes."""
        encoder = self.node.encoder
        self.node._send(encoder.heartbeat_id, encoder.encode_heartbeat(F.NmtState.OPERATIONAL))

    @abstractmethod
    def command(self, force_n: float, cycle: int) -> None:
        """Send the cycle's force (N)."""

    @abstractmethod
    def request(self, request: F.DriveRequest) -> None:
        """ENABLE or DISABLE (the drive confirms with its state)."""

    def safe_stop(self, cycle: int) -> None:
        """Zero force and disable, each send on its own (the loop's guard calls this)."""
        for action in (lambda: self.command(0.0, cycle), lambda: self.request(F.DriveRequest.DISABLE)):
            try:
                action()
            except Exception:  # noqa: BLE001 - keep trying the other frame
                pass

    def estop(self, reason: F.FaultCode) -> bool:
        """beamrig's ESTOP frame (PROTOCOL.md §4: every node stops on its ID alone, the
        simulated CiA 402 drive too), for a drive the loop cannot stop by disabling it;
        False: the send failed."""
        return bool(self.node._send(F.ESTOP.can_id, self.node.encoder.encode_estop(reason)))

    def fault_detail(self) -> str:
        """More on the drive's fault for the stop message ("" when there is nothing more)."""
        return ""

    def finish(self) -> None:
        """After the last cycle (the drive is stopped): leave the drive tidy; never raises."""
        return None  # a hook: nothing to tidy for the native drive

    def summary(self) -> DriveSummary:
        return DriveSummary()

    def close(self) -> None:
        """Release what :meth:`start` opened."""
        return None  # a hook: the native drive opens nothing


class BeamrigDrive(DriveBackend):
    """The native drive: FORCE_COMMAND and DRIVE_CONTROL out (its status: the controller's decoder)."""

    def __init__(self, node, clear_fault: bool = False) -> None:
        super().__init__(node)
        self.clear_fault = clear_fault
        self._encoder = node.encoder

    def start(self) -> list[str]:
        if not self.clear_fault:
            return []
        # acted on only in FAULT and once the cause is gone (PROTOCOL.md §7); a person asked
        self.node._send(F.DRIVE_CONTROL.can_id, self._encoder.encode_drive_control(F.DriveRequest.CLEAR_FAULT))
        return ["CLEAR_FAULT sent (--clear-fault)"]

    def command(self, force_n: float, cycle: int) -> None:
        self.node._send(F.FORCE_COMMAND.can_id, self._encoder.encode_force_command(force_n, cycle))

    def request(self, request: F.DriveRequest) -> None:
        self.node._send(F.DRIVE_CONTROL.can_id, self._encoder.encode_drive_control(request))


class Cia402Drive(DriveBackend):
    """A CiA 402 drive in CST mode (``rig.cia402``): SDO start-up, SYNC + PDOs per cycle.

    Each cycle: :meth:`sync` sends the CANopen SYNC (the drive latches the previous RPDO
    and answers with TPDO1/TPDO2); TPDO1 brings the statusword, the applied force and W;
    :meth:`command` sends RPDO1 with the controlword of
    :func:`~beamrig.cia402.state.next_controlword` and U as per mille of the rated
    force (:func:`~beamrig.cia402.objects.permille`: quantised to 0.1 %, limited to
    0x6072).  The drive's heartbeat is supervised here: silent for ``heartbeat_ms`` of
    cycles, it counts as FAULT ``HEARTBEAT_LOST``.
    """

    def __init__(self, node, clear_fault: bool = False) -> None:
        from ..cia402 import objects as O
        from ..cia402 import pdo as P
        from ..cia402 import state as S
        from ..cia402.master import interpolation_period, load_od

        super().__init__(node)
        self._O, self._P, self._S = O, P, S
        self.settings = settings = node.cfg.rig.cia402
        self.clear_fault = clear_fault
        n = settings.node_id
        ids = O.drive_ids(n)
        self._tpdo1, self._tpdo2, self._rpdo1 = ids["TPDO1"], ids["TPDO2"], ids["RPDO1"]
        self._emcy, self._heartbeat = ids["EMCY"], ids["HEARTBEAT"]
        self.ids = frozenset((self._tpdo1, self._tpdo2, self._emcy, self._heartbeat, ids["SDO_TX"]))
        self._controller_heartbeat = O.HEARTBEAT_BASE + O.CONTROLLER_NODE
        self._heartbeat_data = bytes((F.NmtState.OPERATIONAL,))
        # RPDO1 (controlword, force); not the CANopen SYNC: its empty payload is everyone's
        self.master_ids = frozenset((self._rpdo1,))
        # bad inputs before the loop, as errors naming the key (exit 2), not as a failed run
        self._od = load_od(settings)
        interpolation_period(node.period_us)
        self.master = None
        self.rated_n = math.nan
        self.motor: str | None = None  #: linear or rotary, once the start-up read 0x6402
        self._max_permille = 0
        self._target = S.State.READY_TO_SWITCH_ON  # arming: shutdown until enabled
        self.state402: S.State | None = None
        self._heartbeat_cycles = max(1, math.ceil(settings.heartbeat_ms * 1e-3 * node.rate_hz))
        self._heartbeat_cycle: int | None = None
        self._heartbeat_lost = False
        self._was_enabled = self._left_reported = False
        self._cycle = 0
        self._emcy_fault = F.FaultCode.DRIVE_FAULT
        self._emcy_while_enabled = False  #: an EMCY fault came since OPERATION ENABLED
        self._last_emcy = 0  #: the last EMCY error code (or 0x603F at start-up)
        self.quantisation_max_n = 0.0  #: largest |U − applied| from the 0.1 % steps (unsaturated)
        self.limited_commands = 0  #: commands beyond 0x6072 (saturated by the drive)
        self.emcy_count = 0

    def start(self) -> list[str]:
        from ..cia402.master import Master

        self.master = Master(self.node.bus, self.settings, self._od)
        force_limit_n = self.node.scale.force_to_si(self.node.cfg.control.force_limit)
        setup = self.master.configure(period_us=self.node.period_us, force_limit_n=force_limit_n,
                                      clear_fault=self.clear_fault)
        self.rated_n, self._max_permille = setup.rated_force_n, setup.max_force_permille
        self.motor = setup.motor
        self.master.node.emcy.add_callback(self._on_emcy)
        self._set_state(setup.state)
        if setup.state is self._S.State.FAULT:
            self._emcy_fault, self._last_emcy = self._fault_of(setup.fault_code), setup.fault_code
        return [f"CiA 402 drive {self.settings.node_id}: {line}" for line in setup.lines]

    # ------------------------------------------------------------------ state

    def _set_state(self, state) -> None:
        S = self._S
        self.state402 = state
        if self._heartbeat_lost:
            self.state, self.fault = _FAULT, F.FaultCode.HEARTBEAT_LOST  # until the run ends
        elif state is S.State.OPERATION_ENABLED:
            self.state = _ENABLED
            self._was_enabled = True
            self._emcy_while_enabled = False
        elif self._was_enabled and self._target is S.State.OPERATION_ENABLED:
            # the drive left OPERATION ENABLED by itself (its 0x6007 reaction, a quick stop
            # input, …): a fault for the loop, which did not ask for it, at once (the
            # controlword would walk it back); DRIVE_DISABLED when no EMCY named a cause
            self.state = _FAULT
            self.fault = self._emcy_fault if self._emcy_while_enabled else F.FaultCode.DRIVE_DISABLED
            if not self._left_reported:
                self._left_reported = True
                self.node.event("error", "DRIVE_LEFT_ENABLED", f"CiA 402 drive {self.settings.node_id} "
                                f"left OPERATION ENABLED: {getattr(state, 'label', 'unknown statusword')}")
        elif state in (S.State.FAULT, S.State.FAULT_REACTION_ACTIVE):
            self.state, self.fault = _FAULT, self._emcy_fault
        else:
            self.state = _DISABLED
        self.armed = state in (S.State.READY_TO_SWITCH_ON, S.State.SWITCHED_ON)

    def _fault_of(self, code: int) -> F.FaultCode:
        O = self._O
        return {O.EMCY_HEARTBEAT: F.FaultCode.HEARTBEAT_LOST, O.EMCY_RPDO_TIMEOUT: F.FaultCode.COMMAND_TIMEOUT,
                O.EMCY_TRAVEL: F.FaultCode.TRAVEL_LIMIT,
                O.EMCY_ESTOP: F.FaultCode.EMERGENCY_STOP, O.EMCY_INTERNAL: F.FaultCode.INTERNAL,
                O.EMCY_SYNC: F.FaultCode.PERIOD_MISMATCH}.get(code, F.FaultCode.DRIVE_FAULT)

    def _on_emcy(self, error) -> None:
        """canopen's decoded EMCY (code, register): an event; a fault names the drive's state."""
        self.emcy_count += 1
        if error.code:
            self._emcy_fault = self._fault_of(error.code)
            self._emcy_while_enabled = self._was_enabled
            self._last_emcy = error.code
        self.node.event("warning" if error.code else "info", "EMCY",
                        f"CiA 402 drive {self.settings.node_id}: 0x{error.code:04X} "
                        f"{self._O.EMCY_DESCRIPTIONS.get(error.code, error.get_desc())} "
                        f"(register 0x{error.register:02X})")

    # ------------------------------------------------------------------ per cycle

    def dispatch(self, can_id: int, data: bytes | bytearray, timestamp: float) -> int:
        if can_id == self._tpdo1:
            if len(data) != 8:
                self.node.counters.frames_bad += 1
                return 0
            sw, _torque, counts = self._P.unpack_tpdo1(data)
            self._set_state(self._S.decode_statusword(sw))
            self.base_m = counts / self.settings.counts_per_m
            return STATUS | BASE
        if can_id == self._tpdo2:
            if len(data) == 4:
                self.base_mps = self._P.unpack_tpdo2(data)[0] / self.settings.velocity_units_per_mps
            return 0
        if can_id == self._heartbeat:
            self._heartbeat_cycle = self._cycle
        if self.master is not None:  # EMCY, heartbeat, late SDO: decoded by canopen
            self.master.network.notify(can_id, data, timestamp)
        return 0

    def sync(self, cycle: int) -> None:
        self._cycle = cycle
        self.node._send(self._O.SYNC_ID, b"")
        seen = self._heartbeat_cycle
        if seen is not None and cycle - seen > self._heartbeat_cycles and not self._heartbeat_lost:
            self._heartbeat_lost = True
            self.state, self.fault = _FAULT, F.FaultCode.HEARTBEAT_LOST
            self.node.event("error", "HEARTBEAT_LOST", f"CiA 402 drive {self.settings.node_id}: no heartbeat "
                            f"for {cycle - seen} cycles (heartbeat_ms {self.settings.heartbeat_ms})")

    def heartbeat(self) -> None:
        """The CiA 301 heartbeat on 0x701: DLC 1, the NMT state (PROTOCOL.md §12).

        The drive's consumer (0x1016) takes exactly this: CANopenNode's ignores any other
        length, so beamrig's 3-byte heartbeat would leave it unsupervised.  No node on this
        bus consumes the version and counter: they are for the native drive, which the CiA
        402 drive replaces (the tip sensor supervises no heartbeat: §8)."""
        self.node._send(self._controller_heartbeat, self._heartbeat_data)

    def command(self, force_n: float, cycle: int) -> None:
        S = self._S
        enable = self._target is S.State.OPERATION_ENABLED and self.state402 is S.State.OPERATION_ENABLED
        permille = self._O.permille(force_n, self.rated_n) if enable else 0
        if enable:
            if abs(permille) > self._max_permille:
                self.limited_commands += 1
            else:
                error = abs(force_n - permille * self.rated_n / 1000.0)
                if error > self.quantisation_max_n:
                    self.quantisation_max_n = error
        controlword = S.next_controlword(self.state402, self._target)
        self.node._send(self._rpdo1, self._P.pack_rpdo1(controlword, permille))

    def request(self, request: F.DriveRequest) -> None:
        S = self._S
        if request == F.DriveRequest.ENABLE:
            self._target = S.State.OPERATION_ENABLED
        elif request == F.DriveRequest.DISABLE:
            self._target = S.State.SWITCH_ON_DISABLED

    def fault_detail(self) -> str:
        code = self._last_emcy
        what = f"0x603F 0x{code:04X} {self._O.EMCY_DESCRIPTIONS.get(code, '')}".rstrip() if code else "no EMCY"
        return (f" ({what}; a fault reset is a person's decision: beamrig control --clear-fault, "
                "once the cause is gone)")

    def summary(self) -> Cia402DriveSummary:
        return Cia402DriveSummary(
            drive="cia402", cia402_state=None if self.state402 is None else self.state402.name,
            cia402_motor=self.motor, cia402_rated_force_N=self.rated_n,
            cia402_quantisation_step_N=self.rated_n / 1000.0,
            cia402_quantisation_max_N=float(self.quantisation_max_n),
            cia402_limited_commands=self.limited_commands, cia402_emcy=self.emcy_count)

    def finish(self) -> None:
        """NMT PRE-OPERATIONAL: no PDOs expected any more, so the drive's RPDO deadline does
        not fire after a run that ended in order (its heartbeat consumer still watches)."""
        if self.master is None:
            return
        try:
            self.master.node.nmt.send_command(0x80)
        except Exception:  # noqa: BLE001 - a failed bus: the drive's deadline makes it safe anyway
            pass

    def close(self) -> None:
        if self.master is not None:
            self.master.close()


def make_drive(node, clear_fault: bool = False) -> DriveBackend:
    """The backend ``rig.drive`` names (``beamrig/drives.py``'s table), for controller ``node``."""
    backend: DriveBackend = load(drive_kind(node.cfg.rig.drive).backend)(node, clear_fault)
    return backend


def master_ids(cfg) -> frozenset[int]:
    """The IDs only a master sends (beamrig's SYNC and the drive's command frames): a
    controller receives them to see a second master's."""
    if cfg.rig.drive != "cia402":
        return frozenset((F.SYNC.can_id,)) | DriveBackend.master_ids
    from ..cia402 import objects as O

    return frozenset((F.SYNC.can_id, O.drive_ids(cfg.rig.cia402.node_id)["RPDO1"]))


def drive_filters(cfg) -> list:
    """Bus receive filters for the drive backend's own frames (none for the native drive)."""
    reference = drive_kind(cfg.rig.drive).controller_filters
    return [] if reference is None else list(load(reference)(cfg))


def cia402_filters(cfg) -> list:
    """The controller's receive filters for a CiA 402 drive's TPDOs, EMCY, heartbeat and SDO replies."""
    from ..cia402 import objects as O

    ids = O.drive_ids(cfg.rig.cia402.node_id)
    return filters_for(ids[k] for k in ("TPDO1", "TPDO2", "EMCY", "HEARTBEAT", "SDO_TX"))
