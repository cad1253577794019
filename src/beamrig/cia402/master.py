"""Start-up configuration of a CiA 402 drive over SDO, with canopen's master objects.

:func:`configure` runs before the loop (it may block, within ``boot_timeout_s``): it waits
for the drive (a boot-up or heartbeat, else an SDO answer; an unanswered SDO request is
repeated until the limit), then the drive to PRE-OPERATIONAL,
checks of 0x1000 (a 402 device) and 0x6502 (CST supported), the cycle (0x1006, 0x60C2),
the motor (0x6402: linear, or rotary with
``feed_m_per_rev``/``gear_ratio``, 0x6091/0x6092 shown), the rated force (0x6076 unless
configured; a rotary motor's rated torque through the screw), the safety
objects (0x6072 max torque, 0x6080 max speed; the reaction to a lost controller: 0x6007
abort connection, read back, and where the drive has them 0x605A quick stop and 0x605E
fault reaction), the drive's homing when ``homing_method`` is set (only now: it enables
the drive), 0x6060 = 10 read back in 0x6061, heartbeats both ways (0x1017 producer; 0x1016 consumer of the
controller's CiA 301 heartbeat), the PDO mapping of :mod:`.pdo` (transmission type 1,
every other PDO disabled) with RPDO1's deadline (0x1400 sub 5 = ``command_timeout_ms``,
read back), an optional fault reset (a person asked: ``--clear-fault``), then NMT
OPERATIONAL.

The loop owns the bus afterwards: canopen's :class:`~canopen.Network` stays attached
without a notifier, and the loop feeds it the EMCY and heartbeat frames it receives
(:meth:`canopen.Network.notify`), so decoding stays canopen's and the loop never blocks.
"""

from __future__ import annotations

import logging
import math
import struct
import threading
import time
from dataclasses import dataclass, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable

import can
import canopen
from canopen.objectdictionary import ObjectDictionary
from canopen.sdo.client import SdoClient
from canopen.sdo.exceptions import SdoAbortedError, SdoCommunicationError

from ..errors import ConfigError, ProtocolError, StartupStopped
from ..units import torque_to_force
from . import objects as O
from . import pdo as P
from .state import CW_DISABLE_VOLTAGE, CW_FAULT_RESET, CW_SHUTDOWN, State, decode_statusword, next_controlword

if TYPE_CHECKING:
    from ..config import Cia402Config

# canopen logs SDO aborts and timeouts as warnings; beamrig reports them itself (one error
# line, an event), so they must not reach stderr through logging's last-resort handler
logging.getLogger("canopen").addHandler(logging.NullHandler())

SDO_TIMEOUT_S = 1.0  #: per SDO response (a simulated drive shares two busy cores)
PRESENCE_WAIT_S = 0.5  #: listen this long for a boot-up or heartbeat before asking by SDO
DEADLINE_CYCLES, DEADLINE_FLOOR_MS = 5, 5  #: default RPDO deadline: max(5 T, 5 ms)
FAULT_RESET_TIMEOUT_S = 1.0
HOMING_TIMEOUT_S = 60.0  #: the drive's homing run (``rig.cia402.homing_method``) must end within this


@dataclass(frozen=True)
class DriveSetup:
    """What the start-up found and set."""

    rated_force_n: float  #: 0x6076 in N (mN / 1000; rotary: mN·m through the screw)
    max_force_permille: int  #: 0x6072 written
    device_type: int
    supported_modes: int
    state: State | None  #: 402 state after the start-up
    fault_code: int  #: 0x603F after the start-up (0: none)
    lines: tuple[str, ...]  #: what was checked and set, for the start report
    motor: str = "linear"  #: ``linear`` or ``rotary`` (0x6402, rig.cia402.motor)


def interpolation_period(period_us: int) -> tuple[int, int]:
    """0x60C2 (value u8, index i8 with period = value·10^index s) for a period in µs."""
    for index in (-3, -4, -5, -6):
        step = 10 ** (6 + index)
        if period_us % step == 0 and period_us // step <= 255:
            return period_us // step, index
    raise ConfigError(f"rig.rate_hz: a {period_us} us period does not fit 0x60C2 (value 1..255 × 10^index s)")


