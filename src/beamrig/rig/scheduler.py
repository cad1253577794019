"""Fixed-rate timing: absolute deadlines on the monotonic clock, sleep-then-spin.

Measured on this kind of machine (``docs/timing.md``):
``time.sleep`` alone wakes 78 µs late at the median and up to milliseconds at
the tail; sleeping until ~300 µs before the deadline and spinning the rest gives
sub-µs median lateness.  Deadlines are absolute (``next += period``), so errors
never accumulate; a cycle whose deadline has already passed by a whole period is
skipped and counted, never bursted (ros2_control's policy).
"""

from __future__ import annotations

import ctypes
import ctypes.util
import gc
import os
import sys
import time
from dataclasses import dataclass

from ..errors import RealtimeRefusedError

__all__ = ["CpuLatencyHold", "PeriodicTimer", "RealtimeRequest", "RealtimeScope", "SettingOutcome",
           "apply_realtime", "freeze_heap"]

_PR_SET_TIMERSLACK, _PR_GET_TIMERSLACK = 29, 30
_MCL_CURRENT, _MCL_FUTURE = 1, 2


class PeriodicTimer:
    """Wake at t0 + k·period for k = 1, 2, …; spin the last ``spin_ns`` before each.

    Parameters
    ----------
    period_ns : int
        Cycle period.
    spin_ns : int
        Busy-wait window before each deadline (0: sleep only).
    """

    def __init__(self, period_ns: int, spin_ns: int = 300_000) -> None:
        if period_ns <= 0:
            raise ValueError("period must be positive")
        self.period_ns = int(period_ns)
        self.spin_ns = int(min(spin_ns, period_ns))
        self.deadline_ns = 0
        self.skipped = 0  #: cycles skipped because their deadline had passed

    def start(self, now_ns: int | None = None) -> int:
        """Arm the timer; the first deadline is one period from now. Returns t0."""
        t0 = time.monotonic_ns() if now_ns is None else now_ns
        self.deadline_ns = t0 + self.period_ns
        return t0

    def wait(self) -> tuple[int, int]:
        """Block until the next deadline; return (deadline_ns, lateness_ns).

        If the deadline has already passed by at least one period, the missed
        deadlines are skipped (counted in :attr:`skipped`) and the timer waits
        for the next one still ahead, so the loop never runs a burst of cycles.
        """
        now = time.monotonic_ns()
        late = now - self.deadline_ns
        if late >= self.period_ns:
            # deadlines D, D+P, …, D+kP (k = late // P) are all behind us: skip them
            missed = late // self.period_ns + 1
            self.skipped += missed
            self.deadline_ns += missed * self.period_ns
        deadline = self.deadline_ns
        sleep_ns = deadline - self.spin_ns - time.monotonic_ns()
        if sleep_ns > 0:
            time.sleep(sleep_ns / 1e9)
        # spin on the float clock: a float comes from the free list, where each int of
        # monotonic_ns() is a heap allocation (≈ 3000 per 300 µs spin, measured); its
        # rounding (< 1 ns at today's uptimes) is made up on the ns clock below
        until = deadline / 1e9
        while time.monotonic() < until:
            pass
        while (now := time.monotonic_ns()) < deadline:
            pass
        self.deadline_ns = deadline + self.period_ns
        return deadline, now - deadline


@dataclass(frozen=True)
class RealtimeRequest:
    """Optional real-time settings; each is applied only if asked and permitted."""

    priority: int | None = None  #: SCHED_FIFO priority (1–99) for the calling thread
    cpu: int | None = None  #: pin the calling thread to this CPU
    lock_memory: bool = False  #: mlockall(MCL_CURRENT | MCL_FUTURE)
    timer_slack_ns: int | None = 1  #: prctl(PR_SET_TIMERSLACK); default slack is 50 µs


@dataclass(frozen=True)
class SettingOutcome:
    """One requested real-time setting: applied, or refused and why."""

    name: str  #: e.g. ``SCHED_FIFO 80``
    applied: bool
    reason: str = ""  #: the OS's refusal (strerror), empty when applied

    @property
    def line(self) -> str:
        return f"{self.name}: " + ("set" if self.applied else f"refused ({self.reason})")


def _libc() -> ctypes.CDLL:
    return ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)


