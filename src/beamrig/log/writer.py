"""MCAP logging off the real-time path: a writer process fed through a shared-memory ring.

Measured (``docs/timing.md``), ``mcap.Writer.add_message`` on the loop thread ruins 1 kHz
timing (a chunk close stalls 4–36 ms) and a writer *thread* still holds the GIL for
milliseconds.  So the loop thread only packs records (precompiled ``struct``) into a
slot of a shared-memory ring; every ``batch_period_s`` it publishes the slot with a
16-byte note (slot, bytes used, drop count) over a pipe and moves on to the next free
slot.  A separate process (``spawn``) owns the ``mcap.Writer``: it copies each
published slot out, frees it, writes the messages and flushes every
``flush_period_s``, so a SIGKILL of everything loses at most about one batch plus one flush period.

A writer that fails (a write error such as ENOSPC, or the process killed) is noticed
by the loop thread at its next hand-off (a ``poll`` of the pipe, every
``batch_period_s``): :attr:`LogWriter.failure` then names the cause, every later
record is dropped and counted, and :meth:`LogWriter.close` returns without raising, so
the run goes on and its summary survives.  The writer process itself never prints a
traceback: it tells the parent why it failed and leaves the file as a crash would
(``log recover`` reads it).

The hand-off never blocks: at most ``n_slots`` notes are ever in flight (far below
the socket buffer), and when no slot is free the record is dropped and counted
(:attr:`LogWriter.dropped`).  The writer process logs the count as ``/events`` and in
the final ``beamrig.close`` metadata.

Record framing inside a slot: the batch framing of :mod:`beamrig.log.sink`, which
writes the file.

Ordering assumption: the loop's stores into the slot happen before the ``send``
system call that publishes it, and the writer reads the slot only after receiving
that note; the writer frees a slot (``consumed`` counter, one aligned 8-byte store)
only after copying it out.
"""

from __future__ import annotations

import atexit
import contextlib
import json
import multiprocessing
import multiprocessing.connection
import os
import signal
import struct
import sys
import time
from collections.abc import Mapping
from dataclasses import dataclass
from multiprocessing import shared_memory
from multiprocessing.connection import Connection
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import OutputExistsError
from .metadata import config_dict
from .output import refuse_busy, refuse_existing
from .schema import (CDR_HEADER, FRAME_STRUCT, LEVEL_NAMES, LOG_LEVELS, STEP_NAMES, STEP_STRUCT,
                     TOPIC_ID, ShapeLayout, StepRecord, encode_log)
from .live_view import LiveAddress, open_sink
from .sink import RECORD_HEADER, LogSink, SinkSetup
_STEP_RECORD = struct.Struct(RECORD_HEADER.format + STEP_STRUCT.format[1:])
_FRAME_RECORD = struct.Struct(RECORD_HEADER.format + FRAME_STRUCT.format[1:])
#: Note loop → writer: slot index, bytes used, messages dropped so far.
_NOTE = struct.Struct("<IIQ")
_CLOSE = b"close"
_READY = b"ready"
_FAILED = b"failed:"  #: writer → loop: a write error, then its cause
_ENDED = b"ended:"  #: writer → loop: the log ended before close (the writer got SIGTERM)
_WRITER_NICENESS = 5
_RING_HEADER = 64  # bytes before the first slot; word 0 = slots consumed by the writer

_STEP_SIZE = STEP_STRUCT.size
_FRAME_SIZE = FRAME_STRUCT.size
_TOPIC_STEP = TOPIC_ID["/step"]
_TOPIC_SHAPE = TOPIC_ID["/observer/shape"]
_TOPIC_EVENTS = TOPIC_ID["/events"]
_FRAME_TOPIC = {"rx": TOPIC_ID["/can/rx"], "tx": TOPIC_ID["/can/tx"]}


