"""The controller node: one fixed-rate loop, SYNC → measurements → observer → force command.

Each cycle (period T, deadlines from ``firmware-protocol/PROTOCOL.md`` §5):

1. wake at the absolute deadline (sleep-then-spin), send SYNC;
2. collect this cycle's TIP_SENSOR, BASE_ENCODER and DRIVE_STATUS until
   ``rig.collect_window``·T, each E2E-checked by the decoder, and then what is already
   queued (``rig.lockstep``: until they are in, within the stall limit —
   :meth:`ControllerNode._collect`);
3. step the observer with w(0), φ(0), W (model units; a missing sample holds the
   last one so the observer stays on the clock);
4. supervise (:meth:`ControllerNode._supervise`): any fault moves the loop to
   :attr:`Phase.STOPPING` and zeroes this very cycle's command;
5. U = −c0·ŵ(1) − c1·ŵ_t(1), slew-limited and saturated; send FORCE_COMMAND;
6. the phase transition (:meth:`ControllerNode._transition`: the drive's enable and
   disable handshakes) and the record (:meth:`ControllerNode._record`: lateness,
   sensor-to-command latency, compute time, frame counts, the ``/step`` record).

Phases (:class:`~beamrig.rig.phase.Phase`): ARMING (zero commands until the drive is
armed, then ENABLE until it reports ENABLED), RUNNING, STOPPING (zero force, DISABLE
until the drive confirms), DONE.  Faults (sensor timeout, non-finite state, travel
limit, drive fault, e-stop, enable refused, bus failure, duplicate node) are events
with a cause.  Any exception inside the loop is caught by :meth:`ControllerNode.run`:
zero force, DISABLE, an ``INTERNAL`` fault naming the exception.

Nothing on the loop thread allocates beyond small temporaries, compiles, prints
or touches disk: the kernel is solved (or loaded) and the observer JIT-compiled
in the constructor, codecs are built there, and logging goes through
:class:`beamrig.log.writer.LogWriter`'s non-blocking hand-off.
"""

from __future__ import annotations

import collections
import math
import threading
import time
from dataclasses import dataclass

import can

from ..config import Config
from ..control import PassivityLaw
from ..errors import ConfigError, ProtocolError, RealtimeRefusedError
from ..log.schema import StepRecord
from ..protocol import frames as F
from ..protocol import cycle_decode as CD
from ..protocol.codec import Decoder, Encoder
from ..protocol.e2e import USABLE, FrameStatus
from ..units import Scaling
from .control_step import ControlStep
from .cycle_stats import CycleStats
from .events import Event
from .excitation import Excitation
from .loop_config import rig_config
from .drive_backend import make_drive
from .node import BusNode
from .phase import Phase
from .scheduler import PeriodicTimer, RealtimeRequest, RealtimeScope
from .sync_clock import LOCKSTEP_STALL_S
from .tuning import TUNABLE, tuned_message

__all__ = ["ControllerNode", "Counters", "Event", "LiveStatus", "open_controller_log",
           "ENABLE_TIMEOUT_S", "STOP_CYCLES", "DUPLICATE_WARN_CYCLES", "DUPLICATE_NODE_CYCLES"]

_TIP, _BASE, _STATUS = 1, 2, 4  #: the frames each cycle waits for
_ALL_FRAMES = _TIP | _BASE | _STATUS
_FRAME_BITS = {F.FrameKind.TIP_SENSOR: _TIP, F.FrameKind.BASE_ENCODER: _BASE, F.FrameKind.DRIVE_STATUS: _STATUS}
_REPEATED = FrameStatus.REPEATED
_USABLE_CODE = tuple(FrameStatus(c) in USABLE if c < len(FrameStatus) else False for c in range(8))
_REPEATED_CODE = int(FrameStatus.REPEATED)
_STREAM_KIND = CD.STREAMS
_CYCLE_BITS = tuple(_FRAME_BITS.get(kind, 0) for kind in CD.STREAMS)
_DRIVE_STATES = {int(m): m for m in F.DriveState}
_FAULTS = {int(m): m for m in F.FaultCode}
_V_W0, _V_PHI0, _V_WT0, _V_BASE = CD.W0, CD.PHI0, CD.WT0, CD.BASE_W
_V_STATE, _V_FAULT, _V_ARMED, _V_FLAG_A, _V_FLAG_B = CD.STATE, CD.FAULT, CD.ARMED, CD.FLAG_A, CD.FLAG_B
_TIP_SENSOR, _BASE_ENCODER, _DRIVE_STATUS, _TIP_RATE = (
    F.FrameKind.TIP_SENSOR, F.FrameKind.BASE_ENCODER, F.FrameKind.DRIVE_STATUS, F.FrameKind.TIP_RATE)
