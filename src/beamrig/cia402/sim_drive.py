"""A simulated CiA 402 drive in CST mode: canopen's ``LocalNode`` plus our 402 state machine.

What a master sees (the shipped EDS, ``firmware-protocol/cia402/beamrig-sim-drive.eds``):

* SDO server over the whole dictionary; read-only objects refuse writes (canopen's
  server); 0x6041, 0x6061, 0x603F, 0x1001 and the actual values are live on read;
* NMT slave: boot-up, PRE-OPERATIONAL, OPERATIONAL (PDOs only there), STOPPED;
* the PDO mapping the master wrote (0x1400–0x1A01), read back at OPERATIONAL and
  honoured: RPDOs are latched and applied at the next SYNC (synchronous transmission
  types 0–240), TPDOs of type n go out on every n-th SYNC with the mapped objects;
* the 402 state machine (:class:`~beamrig.cia402.state.DriveStateTable`) with 0x605A;
* RPDO deadline monitoring (0x1400+n sub 5, CiA 301's event timer of an RPDO): EMCY
  0x8250 and the 0x6007 reaction when the commands stop;
* heartbeat producer (0x1017) and consumer (0x1016) with the 0x6007 reaction on loss —
  the consumer as CiA 301's: a frame on 0x701 is a heartbeat only with DLC 1, and the
  supervision starts with the first one — and EMCY (0x080+n) with 0x603F/0x1001 on every
  fault and at a fault reset;
* homing (0x6060 = 6, methods 35/37 of 0x6098: the current position is home) with the
  homing bits of 0x6041 (10, 12, 13), optionally in progress for a while, with an attained
  bit left from an earlier homing, or ignoring the start (``homing_*`` attributes);
* torque: 0x6071 per mille of 0x6076 (mN), limited to ±0x6072, applied only in
  OPERATION ENABLED — so the force is quantised to 0.1 % of the rated force; 0x6402 = 0
  (shipped: non-standard, the simulated linear stage) or a rotary motor code, then 0x6076
  in mN·m through the screw of 0x6091/0x6092.

Its clock is the caller's ``now`` (seconds): wall time in realtime mode; in lockstep
mode the plant's :class:`~beamrig.rig.sync_clock.SyncClock` advanced by 0x1006 at each
SYNC, so heartbeat and RPDO deadline supervision count cycles, not host time.  The 0x6007
reaction (fault, disable voltage, quick stop) applies in OPERATION ENABLED, the state that
applies torque; in any state a lost connection sends its EMCY.
"""

from __future__ import annotations

import logging
import struct
from typing import TYPE_CHECKING, Callable

import canopen
from canopen.objectdictionary import ODVariable
from canopen.pdo.base import PdoMap
from canopen.sdo.base import SdoVariable
from canopen.sdo.exceptions import SdoAbortedError

from ..units import torque_to_force
from . import objects as O
from .state import DriveStateTable, State

if TYPE_CHECKING:
    from ..config import Cia402Config

# canopen logs SDO aborts and timeouts as warnings; beamrig reports them itself (one error
# line, an event), so they must not reach stderr through logging's last-resort handler
logging.getLogger("canopen").addHandler(logging.NullHandler())

_U16 = struct.Struct("<H")
#: 0x6098 methods the simulated stage has (no limit or home switches): 35 and 37, the
#: current position is home (CiA 402-2; 35 is the older number of 37)
HOMING_METHODS = (35, 37)
#: Timeouts fire when strictly beyond their limit (CANopenNode: ``timer > time``); the
#: lockstep clock sums float periods, so "beyond" has a margin of rounding error
_BEYOND_S = 1e-9
_NMT_OPERATIONAL = "OPERATIONAL"
_NMT_CODES = {"STOPPED": 0x04, "OPERATIONAL": 0x05, "PRE-OPERATIONAL": 0x7F}  #: heartbeat byte


class _Network(canopen.Network):
    """canopen's network whose sends go through the node's own (counted) send."""

    def __init__(self, send: Callable[[int, bytes], object]) -> None:
        super().__init__(None)
        self._send_frame = send

    def send_message(self, can_id: int, data: bytes | bytearray, remote: bool = False) -> None:
        self._send_frame(can_id, bytes(data))


