"""What a thread of the rig was doing when one of its iterations came late (``rig.stall_record_ms``).

A loop thread that comes back from one iteration more than the threshold after the
previous one was either running all that time (its own work: a garbage collection, page
faults, a compile), waiting (a futex: the GIL held by another thread of the process, a
lock), or descheduled (the kernel ran something else: another process, or a thread of
higher priority).  :class:`StallRecorder` tells these apart from what the kernel counts
per thread — ``getrusage(RUSAGE_THREAD)``: CPU time, voluntary and involuntary context
switches, minor and major page faults —, the process's garbage collections, and which
other threads of the process ran meanwhile (their CPU clocks): a thread that held the GIL
while this one waited shows up with CPU time over the gap.

It costs a ``getrusage`` and one clock read per other thread at every :meth:`tick`
(≈ 1 µs each on this VM), so it is off unless asked for.  Records go into a bounded
list (no disk, no lock, nothing the loop thread waits on); :meth:`report` is read after
the run, and :meth:`close` gives the process its garbage-collector callbacks back.
docs/timing.md "The rig's own stalls" has what it found.
"""

from __future__ import annotations

import gc
import resource
import threading
import time
from dataclasses import asdict, dataclass, field

__all__ = ["Stall", "StallRecorder", "gc_collections"]

_MAX_RECORDS = 200  #: kept per thread: the first ones (a run that stalls this often says so anyway)
_gc = [0]
_active = [0]  #: started, not yet closed recorders: the gc callback is installed while any is


def _count_collections(phase: str, info: dict[str, int]) -> None:
    if phase == "start":
        _gc[0] += 1


def gc_collections() -> int:
    """Garbage collections in this process since the first recorder was made."""
    return _gc[0]


@dataclass(frozen=True)
class Stall:
    """One late iteration of a thread: the gap and what the kernel counted over it."""

    thread: str
    at_s: float  #: monotonic time at the end of the gap
    iteration: int
    gap_ms: float  #: since the previous iteration began
    cpu_ms: float  #: CPU time this thread used over the gap
    voluntary: int  #: context switches it asked for (a sleep, a receive, a futex: the GIL or a lock)
    involuntary: int  #: times the kernel took its CPU away (preempted)
    minor_faults: int
    major_faults: int
    collections: int  #: garbage collections of the process over the gap
    others_ms: dict[str, float] = field(default_factory=dict)  #: other threads' CPU time over the gap
    #: work items the thread counted over the gap (:attr:`StallRecorder.items`: the plant's
    #: frames handled), None for a thread that does not count: CPU time with nothing handled
    #: is time the machine charged to the thread, not work it did (docs/timing.md)
    items: int | None = None

    def cause(self) -> str:
        """The likely cause, from the counts (a reading aid: the numbers are in the record)."""
        if self.collections:
            return "garbage collection"
        if self.major_faults or self.minor_faults > 50:
            return "page faults"
        if self.cpu_ms > 0.5 * self.gap_ms:
            # a serving loop that handled nothing and never slept did not run its code that long
            if self.items == 0 and not self.voluntary:
                return "charged, no work done (the machine)"
            return "own work"
        busy = max(self.others_ms.items(), key=lambda kv: kv[1], default=("", 0.0))
        if busy[1] > 0.5 * self.gap_ms:
            return f"thread {busy[0]} ran (the GIL)"
        if self.involuntary:
            return "preempted"
        # no other thread of the process ran (so not the GIL), the thread did not run: it was
        # blocked in the kernel, or woken late (the machine's wake-up latency)
        return "blocked or woken late"

    def to_json(self) -> dict[str, object]:
        return {**asdict(self), "cause": self.cause()}


