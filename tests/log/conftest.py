"""A log with known content, written once per session through the real writer process."""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path

import can
import numpy as np
import pytest

from beamrig import config as config_module
from beamrig.log.schema import STEP_FIELDS
from beamrig.log.writer import LogWriter

NODES = 41
CYCLES = 300


def random_step(rng: np.random.Generator, cycle: int) -> dict:
    values = {}
    for f in STEP_FIELDS:
        if f.ros_type == "bool":
            values[f.name] = bool(rng.integers(2))
        elif f.ros_type.startswith("uint"):
            values[f.name] = int(rng.integers(0, 2 ** (8 if f.ros_type == "uint8" else 31)))
        elif f.ros_type == "float32":
            values[f.name] = float(np.float32(rng.normal() * 100))
        else:
            values[f.name] = float(rng.normal())
    values["cycle"] = cycle
    return values


def random_frame(rng: np.random.Generator, stamped: bool) -> can.Message:
    extended = bool(rng.integers(2))
    dlc = int(rng.integers(0, 9))
    return can.Message(
        arbitration_id=int(rng.integers(0, 2**29 if extended else 2**11)),
        is_extended_id=extended, is_remote_frame=bool(rng.random() < 0.1),
        is_error_frame=bool(rng.random() < 0.05), dlc=dlc,
        data=rng.integers(0, 256, dlc).astype(np.uint8).tobytes(),
        timestamp=1_700_000_000.25 + rng.random() if stamped else 0.0)


@dataclass
class WrittenLog:
    """What was handed to the LogWriter, to compare the file against."""

    path: Path
    config: dict
    x: np.ndarray
    t_ns: list = field(default_factory=list)
    steps: list = field(default_factory=list)
    shapes: list = field(default_factory=list)
    frames: dict = field(default_factory=lambda: {"rx": [], "tx": []})
    events: list = field(default_factory=list)
    clock_offset_ns: int = 0
    dropped: int = 0


@pytest.fixture(scope="session")
def written_log(tmp_path_factory, paper_config_path) -> WrittenLog:
    rng = np.random.default_rng(6)
    path = tmp_path_factory.mktemp("log") / "run.mcap"
    cfg = config_module.load(paper_config_path, [])
    x = np.linspace(0.0, 1.0, NODES)
    out = WrittenLog(path, cfg.to_dict(), x)
    with LogWriter(path, cfg, shape_x=x, metadata={"kernel_cache_key": "k123", "bus": "vcan0"},
                   batch_period_s=0.01) as log:
        out.clock_offset_ns = log._clock_offset_ns
        t0 = time.monotonic_ns()
        for k in range(CYCLES):
            t = t0 + k * 1_000_000
            step, w_hat = random_step(rng, k), rng.normal(size=NODES)
            log.step(t, **step)
            log.shape(w_hat, t)
            for direction in ("rx", "tx"):
                msg = random_frame(rng, stamped=direction == "rx")
                log.frame(direction, msg, t)
                out.frames[direction].append(msg)
            out.t_ns.append(t)
            out.steps.append(step)
            out.shapes.append(w_hat)
            if k % 100 == 50:
                event = (["info", "warning", "error"][k // 100], f"test.e{k}", f"event at {k} ±µ")
                log.event(*event, t_ns=t)
                out.events.append((t, *event))
        out.dropped = log.dropped
    return out