class SimulatedDrive:
    """The drive of node ``settings.node_id``; frames in through :meth:`handle`.

    Parameters
    ----------
    settings : Cia402Config
        Node ID, position and velocity scaling (the rest is written by the master).
    send : callable
        ``send(can_id, data)``: the node's frame output.
    """

    def __init__(self, settings: Cia402Config, send: Callable[[int, bytes], object]) -> None:
        self.settings = settings
        self.node_id = settings.node_id
        self.network = _Network(send)
        self.node = canopen.LocalNode(self.node_id, canopen.import_od(str(O.shipped_eds()), self.node_id))
        # the heartbeat is produced by poll() on the drive's clock, not by a library thread
        self.node._write_callbacks.remove(self.node.nmt.on_write)
        # (canopen's LocalNode leaves its callback registration unannotated)
        self.node.add_write_callback(self._on_write)  # type: ignore[no-untyped-call]
        self.node.add_read_callback(self._on_read)  # type: ignore[no-untyped-call]
        self.network.add_node(self.node)
        self.table = DriveStateTable(self._raw(O.QUICK_STOP_OPTION))
        self.force_n = 0.0  #: force applied now
        self.limited = False  #: 0x6072 clipped the last target
        self.position_m = self.velocity_mps = 0.0  #: the stage, set by the plant before SYNC
        #: the stage's (position m, velocity m/s) at any time (the plant's; None: position_m),
        #: for homing during the start-up, before any SYNC moved the stage
        self.read_stage: Callable[[], tuple[float, float]] | None = None
        self.home_m = 0.0  #: where homing put 0x6064's zero (methods 35/37: the position then)
        # homing as drives differ (tests set these before the start-up): a homing in progress
        # for this many 0x6041 reads after the start (0: at once, as methods 35/37 are); the
        # attained bit left set by an earlier homing (until a homing starts); a start ignored
        self.homing_progress_reads = 0
        self.homing_stale_attained = False
        self.homing_start_ignored = False
        self.homings = 0  #: homings completed
        self._homing_done = False
        self._homing_left: int | None = None  #: 0x6041 reads until the homing in progress ends
        self._controlword_bits = 0
        self.syncs = 0
        self.faults: list[tuple[int, str]] = []  #: (EMCY code, text) raised, for the plant's events
        self._target_permille = 0
        self._pdo_operational = False
        self._rpdos: list[PdoMap] = []
        self._tpdos: list[tuple[PdoMap, int]] = []  #: (TPDO, its transmission type: every n-th SYNC)
        self._heartbeat_seen_s: float | None = None  #: the last valid controller heartbeat (None: unsupervised)
        self.ignored_heartbeats = 0  #: frames on 0x701 that were no CiA 301 heartbeat (DLC ≠ 1)
        self._heartbeat_lost = False
        self._next_heartbeat_s = 0.0
        self._deadlines: dict[int, float] = {}  #: RPDO COB-ID → its deadline (0x1400 sub 5), s
        self._rpdo_seen_s: dict[int, float] = {}  #: RPDO COB-ID → when it last came
        self._rpdo_late: set[int] = set()  #: RPDOs past their deadline (reacted to once)
        self._started = False
        #: dictionary values read every cycle, (index, subindex) → value; an SDO write of one
        #: drops it (canopen's ``.raw`` costs ≈ 10 µs a read: at 1 kHz the reads alone were
        #: ~40 µs of each cycle, and the drive answered SYNC late)
        self._params: dict[tuple[int, int], int] = {}

    # ------------------------------------------------------------------ dictionary hooks

    def _on_read(self, index: int, subindex: int, od: ODVariable) -> int | None:
        if index == O.STATUSWORD:
            word = self.table.statusword | (1 << 11 if self.limited else 0)
            return self._homing_statusword(word) if self._homing_mode() else word
        if index == O.ERROR_CODE:
            return self.table.fault_code
        if index == O.ERROR_REGISTER:
            return 1 if self.table.fault_code else 0
        if index == O.MODES_DISPLAY:
            return self._raw(O.MODES_OF_OPERATION)  # CST is the only mode it has
        if index == O.POSITION_ACTUAL:
            return self._counts()
        if index == O.VELOCITY_ACTUAL:
            return self._velocity_units()
        if index == O.TORQUE_ACTUAL:
            return self._torque_permille()
        return None

    def _param(self, index: int, subindex: int = 0) -> int:
        """A dictionary value, cached until the master writes it."""
        key = (index, subindex)
        value = self._params.get(key)
        if value is None:
            value = self._params[key] = self._raw(index, subindex)
        return value

    def _raw(self, index: int, subindex: int = 0) -> int:
        """An integer object of the dictionary, read now (≈ 10 µs: :meth:`_param` caches)."""
        var = self.node.sdo[index]
        if subindex:
            if isinstance(var, SdoVariable):
                raise TypeError(f"0x{index:04X} has no subindex {subindex}")
            var = var[subindex]
        value = var.raw if isinstance(var, SdoVariable) else None
        if not isinstance(value, int):  # the objects read here are all integers (the EDS)
            raise TypeError(f"0x{index:04X} sub {subindex} is no integer variable of the dictionary")
        return value

    def _on_write(self, index: int, subindex: int, od: ODVariable, data: bytes) -> None:
        self._params.pop((index, subindex), None)  # called before the value is stored
        if index == O.CONTROLWORD:
            self._controlword(_U16.unpack(data)[0])  # an SDO write acts at once
        elif index == O.QUICK_STOP_OPTION:
            self.table.quick_stop_option = struct.unpack("<h", data)[0]
        elif index == O.MODES_OF_OPERATION and struct.unpack("<b", data)[0] not in (O.MODE_CST, O.MODE_HOMING):
            raise SdoAbortedError(0x06090030)  # value range: CST (and homing, to start)
        elif index == O.HOMING_METHOD and struct.unpack("<b", data)[0] not in HOMING_METHODS:
            raise SdoAbortedError(0x06090030)  # a stage without switches: the current position
        elif index == O.FAULT_REACTION_OPTION and struct.unpack("<h", data)[0] != O.FAULT_REACTION_TORQUE_OFF:
            raise SdoAbortedError(0x06090030)  # its one fault reaction: torque off
        elif index == O.ABORT_CONNECTION and struct.unpack("<h", data)[0] not in (0, *O.ABORT_CODES.values()):
            raise SdoAbortedError(0x06090030)  # the reactions it has: 0–3

    # ------------------------------------------------------------------ values

    def _rated_n(self) -> float:
        """0x6076 as a stage force: mN, or — 0x6402 a rotary motor — mN·m through the screw its
        0x6091 gear ratio and 0x6092 feed constant (position units per shaft revolution) describe."""
        rated = self._param(O.RATED_TORQUE) / 1000.0
        if O.motor_kind(self._param(O.MOTOR_TYPE)) != "rotary":
            return rated
        gear = self._param(O.GEAR_RATIO, 1) / max(1, self._param(O.GEAR_RATIO, 2))
        feed_m = self._param(O.FEED_CONSTANT, 1) / max(1, self._param(O.FEED_CONSTANT, 2)) / self.settings.counts_per_m
        return torque_to_force(rated, feed_m, gear) if feed_m > 0 and gear > 0 else 0.0

    def _counts(self) -> int:
        return max(-2**31, min(2**31 - 1, round((self.position_m - self.home_m) * self.settings.counts_per_m)))

    def _homing_mode(self) -> bool:
        return self._raw(O.MODES_OF_OPERATION) == O.MODE_HOMING

    def _homing_statusword(self, word: int) -> int:
        """0x6041 in homing mode: bits 10, 12, 13 are the homing's (CiA 402-2: 0, 0, 0 in
        progress; 1, 1, 0 attained and target reached), not CST's "target torque used"."""
        word &= ~(O.HOMING_ATTAINED | O.HOMING_ERROR | O.TARGET_REACHED)
        if self._homing_left is not None:
            self._homing_left -= 1
            if self._homing_left <= 0:
                self._home()
            return word
        done = self._homing_done or self.homing_stale_attained
        return word | (O.HOMING_ATTAINED | O.TARGET_REACHED if done else 0)

    def _start_homing(self) -> None:
        """Controlword bit 4's rising edge in homing mode, OPERATION ENABLED."""
        if self.homing_start_ignored:
            return
        self.homing_stale_attained = self._homing_done = False
        if self.homing_progress_reads > 0:
            self._homing_left = self.homing_progress_reads
        else:
            self._home()

    def _home(self) -> None:
        """Homing methods 35/37: the position now is home (0x6064 reads 0 there)."""
        if self.read_stage is not None:
            self.position_m, self.velocity_mps = self.read_stage()
        self.home_m = self.position_m
        self._homing_done = True
        self._homing_left = None
        self.homings += 1

    def _velocity_units(self) -> int:
        return max(-2**31, min(2**31 - 1, round(self.velocity_mps * self.settings.velocity_units_per_mps)))

    def _torque_permille(self) -> int:
        rated = self._rated_n()
        return round(1000.0 * self.force_n / rated) if rated > 0 else 0

    # ------------------------------------------------------------------ bus input

    def start(self) -> None:
        """Power-on: boot-up message, PRE-OPERATIONAL (transitions 0 and 1 follow)."""
        if not self._started:
            self._started = True
            self.network.send_message(O.HEARTBEAT_BASE + self.node_id, b"\x00")
            self.node.nmt.send_command(0x80)
            self.table.tick()  # transition 1: self-test passed

    @property
    def period_us(self) -> int:
        """0x1006 as the master wrote it (0: not yet)."""
        return self._param(O.CYCLE_PERIOD)

    def controller_heartbeat(self, now: float) -> None:
        """A valid heartbeat of the controller (node 1): supervision (re)starts with it."""
        self._heartbeat_seen_s = now
        self._heartbeat_lost = False

    def _heartbeat_frame(self, data: bytes, now: float) -> None:
        """0x701 as CiA 301's consumer takes it (CANopenNode ``CO_HBcons_receive``): only a
        1-byte frame is a heartbeat, anything else is ignored; a boot-up (state 0) ends the
        supervision until the next heartbeat (the node restarted: CiA 301 "remote reset")."""
        if len(data) != 1:
            self.ignored_heartbeats += 1
            return
        if data[0] == 0x00:
            self._heartbeat_seen_s = None
            return
        self.controller_heartbeat(now)

    def handle(self, can_id: int, data: bytes, now: float) -> None:
        """A received frame (SDO, NMT, RPDO, the controller's heartbeat); SYNC: :meth:`on_sync`."""
        if can_id == O.HEARTBEAT_BASE + O.CONTROLLER_NODE:
            self._heartbeat_frame(data, now)
            return
        self.network.notify(can_id, data, now)  # type: ignore[arg-type]  # canopen says bytearray; it reads bytes
        if can_id in self._deadlines:
            self._rpdo_seen_s[can_id] = now  # (re)starts its deadline, as CANopenNode's RPDO timer
            self._rpdo_late.discard(can_id)
        operational = self.node.nmt.state == _NMT_OPERATIONAL
        if operational != self._pdo_operational:
            if not operational and self.table.enabled:  # NMT Stop while applying torque: no
                # more commands will come (CiA 402: the 0x6007 abort-connection reaction)
                self._abort_connection(O.EMCY_COMMUNICATION, f"NMT {self.node.nmt.state} while enabled")
            self._pdo_operational = operational
            self._rpdo_seen_s.clear()  # monitoring restarts with the first RPDO in OPERATIONAL
            self._rpdo_late.clear()
            if operational:
                self._read_mapping()

    def _read_mapping(self) -> None:
        """The mapping the master wrote, from the dictionary (canopen's PdoMap.read)."""
        self.node.rpdo.read()  # type: ignore[no-untyped-call]  # (canopen: unannotated) subscribes the enabled RPDOs
        self.node.tpdo.read()  # type: ignore[no-untyped-call]
        rpdo, tpdo = self.node.rpdo.map, self.node.tpdo.map
        if rpdo is None or tpdo is None:  # (typed Optional: canopen's RPDO and TPDO build theirs)
            raise RuntimeError("canopen's LocalNode has no PDO maps")
        self._rpdos = [m for m in rpdo.values() if m.enabled and m.trans_type <= 240]
        self._tpdos = [(m, m.trans_type) for m in tpdo.values() if m.enabled and 1 <= m.trans_type <= 240]
        # sub 5 by hand: canopen's PdoMap.read takes the event timer only for types 254/255
        self._deadlines = {m.cob_id: self._param(m.com_record.od.index, O.RPDO_EVENT_TIMER) / 1000.0
                           for m in self._rpdos
                           if m.cob_id is not None and self._param(m.com_record.od.index, O.RPDO_EVENT_TIMER)}

    def on_sync(self, now: float, stage: Callable[[], tuple[float, float]] | None = None) -> None:
        """A CANopen SYNC: latch the RPDOs, apply them, send the TPDOs due.

        ``stage()``, called between the two, moves the stage (a lockstep model step with
        the force just latched) and returns its (position m, velocity m/s) for the TPDOs.
        """
        self.syncs += 1
        self._check_deadlines(now)  # before the latch: a missed deadline zeroes this very step
        table = self.table
        table.tick()
        if self._pdo_operational:
            for pdo_map in self._rpdos:
                if pdo_map.is_received:
                    for var in pdo_map.map:
                        if var.index == O.CONTROLWORD:
                            self._controlword(int(var.raw))  # (int(): canopen types raw as any value)
                        elif var.index == O.TARGET_TORQUE:
                            self._target_permille = int(var.raw)
                    pdo_map.is_received = False
        self._apply_torque()
        if stage is not None:
            self.position_m, self.velocity_mps = stage()
        if self._pdo_operational:
            values = {O.STATUSWORD: table.statusword | (1 << 11 if self.limited else 0),
                      O.POSITION_ACTUAL: self._counts(), O.VELOCITY_ACTUAL: self._velocity_units(),
                      O.TORQUE_ACTUAL: self._torque_permille(), O.MODES_DISPLAY: O.MODE_CST}
            for pdo_map, every in self._tpdos:
                if self.syncs % every == 0:
                    for var in pdo_map.map:
                        var.raw = values.get(var.index, 0)
                    pdo_map.transmit()

    def _controlword(self, cw: int) -> None:
        in_fault = self.table.state is State.FAULT
        self.table.controlword(cw)
        rising = cw & ~self._controlword_bits
        self._controlword_bits = cw
        if rising & O.HOMING_START and self.table.enabled and self._homing_mode():
            self._start_homing()
        elif not self.table.enabled:
            self._homing_left = None  # a homing in progress is interrupted by leaving OPERATION ENABLED
        if in_fault and self.table.state is not State.FAULT:
            self.faults.append((0, "fault reset"))
            self.node.emcy.reset()

    def _apply_torque(self) -> None:
        if not self.table.enabled:
            self.force_n, self.limited = 0.0, False
            return
        limit = self._param(O.MAX_TORQUE)
        target = self._target_permille
        self.limited = not -limit <= target <= limit
        self.force_n = max(-limit, min(limit, target)) * self._rated_n() / 1000.0

    # ------------------------------------------------------------------ supervision

    def poll(self, now: float) -> None:
        """Automatic transitions, heartbeat producer and consumer (0x6007 reaction); call at
        least once per cycle (the drive's own work: a quick stop ends without a SYNC)."""
        self.start()
        self.table.tick()
        producer_ms = self._param(O.PRODUCER_HEARTBEAT)
        if producer_ms and now >= self._next_heartbeat_s:
            self._next_heartbeat_s = now + producer_ms / 1000.0
            state = _NMT_CODES.get(self.node.nmt.state, 0x7F)
            self.network.send_message(O.HEARTBEAT_BASE + self.node_id, bytes((state,)))
        consumer = self._param(O.CONSUMER_HEARTBEAT, 1)
        node, time_ms = consumer >> 16 & 0xFF, consumer & 0xFFFF
        seen = self._heartbeat_seen_s
        if (time_ms and node == O.CONTROLLER_NODE and seen is not None and not self._heartbeat_lost
                and now - seen > time_ms / 1000.0 + _BEYOND_S):
            self._heartbeat_lost = True
            self._abort_connection(O.EMCY_HEARTBEAT, f"controller heartbeat lost ({(now - seen) * 1000:.0f} ms)")
        self._check_deadlines(now)

    def _check_deadlines(self, now: float) -> None:
        """The RPDO deadline (0x1400 sub 5, CiA 301 "RPDO timeout"): monitored from the first
        RPDO in OPERATIONAL; once more than the event timer passes without it, EMCY 0x8250 and
        the 0x6007 reaction — in lockstep the clock is SYNC × 0x1006, so this counts cycles."""
        if not self._pdo_operational:
            return
        for cob_id, deadline_s in self._deadlines.items():
            seen = self._rpdo_seen_s.get(cob_id)
            if seen is not None and cob_id not in self._rpdo_late and now - seen > deadline_s + _BEYOND_S:
                self._rpdo_late.add(cob_id)
                self._abort_connection(O.EMCY_RPDO_TIMEOUT, f"no RPDO 0x{cob_id:03X} for "
                                       f"{(now - seen) * 1000:.0f} ms (deadline {deadline_s * 1000:g} ms)")

    def _abort_connection(self, code: int, why: str) -> None:
        """A lost connection to the controller: EMCY ``code``; in OPERATION ENABLED (the one
        state that applies torque) the 0x6007 reaction too."""
        option = self._param(O.ABORT_CONNECTION)
        text = f"{why}, 0x6007 = {option}"
        if option == 1 and self.table.enabled:
            self.fault(code, text)
            return
        self.faults.append((code, text))  # reported, though not a 402 fault here
        self.node.emcy.send(code, 0)
        if self.table.enabled and option == 2:
            self.table.disable_voltage()
        elif self.table.enabled and option == 3:
            self.table.quick_stop()
        self._apply_torque()

    def power_off(self) -> None:
        """The plant stops serving: disable voltage (SWITCH ON DISABLED), zero torque."""
        self.table.disable_voltage()
        self._apply_torque()

    def fault(self, code: int, text: str) -> None:
        """A local fault (travel limit, internal error): FAULT REACTION ACTIVE, zero torque, EMCY."""
        if self.table.fault(code):
            self.faults.append((code, text))
            self.node.emcy.send(code, 1)  # error register bit 0: generic error
        self._apply_torque()

    @property
    def state(self) -> State:
        return self.table.state