class LogWriter:
    """Log a run to ``path`` (MCAP) from a real-time loop without ever blocking it.

    Parameters
    ----------
    path
        Output ``.mcap`` file; an existing file is refused
        (:class:`~beamrig.errors.OutputExistsError`) unless ``overwrite``.
    config
        The run's config (a ``Config`` or a mapping): written as the first ``/config``
        message, as the ``config.json`` attachment and as ``config`` metadata.
    shape_x
        Grid positions of the observer's ŵ vector, needed by :meth:`shape`.
    metadata
        Extra ``beamrig`` metadata (e.g. ``kernel_cache_key``, ``bus``).
    batch_period_s
        How often the loop thread publishes its batch (10–50 ms).
    flush_period_s
        How often the writer process flushes the file (100–250 ms).
    ring_bytes, slot_bytes
        Shared-memory ring size and slot (batch) size: the ring absorbs
        ``ring_bytes / bytes per second`` of writer stall before dropping.
    compression
        ``"zstd"``, ``"lz4"`` or ``"none"`` (chunk compression, in the writer process).
    start_timeout_s
        How long to wait for the writer process to have the file's head on disk.
    overwrite
        Replace an existing file at ``path`` (``--force``).
    live
        Also serve the records to Foxglove clients at this address, from the writer
        process (:mod:`beamrig.log.live_view`; decimated there, the file gets all).

    Notes
    -----
    The per-cycle methods (:meth:`step`, :meth:`frame`, :meth:`shape`, :meth:`event`)
    take ``t_ns``, a ``time.monotonic_ns()`` reading (default: now); the log time is
    that reading shifted to the wall clock of the start.  They are meant for one
    thread.  Use as a context manager; :meth:`close` is idempotent.
    """

    def __init__(self, path: str | Path, config: Any, *, shape_x: np.ndarray | None = None,
                 metadata: Mapping[str, str] | None = None, batch_period_s: float = 0.02,
                 flush_period_s: float = 0.1, ring_bytes: int = 8 << 20,
                 slot_bytes: int = 256 << 10, compression: str = "zstd",
                 start_timeout_s: float = 30.0, overwrite: bool = False,
                 live: LiveAddress | None = None) -> None:
        if not 0 < batch_period_s <= flush_period_s:
            raise ValueError("need 0 < batch_period_s <= flush_period_s")
        if compression not in ("zstd", "lz4", "none"):
            raise ValueError(f"compression must be zstd, lz4 or none, not {compression!r}")
        self.path = Path(path)
        refuse_existing(self.path, overwrite)  # here, before a process is spawned
        refuse_busy(self.path)  # another run's log, even with overwrite (the sink locks it)
        self._shape = None if shape_x is None else ShapeLayout(np.asarray(shape_x, float))
        self._n_slots = max(2, ring_bytes // slot_bytes)
        self._slot_bytes = slot_bytes
        self._period_ns = int(batch_period_s * 1e9)
        self._closed = False
        self._dead = False  # writer process gone: everything from now on is dropped
        self.failure: str | None = None  #: why the log stopped before close(), once noticed
        self.dropped = 0  #: messages dropped because the hand-off was full
        #: metadata records (name → {key: text}) the writer adds when the log is closed: what
        #: the run learnt after the file's head was written (the controller's beamrig.reference)
        self.close_metadata: dict[str, dict[str, str]] = {}
        self.logged = 0  #: messages accepted into the hand-off
        self._batch_count = 0

        start_wall_ns = time.time_ns()
        self._clock_offset_ns = start_wall_ns - time.monotonic_ns()
        self._shm = shared_memory.SharedMemory(
            create=True, size=_RING_HEADER + self._n_slots * slot_bytes)
        buf = self._shm.buf
        if buf is None:  # (typeshed: None once closed; a block just created is open)
            self._shm.unlink()
            raise OSError("the log's shared-memory ring closed as it was created")
        self._buf = buf
        self._words = self._buf[:_RING_HEADER].cast("Q")
        self._words[0] = 0
        self._published = 0
        self._slot_base = self._pos = self._end = 0
        self._batch_t0 = time.monotonic_ns()

        ctx = multiprocessing.get_context("spawn")
        self._conn, child_conn = ctx.Pipe(duplex=True)
        # the live view's operator requests (a stop from the screen), read by the command's
        # main thread (operator_requests), never by the loop
        self._operator: Connection | None
        operator_end: Connection | None
        self._operator, operator_end = (ctx.Pipe(duplex=False) if live is not None
                                        and live.operator is not None else (None, None))
        setup = SinkSetup(path=str(self.path), config_json=json.dumps(config_dict(config)),
                          start_time_ns=start_wall_ns, metadata=dict(metadata or {}),
                          compression=compression, overwrite=overwrite)
        ring = _Ring(self._shm.name, self._n_slots, slot_bytes, flush_period_s)
        self._process = ctx.Process(target=_writer_main, args=(setup, ring, child_conn, live, operator_end),
                                    name="beamrig-log-writer", daemon=True)
        # daemon: if close() is forgotten, exit terminates the writer, and SIGTERM
        # makes it finish the file rather than hang the interpreter's exit.
        try:
            self._process.start()
            child_conn.close()
            if operator_end is not None:
                operator_end.close()
            self._await_ready(start_timeout_s)
        except BaseException:
            self._abort()
            raise
        self._acquire_slot()
        atexit.register(self.close)  # a forgotten close() still finishes the file

    # -- the loop thread's API ---------------------------------------------------
    def step(self, t_ns: int | None = None, **fields: float) -> None:
        """Log one ``/step`` record; ``fields`` are exactly :data:`~beamrig.log.schema.STEP_NAMES`."""
        try:
            # the int and bool fields arrive as numbers too: StepRecord and the packing check them
            record = StepRecord(**fields)  # type: ignore[arg-type]
        except TypeError as exc:
            raise TypeError(f"step() needs exactly the fields {STEP_NAMES}; "
                            f"unknown: {sorted(set(fields) - set(STEP_NAMES))}, "
                            f"missing: {sorted(set(STEP_NAMES) - set(fields))}") from exc
        self.step_record(record, t_ns)

    def step_record(self, record: StepRecord, t_ns: int | None = None) -> None:
        """Log one ``/step`` record built as a :class:`~beamrig.log.schema.StepRecord`."""
        now = time.monotonic_ns() if t_ns is None else t_ns
        pos = self._reserve(_STEP_RECORD.size, now)
        if pos < 0:
            return
        try:
            _STEP_RECORD.pack_into(self._buf, pos, now + self._clock_offset_ns, _STEP_SIZE,
                                   _TOPIC_STEP, CDR_HEADER, *record)
        except struct.error as exc:
            self._unreserve(pos)
            raise TypeError(f"step(): bad field value: {exc}") from exc

    def frame(self, direction: str, msg: Any, t_ns: int | None = None) -> None:
        """Log a raw CAN frame (a ``can.Message``) on ``/can/rx`` or ``/can/tx``.

        ``header.stamp`` is the frame's own timestamp (the driver's clock), or the
        log time when it has none.  Payloads beyond 8 bytes are truncated.
        """
        topic = _FRAME_TOPIC[direction]
        now = time.monotonic_ns() if t_ns is None else t_ns
        pos = self._reserve(_FRAME_RECORD.size, now)
        if pos < 0:
            return
        log_time = now + self._clock_offset_ns
        stamp = msg.timestamp
        if stamp:
            sec = int(stamp)
            nsec = int((stamp - sec) * 1e9)
        else:
            sec, nsec = divmod(log_time, 1_000_000_000)
        _FRAME_RECORD.pack_into(self._buf, pos, log_time, _FRAME_SIZE, topic, CDR_HEADER,
                                sec, nsec, 1, b"", msg.arbitration_id, msg.is_remote_frame,
                                msg.is_extended_id, msg.is_error_frame, msg.dlc, msg.data)

    def shape(self, w_hat: np.ndarray, t_ns: int | None = None) -> None:
        """Log the observer's ŵ (float64, one value per node of ``shape_x``) on ``/observer/shape``."""
        layout = self._shape
        if layout is None:
            raise TypeError("shape() needs LogWriter(..., shape_x=grid)")
        data = w_hat.data  # (memoryview(w_hat): numpy's stubs make ndarray a Buffer from Python 3.12 only)
        if data.format != "d" or data.nbytes != 8 * layout.n:
            raise ValueError(f"w_hat must be {layout.n} contiguous float64 values")
        now = time.monotonic_ns() if t_ns is None else t_ns
        pos = self._reserve(RECORD_HEADER.size + layout.size, now)
        if pos < 0:
            return
        buf = self._buf
        RECORD_HEADER.pack_into(buf, pos, now + self._clock_offset_ns, layout.size, _TOPIC_SHAPE)
        pos += RECORD_HEADER.size
        buf[pos:pos + 12] = layout.prefix
        pos += 12
        buf[pos:pos + data.nbytes] = data.cast("B")
        pos += data.nbytes
        buf[pos:pos + len(layout.suffix)] = layout.suffix

    def event(self, level: str | int, name: str, message: str, t_ns: int | None = None) -> None:
        """Log a fault or rare event on ``/events`` (foxglove.Log; level name or 0–5)."""
        level_no = LOG_LEVELS[level] if isinstance(level, str) else int(level)
        if level_no not in LEVEL_NAMES:
            raise ValueError(f"unknown log level {level!r}")
        now = time.monotonic_ns() if t_ns is None else t_ns
        log_time = now + self._clock_offset_ns
        payload = encode_log(log_time, level_no, name, message)
        pos = self._reserve(RECORD_HEADER.size + len(payload), now)
        if pos < 0:
            return
        RECORD_HEADER.pack_into(self._buf, pos, log_time, len(payload), _TOPIC_EVENTS)
        start = pos + RECORD_HEADER.size
        self._buf[start:start + len(payload)] = payload

    def operator_requests(self) -> list[str]:
        """The live view's granted operator requests since the last call (``stop CLIENT``);
        for the command's main thread, never the loop's (a pipe read)."""
        out = []
        try:
            while self._operator is not None and self._operator.poll(0):
                out.append(self._operator.recv_bytes().decode(errors="replace"))
        except (OSError, EOFError):
            self._operator = None  # the writer is gone: its failure is reported elsewhere
        return out

    @property
    def writer_pid(self) -> int | None:
        """Process id of the writer process."""
        return self._process.pid

    @property
    def writer_alive(self) -> bool:
        """Whether the writer process is still running (a system call: not per cycle)."""
        return not self._dead and self._process.is_alive()

    # -- the ring ----------------------------------------------------------------
    def _reserve(self, size: int, now: int) -> int:
        """Offset for a record of ``size`` bytes in the current slot, or -1 (dropped)."""
        if now - self._batch_t0 >= self._period_ns or self._pos + size > self._end:
            self._handoff(now)
            if self._pos + size > self._end:
                self.dropped += 1
                return -1
        pos = self._pos
        self._pos = pos + size
        self._batch_count += 1
        self.logged += 1
        return pos

    def _unreserve(self, pos: int) -> None:
        self._pos = pos
        self._batch_count -= 1
        self.logged -= 1

    def _handoff(self, now: int) -> None:
        self._batch_t0 = now
        if self._pos > self._slot_base:  # publish a non-empty batch
            try:
                if self._dead or self._conn.poll(0):  # the writer only speaks when it stops
                    raise OSError(self._writer_stopped())
                self._conn.send_bytes(_NOTE.pack(self._published % self._n_slots,
                                                 self._pos - self._slot_base, self.dropped))
            except OSError as exc:  # the writer process is gone
                self._writer_gone(exc)
                self.dropped += self._batch_count
                self.logged -= self._batch_count
            self._published += 1
            self._slot_base = self._pos = self._end = 0
            self._batch_count = 0
        if self._end == 0:
            self._acquire_slot()

    def _acquire_slot(self) -> None:
        if self._dead or self._published - self._words[0] >= self._n_slots:
            return  # ring full: records are dropped until the writer frees a slot
        base = _RING_HEADER + (self._published % self._n_slots) * self._slot_bytes
        self._slot_base = self._pos = base
        self._end = base + self._slot_bytes

    def _writer_stopped(self) -> str:
        """Why the writer process stopped talking (it says why, or it died)."""
        if self.failure is not None:
            return self.failure
        try:
            reply = self._conn.recv_bytes()
        except (EOFError, OSError):
            return self._death()
        for prefix in (_FAILED, _ENDED):
            if reply.startswith(prefix):
                return reply[len(prefix):].decode(errors="replace")
        return f"unexpected reply from the log writer: {reply[:40]!r}"

    def _death(self) -> str:
        self._process.join(0.05)  # a killed child is reaped at once
        code = self._process.exitcode
        if code is None:
            return "log writer process stopped answering"
        if code < 0:
            return f"log writer process killed by {signal.Signals(-code).name}"
        return f"log writer process exited (exit code {code})"

    def _writer_gone(self, exc: OSError) -> None:
        self._dead = True
        if self.failure is None:
            self.failure = (str(exc) if exc.errno is None else self._death()) or self._death()

    # -- life cycle --------------------------------------------------------------
    def _await_ready(self, timeout_s: float) -> None:
        if not self._conn.poll(timeout_s):
            raise TimeoutError(f"log writer for {self.path} did not start within {timeout_s} s")
        try:
            reply = self._conn.recv_bytes()
        except EOFError:
            raise OSError(f"log writer for {self.path} exited at start "
                          f"(exit code {self._process.exitcode})") from None
        if reply.startswith(OutputExistsError.__name__.encode()):  # created meanwhile
            raise OutputExistsError(reply.decode(errors="replace").partition(": ")[2])
        if reply != _READY:
            raise OSError(f"cannot log to {self.path}: {reply.decode(errors='replace')}")

    def close(self, timeout_s: float = 60.0) -> None:
        """Publish the last batch, let the writer finish the file, and wait for it.

        A writer that failed during the run (:attr:`failure`) is not an error here:
        the run's records up to the failure are in the file and its summary says what
        was lost.  Raises :class:`OSError` only when the writer fails at the close itself.
        """
        if self._closed:
            return
        self._closed = True
        atexit.unregister(self.close)
        error = None
        try:
            self._handoff(time.monotonic_ns())
            if self.failure is None:
                self._conn.send_bytes(_CLOSE + struct.pack("<Q", self.dropped)
                                      + json.dumps(self.close_metadata).encode())
                self._process.join(timeout_s)
                if self._conn.poll(0):
                    reply = self._conn.recv_bytes()
                    if reply != _READY:
                        error = self._writer_message(reply)
                elif self._process.exitcode is None:
                    error = f"did not finish within {timeout_s:g} s"
        except (OSError, EOFError) as exc:
            error = str(exc) or self._death()
        finally:
            self._abort()
        if error is None and self.failure is None and self._process.exitcode:
            error = self._death()
        if error is not None:
            raise OSError(f"log writer for {self.path} failed: {error}")

    @staticmethod
    def _writer_message(reply: bytes) -> str:
        for prefix in (_FAILED, _ENDED):
            if reply.startswith(prefix):
                return reply[len(prefix):].decode(errors="replace")
        return reply.decode(errors="replace")

    def _abort(self) -> None:
        """Release the process, pipe and ring, whatever state they are in."""
        self._closed = True
        self._dead = True  # later calls on the loop thread drop and count, never crash
        self._slot_base = self._pos = self._end = 0
        if self._process.is_alive():
            self._process.terminate()
            self._process.join(5)
        self._conn.close()
        if self._operator is not None:
            self._operator.close()
            self._operator = None
        self._words.release()
        self._buf = memoryview(b"")  # no ring any more: the loop thread drops from now on
        self._shm.close()
        self._shm.unlink()

    def __enter__(self) -> "LogWriter":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


# ---------------------------------------------------------------- writer process --
@dataclass(frozen=True)
class _Ring:
    """The writer process's view of the hand-off (picklable: it crosses ``spawn``)."""

    shm_name: str
    n_slots: int
    slot_bytes: int
    flush_period_s: float


def _writer_main(setup: SinkSetup, ring: _Ring,
                 conn: multiprocessing.connection.Connection, live: LiveAddress | None = None,
                 operator: multiprocessing.connection.Connection | None = None) -> None:
    """Entry point of the writer process: own the MCAP sink (and live view) until told to close."""
    parent = multiprocessing.parent_process()
    if parent is None:
        raise RuntimeError("the log writer runs in a child process of the run")
    # Ctrl-C reaches the whole process group: the parent decides when the log ends.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    # Yield the CPU to the loop on a busy machine: the ring absorbs seconds of delay.
    os.nice(_WRITER_NICENESS)
    stop = []
    signal.signal(signal.SIGTERM, lambda *_: stop.append("SIGTERM"))
    try:
        sink = open_sink(setup, live, operator)
    except Exception as exc:  # report why the file could not be started, then exit
        conn.send_bytes(f"{type(exc).__name__}: {exc}".encode())
        return
    shm = shared_memory.SharedMemory(name=ring.shm_name)
    buf = shm.buf
    if buf is None:  # (typeshed: None once closed; a block just attached is open)
        raise OSError("the log's shared-memory ring closed as it was attached")
    words = buf[:_RING_HEADER].cast("Q")
    failed = False
    try:
        conn.send_bytes(_READY)
        reason = _consume(sink, ring, conn, buf, words, parent.sentinel, stop)
        sink.finish(reason)
        _tell(conn, _READY if reason == "closed" else _ENDED + f"log writer stopped: {reason}".encode())
    except Exception as exc:  # noqa: BLE001 - the parent reports it; no traceback here
        failed = True
        with contextlib.suppress(Exception):
            sink.abandon()  # what a crash leaves: ``log recover`` reads it
        _tell(conn, _FAILED + f"log write failed: {_cause(exc)}".encode())
    finally:
        words.release()
        shm.close()  # the parent unlinks it (or its resource tracker, if it died)
    if failed:
        sys.exit(1)


def _tell(conn: Connection, message: bytes) -> None:
    try:
        conn.send_bytes(message)
    except OSError:
        pass  # parent gone: nobody to tell


def _cause(exc: BaseException) -> str:
    """An exception as a person reads it: ``No space left on device``, not a traceback."""
    if isinstance(exc, OSError) and exc.strerror:
        return exc.strerror + (f" ({exc.filename})" if exc.filename else "")
    return f"{type(exc).__name__}: {exc}"


def _consume(sink: LogSink, ring: _Ring, conn: Connection, buf: memoryview, words: memoryview,
             parent_sentinel: int, stop: list[str]) -> str:
    """Write published slots into ``sink`` until the log ends; returns why it ended."""
    period = ring.flush_period_s
    next_flush = time.monotonic() + period
    while True:
        ready = multiprocessing.connection.wait(
            [conn, parent_sentinel], max(0.0, next_flush - time.monotonic()))
        ended = _drain(sink, ring, conn, buf, words)
        if ended:
            return ended
        if stop:
            return f"writer process got {stop[0]}"
        if parent_sentinel in ready:
            return "parent exited without closing the log"
        if time.monotonic() >= next_flush:
            sink.flush()
            next_flush = time.monotonic() + period


def _drain(sink: LogSink, ring: _Ring, conn: Connection, buf: memoryview, words: memoryview) -> str | None:
    """Write every published slot; returns why the log ends, if a note says so."""
    while conn.poll(0):
        try:
            note = conn.recv_bytes()
        except EOFError:
            return "parent exited without closing the log"
        if note.startswith(_CLOSE):
            sink.note_dropped(struct.unpack_from("<Q", note, len(_CLOSE))[0], force=True)
            extra = note[len(_CLOSE) + 8:]
            if extra:  # the parent's close_metadata: name → {key: text}
                sink.closing.update({str(n): {str(k): str(v) for k, v in values.items()}
                                     for n, values in json.loads(extra).items()})
            return "closed"
        slot, used, dropped = _NOTE.unpack(note)
        start = _RING_HEADER + slot * ring.slot_bytes
        batch = bytes(buf[start:start + used])
        words[0] += 1  # free the slot before the slow part
        sink.write_batch(batch)
        sink.note_dropped(dropped)
    return None
