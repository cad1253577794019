"""The controller's CiA 402 drive backend (``rig.drive: cia402``): :class:`Cia402Drive`.

The drive seam it implements is :class:`~beamrig.rig.drive_backend.DriveBackend`;
``beamrig/drives.py``'s table names this class, :func:`cia402_filters` and
:func:`master_ids`, so the controller imports nothing of this package.
"""

from __future__ import annotations

import math

from can.typechecking import CanFilter
from canopen.emcy import EmcyError

from ..config import Config, resolved
from ..protocol import frames as F
from ..protocol.bus import filters_for
from ..rig.drive_backend import BASE, STATUS, DriveBackend, DriveHost
from ..rig.summary import Cia402DriveSummary
from . import objects as O
from . import pdo as P
from . import state as S
from .master import Master, interpolation_period, load_od

__all__ = ["Cia402Drive", "cia402_filters", "master_ids"]

_ENABLED, _DISABLED, _FAULT = F.DriveState.ENABLED, F.DriveState.DISABLED, F.DriveState.FAULT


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

    def __init__(self, node: DriveHost, clear_fault: bool = False) -> None:
        super().__init__(node)
        self.settings = settings = resolved(node.cfg.rig.cia402, "rig.cia402")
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
        self.master: Master | None = None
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
        #: the open fault episode's EMCY codes, the first (the cause) first: the drive's
        #: own consequences (a SYNC or RPDO timeout once the loop stopped) come after it
        self._episode: list[int] = []
        self.quantisation_max_n = 0.0  #: largest |U − applied| from the 0.1 % steps (unsaturated)
        self.limited_commands = 0  #: commands beyond 0x6072 (saturated by the drive)
        self.emcy_count = 0

    def start(self) -> list[str]:
        self.master = master = Master(self.node.bus, self.settings, self._od)
        master.stop_requested = lambda: self.node.stop_requested  # Ctrl-C while the drive homes
        force_limit_N = self.node.scale.force_to_si(resolved(self.node.cfg.control.force_limit,
                                                             "control.force_limit"))
        setup = master.configure(period_us=self.node.period_us, force_limit_N=force_limit_N,
                                 clear_fault=self.clear_fault)
        self.rated_n, self._max_permille = setup.rated_force_n, setup.max_force_permille
        self.motor = setup.motor
        master.node.emcy.add_callback(self._on_emcy)
        self._set_state(setup.state)
        if setup.state is S.State.FAULT:
            self._open_episode(setup.fault_code)
        return [f"CiA 402 drive {self.settings.node_id}: {line}" for line in setup.lines]

    # ------------------------------------------------------------------ state

    def _set_state(self, state: S.State | None) -> None:
        entered = state is not self.state402
        self.state402 = state
        if self._heartbeat_lost:
            self.state, self.fault = _FAULT, F.FaultCode.HEARTBEAT_LOST  # until the run ends
        elif state is S.State.OPERATION_ENABLED:
            self.state = _ENABLED
            self._was_enabled = True
            if entered:  # an enabled drive has no fault: what came before is no cause of the next
                self._emcy_while_enabled = False
                self._episode = []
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
        return {O.EMCY_HEARTBEAT: F.FaultCode.HEARTBEAT_LOST, O.EMCY_RPDO_TIMEOUT: F.FaultCode.COMMAND_TIMEOUT,
                O.EMCY_TRAVEL: F.FaultCode.TRAVEL_LIMIT,
                O.EMCY_ESTOP: F.FaultCode.EMERGENCY_STOP, O.EMCY_INTERNAL: F.FaultCode.INTERNAL,
                O.EMCY_SYNC: F.FaultCode.PERIOD_MISMATCH,
                O.EMCY_SECOND_MASTER: F.FaultCode.SECOND_MASTER}.get(code, F.FaultCode.DRIVE_FAULT)

    def _open_episode(self, code: int) -> None:
        self._episode = [code]
        self._emcy_fault = self._fault_of(code)

    def _cause(self) -> int:
        """The episode's cause: its first code that is not a bus warning, else its first (0: none)."""
        episode = self._episode
        return next((c for c in episode if c not in O.EMCY_BUS_WARNINGS), episode[0] if episode else 0)

    def _on_emcy(self, error: EmcyError) -> None:
        """canopen's decoded EMCY (code, register): always an event; the first code of a
        fault episode names the fault.

        An episode opens with an EMCY whose code is not 0 and lasts until the drive enters
        OPERATION ENABLED again (an enabled drive has no fault) or a fault reset at
        start-up (``--clear-fault``).  Later codes are kept beside the first, never over
        it: after a fault the drive's SYNC timeout (0x8100) or RPDO deadline (0x8250)
        follow, and the cause must not be lost.  A bus warning
        (:data:`~beamrig.cia402.objects.EMCY_BUS_WARNINGS`: a slow master's SYNC timeout,
        open when the fault came) names the fault only if nothing else does, and leaves
        the episode when the drive reports no error left (CiA 301: code 0x0000, error
        register 0).  A fault code does not: a CiA 402 fault lasts until a fault reset,
        and whether the register still shows it varies (CANopenNode's leaves the
        application's error bits out of it by default)."""
        self.emcy_count += 1
        if error.code:
            if self._episode:
                self._episode.append(error.code)
                self._emcy_fault = self._fault_of(self._cause())
            else:
                self._open_episode(error.code)
            self._emcy_while_enabled = self._emcy_while_enabled or self._was_enabled
        elif error.register == 0 and self._episode:
            self._episode = [c for c in self._episode if c not in O.EMCY_BUS_WARNINGS]
            if self._episode:
                self._emcy_fault = self._fault_of(self._cause())
        self.node.event("warning" if error.code else "info", "EMCY",
                        f"CiA 402 drive {self.settings.node_id}: 0x{error.code:04X} "
                        f"{O.EMCY_DESCRIPTIONS.get(error.code, error.get_desc())} "
                        f"(register 0x{error.register:02X})")

    # ------------------------------------------------------------------ per cycle

    def dispatch(self, can_id: int, data: bytes | bytearray, timestamp: float) -> int:
        if can_id == self._tpdo1:
            if len(data) != 8:
                self.node.counters.frames_bad += 1
                return 0
            sw, _torque, counts = P.unpack_tpdo1(data)
            self._set_state(S.decode_statusword(sw))
            self.base_m = counts / self.settings.counts_per_m
            return STATUS | BASE
        if can_id == self._tpdo2:
            if len(data) == 4:
                self.base_mps = P.unpack_tpdo2(data)[0] / self.settings.velocity_units_per_mps
            return 0
        if can_id == self._heartbeat:
            self._heartbeat_cycle = self._cycle
        if self.master is not None:  # EMCY, heartbeat, late SDO: decoded by canopen
            self.master.network.notify(can_id, data, timestamp)  # type: ignore[arg-type]  # canopen: bytearray; reads bytes
        return 0

    def sync(self, cycle: int) -> None:
        self._cycle = cycle
        self.node.send(O.SYNC_ID, b"")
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
        self.node.send(self._controller_heartbeat, self._heartbeat_data)

    def command(self, force_n: float, cycle: int) -> None:
        enable = self._target is S.State.OPERATION_ENABLED and self.state402 is S.State.OPERATION_ENABLED
        permille = O.permille(force_n, self.rated_n) if enable else 0
        if enable:
            if abs(permille) > self._max_permille:
                self.limited_commands += 1
            else:
                error = abs(force_n - permille * self.rated_n / 1000.0)
                if error > self.quantisation_max_n:
                    self.quantisation_max_n = error
        controlword = S.next_controlword(self.state402, self._target)
        self.node.send(self._rpdo1, P.pack_rpdo1(controlword, permille))

    def estop(self, reason: F.FaultCode) -> bool:
        """A CiA 402 drive knows no beamrig ESTOP frame (0x001; sent too, for beamrig's own
        nodes): RPDO1 with Disable Voltage and zero torque, a CANopen SYNC so a synchronous
        RPDO acts now, then NMT Stop to the drive, whose 0x6007 reaction (abort connection:
        leaving OPERATIONAL) stops it even when it ignores the controlword.  PROTOCOL.md §12."""
        native = super().estop(reason)
        sent = [self.node.send(self._rpdo1, P.pack_rpdo1(S.CW_DISABLE_VOLTAGE, 0)),
                self.node.send(O.SYNC_ID, b""),
                self.node.send(O.NMT_ID, bytes((O.NMT_STOP, self.settings.node_id)))]
        return native or any(sent)

    def request(self, request: F.DriveRequest) -> None:
        if request == F.DriveRequest.ENABLE:
            self._target = S.State.OPERATION_ENABLED
        elif request == F.DriveRequest.DISABLE:
            self._target = S.State.SWITCH_ON_DISABLED

    def fault_detail(self) -> str:
        if self._heartbeat_lost:  # the controller's own finding: no EMCY names it
            return (f" (no heartbeat from drive {self.settings.node_id} on 0x{self._heartbeat:03X} for "
                    f"rig.cia402.heartbeat_ms {self.settings.heartbeat_ms} ms of cycles)")
        code = self._cause()
        what = f"0x603F 0x{code:04X} {O.EMCY_DESCRIPTIONS.get(code, '')}".rstrip() if code else "no EMCY"
        others = list(self._episode)
        if code:
            others.remove(code)
        if others:
            what += "; with EMCY " + ", ".join(f"0x{c:04X}" for c in others)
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


def cia402_filters(cfg: Config) -> list[CanFilter]:
    """The controller's receive filters for a CiA 402 drive's TPDOs, EMCY, heartbeat and SDO replies."""
    ids = O.drive_ids(resolved(cfg.rig.cia402, "rig.cia402").node_id)
    return filters_for(ids[k] for k in ("TPDO1", "TPDO2", "EMCY", "HEARTBEAT", "SDO_TX"))


def master_ids(cfg: Config) -> frozenset[int]:
    """The drive's command frame (RPDO1): only a master sends it (rig/masters.py)."""
    return frozenset((O.drive_ids(resolved(cfg.rig.cia402, "rig.cia402").node_id)["RPDO1"],))
