"""Live view: does serving Foxglove clients from the writer process disturb a 1 kHz loop?

The loop of ``log.py`` (1 kHz sleep-then-spin, a Step, a 41-node shape and 4 CAN frames
per logged cycle) runs 10 s in alternate 0.5 s blocks: logging *with the live view on*
(``LogWriter(..., live=…)``) and two subscribed clients in processes of their own — one
reading everything, one stalled (it never reads: its queue in the server fills and is
dropped from) — against blocks with no logging at all.
``live_vs_nolog_lateness_p999_ratio`` is the p99.9 wake-up lateness of the first over
the second, under the same machine load.
"""

from __future__ import annotations

import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
from log import NODES, _lateness_loop  # the same loop as log_vs_nolog_lateness_p999_ratio

from beamrig.log.live_view import LiveAddress, resolve
from beamrig.log.reader import read_log
from beamrig.log.writer import LogWriter

ROOT = Path(__file__).resolve().parents[2]  # the repo root: tests.live.client is the client

TARGETS = {
    "live_vs_nolog_lateness_p999_ratio": ("<=", 1.5),
    "live_log_dropped_messages": ("<=", 0),
}


def _client(url: str, *flags: str) -> subprocess.Popen:
    proc = subprocess.Popen([sys.executable, "-m", "tests.live.client", url, *flags], cwd=ROOT,
                            stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    if proc.stdout.readline().strip() != "subscribed":
        proc.kill()
        raise RuntimeError(f"live client {flags} did not subscribe")
    return proc


def run() -> dict[str, float]:
    w_hat = np.linspace(0.0, 1.0, NODES)
    address = resolve(LiveAddress("127.0.0.1", 0))
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "bench.mcap"
        with LogWriter(path, {"bench": True}, shape_x=w_hat, live=address) as log:
            reader = _client(address.url)
            staller = _client(address.url, "--stall")
            try:
                with_live, nolog = _lateness_loop(log, w_hat)
                dropped = log.dropped
            finally:
                staller.stdin.close()
        received = reader.communicate(timeout=60)[0].split()  # the server closed with the log
        staller.wait(60)
        written = sum(read_log(path).counts.values())
    p_live = float(np.percentile(with_live, 99.9))
    p_nolog = float(np.percentile(nolog, 99.9))
    return {
        "live_lateness_p999_us": p_live,
        "live_nolog_lateness_p999_us": p_nolog,
        "live_vs_nolog_lateness_p999_ratio": p_live / p_nolog,
        "live_lateness_p50_us": float(np.median(with_live)),
        "live_log_dropped_messages": dropped,
        "live_messages_logged": float(written),
        "live_messages_received": float(received[-1]) if received else 0.0,
    }