_ESTOP, _EMCY = F.FrameKind.ESTOP, F.FrameKind.EMCY
_ENABLED, _FAULT = F.DriveState.ENABLED, F.DriveState.FAULT
_ARMING, _RUNNING, _STOPPING, _DONE = Phase.ARMING, Phase.RUNNING, Phase.STOPPING, Phase.DONE
#: Arming + enabling (first samples, armed, ENABLED) must finish within this time, or within
#: the run's duration when that is shorter, but never less than ENABLE_MIN_CYCLES cycles.
ENABLE_TIMEOUT_S = 2.0
ENABLE_MIN_CYCLES = 3 * F.ARM_CYCLES  #: the drive needs ARM_CYCLES zero commands, then ENABLE
STOP_CYCLES = 20  #: cycles of zero force / DISABLE before the loop ends
#: A second responder on the bus (a twin plant or sensor) answers each SYNC again: its
#: frames come in with the same alive counter (REPEATED), identical or conflicting.  A few
#: cycles in a row with such a frame are a warning, this many a DUPLICATE_NODE fault (a
#: sender that duplicates an occasional frame never makes 10 cycles in a row).
DUPLICATE_WARN_CYCLES = 3
DUPLICATE_NODE_CYCLES = 10
_SAFE_STOP_ROUNDS = 3  #: zero-force + DISABLE rounds sent after an internal error
_QUEUED_MAX = 8  #: frames taken from the queue after the collect window (a cycle has ≤ 6)


@dataclass
class Counters:
    frames_ok: int = 0  #: usable frames received
    frames_lost: int = 0  #: expected cycle frames (tip, encoder, status) that missed their cycle
    frames_bad: int = 0  #: frames rejected: CRC, length, counter, range, error frames
    sensor_misses: int = 0  #: cycles without both a fresh tip and a fresh encoder sample
    duplicates: int = 0  #: REPEATED cycle frames (a second sender, or a duplicating one)
    conflicts: int = 0  #: of those, with a payload that differs from the one taken


@dataclass
class LiveStatus:
    """What the CLI's status line shows; written by the loop, read by the main thread."""

    cycle: int = 0
    phase: Phase = Phase.ARMING
    u_n: float = 0.0
    v_hat: float = 0.0
    frames_lost: int = 0


