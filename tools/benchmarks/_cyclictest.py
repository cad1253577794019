"""cyclictest beside the loop: the machine's own wake-up latency, in the same run.

``cyclictest`` (Debian ``rt-tests``) sleeps to absolute deadlines with
``clock_nanosleep`` at a fixed interval and histograms how late it wakes — what any
periodic thread on this machine gets, whatever its code.  :class:`Cyclictest` runs it
with the loop's rate, priority (SCHED_FIFO or SCHED_OTHER), CPU and mlockall for exactly
as long as the loop runs (SIGINT ends it; it then writes its 1 µs histogram), so
``loop p99.9 / cyclictest p99.9`` separates a machine problem (both high) from a rig
problem (only the loop's).  Installed with ``apt-get install rt-tests`` when absent (root).
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import tempfile
from collections.abc import Sequence
from pathlib import Path

HISTOGRAM_US = 50_000  #: 1 µs buckets up to 50 ms; later wake-ups are counted as overflows


def ensure_cyclictest() -> str | None:
    """The cyclictest binary, installing ``rt-tests`` first if missing (root only); None if absent."""
    path = shutil.which("cyclictest")
    if path is not None or os.geteuid() != 0 or shutil.which("apt-get") is None:
        return path
    quiet = {"stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL, "timeout": 600}
    if subprocess.run(["apt-get", "install", "-y", "rt-tests"], **quiet).returncode != 0:
        subprocess.run(["apt-get", "update"], **quiet)
        subprocess.run(["apt-get", "install", "-y", "rt-tests"], **quiet)
    return shutil.which("cyclictest")


def parse_histogram(text: str, period_us: int | None = None) -> dict[str, float]:
    """``cyclictest -h`` output → ``{"p99_us", "p999_us", "max_us", "samples", "overflows"}``.

    Percentiles are the smallest bucket b with count(latency ≤ b) ≥ q·n over all n
    samples (overflows included, as latencies above the range: a percentile that falls
    among them is reported as the max).  With ``period_us`` P, also ``missed_fraction``:
    the deadlines a loop at that rate would have had to skip however little it computed,
    counted as the loop's timer counts them (``rig/scheduler.py``: a wake-up L ≥ P late
    skips ⌊L/P⌋ + 1 deadlines) over all deadlines.  cyclictest skips the ⌊L/P⌋ deadlines
    already past after such a wake-up (they have no sample), so those are added to its n;
    overflows count as HISTOGRAM_US late, a lower bound.
    """
    counts: list[tuple[int, int]] = []
    max_us = overflows = 0
    per_thread_max: list[int] = []
    for line in text.splitlines():
        if line.startswith("# Max Latencies:"):
            per_thread_max = [int(v) for v in line.split(":")[1].split()]
            max_us = max(per_thread_max)
        elif line.startswith("# Histogram Overflows:"):
            overflows = sum(int(v) for v in line.split(":")[1].split())
        elif line and line[0].isdigit():
            bucket, *per_thread = line.split()
            counts.append((int(bucket), sum(int(c) for c in per_thread)))
    n = sum(c for _, c in counts) + overflows
    if n == 0:
        raise ValueError("cyclictest wrote an empty histogram")

    def percentile(q: float) -> float:
        need, seen = q * n, 0
        for bucket, count in counts:
            seen += count
            if seen >= need:
                return float(bucket)
        return float(max_us)

    out = {"p99_us": percentile(0.99), "p999_us": percentile(0.999), "max_us": float(max_us),
           "samples": float(n), "overflows": float(overflows),
           "max_us_per_thread": [float(v) for v in per_thread_max]}
    if period_us is not None:
        late = [(bucket, c) for bucket, c in counts if bucket >= period_us]
        late.append((HISTOGRAM_US, overflows))
        unsampled = sum(c * (bucket // period_us) for bucket, c in late)
        out["missed_fraction"] = (unsampled + sum(c for _, c in late)) / (n + unsampled)
    return out


class Cyclictest:
    """``with Cyclictest(rate_hz, priority, cpus, lock_memory, dma_latency_us) as ct: <run the
    loop>``; then ``ct.result`` (:func:`parse_histogram`), or None when cyclictest is
    unavailable (``ct.problem`` says why).  ``cpus``: one cyclictest thread pinned to each
    (the CPUs the rig's nodes run on: a stall of the plant's CPU is invisible to a thread on
    the controller's), None for one unpinned thread.  ``dma_latency_us`` is the loop's
    ``rig.cpu_dma_latency_us``: cyclictest holds the same PM QoS request (``--latency``),
    or none (``--laptop``) when the loop holds none."""

    def __init__(self, rate_hz: float, priority: int | None = None, cpus: Sequence[int] | None = None,
                 lock_memory: bool = False, dma_latency_us: int | None = 0) -> None:
        self.interval_us = round(1e6 / rate_hz)
        threads = 1 if cpus is None else len(cpus)
        # -d 0: every thread at the loop's interval (cyclictest adds 500 µs per thread by default)
        self.args = ["-q", "-t", str(threads), "-d", "0", "-i", str(self.interval_us), "-h", str(HISTOGRAM_US)]
        self.args += ["--policy=fifo", "-p", str(priority)] if priority else ["--policy=other"]
        if cpus is not None:
            self.args += ["-a", ",".join(str(c) for c in cpus)]
        if lock_memory:
            self.args.append("-m")
        self.args.append("--laptop" if dma_latency_us is None else f"--latency={dma_latency_us}")
        self.result: dict[str, float] | None = None
        self.problem: str | None = None
        self._proc: subprocess.Popen | None = None

    def __enter__(self) -> "Cyclictest":
        binary = ensure_cyclictest()
        if binary is None:
            self.problem = "cyclictest not installed (apt-get install rt-tests, as root)"
            return self
        self._dir = tempfile.TemporaryDirectory(prefix="beamrig-cyclictest-")
        self._hist = Path(self._dir.name) / "histogram.txt"
        self._proc = subprocess.Popen([binary, *self.args, f"--histfile={self._hist}"],
                                      stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        return self

    def __exit__(self, *exc) -> None:
        proc = self._proc
        if proc is None:
            return
        try:
            if proc.poll() is None:
                proc.send_signal(signal.SIGINT)  # ends the run; cyclictest then writes the histogram
            try:
                _, err = proc.communicate(timeout=30)
            except subprocess.TimeoutExpired:
                proc.kill()
                _, err = proc.communicate()
            try:
                self.result = parse_histogram(self._hist.read_text(), self.interval_us)
            except (OSError, ValueError) as exc:
                self.problem = f"cyclictest failed ({proc.returncode}): {exc}; {err.strip()[-200:]}"
        finally:
            self._dir.cleanup()
