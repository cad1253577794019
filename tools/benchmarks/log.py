"""MCAP logging: hand-off cost on the loop thread and its effect on 1 kHz wake-up timing.

``log_handoff_us`` is the worst per-message cost of ``LogWriter.step`` / ``frame`` /
``shape`` with the writer process running.  The lateness pair comes from one 10 s
run of a 1 kHz sleep-then-spin loop that logs (a Step, a 41-node shape and 4 CAN
frames per cycle) in alternate 0.5 s blocks: 5 s with, 5 s without logging, under
the same machine load.
"""

from __future__ import annotations

import statistics
import tempfile
import time
from pathlib import Path

import can
import numpy as np

from beamrig.log.reader import read_log
from beamrig.log.schema import STEP_FIELDS
from beamrig.log.writer import LogWriter

TARGETS = {
    "log_handoff_us": ("<=", 5.0),
    "log_vs_nolog_lateness_p999_ratio": ("<=", 2.0),
    "log_dropped_messages": ("<=", 0),
}

RATE_HZ = 1000
SECONDS = 5.0
SPIN_S = 300e-6  # sleep until this long before the deadline, then spin
NODES = 41
BLOCK_CYCLES = 500  # alternate logging on/off every 0.5 s


def _step_fields(cycle: int) -> dict[str, float]:
    fields = {f.name: (0 if f.ros_type.startswith(("uint", "bool")) else 0.5) for f in STEP_FIELDS}
    fields["cycle"] = cycle
    return fields


def _frames() -> list[can.Message]:
    return [can.Message(arbitration_id=0x100 + i, is_extended_id=False, data=bytes(range(8)))
            for i in range(4)]


def _handoff_costs(log: LogWriter, w_hat: np.ndarray) -> dict[str, float]:
    """Median over repeats of the mean per-call cost, pausing so the writer keeps up."""
    fields, frame = _step_fields(0), _frames()[0]
    calls = {
        "step": lambda: log.step(**fields),
        "frame": lambda: log.frame("rx", frame),
        "shape": lambda: log.shape(w_hat),
    }
    costs = {}
    for name, call in calls.items():
        samples = []
        for _ in range(15):
            t0 = time.perf_counter_ns()
            for _ in range(200):
                call()
            samples.append((time.perf_counter_ns() - t0) / 200 / 1e3)
            time.sleep(0.02)
        costs[name] = statistics.median(samples)
    return costs


def _lateness_loop(log: LogWriter, w_hat: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Wake-up lateness [µs] of a 1 kHz sleep-then-spin loop, (with logging, without).

    Logging is on in every other block of ``BLOCK_CYCLES`` cycles, so both halves
    see the same background load of this shared machine.
    """
    period_ns = int(1e9 / RATE_HZ)
    cycles = int(2 * SECONDS * RATE_HZ)
    lateness = np.empty(cycles)
    logging = (np.arange(cycles) // BLOCK_CYCLES) % 2 == 0
    frames = _frames()
    fields = _step_fields(0)
    deadline = time.monotonic_ns() + period_ns
    for k in range(cycles):
        remaining = (deadline - time.monotonic_ns()) / 1e9 - SPIN_S
        if remaining > 0:
            time.sleep(remaining)
        while (now := time.monotonic_ns()) < deadline:
            pass
        lateness[k] = (now - deadline) / 1e3
        if logging[k]:
            fields["cycle"] = k
            log.step(now, **fields)
            log.shape(w_hat, now)
            for msg in frames:
                log.frame("rx" if msg.arbitration_id & 1 else "tx", msg, now)
        deadline += period_ns
        while deadline <= time.monotonic_ns():  # skip missed cycles, never burst
            deadline += period_ns
    return lateness[logging], lateness[~logging]


def run() -> dict[str, float]:
    w_hat = np.linspace(0.0, 1.0, NODES)
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "bench.mcap"
        with LogWriter(path, {"bench": True}, shape_x=w_hat) as log:
            with_log, nolog = _lateness_loop(log, w_hat)
            costs = _handoff_costs(log, w_hat)
            dropped = log.dropped
        contents = read_log(path)
        size_mb = path.stat().st_size / 1e6
    p_log = float(np.percentile(with_log, 99.9))
    p_nolog = float(np.percentile(nolog, 99.9))
    return {
        "log_handoff_us": max(costs.values()),
        "log_handoff_step_us": costs["step"],
        "log_handoff_frame_us": costs["frame"],
        "log_handoff_shape_us": costs["shape"],
        "log_lateness_p999_us": p_log,
        "nolog_lateness_p999_us": p_nolog,
        "log_vs_nolog_lateness_p999_ratio": p_log / p_nolog,
        "log_lateness_p50_us": float(np.median(with_log)),
        "nolog_lateness_p50_us": float(np.median(nolog)),
        "log_late_cycles_over_1ms": float(np.sum(with_log > 1000)),
        "nolog_late_cycles_over_1ms": float(np.sum(nolog > 1000)),
        "log_dropped_messages": dropped,
        "log_messages_written": float(sum(contents.counts.values())),
        "log_file_mb": size_mb,
    }