def _apply(request: RealtimeRequest, libc: ctypes.CDLL) -> list[SettingOutcome]:
    outcomes = []
    if request.timer_slack_ns is not None:
        ok = libc.prctl(_PR_SET_TIMERSLACK, ctypes.c_ulong(request.timer_slack_ns), 0, 0, 0) == 0
        outcomes.append(SettingOutcome(f"timer slack {request.timer_slack_ns} ns", ok,
                                       "" if ok else os.strerror(ctypes.get_errno())))
    if request.cpu is not None:
        try:
            os.sched_setaffinity(0, {request.cpu})
            outcomes.append(SettingOutcome(f"CPU affinity {request.cpu}", True))
        except OSError as exc:
            outcomes.append(SettingOutcome(f"CPU affinity {request.cpu}", False, exc.strerror or str(exc)))
    if request.priority is not None:
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(request.priority))
            outcomes.append(SettingOutcome(f"SCHED_FIFO {request.priority}", True))
        except OSError as exc:
            outcomes.append(SettingOutcome(f"SCHED_FIFO {request.priority}", False, exc.strerror or str(exc)))
    if request.lock_memory:
        ok = libc.mlockall(_MCL_CURRENT | _MCL_FUTURE) == 0
        outcomes.append(SettingOutcome("mlockall", ok, "" if ok else os.strerror(ctypes.get_errno())))
    return outcomes


def apply_realtime(request: RealtimeRequest) -> list[str]:
    """Apply what ``request`` asks for to the calling thread; return one line per setting.

    Nothing here raises: an unavailable or refused setting is reported
    (e.g. ``SCHED_FIFO 80: refused (Operation not permitted)``) and the loop
    runs without it.  Nothing is undone either: a run uses :class:`RealtimeScope`.
    """
    return [outcome.line for outcome in _apply(request, _libc())]


def _locked_kib() -> int:
    """This process's locked memory (``VmLck``), 0 when unknown."""
    try:
        with open("/proc/self/status", encoding="ascii") as status:
            for line in status:
                if line.startswith("VmLck:"):
                    return int(line.split()[1])
    except (OSError, ValueError, IndexError):
        pass
    return 0


@dataclass(frozen=True)
class _ThreadState:
    """What a run may change in its process, taken before it does."""

    policy: int
    priority: int
    affinity: frozenset[int]
    timer_slack_ns: int  #: -1: could not be read
    memory_locked: bool
    heap_frozen: bool

    @classmethod
    def now(cls, libc: ctypes.CDLL) -> "_ThreadState":
        return cls(os.sched_getscheduler(0), os.sched_getparam(0).sched_priority,
                   frozenset(os.sched_getaffinity(0)), libc.prctl(_PR_GET_TIMERSLACK, 0, 0, 0, 0),
                   _locked_kib() > 0, gc.get_freeze_count() > 0)