class StallRecorder:
    """Per thread: call :meth:`tick` at the start of each iteration, from that thread.

    An iteration is late when it starts more than ``threshold_ms`` after it was due: later
    than ``expected_ms`` (its period, or its poll timeout) plus the threshold after the
    previous one.  ``threshold_ms`` 0 makes a recorder that does nothing (one attribute
    test per tick).
    """

    def __init__(self, name: str, threshold_ms: float, expected_ms: float = 0.0,
                 counts_items: bool = False) -> None:
        self.name = name
        self.counts_items = counts_items  #: the thread adds to :attr:`items` (see Stall.items)
        self.enabled = threshold_ms > 0.0
        self._threshold_ns = round((threshold_ms + expected_ms) * 1e6)
        self.stalls: list[Stall] = []
        self.iterations = 0
        self.items = 0  #: the thread adds its work items here (e.g. frames handled) when it counts them
        self._last_items = 0
        self._last_ns = 0
        self._last: resource.struct_rusage | None = None
        self._last_gc = 0
        self._others: list[tuple[str, int, int]] = []  #: (name, cpu clock id, last CPU ns)
        self._started = False

    def start(self) -> None:
        """From the recorded thread, before its first iteration: the other threads it watches
        are the process's threads alive now (a thread started later is not watched)."""
        if not self.enabled:
            return
        if not self._started:  # the process's gc callbacks as they were once the last one closes
            self._started = True
            _active[0] += 1
            if _count_collections not in gc.callbacks:
                gc.callbacks.append(_count_collections)
        me = threading.get_ident()
        self._others = []
        for thread in threading.enumerate():
            if thread.ident is None or thread.ident == me:
                continue
            try:
                clock = time.pthread_getcpuclockid(thread.ident)
                self._others.append((thread.name, clock, time.clock_gettime_ns(clock)))
            except (OSError, AttributeError):
                continue  # gone, or a platform without per-thread clocks
        self._last_ns = time.monotonic_ns()
        self._last = resource.getrusage(resource.RUSAGE_THREAD)
        self._last_gc = _gc[0]

    def watch(self, thread: threading.Thread) -> None:
        """Also watch ``thread`` (started after :meth:`start`)."""
        if self.enabled and thread.ident is not None:
            clock = time.pthread_getcpuclockid(thread.ident)
            self._others.append((thread.name, clock, time.clock_gettime_ns(clock)))

    def tick(self) -> None:
        if not self.enabled:
            return
        now = time.monotonic_ns()
        usage = resource.getrusage(resource.RUSAGE_THREAD)
        last = self._last
        gap = now - self._last_ns
        others = self._others
        if gap > self._threshold_ns and last is not None and len(self.stalls) < _MAX_RECORDS:
            spent = {}
            for k, (name, clock, before) in enumerate(others):
                try:
                    cpu = time.clock_gettime_ns(clock)
                except OSError:
                    continue
                spent[name] = round((cpu - before) / 1e6, 3)
                others[k] = (name, clock, cpu)
            self.stalls.append(Stall(
                self.name, now / 1e9, self.iterations, round(gap / 1e6, 3),
                round((usage.ru_utime + usage.ru_stime - last.ru_utime - last.ru_stime) * 1e3, 3),
                usage.ru_nvcsw - last.ru_nvcsw, usage.ru_nivcsw - last.ru_nivcsw,
                usage.ru_minflt - last.ru_minflt, usage.ru_majflt - last.ru_majflt,
                _gc[0] - self._last_gc, spent,
                self.items - self._last_items if self.counts_items else None))
        else:
            for k, (name, clock, _) in enumerate(others):
                try:
                    others[k] = (name, clock, time.clock_gettime_ns(clock))
                except OSError:
                    continue
        self.iterations += 1
        self._last_items = self.items
        self._last_ns = now
        self._last = usage
        self._last_gc = _gc[0]

    def close(self) -> None:
        """After the last :meth:`tick` (idempotent): the records stay, the gc callback goes with
        the last open recorder."""
        if self._started:
            self._started = False
            _active[0] -= 1
            if _active[0] == 0 and _count_collections in gc.callbacks:
                gc.callbacks.remove(_count_collections)

    def report(self) -> list[dict[str, object]]:
        return [stall.to_json() for stall in self.stalls]
