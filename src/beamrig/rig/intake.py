"""The controller's frame intake: drain, collect, decode and take each cycle's replies.

:class:`Intake` receives the frames of one cycle (:meth:`Intake.collect`; the ones
queued before SYNC: :meth:`Intake.drain`), decodes each once (the compiled
:class:`~beamrig.protocol.cycle_decode.CycleDecoder` for the cycle frames, the reference
:class:`~beamrig.protocol.codec.Decoder` for the rest, the drive backend for its own
frames), writes the values it takes into the loop's
:class:`~beamrig.rig.supervisor.CycleState`, counts frames (:class:`Counters`) and
tracks repeated cycle frames (a second responder on the bus).  It decides nothing: an
e-stop or a sensor at its range is latched in the state, and the supervisor
(:mod:`.supervisor`) turns it into the stop.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any, Callable, Protocol

import can

from ..protocol import cycle_decode as CD
from ..protocol import frames as F
from ..protocol.codec import Decoder
from ..protocol.e2e import USABLE, FrameStatus
from .masters import ForeignCycles, OwnFrames
from .sync_clock import LOCKSTEP_STALL_S
from .supervisor import CycleState
from .events import EventName

__all__ = ["ALL_FRAMES", "BASE", "Counters", "DUPLICATE_WARN_CYCLES", "Intake", "LATE_REPLY_CYCLES", "STATUS",
           "TIP"]

TIP, BASE, STATUS = 1, 2, 4  #: the frames each cycle waits for (bits of ``got``)
ALL_FRAMES = TIP | BASE | STATUS
#: A second responder on the bus (a twin plant or sensor) answers each SYNC again: its
#: frames come in with the same alive counter (REPEATED), identical or conflicting.  A few
#: cycles in a row with such a frame are a warning (here); ``Limits.duplicate_node_cycles``
#: of them a DUPLICATE_NODE fault (the supervisor; a sender that duplicates an occasional
#: frame never makes 10 cycles in a row).
DUPLICATE_WARN_CYCLES = 3
_QUEUED_MAX = 8  #: frames taken from the queue after the collect window (a cycle has ≤ 6)
#: A usable reply to one of the last this many SYNCs before the cycle it is counted in still
#: shows its sender answering (PROTOCOL.md §8): it keeps the sensor and status timeouts from
#: counting, as the age of what it carries (an older one updates the values only).  A host that
#: slows the plant 2–3× for 20 ms makes its replies 0.6–1.4 ms late (docs/timing.md), and one
#: that misses its window is drained at the next cycle's start, one cycle later again (the
#: benches without a rig fault judged drained replies this leniently: docs/timing.md).
LATE_REPLY_CYCLES = 3
#: The alive counter's modulus: a reply read as answering SYNC j may answer j − 16.
_MODULUS = 16
_FRAME_BITS = {F.FrameKind.TIP_SENSOR: TIP, F.FrameKind.BASE_ENCODER: BASE, F.FrameKind.DRIVE_STATUS: STATUS}
_USABLE_CODE = tuple(FrameStatus(c) in USABLE if c < len(FrameStatus) else False for c in range(8))
_REPEATED_CODE = int(FrameStatus.REPEATED)
_STREAM_KIND = CD.STREAMS
_CYCLE_BITS = tuple(_FRAME_BITS.get(kind, 0) for kind in CD.STREAMS)
_DRIVE_STATES = {int(m): m for m in F.DriveState}
_FAULTS = {int(m): m for m in F.FaultCode}
_V_W0, _V_PHI0, _V_WT0, _V_BASE, _V_BASE_V = CD.W0, CD.PHI0, CD.WT0, CD.BASE_W, CD.BASE_V
_V_STATE, _V_FAULT, _V_ARMED, _V_FLAG_A, _V_FLAG_B = CD.STATE, CD.FAULT, CD.ARMED, CD.FLAG_A, CD.FLAG_B
_TIP_SENSOR, _BASE_ENCODER, _TIP_RATE = F.FrameKind.TIP_SENSOR, F.FrameKind.BASE_ENCODER, F.FrameKind.TIP_RATE
_ESTOP, _EMCY = F.FrameKind.ESTOP, F.FrameKind.EMCY


@dataclass
class Counters:
    frames_ok: int = 0  #: usable frames received
    frames_lost: int = 0  #: expected cycle frames (tip, encoder, status) that missed their cycle
    frames_bad: int = 0  #: frames rejected: CRC, length, counter, range, error frames
    sensor_misses: int = 0  #: cycles without both a fresh tip and a fresh encoder sample
    #: of those, the cycles after the first sample: the observer ran on a held (older) sample
    held_samples: int = 0
    duplicates: int = 0  #: REPEATED cycle frames (a second sender, or a duplicating one)
    conflicts: int = 0  #: of those, with a payload that differs from the one taken


class _Node(Protocol):
    """What the intake uses of its node (:class:`~beamrig.rig.node.BusNode`)."""

    @property
    def rx_failing(self) -> int: ...

    def event(self, level: str, name: str, message: str) -> object: ...


class _Drive(Protocol):
    """What the intake uses of the drive backend (:mod:`.drive_backend`)."""

    ids: frozenset[int]
    state: F.DriveState | None
    fault: F.FaultCode
    armed: bool
    base_m: float
    base_mps: float  #: NaN: the drive does not measure W_t

    def dispatch(self, can_id: int, data: bytes | bytearray, timestamp: float) -> int: ...


class Intake:
    """The receiving side of the controller's loop (see the module docstring).

    Parameters
    ----------
    node : the controller (its :meth:`_receive`, :attr:`rx_failing`, :meth:`event`)
    state : CycleState
        Written with every value taken.
    drive : the drive backend (its frames, state and W)
    own : the master frames this node sends (a foreign one on their IDs: a second master)
    collect_ns, lockstep, busy_poll : from ``rig.collect_window``·T, ``rig.lockstep``,
        ``rig.busy_poll``
    """

    def __init__(self, node: _Node, receive: Callable[[float], can.Message | None], state: CycleState,
                 drive: _Drive, own: OwnFrames, *,
                 collect_ns: int, lockstep: bool, busy_poll: bool) -> None:
        self.node = node
        self._receive = receive
        self._event = node.event
        self.state = state
        self.drive = drive
        self.log: Any = None  #: a LogWriter: every consumed frame goes to it
        self.counters = Counters()
        self.decoder = Decoder()  # the frames that do not come every cycle
        self.cycle_decoder = CD.CycleDecoder()  # compiled: TIP_SENSOR, TIP_RATE, BASE_ENCODER, DRIVE_STATUS
        self._stream_of = self.cycle_decoder.stream_of
        self._values = self.cycle_decoder.values
        self._drive_ids = drive.ids
        self._own = own  #: the master frames this node sent (rig/masters.py)
        self.foreign = ForeignCycles()  #: master frames it did not send: a second master?
        self._own_ids = own.ids
        self._consumed = frozenset(F.consumed_ids(F.Node.CONTROLLER)) | drive.ids | own.ids
        self.cycle = 0  #: the SYNC cycle whose replies complete a cycle
        #: the newest SYNC cycle a usable reply answered, by TIP, BASE, STATUS bit (0: none yet):
        #: the sample ages the timeouts count (:meth:`close_cycle`)
        self.answered = {TIP: 0, BASE: 0, STATUS: 0}
        self._draining = 0  #: 1 in :meth:`drain`: the cycle the tally closes next is self.cycle + 1
        self._held = {TIP: 0, BASE: 0, STATUS: 0}  #: the SYNC whose reply's values are held, by bit
        self._collect_ns = collect_ns
        self._lockstep = lockstep
        self._busy = busy_poll
        self._stall_ns = round(LOCKSTEP_STALL_S * 1e9)
        self._peer_silent = False  #: lockstep: a whole stall limit passed without a reply
        self.lockstep_waits = 0  #: lockstep: cycles whose replies came after the collect window
        self._bad_bits = 0
        # duplicate responders: the payload last taken per cycle frame, this cycle's repeats
        self._taken: dict[F.FrameKind, bytes | bytearray] = {}
        self._repeats = 0
        self._conflict = False

    # ------------------------------------------------------------------ receiving

    def drain(self) -> None:
        """Take every frame queued before this cycle's SYNC goes out.

        They answer an earlier SYNC (a reply that missed its collect window, or
        traffic queued while the loop was starting): their values are the newest
        known, and reading them now keeps the queue short.  Whether a reply counts
        for a cycle is decided by its alive counter (:meth:`dispatch`).
        """
        node = self.node
        self._draining = 1
        try:
            while (msg := self._receive(0.0)) is not None or 0 < node.rx_failing < 2:
                if msg is not None:
                    self.dispatch(msg)
        finally:
            self._draining = 0

    def collect(self, deadline_ns: int) -> tuple[int, int]:
        """Receive this cycle's frames, until all are in or the collect deadline passes.

        Returns which of them arrived (``TIP | BASE | STATUS`` bits) and when the last
        measurement did (monotonic ns).  A failed receive drops that one frame; two in a
        row end the collection for this cycle (the bus-failure rule: :mod:`.node`).  When
        the window is over, the frames already queued are still taken
        (:meth:`_take_queued`).

        ``rig.lockstep`` (against a lockstep plant, whose model waits for SYNC anyway): a
        host stall of either process, also one between two replies of a cycle, must not
        lose frames (the first cycle's neither: a plant process may still be starting),
        so the deadline is the stall limit L (:data:`~beamrig.rig.sync_clock.LOCKSTEP_STALL_S`)
        until each of the three has come, usable or not (a corrupted frame ends the
        wait for its kind; a dropped one costs L).  A cycle that waits all of L for
        nothing marks the peer silent: later cycles wait the window only, until one gets
        all its replies (a silent plant is a sensor timeout after L + K cycles; no peer at
        all costs L once).
        """
        got = 0
        last_rx = 0
        until = deadline_ns + self._collect_ns
        stall = self._lockstep and not self._peer_silent
        end = deadline_ns + self._stall_ns if stall else until
        busy = self._busy
        node = self.node
        self._bad_bits = 0  #: cycle frame kinds that came unusable (set by dispatch)
        while got != ALL_FRAMES and not (stall and got | self._bad_bits == ALL_FRAMES):
            remaining = end - time.monotonic_ns()
            if remaining <= 0:
                if not stall:  # stop waiting, but take what is already queued
                    got, last_rx = self._take_queued(got, last_rx)
                break
            msg = self._receive(0.0 if busy else remaining / 1e9)
            if msg is None:
                if node.rx_failing:
                    if node.rx_failing >= 2:
                        break
                    continue
                if busy:
                    continue
                break
            new = self.dispatch(msg)
            if new & (TIP | BASE):
                last_rx = time.monotonic_ns()
            got |= new
        if stall:
            if got | self._bad_bits == 0:
                self._peer_silent = True
            elif time.monotonic_ns() > until:
                self.lockstep_waits += 1
        elif got == ALL_FRAMES:
            self._peer_silent = False
        return got, last_rx

    def _take_queued(self, got: int, last_rx: int) -> tuple[int, int]:
        """The frames already in the receive queue when the collect window ends.

        A loop thread that comes back late (a host stall; on a virtual bus the GIL held
        by the plant thread in the same process) finds this cycle's replies queued; they
        are used rather than counted missing, or one late cycle makes the next ones late
        and twenty in a row are a sensor timeout.  Bounded: at most a cycle's worth.
        """
        for _ in range(_QUEUED_MAX):
            if got == ALL_FRAMES:
                break
            msg = self._receive(0.0)
            if msg is None:
                break
            new = self.dispatch(msg)
            if new & (TIP | BASE):
                last_rx = time.monotonic_ns()
            got |= new
        return got, last_rx

    # ------------------------------------------------------------------ decoding

    def dispatch(self, msg: can.Message) -> int:
        """Decode one frame and take its values; return which cycle frames it was."""
        counters = self.counters
        if msg.is_error_frame:
            counters.frames_bad += 1
            self._event("warning", EventName.ERROR_FRAME, f"bus error frame 0x{msg.arbitration_id:X}")
            return 0
        can_id = msg.arbitration_id
        if can_id not in self._consumed:
            return 0  # our own echo (udp_multicast) or a foreign frame
        if self.log is not None:
            self.log.frame("rx", msg)
        if msg.is_extended_id or msg.is_remote_frame or msg.is_fd:
            counters.frames_bad += 1  # the protocol is classic, 11-bit, data frames only
            return 0
        data = msg.data
        if can_id in self._own_ids:  # a master's frame: our echo (udp_multicast), or another master's
            if self._own.foreign(can_id, data):
                self.foreign.frame(can_id)
            return 0
        if can_id in self._drive_ids:  # the backend's own frames (CiA 402: PDOs, EMCY, heartbeat)
            return self._drive_frame(can_id, data, msg.timestamp)
        stream = self._stream_of.get(can_id)
        if stream is not None:
            return self._cycle_frame(stream, data)
        kind, values, status = self.decoder.decode(can_id, data)
        if kind is _ESTOP:  # acted on by ID alone, whatever the payload (PROTOCOL.md §4)
            self.state.estop = True
            return 0
        if status not in USABLE:
            counters.frames_bad += 1
            return 0
        counters.frames_ok += 1
        if kind is _EMCY and values is not None:
            self._event("warning", EventName.EMCY, f"node 0x{can_id & 0xF:X}: {values[0].name} "
                        f"({values[1].name.lower()}, detail {values[2]})")
        return 0

    def _cycle_frame(self, stream: int, data: bytes | bytearray) -> int:
        """A TIP_SENSOR, TIP_RATE, BASE_ENCODER or DRIVE_STATUS frame (compiled decode);
        return which cycle frame it completes."""
        code = self.cycle_decoder.decode(stream, data)
        kind = _STREAM_KIND[stream]
        if not _USABLE_CODE[code & 0x7]:
            self.counters.frames_bad += 1
            self._bad_bits |= _CYCLE_BITS[stream]
            if code & 0x7 == _REPEATED_CODE and kind in self._taken:
                self._repeated(kind, data)
            return 0
        self.counters.frames_ok += 1
        values, state = self._values, self.state
        if kind is _TIP_RATE:
            state.wt0_mps = values.item(_V_WT0)
            return 0
        # A SYNC reply's alive counter is its cycle mod 16 (PROTOCOL.md §4, SYNC): a late
        # reply to an earlier SYNC updates the values but does not complete this cycle.
        bit = _CYCLE_BITS[stream]
        age = (self.cycle - (code >> 3)) & 0xF  # SYNCs sent after the one it answers
        answers = self.cycle - age
        held = self._held[bit]
        if answers < held:  # older than the values held (frames reordered): not taken
            if code & 0x80:
                self._saturated(kind)
            return 0
        self._taken[kind] = data
        if held and answers - _MODULUS > held:
            # it may answer a SYNC 16 older, still newer than the values held (the sender
            # skipped 15 or more): held as the older one, the values newer either way, no
            # credit, and it completes no cycle (a gap that long ends in the timeout)
            self._held[bit] = answers - _MODULUS
            current = False
        else:
            self._held[bit] = answers
            self._answer(bit, answers)
            current = age == 0
        if kind is _TIP_SENSOR:
            state.w0_m, state.phi0_rad = values.item(_V_W0), values.item(_V_PHI0)
            if code & 0x80:
                self._saturated(kind)
            return TIP if current else 0
        if kind is _BASE_ENCODER:
            state.base_m, state.base_mps = values.item(_V_BASE), values.item(_V_BASE_V)
            if code & 0x80:
                self._saturated(kind)
            return BASE if current else 0
        state.drive_state = _DRIVE_STATES[int(values.item(_V_STATE))]
        state.drive_fault = _FAULTS[int(values.item(_V_FAULT))]
        state.drive_armed = values.item(_V_ARMED) != 0.0
        return STATUS if current else 0

    def _drive_frame(self, can_id: int, data: bytes | bytearray, timestamp: float) -> int:
        drive, state = self.drive, self.state
        got = drive.dispatch(can_id, data, timestamp)
        state.drive_state, state.drive_fault, state.drive_armed = drive.state, drive.fault, drive.armed
        if got:
            self.counters.frames_ok += 1
            state.base_m, state.base_mps = drive.base_m, drive.base_mps
            # a CiA 402 TPDO carries no counter: it answers the SYNC last sent
            for bit in (BASE, STATUS):
                if got & bit:
                    self._answer(bit, self.cycle)
        return got

    def _answer(self, bit: int, cycle: int) -> None:
        """A usable reply of kind ``bit`` answered SYNC ``cycle``: the sample's age for the
        timeouts, when it is at most :data:`LATE_REPLY_CYCLES` older than the cycle the tally
        closes next."""
        answered = self.answered
        if cycle > answered[bit] and self.cycle + self._draining - cycle <= LATE_REPLY_CYCLES:
            answered[bit] = cycle

    def _saturated(self, kind: F.FrameKind) -> None:
        """A sensor at its range (a ``_saturated`` flag): latched for the supervisor (PROTOCOL.md §8)."""
        if self.state.saturation:
            return  # the first one is the cause
        frame = F.TIP_SENSOR if kind is _TIP_SENSOR else F.BASE_ENCODER
        names = [sig.name for sig in frame.signals if sig.rule == "flag"]
        flags = [name for name, slot in zip(names, (_V_FLAG_A, _V_FLAG_B)) if self._values[slot]]
        self.state.saturation = f"{kind.name}: {', '.join(flags)}"

    def _repeated(self, kind: F.FrameKind, data: bytes | bytearray) -> None:
        """A cycle frame with the counter of the one already taken: a second sender?"""
        self.counters.duplicates += 1
        self._repeats += 1
        if data != self._taken[kind]:
            self.counters.conflicts += 1
            self.state.conflicts = self.counters.conflicts
            if not self._conflict:
                self._conflict = True
                self._event("warning", EventName.DUPLICATE_FRAMES,
                            f"two different {kind.name} frames for one cycle: a second "
                            f"{kind.name.lower()} sender on the bus?")

    # ------------------------------------------------------------------ the cycle's tally

    def close_cycle(self, got: int) -> None:
        """Count the cycle's frames (``got``: :meth:`collect`'s bits) into the state: the
        samples' and the status's age (``missing``, ``status_age``: SYNCs since the newest one
        a usable reply answered, late ones within :data:`LATE_REPLY_CYCLES` included), the
        cycles whose own replies missed (``sensor_misses``), lost frames, repeated frames (a
        warning on a burst; the faults are the supervisor's)."""
        # (a reply that set a bit of ``got`` was credited to this cycle when it was dispatched)
        state, counters, answered, cycle = self.state, self.counters, self.answered, self.cycle
        if got & (TIP | BASE) != TIP | BASE:
            counters.sensor_misses += 1  # this cycle's own replies did not come in time
            if state.sampling:
                counters.held_samples += 1
        if got != ALL_FRAMES:
            counters.frames_lost += (not got & TIP) + (not got & BASE) + (not got & STATUS)
        # the timeouts count the age of the newest answered SYNC (0: this cycle's), not the
        # cycles whose own replies missed the window: a late reply shows a live sender
        sample = min(answered[TIP], answered[BASE])
        if sample:
            state.sampling = True
            state.missing = cycle - sample
        else:
            state.missing += 1
        status = answered[STATUS]
        state.status_age = cycle - status if status else state.status_age + 1
        foreign = self.foreign
        if foreign.end_cycle():  # established: the supervisor's SECOND_MASTER rule
            state.second_master = (f"{foreign.frames} frames on master IDs this controller did not send "
                                   f"(last 0x{foreign.last_id or 0:03X}) in {foreign.cycles} of the last cycles")
        if self._repeats:
            state.duplicate_cycles += 1
            if state.duplicate_cycles == DUPLICATE_WARN_CYCLES:
                self._event("warning", EventName.DUPLICATE_FRAMES,
                            f"repeated sensor/drive frames in {DUPLICATE_WARN_CYCLES} cycles in a row "
                            f"({counters.duplicates} so far)")
            self._repeats = 0
            self._conflict = False
        elif state.duplicate_cycles:
            state.duplicate_cycles = 0
            self._conflict = False