class RealtimeScope:
    """A run's real-time settings, applied on entry and undone on exit (idempotent).

    Entering freezes the heap (:func:`freeze_heap`, optional), applies ``request`` to the
    calling thread and opens the PM QoS request (:class:`CpuLatencyHold`); leaving
    withdraws the request, and puts the thread's scheduling policy and priority, its CPU
    affinity and timer slack, the process's memory lock and the garbage collector's frozen
    generation back as they were.  Without it a controller run from Python (a notebook, a
    test, the bench) left its caller at SCHED_FIFO pinned to one CPU: a later
    ``numpy.linalg.solve`` waited 25 minutes on an OpenBLAS worker that inherited the
    priority on the same CPU.

    Parameters
    ----------
    request : RealtimeRequest
        The settings to apply.
    latency_us : int or None
        PM QoS bound to hold while entered (None: leave the idle states alone).
    freeze : bool
        Freeze the heap on entry (undone on exit when nothing was frozen before).
    """

    def __init__(self, request: RealtimeRequest, latency_us: int | None = None, freeze: bool = True) -> None:
        self.request = request
        self.freeze = freeze
        self._hold = None if latency_us is None else CpuLatencyHold(latency_us)
        self._before: _ThreadState | None = None
        self.outcomes: tuple[SettingOutcome, ...] = ()

    @property
    def report(self) -> list[str]:
        """One line per setting, as :func:`apply_realtime` reports them."""
        return [outcome.line for outcome in self.outcomes]

    @property
    def refused(self) -> tuple[SettingOutcome, ...]:
        return tuple(outcome for outcome in self.outcomes if not outcome.applied)

    def check_granted(self) -> None:
        """Raise :class:`~beamrig.errors.RealtimeRefusedError` naming each setting the OS
        refuses: every setting is tried on a probe and undone (the heap is not frozen)."""
        probe = RealtimeScope(self.request, None if self._hold is None else self._hold.latency_us, freeze=False)
        with probe:
            refused = [(outcome.name, outcome.reason) for outcome in probe.refused]
        if refused:
            raise RealtimeRefusedError(refused)

    def enter(self) -> list[str]:
        """Apply the settings (once; a second call reports the first); return the report."""
        if self._before is not None:
            return self.report
        libc = _libc()
        self._before = _ThreadState.now(libc)
        if self.freeze:
            freeze_heap()
        outcomes = _apply(self.request, libc)
        if self._hold is not None:
            self._hold.open()
            outcomes.append(SettingOutcome(self._hold.name, self._hold.held, self._hold.refusal))
        self.outcomes = tuple(outcomes)
        return self.report

    def exit(self) -> None:
        """Undo what :meth:`enter` changed (idempotent; nothing raises)."""
        before, self._before = self._before, None
        if before is None:
            return
        if self._hold is not None:
            self._hold.close()
        libc = _libc()
        # scheduling first: a FIFO thread pinned to a busy CPU is what starved the caller
        try:
            os.sched_setscheduler(0, before.policy, os.sched_param(before.priority))
        except OSError:
            pass
        try:
            os.sched_setaffinity(0, before.affinity)
        except OSError:
            pass
        if before.timer_slack_ns >= 0:
            libc.prctl(_PR_SET_TIMERSLACK, ctypes.c_ulong(before.timer_slack_ns), 0, 0, 0)
        if self.request.lock_memory and not before.memory_locked:
            libc.munlockall()
        if self.freeze and not before.heap_frozen:
            gc.unfreeze()

    def __enter__(self) -> "RealtimeScope":
        self.enter()
        return self

    def __exit__(self, *exc: object) -> None:
        self.exit()


class CpuLatencyHold:
    """Keep every CPU out of deep idle states while open: the kernel's PM QoS request.

    A process that writes a latency bound to ``/dev/cpu_dma_latency`` and keeps the file
    open tells the cpuidle governor not to enter an idle state slower to leave than that
    (0: poll, never halt); closing the file withdraws the request (cyclictest does the
    same by default).  Measured here (a KVM guest, ``haltpoll`` cpuidle): after a 0.5 ms
    sleep the fused observer step took 16.4 µs at the median without the request and
    2.9 µs with it (0.6 µs when called back to back) — a halted virtual CPU comes back
    with cold caches.  The cost is power: a polling core never sleeps.

    Parameters
    ----------
    latency_us : int
        The bound in µs (0 for none at all).
    """

    PATH = "/dev/cpu_dma_latency"

    def __init__(self, latency_us: int) -> None:
        self.latency_us = int(latency_us)
        self._fd: int | None = None
        self.refusal = ""  #: why the last :meth:`open` was refused (strerror), else empty

    @property
    def name(self) -> str:
        return f"cpu_dma_latency {self.latency_us} µs"

    def open(self) -> str:
        """Make the request; return one report line (refused: why; nothing raises)."""
        if self._fd is None:
            self.refusal = ""
            try:
                fd = os.open(self.PATH, os.O_WRONLY | os.O_CLOEXEC)
            except OSError as exc:
                self.refusal = exc.strerror or str(exc)
                return f"{self.name}: refused ({self.refusal})"
            try:
                os.write(fd, self.latency_us.to_bytes(4, sys.byteorder, signed=True))
            except OSError as exc:
                os.close(fd)
                self.refusal = exc.strerror or str(exc)
                return f"{self.name}: refused ({self.refusal})"
            self._fd = fd
        return f"{self.name}: set"

    def close(self) -> None:
        """Withdraw the request (idempotent)."""
        fd, self._fd = self._fd, None
        if fd is not None:
            os.close(fd)

    @property
    def held(self) -> bool:
        return self._fd is not None

    def __enter__(self) -> "CpuLatencyHold":
        self.open()
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def freeze_heap() -> None:
    """Collect once, then move every object alive now out of the garbage collector's view.

    With numba, numpy and python-can loaded a full (generation 2) collection walks
    ~120 000 objects and takes ≈ 23 ms here, a pause that trips a 20 ms watchdog;
    after :func:`gc.freeze` it takes microseconds.  Collection stays enabled for the
    few objects a loop creates afterwards.
    """
    gc.collect()
    gc.freeze()