class ControllerNode(BusNode):
    """The live loop on ``bus``; :meth:`run` blocks until the run ends.

    Parameters
    ----------
    cfg : Config
        Run config; the loop runs at ``rate_hz`` (default ``rig.rate_hz``) and the
        observer's Δt is one period in model units.
    bus : can.BusABC
    duration_s : float, optional
        Run this long after the drive is enabled (None: until :meth:`stop`).
    log : LogWriter, optional
        Receives every frame, one ``/step`` record and the ŵ shape per cycle, events.
    """

    def __init__(self, cfg: Config, bus: can.BusABC, *, rate_hz: float | None = None,
                 duration_s: float | None = None, log=None, kernel_cache_dir=None,
                 excitation=None, clear_fault: bool = False) -> None:
        self.cfg = rig_config(cfg, rate_hz)
        self.log = log
        self.duration_s = duration_s
        self.scale = Scaling.from_config(self.cfg)
        self.rate_hz = self.cfg.rig.rate_hz
        self.period_ns = round(1e9 / self.rate_hz)
        self.period_us = round(self.period_ns / 1000)
        if not 1 <= self.period_us <= 0xFFFF:
            raise ConfigError(f"rig.rate_hz: {self.rate_hz} gives a period outside 1..65535 µs")
        super().__init__(bus, 1.0 / self.rate_hz)
        # V̂ is for people (status line, log), not for the law: ~100 Hz is plenty
        self.compute = ControlStep(self.cfg, kernel_cache_dir=kernel_cache_dir,
                                   energy_every=max(1, round(self.rate_hz / 100)),
                                   deferred_energy=True)  # refreshed after the command is sent
        self.encoder = Encoder(F.Node.CONTROLLER)
        self.decoder = Decoder()  # the frames that do not come every cycle
        self.cycle_decoder = CD.CycleDecoder()  # compiled: TIP_SENSOR, TIP_RATE, BASE_ENCODER, DRIVE_STATUS
        self._stream_of = self.cycle_decoder.stream_of
        self._values = self.cycle_decoder.values
        self._consumed = frozenset(F.consumed_ids(F.Node.CONTROLLER))
        self.drive = make_drive(self, clear_fault)  # native frames or CiA 402 (rig/drive_backend.py)
        self._drive_ids = self.drive.ids
        self._consumed = self._consumed | self._drive_ids
        self._cycle = 0  #: the SYNC cycle in progress
        self.timer = PeriodicTimer(self.period_ns, round(self.cfg.rig.spin_us * 1000))
        self._collect_ns = round(self.cfg.rig.collect_window * self.period_ns)
        self._lockstep = self.cfg.rig.lockstep
        self._stall_ns = round(LOCKSTEP_STALL_S * 1e9)
        self._peer_silent = False  #: lockstep: a whole stall limit passed without a reply
        self.lockstep_waits = 0  #: lockstep: cycles whose replies came after the collect window
        self._bad_bits = 0
        enable_s = ENABLE_TIMEOUT_S if duration_s is None else min(ENABLE_TIMEOUT_S, duration_s)
        self._enable_timeout_cycles = max(round(enable_s * self.rate_hz), ENABLE_MIN_CYCLES)
        cycles = (duration_s or 600.0) * self.rate_hz + self._enable_timeout_cycles + STOP_CYCLES
        self.stats = CycleStats(int(min(cycles, 10 * 60 * self.rate_hz)))
        self.counters = Counters()
        self.status = LiveStatus()
        self.fault: Event | None = None
        self.log_failure: str | None = None  #: why the log stopped during the run (LOG_FAILED)
        self._stop = threading.Event()
        self.realtime_report: list[str] = []
        rt = self.cfg.rig
        # entered when the loop starts, left when run() returns, however it ends
        self._realtime = RealtimeScope(RealtimeRequest(priority=rt.realtime_priority, cpu=rt.cpu,
                                                       lock_memory=rt.lock_memory),
                                       latency_us=rt.cpu_dma_latency_us)
        # cycle-counted timeouts never drop below the protocol's floor (PROTOCOL.md §7)
        period_s = 1.0 / self.rate_hz
        self._sensor_timeout = F.timeout_cycles(self.cfg.rig.sensor_timeout_cycles, period_s)
        self._status_timeout = F.timeout_cycles(F.STATUS_TIMEOUT_CYCLES, period_s)
        self._command_deadline_ns = round(F.COMMAND_DEADLINE * self.period_ns)
        self.late_commands = 0  #: FORCE_COMMANDs queued after COMMAND_DEADLINE·T
        self._enable_requests = self._disable_requests = 0  #: DRIVE_CONTROL requests sent
        self._heartbeat_every = max(1, round(F.HEARTBEAT_PERIOD_S * self.rate_hz))
        self._travel_limit = self.cfg.rig.travel_limit  # model length
        self._length_m = self.scale.length_m
        # latest decoded measurements (SI) and drive state
        self._w0 = self._phi0 = self._base = 0.0
        self._wt0 = math.nan
        self._drive_state = -1
        self._drive_fault = F.FaultCode.NONE
        self._drive_armed = False
        self._status_age = 0
        self._missing = 0
        self._sampling = False  # the sensor timeout starts counting after the first sample
        self._run_start_cycle = 0
        self._stop_left = STOP_CYCLES
        # duplicate responders: the payload last taken per cycle frame, this cycle's repeats
        self._taken: dict[F.FrameKind, bytes] = {}
        self._repeats = 0
        self._conflict = False
        self._duplicate_cycles = 0
        #: ``--excite`` (an ExcitationSpec): rig/excitation.py's command replaces the law's
        self.excitation = None if excitation is None else Excitation(self.cfg, excitation)
        #: live tuning (``--allow-tuning``): (gain, value, client) queued by the command's
        #: main thread, applied by the loop at its next cycle boundary (deque: no lock)
        self._tuning_requests: collections.deque = collections.deque()
        self.tuned: list[dict] = []  #: the changes applied: key, old, new, cycle, client

    # ------------------------------------------------------------------ events

    def _log_event(self, level: str, name: str, message: str) -> None:
        if self.log is not None:
            self.log.event(level, name, message)

    def _fail(self, code: F.FaultCode, message: str) -> None:
        if self.fault is None:
            self.fault = (self.event("error", code.name, message)
                          or Event((time.monotonic_ns() - self._t0_ns) / 1e9, "error", code.name, message))
        if self.status.phase < _STOPPING:
            self.status.phase = _STOPPING

    def stop(self) -> None:
        """Request a safe stop (zero force, disable); safe to call from any thread."""
        self._stop.set()

    def request_tuning(self, key: str, value: float, client: str = "") -> None:
        """Set ``control.c0``/``control.c1`` at the next cycle boundary (any thread; the
        bounds were checked by the live view: ``rig.tuning``)."""
        if key not in TUNABLE:
            raise ConfigError(f"{key}: not tunable live (tunable: {', '.join(TUNABLE)})")
        self._tuning_requests.append((key, value, client))

    def _apply_tuning(self, cycle: int) -> None:
        """Between two numba steps: the queued gains, each a ``TUNED`` log event that
        replay applies at the same cycle (the event log's rate limit is bypassed)."""
        while self._tuning_requests:
            key, value, client = self._tuning_requests.popleft()
            gain = TUNABLE[key]
            old = self.compute.law.gain(gain)
            self.compute.law.set_gains(**{gain: value})
            self.tuned.append({"key": key, "old": old, "new": value, "cycle": cycle, "client": client})
            self._log_event("info", "TUNED", tuned_message(key, old, value, cycle, client))

    # ------------------------------------------------------------------ bus I/O

    def _sent(self, msg: can.Message) -> None:
        if self.log is not None:
            self.log.frame("tx", msg)

    def _drain(self) -> None:
        """Take every frame queued before this cycle's SYNC goes out.

        They answer an earlier SYNC (a reply that missed its collect window, or
        traffic queued while the loop was starting): their values are the newest
        known, and reading them now keeps the queue short.  Whether a reply counts
        for a cycle is decided by its alive counter (:meth:`_dispatch`).
        """
        while (msg := self._receive(0.0)) is not None or 0 < self.rx_failing < 2:
            if msg is not None:
                self._dispatch(msg)

    def _collect(self, deadline_ns: int) -> tuple[int, int]:
        """Receive this cycle's frames, until all are in or the collect deadline passes.

        Returns which of them arrived (``_TIP | _BASE | _STATUS`` bits) and when the last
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
        busy = self.cfg.rig.busy_poll
        self._bad_bits = 0  #: cycle frame kinds that came unusable (set by _dispatch)
        while got != _ALL_FRAMES and not (stall and got | self._bad_bits == _ALL_FRAMES):
            remaining = end - time.monotonic_ns()
            if remaining <= 0:
                if not stall:  # stop waiting, but take what is already queued
                    got, last_rx = self._take_queued(got, last_rx)
                break
            msg = self._receive(0.0 if busy else remaining / 1e9)
            if msg is None:
                if self.rx_failing:
                    if self.rx_failing >= 2:
                        break
                    continue
                if busy:
                    continue
                break
            new = self._dispatch(msg)
            if new & (_TIP | _BASE):
                last_rx = time.monotonic_ns()
            got |= new
        if stall:
            if got | self._bad_bits == 0:
                self._peer_silent = True
            elif time.monotonic_ns() > until:
                self.lockstep_waits += 1
        elif got == _ALL_FRAMES:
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
            if got == _ALL_FRAMES:
                break
            msg = self._receive(0.0)
            if msg is None:
                break
            new = self._dispatch(msg)
            if new & (_TIP | _BASE):
                last_rx = time.monotonic_ns()
            got |= new
        return got, last_rx

    def _dispatch(self, msg: can.Message) -> int:
        """Decode one frame and take its values; return which cycle frames it was."""
        counters = self.counters
        if msg.is_error_frame:
            counters.frames_bad += 1
            self.event("warning", "ERROR_FRAME", f"bus error frame 0x{msg.arbitration_id:X}")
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
        if can_id in self._drive_ids:  # the backend's own frames (CiA 402: PDOs, EMCY, heartbeat)
            return self._drive_frame(can_id, data, msg.timestamp)
        stream = self._stream_of.get(can_id)
        if stream is not None:
            return self._cycle_frame(stream, data)
        kind, values, status = self.decoder.decode(can_id, data)
        if kind is _ESTOP:  # acted on by ID alone, whatever the payload (PROTOCOL.md §4)
            self._fail(F.FaultCode.EMERGENCY_STOP, "e-stop frame received")
            return 0
        if status not in USABLE:
            counters.frames_bad += 1
            return 0
        counters.frames_ok += 1
        if kind is _EMCY:
            self.event("warning", "EMCY", f"node 0x{can_id & 0xF:X}: {values[0].name} "
                       f"({values[1].name.lower()}, detail {values[2]})")
        return 0

    def _cycle_frame(self, stream: int, data) -> int:
        """A TIP_SENSOR, TIP_RATE, BASE_ENCODER or DRIVE_STATUS frame (compiled decode);
        return which cycle frame it completes."""
        code = self.cycle_decoder.decode(stream, data)
        counters = self.counters
        kind = _STREAM_KIND[stream]
        if not _USABLE_CODE[code & 0x7]:
            counters.frames_bad += 1
            self._bad_bits |= _CYCLE_BITS[stream]
            if code & 0x7 == _REPEATED_CODE and kind in self._taken:
                self._repeated(kind, data)
            return 0
        counters.frames_ok += 1
        values = self._values
        if kind is _TIP_RATE:
            self._wt0 = values.item(_V_WT0)
            return 0
        # A SYNC reply's alive counter is its cycle mod 16 (PROTOCOL.md §4, SYNC): a late
        # reply to an earlier SYNC updates the values but does not complete this cycle.
        current = (code >> 3) & 0xF == self._cycle & 0xF
        self._taken[kind] = data
        if kind is _TIP_SENSOR:
            self._w0, self._phi0 = values.item(_V_W0), values.item(_V_PHI0)
            if code & 0x80:
                self._saturated(kind)
            return _TIP if current else 0
        if kind is _BASE_ENCODER:
            self._base = values.item(_V_BASE)
            if code & 0x80:
                self._saturated(kind)
            return _BASE if current else 0
        self._drive_state = _DRIVE_STATES[int(values.item(_V_STATE))]
        self._drive_fault = _FAULTS[int(values.item(_V_FAULT))]
        self._drive_armed = values.item(_V_ARMED) != 0.0
        return _STATUS if current else 0

    def _drive_frame(self, can_id: int, data, timestamp: float) -> int:
        drive = self.drive
        got = drive.dispatch(can_id, data, timestamp)
        self._drive_state, self._drive_fault, self._drive_armed = drive.state, drive.fault, drive.armed
        if got:
            self.counters.frames_ok += 1
            self._base = drive.base_m
        return got

    def _saturated(self, kind: F.FrameKind) -> None:
        """A sensor at its range (a ``_saturated`` flag): a travel-limit event (PROTOCOL.md §8)."""
        frame = F.TIP_SENSOR if kind is _TIP_SENSOR else F.BASE_ENCODER
        names = [sig.name for sig in frame.signals if sig.rule == "flag"]
        flags = [name for name, slot in zip(names, (_V_FLAG_A, _V_FLAG_B)) if self._values[slot]]
        self._fail(F.FaultCode.TRAVEL_LIMIT, f"{kind.name}: {', '.join(flags)} (sensor at its range)")

    def _repeated(self, kind: F.FrameKind, data: bytes) -> None:
        """A cycle frame with the counter of the one already taken: a second sender?"""
        self.counters.duplicates += 1
        self._repeats += 1
        if data != self._taken[kind]:
            self.counters.conflicts += 1
            if not self._conflict:
                self._conflict = True
                self.event("warning", "DUPLICATE_FRAMES",
                           f"two different {kind.name} frames for one cycle: a second "
                           f"{kind.name.lower()} sender on the bus?")

    # ------------------------------------------------------------------ the loop

    def run(self) -> dict:
        """Run until the duration ends, :meth:`stop` is called or a fault; return the summary.

        Never raises for what happens inside the loop: an exception is an ``INTERNAL``
        fault, and the drive is sent zero force and DISABLE before this returns.
        """
        try:
            self._start()
            while self.status.phase is not _DONE and self._cycle_once():
                pass
        except RealtimeRefusedError:
            raise  # rig.require_realtime: no cycle ran, nothing to make safe; the CLI says why
        except Exception as exc:  # noqa: BLE001 - the guard of the loop thread
            self._internal_error(exc)
        finally:
            self._realtime.exit()  # the caller's scheduling, affinity, memory lock, heap as before
        self.drive.finish()
        try:
            self.eventlog.flush()
        except Exception:  # noqa: BLE001 - a failed log: the tallies are in memory all the same
            pass
        return self.summary()

    def _start(self) -> None:
        rt = self.cfg.rig
        if rt.require_realtime:
            self._realtime.check_granted()  # before the drive is touched
        try:
            lines = self.drive.start()  # before the heap freeze: SDO configuration may block
        except ProtocolError as exc:  # the drive did not take its configuration: no cycle runs
            self._fail(F.FaultCode.DRIVE_FAULT, f"drive start-up failed: {exc}")
            self.status.phase = _DONE
            return
        if lines:
            self.event("info", "DRIVE", "; ".join(lines))
        self.realtime_report = self._realtime.enter()  # heap frozen, then the thread's settings
        self._t0_ns = self.timer.start()
        # one event: the event log keeps only the first of a name within a second
        self.event("info", "REALTIME", "; ".join(self.realtime_report))

    def _cycle_once(self) -> bool:
        """One cycle; False once the run is DONE."""
        deadline, late_ns = self.timer.wait()
        cycle = self._cycle + 1
        if self._tuning_requests:
            self._apply_tuning(cycle)
        self._drain()  # before SYNC: whatever is queued answers an earlier one
        self._cycle = cycle
        self.drive.sync(cycle)  # CiA 402: CANopen SYNC first, so the plant steps before the tip samples
        if self.drive.state is _FAULT:
            self._drive_state, self._drive_fault = _FAULT, self.drive.fault  # heartbeat lost
        self._send(F.SYNC.can_id, self.encoder.encode_sync(cycle, self.period_us))
        if cycle % self._heartbeat_every == 1:
            self.drive.heartbeat()  # native: beamrig's 3 bytes; CiA 402: CiA 301's 1 byte
        got, last_rx = self._collect(deadline)
        t_compute = time.monotonic_ns()
        compute = self.compute
        was_running = self.status.phase is _RUNNING
        excite = self.excitation
        compute(self._w0, self._phi0, self._base, self._wt0, was_running and excite is None)
        if excite is not None and was_running:  # an identification run: the law is off
            compute.override(excite(cycle - self._run_start_cycle - 1, self._base))
        self._supervise(got)
        phase = self.status.phase
        if was_running and phase is not _RUNNING:  # a fault raised above zeroes this very command
            compute.law.reset()
            compute.override(0.0)
        t_computed = time.monotonic_ns()
        self.drive.command(compute.u_n, cycle)
        t_sent = time.monotonic_ns()
        compute.update_energy()  # V̂ is for people, not for the law: after the command
        if t_sent - deadline > self._command_deadline_ns:
            self.late_commands += 1
        self._transition(phase, cycle)
        self._record(deadline, late_ns, got, last_rx, phase, t_compute, t_computed, t_sent)
        return self.status.phase is not _DONE

    def _supervise(self, got: int) -> None:
        """Count this cycle's frames and check every safety condition (faults → STOPPING)."""
        counters = self.counters
        fresh = got & (_TIP | _BASE) == _TIP | _BASE
        if fresh:
            self._missing = 0
            self._sampling = True
        else:
            self._missing += 1
            counters.sensor_misses += 1
        if got != _ALL_FRAMES:
            counters.frames_lost += (not got & _TIP) + (not got & _BASE) + (not got & _STATUS)
        self._status_age = 0 if got & _STATUS else self._status_age + 1
        if self._repeats or self._duplicate_cycles:
            self._duplicates()
        phase = self.status.phase
        if phase > _RUNNING:
            return
        if self._rx_failures and (failure := self.bus_failure(
                self._sampling and self._missing >= self._sensor_timeout)):
            self._fail(F.FaultCode.INTERNAL, failure)  # the cause of a sensor timeout, if both
        elif self._sampling and self._missing >= self._sensor_timeout:
            self._fail(F.FaultCode.SENSOR_TIMEOUT,
                       f"no valid tip-sensor and encoder frames for {self._missing} cycles")
        elif not self.compute.finite:
            self._fail(F.FaultCode.NON_FINITE_STATE, "observer state is not finite")
        elif abs(self._base / self._length_m) > self._travel_limit:  # Scaling.length_from_si
            self._fail(F.FaultCode.TRAVEL_LIMIT,
                       f"base at {self._base:+.6f} m beyond the travel limit "
                       f"{self.scale.length_to_si(self.cfg.rig.travel_limit):.6f} m")
        elif self._drive_state is _FAULT:
            self._fail(F.FaultCode.DRIVE_FAULT, f"drive reports FAULT {self._drive_fault.name}"
                       + self.drive.fault_detail())
        elif self._status_age >= self._status_timeout and phase is _RUNNING:
            self._fail(F.FaultCode.DRIVE_FAULT, f"no drive status for {self._status_age} cycles")
        elif self._duplicate_cycles >= DUPLICATE_NODE_CYCLES:
            self._fail(F.FaultCode.DUPLICATE_NODE,
                       f"repeated or conflicting sensor/drive frames in {self._duplicate_cycles} "
                       f"cycles in a row ({self.counters.conflicts} conflicting): a second node "
                       "answers SYNC")
        elif self._stop.is_set():
            self.event("info", "STOP", "stop requested")
            self.status.phase = _STOPPING

    def _duplicates(self) -> None:
        """Track cycles with a repeated cycle frame; warn on a burst (fault: _supervise)."""
        if self._repeats:
            self._duplicate_cycles += 1
            if self._duplicate_cycles == DUPLICATE_WARN_CYCLES:
                self.event("warning", "DUPLICATE_FRAMES",
                           f"repeated sensor/drive frames in {DUPLICATE_WARN_CYCLES} cycles in a row "
                           f"({self.counters.duplicates} so far)")
        else:
            self._duplicate_cycles = 0
        self._repeats = 0
        self._conflict = False

    def _transition(self, phase: Phase, cycle: int) -> None:
        """The drive's enable and disable handshakes, and the end of the run."""
        status = self.status
        if phase is _ARMING:
            if self._drive_state is _ENABLED:
                status.phase = _RUNNING
                self._run_start_cycle = cycle
                self.event("info", "ENABLED", f"drive enabled at cycle {cycle}")
            elif self._enable_requests >= F.CONTROL_RETRY_CYCLES:
                self._fail(F.FaultCode.ENABLE_REJECTED,
                           f"drive did not confirm ENABLE after {self._enable_requests} requests "
                           f"(state {self._drive_state.name})")
            elif self._sampling and self._missing == 0 and self._drive_armed:
                self.drive.request(F.DriveRequest.ENABLE)
                self._enable_requests += 1
            if cycle > self._enable_timeout_cycles and status.phase is _ARMING:
                self._fail(F.FaultCode.ENABLE_REJECTED,
                           f"drive not enabled within {self._enable_timeout_cycles / self.rate_hz:g} s "
                           f"(state {getattr(self._drive_state, 'name', 'unknown: no DRIVE_STATUS')}, "
                           f"samples {'yes' if self._sampling else 'none'})")
        elif phase is _RUNNING:
            if self.duration_s is not None and cycle - self._run_start_cycle >= self.duration_s * self.rate_hz:
                self.event("info", "DONE", f"duration {self.duration_s:g} s reached")
                status.phase = _STOPPING
        elif phase is _STOPPING:
            enabled = self._drive_state is _ENABLED
            if enabled and self._disable_requests < F.CONTROL_RETRY_CYCLES:
                self.drive.request(F.DriveRequest.DISABLE)
                self._disable_requests += 1
            elif enabled and self._disable_requests == F.CONTROL_RETRY_CYCLES:
                self._disable_requests += 1  # reported once; zero force goes on, the drive's watchdog ends it
                self.event("error", "DISABLE_UNCONFIRMED",
                           f"drive still ENABLED after {F.CONTROL_RETRY_CYCLES} DISABLE requests")
            self._stop_left -= 1
            if self._stop_left <= 0 or (not enabled and self._stop_left < STOP_CYCLES - 2):
                status.phase = _DONE

    def _record(self, deadline: int, late_ns: int, got: int, last_rx: int, phase: Phase,
                t_compute: int, t_computed: int, t_sent: int) -> None:
        """Timing statistics, the status line and the ``/step`` record of this cycle."""
        compute, counters, status, s = self.compute, self.counters, self.status, self.scale
        fresh = got & (_TIP | _BASE) == _TIP | _BASE
        compute_us = (t_computed - t_compute) / 1e3
        latency_us = (t_sent - last_rx) / 1e3 if fresh else math.nan
        overrun = t_sent - deadline > self.period_ns
        self.stats.record(late_ns / 1e3, latency_us, compute_us, overrun)
        status.cycle, status.u_n, status.v_hat = self._cycle, compute.u_n, compute.v_hat
        status.frames_lost = counters.frames_lost
        log = self.log
        if log is not None:
            if log.failure is not None and self.log_failure is None:
                self._log_failed(log.failure)
            log.step_record(StepRecord(
                     cycle=self._cycle, t=(deadline - self._t0_ns) / 1e9,
                     w0_m=self._w0, phi0_rad=self._phi0, base_w_m=self._base, wt0_mps=self._wt0,
                     w0=s.length_from_si(self._w0), phi0=self._phi0,
                     base_w=s.length_from_si(self._base),
                     tip_velocity=compute.observer.tip_velocity_measured,
                     tip_status=0 if got & _TIP else 1, encoder_status=0 if got & _BASE else 1,
                     drive_status=max(self._drive_state, 0), phase=phase, u=compute.u, u_n=compute.u_n,
                     saturated=bool(compute.flags & PassivityLaw.SATURATED),
                     slew_limited=bool(compute.flags & PassivityLaw.SLEW_LIMITED),
                     w_hat_1=compute.position, w_hat_t_1=compute.velocity, v_hat=compute.v_hat,
                     lateness_us=late_ns / 1e3, latency_us=latency_us, compute_us=compute_us,
                     frames_ok=counters.frames_ok, frames_lost=counters.frames_lost,
                     frames_bad=counters.frames_bad, overrun=overrun), deadline)
            log.shape(compute.observer.shape)

    def _log_failed(self, cause: str) -> None:
        """The log writer stopped (a write error, killed): the loop goes on, unlogged.

        Not a fault: the drive is as safe as before; the verdict (rig/verdict.py) and the
        summary's ``log_failure`` say the record is incomplete."""
        self.log_failure = cause
        self.event("error", "LOG_FAILED", f"{cause}; the run goes on without its log")

    def _internal_error(self, exc: Exception) -> None:
        """The loop thread's guard: make the drive safe, then record the cause."""
        for round_ in range(_SAFE_STOP_ROUNDS):  # each send may fail on its own
            self.drive.safe_stop(self._cycle)  # zero force and disable, each send on its own
            if round_ + 1 < _SAFE_STOP_ROUNDS:
                time.sleep(self.period_ns / 1e9)
        message = f"loop stopped by {type(exc).__name__}: {exc}"
        try:
            self._fail(F.FaultCode.INTERNAL, message)
        except Exception:  # noqa: BLE001 - the log itself may be what failed
            self.log = None
            self._fail(F.FaultCode.INTERNAL, message)
        self.status.phase = _DONE

    def summary(self) -> dict:
        checkers = [*self.decoder.checkers.values(), *self.cycle_decoder.checkers.values()]
        out = {
            "rate_hz": self.rate_hz,
            "observer_kind": self.compute.kind,
            "cycles": self.stats.count,
            "running_cycles": self._cycle - self._run_start_cycle if self._run_start_cycle else 0,
            "missed_cycles": self.timer.skipped,
            "missed_cycle_fraction": self.timer.skipped / max(1, self.stats.count + self.timer.skipped),
            "overruns": self.stats.overruns,
            "frames_ok": self.counters.frames_ok,
            "frames_lost": self.counters.frames_lost,
            "frames_bad": self.counters.frames_bad,
            "sensor_misses": self.counters.sensor_misses,
            "duplicate_frames": self.counters.duplicates,
            "late_commands": self.late_commands,
            "lockstep": self._lockstep,
            "lockstep_waits": self.lockstep_waits,
            "send_errors": self.send_errors,
            "receive_errors": self.receive_errors,
            "e2e_lost": sum(c.lost for c in checkers),
            "e2e_repeated": sum(c.repeated for c in checkers),
            "fault": None if self.fault is None else self.fault.name,
            "fault_message": None if self.fault is None else self.fault.message,
            "log_failure": self.log_failure,
            "final_v_hat": self.status.v_hat,
            "event_counts": self.eventlog.counts(),
            "realtime": self.realtime_report,
            "tuned": list(self.tuned),
        }
        out.update(self.stats.summary())
        out.update(self.drive.summary())
        return out


def open_controller_log(path, rig_cfg: Config, bus_spec: str, *, excitation=None, **options):
    """The MCAP log of a live run: the rig config (the rate and Δt the loop ran at),
    the observer grid for ``/observer/shape`` and the run's metadata; ``options`` go to
    :class:`~beamrig.log.writer.LogWriter` (e.g. ``overwrite``)."""
    import numpy as np

    from ..log.writer import LogWriter
    from ..observer import observer_kind

    key = f"eps={rig_cfg.model.eps:.12g},nodes={rig_cfg.nodes},method={rig_cfg.observer.kernel_method}"
    return LogWriter(path, rig_cfg, shape_x=np.linspace(0.0, 1.0, rig_cfg.nodes),
                     metadata={"bus": bus_spec, "node": "controller", "kernel_cache_key": key,
                               "observer_kind": observer_kind(rig_cfg),
                               **(excitation.metadata() if excitation is not None else {})},
                     **options)
