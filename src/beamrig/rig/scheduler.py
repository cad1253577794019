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

__all__ = ["CpuLatencyHold", "PeriodicTimer", "RealtimeRequest", "apply_realtime", "freeze_heap"]

_PR_SET_TIMERSLACK = 29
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


def apply_realtime(request: RealtimeRequest) -> list[str]:
    """Apply what ``request`` asks for to the calling thread; return one line per setting.

    Nothing here raises: an unavailable or refused setting is reported
    (e.g. ``SCHED_FIFO 80: refused (Operation not permitted)``) and the loop
    runs without it.
    """
    report = []
    libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)
    if request.timer_slack_ns is not None:
        ok = libc.prctl(_PR_SET_TIMERSLACK, ctypes.c_ulong(request.timer_slack_ns), 0, 0, 0) == 0
        report.append(f"timer slack {request.timer_slack_ns} ns: "
                      + ("set" if ok else f"refused ({os.strerror(ctypes.get_errno())})"))
    if request.cpu is not None:
        try:
            os.sched_setaffinity(0, {request.cpu})
            report.append(f"CPU affinity {request.cpu}: set")
        except OSError as exc:
            report.append(f"CPU affinity {request.cpu}: refused ({exc.strerror})")
    if request.priority is not None:
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(request.priority))
            report.append(f"SCHED_FIFO {request.priority}: set")
        except OSError as exc:
            report.append(f"SCHED_FIFO {request.priority}: refused ({exc.strerror})")
    if request.lock_memory:
        ok = libc.mlockall(_MCL_CURRENT | _MCL_FUTURE) == 0
        report.append("mlockall: " + ("set" if ok else f"refused ({os.strerror(ctypes.get_errno())})"))
    return report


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

    def open(self) -> str:
        """Make the request; return one report line (refused: why; nothing raises)."""
        if self._fd is not None:
            return f"cpu_dma_latency {self.latency_us} µs: set"
        try:
            fd = os.open(self.PATH, os.O_WRONLY | os.O_CLOEXEC)
        except OSError as exc:
            return f"cpu_dma_latency {self.latency_us} µs: refused ({exc.strerror})"
        try:
            os.write(fd, self.latency_us.to_bytes(4, sys.byteorder, signed=True))
        except OSError as exc:
            os.close(fd)
            return f"cpu_dma_latency {self.latency_us} µs: refused ({exc.strerror})"
        self._fd = fd
        return f"cpu_dma_latency {self.latency_us} µs: set"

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

    def __exit__(self, *exc) -> None:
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
