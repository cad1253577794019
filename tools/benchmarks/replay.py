"""Replay: seconds of a run log re-computed per wall-clock second.

The log is made here: 60 s of the paper's observer scenario at 1 kHz, the
energy-scheme plant in lockstep with the rig's own :class:`ControlStep`, every
measurement and command passed through the CAN codec (so quantised exactly as
on the bus: 1 µm, 1 µrad, 1 mN), 0.01 s arming and 0.02 s stopping at the ends,
a ``/step`` record and the ŵ shape per cycle written by the real
:class:`LogWriter`.  ``replay_speed_x`` is the median of three replays
(recomputation only; reading the file is timed separately as ``replay_read_s``).
"""

from __future__ import annotations

import math
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np

from beamrig import config
from beamrig.control import PassivityLaw
from beamrig.log.reader import read_log
from beamrig.replay import replay
from beamrig.log.writer import LogWriter
from beamrig.model.energy_scheme import EnergyScheme
from beamrig.protocol import frames as F
from beamrig.protocol.codec import Decoder, Encoder
from beamrig.rig.control_step import ControlStep
from beamrig.rig.loop_config import rig_config

TARGETS = {
    "replay_speed_x": (">=", 200.0),
    "replay_max_abs_command_diff": ("<=", 0.0),
    "replay_mismatches": ("<=", 0.0),  # the log's cross-checks (replay/consistency.py)
}

RATE_HZ = 1000
SECONDS = 60.0
ARMING, STOPPING = 10, 20  # cycles
CONFIG = Path(__file__).resolve().parents[2] / "configs" / "paper-observer.yaml"


def _write_log(path: Path) -> int:
    """The synthetic run (see the module notes); returns the number of cycles."""
    cfg = rig_config(config.load(CONFIG, []), RATE_HZ)
    plant = EnergyScheme(cfg, base="controlled")  # identity scaling: SI = model units
    compute = ControlStep(cfg)
    tip, drive, me, decoder = (Encoder(F.Node.TIP_SENSOR), Encoder(F.Node.DRIVE),
                               Encoder(F.Node.CONTROLLER), Decoder())
    cycles = round(SECONDS * RATE_HZ)
    period_ns = round(1e9 / RATE_HZ)
    applied = 0.0
    # a ring that holds the whole run: the generator outpaces the writer process
    with LogWriter(path, cfg, shape_x=np.linspace(0.0, 1.0, cfg.nodes), ring_bytes=96 << 20,
                   metadata={"node": "benchmark"}) as log:
        t0 = time.monotonic_ns()
        for k in range(cycles):
            if k:
                plant.step(applied)
            _, (w0, phi0, *_), _ = decoder.decode(F.TIP_SENSOR.can_id, tip.encode_tip_sensor(
                plant.tip_displacement, plant.tip_rotation))
            _, (base, *_), _ = decoder.decode(F.BASE_ENCODER.can_id, drive.encode_base_encoder(
                plant.base_position, plant.base_velocity))
            phase = 0 if k < ARMING else 2 if k >= cycles - STOPPING else 1
            u_n = compute(w0, phi0, base, math.nan, phase == 1)
            _, (applied, *_), _ = decoder.decode(F.FORCE_COMMAND.can_id,
                                                 me.encode_force_command(u_n, k))
            t_ns = t0 + (k + 1) * period_ns
            log.step(t_ns, cycle=k + 1, t=(k + 1) / RATE_HZ, w0_m=w0, phi0_rad=phi0,
                     base_w_m=base, wt0_mps=math.nan, w0=w0, phi0=phi0, base_w=base,
                     tip_velocity=compute.observer.tip_velocity_measured, tip_status=0,
                     encoder_status=0, drive_status=1, phase=phase, u=compute.u, u_n=u_n,
                     saturated=bool(compute.flags & PassivityLaw.SATURATED),
                     slew_limited=bool(compute.flags & PassivityLaw.SLEW_LIMITED),
                     w_hat_1=compute.position, w_hat_t_1=compute.velocity, v_hat=compute.v_hat,
                     lateness_us=0.0, latency_us=0.0, compute_us=0.0, frames_ok=3 * (k + 1),
                     frames_lost=0, frames_bad=0, overrun=False)
            log.shape(compute.observer.shape, t_ns)
        dropped = log.dropped
    if dropped:
        raise RuntimeError(f"benchmark log dropped {dropped} messages: the input is incomplete")
    return cycles


def run() -> dict[str, float]:
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "run.mcap"
        cycles = _write_log(path)
        t0 = time.perf_counter()
        contents = read_log(path)
        read_s = time.perf_counter() - t0
        if len(contents.steps) != cycles:
            raise RuntimeError(f"log holds {len(contents.steps)} of {cycles} steps")
        results = [replay(contents) for _ in range(3)]
    return {
        "replay_speed_x": statistics.median(r.replay_speed_x for r in results),
        "replay_max_abs_command_diff": max(r.max_abs_command_diff for r in results),
        "replay_mismatches": float(max(len(r.mismatches) for r in results)),
        "replay_read_s": read_s,
        "replay_steps": float(cycles),
    }