def command_timeout_ms(settings: Cia402Config, period_us: int) -> int:
    """The RPDO deadline written to 0x1400 sub 5: ``command_timeout_ms``, else max(5 T, 5 ms)
    in whole ms (rounded up: the event timer counts ms)."""
    if settings.command_timeout_ms is not None:
        return settings.command_timeout_ms
    return max(DEADLINE_FLOOR_MS, math.ceil(DEADLINE_CYCLES * period_us / 1000 - 1e-9))


def eds_path(settings: Cia402Config) -> Path:
    if settings.eds is None:
        return O.shipped_eds()
    path = Path(settings.eds)
    if not path.is_file():
        raise ConfigError(f"rig.cia402.eds: no such file {str(path)!r}")
    return path


def load_od(settings: Cia402Config) -> ObjectDictionary:
    """The drive's object dictionary from its EDS (errors name rig.cia402.eds)."""
    path = eds_path(settings)
    try:
        return canopen.import_od(str(path), settings.node_id)
    except Exception as exc:  # noqa: BLE001 - any parse failure of a user file is a bad input
        raise ConfigError(f"rig.cia402.eds: {path}: not a usable EDS ({type(exc).__name__}: {exc})") from exc


class _Named:
    """``node.sdo`` that remembers the object last addressed (for the error message)."""

    def __init__(self, sdo: SdoClient) -> None:
        self._sdo = sdo
        self.at = "NMT"

    def __getitem__(self, index: int) -> Any:
        # Any: canopen's SdoVariable | SdoArray | SdoRecord, and each caller knows which it
        # addressed (narrowing every .raw here is left to a change beyond annotations)
        self.at = f"0x{index:04X}"
        return self._sdo[index]


class _PatientSdoClient(SdoClient):
    """canopen's SDO client that repeats an unanswered request until :attr:`deadline`.

    A drive still booting (or a simulated one in an emulated guest, whose answers take
    seconds) is not a failed start-up; one that never answers within the start-up limit is.
    Each attempt waits RESPONSE_TIMEOUT and ends with canopen's abort (a clean restart for
    the server); every request of the start-up is an idempotent read or write.
    """

    deadline: float | None = None  #: monotonic s; None: one attempt
    retries = 0  #: requests repeated (for the start report)
    stale = 0  #: answers to earlier requests skipped

    # (canopen's SdoClient leaves these unannotated: hence the type: ignore on its calls)
    def request_response(self, sdo_request: bytes | bytearray) -> bytes | bytearray:
        while True:
            try:
                response: bytes | bytearray = super().request_response(sdo_request)  # type: ignore[no-untyped-call]
                # A drive that was stopped (or slow) answers the repeats of earlier requests
                # late: an initiate answer for another object is not this request's
                while _initiate(sdo_request) and bytes(response[1:4]) != bytes(sdo_request[1:4]):
                    self.stale += 1
                    response = self.read_response()  # type: ignore[no-untyped-call]
                return response
            except SdoCommunicationError:
                if self.deadline is None or time.monotonic() + self.RESPONSE_TIMEOUT > self.deadline:
                    raise
                self.retries += 1


def _initiate(request: bytes | bytearray) -> bool:
    """An initiate upload or download request (it names the object in bytes 1–3, and so does its answer)."""
    return request[0] >> 5 in (1, 2)


class _Drive(canopen.RemoteNode):
    """canopen's remote node with a :class:`_PatientSdoClient`."""

    def add_sdo(self, rx_cobid: int, tx_cobid: int) -> _PatientSdoClient:
        client = _PatientSdoClient(rx_cobid, tx_cobid, self.object_dictionary)  # type: ignore[no-untyped-call]
        client.MAX_RETRIES = 1  # the repeats are ours, bounded by time, not by count
        self.sdo_channels.append(client)
        if self.has_network():
            self.network.subscribe(client.tx_cobid, client.on_response)
        return client


class Master:
    """canopen's network and :class:`~canopen.RemoteNode` for one drive on ``bus``."""

    def __init__(self, bus: can.BusABC, settings: Cia402Config, od: ObjectDictionary | None = None) -> None:
        self.settings = settings
        self.network = canopen.Network(bus)
        self.node = _Drive(settings.node_id, od if od is not None else load_od(settings))
        self.node.sdo.RESPONSE_TIMEOUT = SDO_TIMEOUT_S
        self.network.add_node(self.node)
        self.sdo = _Named(self.node.sdo)
        self._heard = threading.Event()  #: a boot-up or heartbeat of the drive came
        #: polled while the start-up waits on the drive (homing): True aborts it (the run's stop)
        self.stop_requested: Callable[[], bool] = lambda: False
        self.node.nmt.add_heartbeat_callback(lambda state: self._heard.set())

    def configure(self, *, period_us: int, force_limit_N: float, clear_fault: bool = False) -> DriveSetup:
        """The start-up sequence of the module docstring; blocks, raises ProtocolError."""
        # (canopen types Network.bus Optional: this one was built on a bus)
        notifier = can.Notifier(self.network.bus, self.network.listeners, timeout=0.02)  # type: ignore[arg-type]
        self.network.notifier = notifier
        limit_s = self.settings.boot_timeout_s
        deadline = time.monotonic() + limit_s
        try:
            found = self._wait_for_drive(deadline)
            self.node.sdo.deadline = deadline
            setup = self._configure(period_us, force_limit_N, clear_fault)
        except (SdoCommunicationError, SdoAbortedError) as exc:
            retried = (f" (repeated within rig.cia402.boot_timeout_s = {limit_s:g} s)"
                       if isinstance(exc, SdoCommunicationError) else "")
            raise ProtocolError(f"CiA 402 drive {self.settings.node_id}: SDO {self.sdo.at} failed: "
                                f"{exc}{retried}") from exc
        finally:
            self.node.sdo.deadline = None
            notifier.stop(0.5)
            self.network.notifier = None
        retries, stale = self.node.sdo.retries, self.node.sdo.stale
        found += f"; {retries} unanswered SDO request{'s' * (retries != 1)} repeated" if retries else ""
        found += f"; {stale} late SDO answer{'s' * (stale != 1)} to earlier requests skipped" if stale else ""
        return replace(setup, lines=(found, *setup.lines))

    def _wait_for_drive(self, deadline: float) -> str:
        """Until the drive is there: its boot-up or heartbeat (0x700 + n), or — a drive that
        booted before the controller listened and produces no heartbeat yet announces
        nothing — an SDO answer to a read of 0x1000; a ProtocolError naming both once the
        start-up limit has passed."""
        n, t0 = self.settings.node_id, time.monotonic()
        self.sdo.at = "0x1000"
        while True:
            if self._heard.wait(max(0.0, min(PRESENCE_WAIT_S, deadline - time.monotonic()))):
                return f"drive found after {time.monotonic() - t0:.1f} s (boot-up or heartbeat on 0x{0x700 + n:03X})"
            try:
                self.node.sdo.upload(O.DEVICE_TYPE, 0)
            except SdoAbortedError:
                pass  # an abort is an answer too: the drive is there (0x1000 is read again below)
            except SdoCommunicationError:
                if time.monotonic() >= deadline:
                    raise ProtocolError(
                        f"CiA 402 drive {n}: no boot-up or heartbeat on 0x{0x700 + n:03X} and no answer "
                        f"to an SDO read of 0x1000 (0x{0x600 + n:03X} → 0x{0x580 + n:03X}) within "
                        f"rig.cia402.boot_timeout_s = {self.settings.boot_timeout_s:g} s: is the drive "
                        f"powered, node {n}, at the bus's bit rate?") from None
                continue
            return f"drive found after {time.monotonic() - t0:.1f} s (SDO answer on 0x{0x580 + n:03X})"

    def _configure(self, period_us: int, force_limit_N: float, clear_fault: bool) -> DriveSetup:
        s, sdo, n = self.settings, self.sdo, self.settings.node_id
        lines = []
        self.node.nmt.send_command(0x80)  # PRE-OPERATIONAL: SDO only, no PDOs
        device = sdo[O.DEVICE_TYPE].raw
        if device & 0xFFFF != O.PROFILE_402:
            raise ProtocolError(f"CiA 402 drive {n}: 0x1000 device type 0x{device:08X} is not a "
                                "402 drive (low 16 bits 0x0192)")
        modes = sdo[O.SUPPORTED_MODES].raw
        if not modes & O.CST_SUPPORTED_BIT:
            raise ProtocolError(f"CiA 402 drive {n}: 0x6502 supported modes 0x{modes:08X} lack "
                                "cyclic synchronous torque (bit 9)")
        sdo[O.CYCLE_PERIOD].raw = period_us
        value, index = interpolation_period(period_us)
        sdo[O.INTERPOLATION_PERIOD][1].raw = value
        sdo[O.INTERPOLATION_PERIOD][2].raw = index
        motor, n_per_unit, line = self._motor()
        lines.append(line)
        if s.rated_force_N is not None:  # 0x6071 is per mille of 0x6076: the two must agree
            try:
                sdo[O.RATED_TORQUE].raw = round(s.rated_force_N / n_per_unit)
            except SdoAbortedError as exc:
                raise ConfigError(f"rig.cia402.rated_force_N: drive {n} refuses 0x6076 ({exc}); leave "
                                  "it unset to use the drive's own rated force") from exc
        rated = sdo[O.RATED_TORQUE].raw * n_per_unit
        if not rated > 0:
            raise ProtocolError(f"CiA 402 drive {n}: 0x6076 rated torque is 0: set rig.cia402.rated_force_N")
        max_force = s.max_force_N if s.max_force_N is not None else force_limit_N
        max_permille = min(0xFFFF, max(1, round(1000.0 * max_force / rated)))
        sdo[O.MAX_TORQUE].raw = max_permille
        if s.max_speed is not None:
            sdo[O.MAX_MOTOR_SPEED].raw = s.max_speed
        lines.append(f"0x6076 rated {rated:g} N, 0x6072 {max_permille} per mille "
                     f"({max_permille * rated / 1000:g} N), 0x6080 "
                     f"{'unchanged' if s.max_speed is None else s.max_speed}")
        lines.append(self._reaction())
        # homing enables the drive: only once 0x6072 limits its force and 0x6007 says what a
        # lost controller does; before CST, so that 0x6064 reads from the home found
        if s.homing_method is not None:
            lines.append(self._home(s.homing_method, modes))
        sdo[O.MODES_OF_OPERATION].raw = O.MODE_CST
        shown = sdo[O.MODES_DISPLAY].raw
        if shown != O.MODE_CST:
            raise ProtocolError(f"CiA 402 drive {n}: 0x6061 shows mode {shown} after 0x6060 = 10 (CST)")
        sdo[O.PRODUCER_HEARTBEAT].raw = O.HEARTBEAT_PERIOD_MS
        sdo[O.CONSUMER_HEARTBEAT][1].raw = O.CONTROLLER_NODE << 16 | s.heartbeat_ms
        sdo.at = "PDO mapping (0x1400-0x1A03)"
        self._map_pdos()
        lines.append(self._deadline(period_us))
        sdo[O.CONTROLWORD].raw = CW_DISABLE_VOLTAGE
        state, code = self._state()
        if state is State.FAULT and clear_fault:
            state, code = self._fault_reset(code)
            lines.append("fault reset (--clear-fault)")
        self.node.nmt.send_command(0x01)  # OPERATIONAL: PDOs on every SYNC
        lines.append(f"node {n} OPERATIONAL, CST, {period_us} us cycle, state "
                     f"{state.label if state is not None else 'unknown'}")
        return DriveSetup(rated, max_permille, device, modes, state, code, tuple(lines), motor)

    def _motor(self) -> tuple[str, float, str]:
        """The motor (0x6402 and ``rig.cia402.motor``): its kind, the newtons of stage force
        per unit of 0x6076 (mN, or mN·m through the screw: units.torque_to_force), a line.

        A rotary motor without ``feed_m_per_rev`` is refused: its torques taken as forces
        would be wrong by 2π·gear/feed.  0x6091/0x6092, where the drive has them, are read
        and shown (they are the drive's position factor group, not written; the keys rule)."""
        s, n = self.settings, self.settings.node_id
        raw = self._read_optional(O.MOTOR_TYPE, 0, "<H")
        code = raw if isinstance(raw, int) else None
        said = (f"0x6402 0x{code:04X} ({O.motor_name(code)})" if code is not None else f"0x6402 {raw}")
        kind = s.motor if s.motor != "auto" else (
            O.motor_kind(code) or ("rotary" if s.feed_m_per_rev is not None else "linear"))
        if kind == "linear":
            return kind, 1e-3, f"{said}: linear motor, 0x6076 in mN (forces)"
        if s.feed_m_per_rev is None:
            raise ProtocolError(f"CiA 402 drive {n}: {said} is a rotary motor: set rig.cia402.feed_m_per_rev "
                                "(travel per screw revolution, m) and rig.cia402.gear_ratio (motor "
                                "revolutions per screw revolution, default 1), or rig.cia402.motor: linear "
                                "for a linear motor")
        per_nm = torque_to_force(1.0, s.feed_m_per_rev, s.gear_ratio)
        factors = []
        for index, name in ((O.GEAR_RATIO, "gear"), (O.FEED_CONSTANT, "feed")):
            parts = [self._read_optional(index, sub, "<I") for sub in (1, 2)]
            factors.append(f"0x{index:04X} {name} {parts[0]}/{parts[1]}" if all(isinstance(p, int) for p in parts)
                           else f"0x{index:04X} {parts[0]}")
        return kind, 1e-3 * per_nm, (f"{said}: rotary motor, feed {s.feed_m_per_rev:g} m/rev, gear "
                                     f"{s.gear_ratio:g}: 0x6076 in mN·m, 1 N·m = {per_nm:.6g} N "
                                     f"(drive's {', '.join(factors)})")

    def _read_optional(self, index: int, subindex: int, fmt: str) -> int | str:
        """An optional object's value, or ``absent`` / ``unreadable (abort …)``."""
        codec = struct.Struct(fmt)
        self.sdo.at = f"0x{index:04X} sub {subindex}"
        try:
            return codec.unpack(  # type: ignore[no-any-return]  # struct's unpack: tuple[Any, ...]
                self.node.sdo.upload(index, subindex)[:codec.size].ljust(codec.size, b"\0"))[0]
        except SdoAbortedError as exc:
            return "absent" if exc.code in O.ABSENT_ABORT_CODES else f"unreadable (abort 0x{exc.code:08X})"

    def _reaction(self) -> str:
        """What the drive does when the controller is gone (0x6007, written and read back:
        required), how a quick stop ends (0x605A) and how a fault reacts (0x605E) — optional:
        a drive without them keeps its own, and the start report says so."""
        n, abort = self.settings.node_id, O.ABORT_CODES[self.settings.abort_connection]
        sdo = self.sdo
        sdo[O.ABORT_CONNECTION].raw = abort
        if (shown := sdo[O.ABORT_CONNECTION].raw) != abort:
            raise ProtocolError(f"CiA 402 drive {n}: 0x6007 reads {shown} after writing {abort} "
                                f"({self.settings.abort_connection})")
        parts = [f"0x6007 {abort} ({self.settings.abort_connection})"]
        for index, value, what in ((O.QUICK_STOP_OPTION, O.QUICK_STOP_THEN_DISABLED, "quick stop, then disabled"),
                                   (O.FAULT_REACTION_OPTION, O.FAULT_REACTION_TORQUE_OFF, "torque off")):
            parts.append(f"0x{index:04X} {self._optional(index, 0, '<h', value, what)}")
        return "on a lost controller: " + ", ".join(parts)

    def _deadline(self, period_us: int) -> str:
        """RPDO1's deadline (0x1400 sub 5), written after the mapping and read back."""
        ms = command_timeout_ms(self.settings, period_us)
        text = self._optional(O.RPDO_COMM_BASE, O.RPDO_EVENT_TIMER, "<H", ms, "ms")
        if not text.startswith(str(ms)):
            return (f"RPDO deadline: 0x1400 sub 5 {text}: NO command deadline, a dead controller "
                    f"is caught by the heartbeat only ({self.settings.heartbeat_ms} ms)")
        return f"RPDO deadline 0x1400 sub 5 = {ms} ms, read back (then the 0x6007 reaction, EMCY 0x8250)"

    def _optional(self, index: int, subindex: int, fmt: str, value: int, what: str) -> str:
        """Write an optional object and read it back: ``value (what)``; ``absent`` when the
        drive lacks it (CiA 301 abort 0x06020000 / 0x06090011) or refuses the value (its own
        stays); a read-back that differs from an accepted write is a ProtocolError."""
        codec = struct.Struct(fmt)
        self.sdo.at = f"0x{index:04X} sub {subindex}"
        sdo = self.node.sdo
        try:
            sdo.download(index, subindex, codec.pack(value))
        except SdoAbortedError as exc:
            if exc.code in O.ABSENT_ABORT_CODES:
                return "absent (the drive's own)"
            try:
                own = codec.unpack(sdo.upload(index, subindex)[:codec.size])[0]
            except SdoAbortedError:
                own = "unreadable"
            return f"refused {value} (abort 0x{exc.code:08X}): the drive's own {own} stays"
        shown = codec.unpack(sdo.upload(index, subindex)[:codec.size])[0]
        if shown != value:
            raise ProtocolError(f"CiA 402 drive {self.settings.node_id}: 0x{index:04X} sub {subindex} "
                                f"reads {shown} after writing {value}")
        return f"{value} ({what})"

    def _map_pdos(self) -> None:
        n = self.settings.node_id
        wanted = {("rpdo", 1): (P.RPDO1, O.RPDO1_BASE + n), ("tpdo", 1): (P.TPDO1, O.TPDO1_BASE + n),
                  ("tpdo", 2): (P.TPDO2, O.TPDO2_BASE + n)}
        for kind in ("rpdo", "tpdo"):
            maps = getattr(self.node, kind).map
            for number, pdo_map in maps.items():
                entries, cob_id = wanted.get((kind, number), ((), None))
                pdo_map.clear()
                for index, bits, _ in entries:
                    pdo_map.add_variable(index, 0, bits)
                pdo_map.cob_id = cob_id if cob_id is not None else pdo_map.predefined_cob_id
                if pdo_map.cob_id is None:
                    continue  # beyond the predefined set and never read: leave it alone
                pdo_map.trans_type = P.TRANSMISSION_SYNC
                pdo_map.enabled = cob_id is not None
                pdo_map.save()
        # The loop decodes the PDOs itself (struct): canopen's subscriptions would parse each twice.
        for cob_id in (O.TPDO1_BASE + n, O.TPDO2_BASE + n, O.RPDO1_BASE + n):
            self.network.subscribers.pop(cob_id, None)

    def _home(self, method: int, modes: int) -> str:
        """The drive's own homing (CiA 402-2 homing mode): 0x6098 = ``method``, 0x6060 = 6,
        OPERATION ENABLED, controlword bit 4 (start), until the statusword says homing
        attained and target reached (bits 12, 10) or a homing error (bit 13); then back to
        READY TO SWITCH ON (no torque) for the CST configuration.  Returns the report line.

        An attained bit already set before the start (an earlier homing's: a drive keeps it
        until a homing starts) is taken only once it was seen clear after the start (the
        homing in progress: bits 13, 12, 10 all clear), so a start the drive ignored is not
        a home.  A stop request (:attr:`stop_requested`: Ctrl-C) is polled while homing
        waits and aborts it; whatever ends the homing other than success — the stop, an
        error, a failed SDO, KeyboardInterrupt — leaves the drive disabled (:meth:`_disable`)."""
        sdo, n = self.sdo, self.settings.node_id
        if not modes & O.HOMING_SUPPORTED_BIT:
            raise ConfigError(f"rig.cia402.homing_method: drive {n}'s 0x6502 supported modes 0x{modes:08X} "
                              "lack homing (bit 5): remove the key")
        try:
            sdo[O.HOMING_METHOD].raw = method
        except SdoAbortedError as exc:
            raise ConfigError(f"rig.cia402.homing_method: drive {n} refuses 0x6098 = {method} ({exc})") from exc
        except KeyError as exc:  # not in the drive's EDS
            raise ConfigError(f"rig.cia402.homing_method: drive {n}'s EDS has no 0x6098 homing method") from exc
        sdo[O.MODES_OF_OPERATION].raw = O.MODE_HOMING
        if (shown := sdo[O.MODES_DISPLAY].raw) != O.MODE_HOMING:
            raise ProtocolError(f"CiA 402 drive {n}: 0x6061 shows mode {shown} after 0x6060 = 6 (homing)")
        t0 = time.monotonic()
        t_end = t0 + HOMING_TIMEOUT_S
        homed = False
        try:
            while (state := self._state()[0]) is not State.OPERATION_ENABLED:
                if state is State.FAULT or time.monotonic() > t_end:
                    raise ProtocolError(f"CiA 402 drive {n}: not OPERATION ENABLED for homing (state "
                                        f"{getattr(state, 'label', 'unknown')})")
                self._stop_point(method)
                sdo[O.CONTROLWORD].raw = next_controlword(state, State.OPERATION_ENABLED)
                time.sleep(0.005)
            stale = bool(sdo[O.STATUSWORD].raw & O.HOMING_ATTAINED)  # before the start: not ours
            enabled = next_controlword(State.OPERATION_ENABLED, State.OPERATION_ENABLED)
            sdo[O.CONTROLWORD].raw = enabled | O.HOMING_START  # the rising edge of bit 4
            while True:
                status = sdo[O.STATUSWORD].raw
                if status & O.HOMING_ERROR:
                    raise ProtocolError(f"CiA 402 drive {n}: homing error (0x6041 = 0x{status:04X}, "
                                        f"method {method})")
                stale = stale and bool(status & O.HOMING_ATTAINED)
                if not stale and status & O.HOMING_ATTAINED and status & O.TARGET_REACHED:
                    break
                if time.monotonic() > t_end:
                    why = (" (0x6041 bit 12 'homing attained' was set before the start and never seen "
                           "clear since: the drive did not start a homing)" if stale else "")
                    raise ProtocolError(f"CiA 402 drive {n}: homing (method {method}) not attained within "
                                        f"{HOMING_TIMEOUT_S:g} s{why} (0x6041 = 0x{status:04X})")
                self._stop_point(method)
                time.sleep(0.01)
            sdo[O.CONTROLWORD].raw = CW_SHUTDOWN  # READY TO SWITCH ON: no torque, for the CST set-up
            homed = True
        finally:
            if not homed:
                self._disable()
        return f"homed (0x6098 method {method}) in {time.monotonic() - t0:.2f} s"

    def _stop_point(self, method: int) -> None:
        """A stop request (Ctrl-C) while the drive homes: :class:`StartupStopped` (the caller's
        ``finally`` disables the drive)."""
        if self.stop_requested():
            raise StartupStopped(f"CiA 402 drive {self.settings.node_id}: homing (method {method}) "
                                 "aborted by a stop request; drive disabled")

    def _disable(self) -> None:
        """The drive must not stay enabled after a failed or aborted homing: controlword
        disable voltage, else shutdown (each SDO may fail on its own: the bus may be what
        failed), else NMT Stop (the drive's 0x6007 reaction: OPERATION ENABLED without a
        controller).  One SDO attempt each (SDO_TIMEOUT_S), not the start-up's repeats until
        boot_timeout_s.  Never raises: the caller's exception is the cause."""
        self.node.sdo.deadline = None
        for controlword in (CW_DISABLE_VOLTAGE, CW_SHUTDOWN):
            try:
                self.node.sdo[O.CONTROLWORD].raw = controlword
                return
            except Exception:  # noqa: BLE001 - the next attempt; the caller's exception stays the cause
                continue
        try:
            self.node.nmt.send_command(0x02)  # NMT Stop
        except Exception:  # noqa: BLE001 - nothing else can be sent; the drive's heartbeat consumer remains
            pass

    def _state(self) -> tuple[State | None, int]:
        return decode_statusword(self.sdo[O.STATUSWORD].raw), self.sdo[O.ERROR_CODE].raw

    def _fault_reset(self, code: int) -> tuple[State | None, int]:
        sdo = self.sdo
        sdo[O.CONTROLWORD].raw = CW_DISABLE_VOLTAGE
        sdo[O.CONTROLWORD].raw = CW_FAULT_RESET  # the rising edge of bit 7
        t_end = time.monotonic() + FAULT_RESET_TIMEOUT_S
        while True:
            state, code_now = self._state()
            if state is not State.FAULT:
                sdo[O.CONTROLWORD].raw = CW_DISABLE_VOLTAGE
                return state, code_now
            if time.monotonic() > t_end:
                raise ProtocolError(f"CiA 402 drive {self.settings.node_id}: still in FAULT "
                                    f"(0x603F = 0x{code_now:04X}) after a fault reset: its cause persists")
            time.sleep(0.02)

    def close(self) -> None:
        """Detach canopen from the bus (the bus is the caller's)."""
        self.network.subscribers.clear()
        self.network.notifier = None
