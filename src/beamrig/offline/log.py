"""``beamrig simulate --log``: an offline run written as a run log (same topics and schemas).

Offline there is no real-time loop to protect, so no writer process: the records are
framed as :class:`~beamrig.log.writer.LogWriter` frames them and handed, in this
process, to the writer process's own :class:`~beamrig.log.sink.McapSink` — the same
file head (schemas, channels, ``/config``, attachment, metadata) and the same
``beamrig.close`` record.  The file is written under a temporary name and moved into
place when complete: a failure leaves no partial log.

One ``/step`` record per step of the simulation: the plant's measurements at its
start (exact, as the plant gives them), the force applied over the step, and
ŵ(1), ŵ_t(1), V̂ plus ``/observer/shape`` when the observer is enabled.  Loop
timing and frame counters are 0, the phase is 1 (running) throughout.
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from ..log.metadata import config_dict
from ..log.output import atomic_output
from ..log.schema import CDR_HEADER, STEP_STRUCT, TOPIC_ID, ShapeLayout, StepRecord
from ..log.sink import RECORD_HEADER, McapSink, SinkSetup
from ..model.simulation import SimulationResult, make_plant
from ..protocol.frames import DriveState
from ..rig.phase import Phase

_BATCH_LEVELS = 1000  #: levels framed per batch handed to the sink


def plant_measurements(result: SimulationResult) -> tuple[int, np.ndarray]:
    """First logged level and the plant's (w(0), φ(0), W, w_t(0)) at every level that
    was followed by a step (the last level has no command of its own).

    The run is stepped again on a fresh plant exactly as
    :func:`beamrig.model.simulation.simulate` stepped it (the collocated law, or the
    recorded forces for an observer-based run), because the result keeps the
    displacement rows but not φ(0), which each scheme derives in its own way.
    """
    cfg = result.config
    plant = make_plant(cfg, base=result.base, scheme=result.scheme)
    first = plant.n  # the paper scheme starts at level 1 (level 0 is its history row)
    levels = result.t.size - 1 - first
    out = np.empty((levels, 4))
    observed = "observer_w_hat" in result.extra
    c = cfg.control
    for k in range(levels):
        out[k] = (plant.tip_displacement, plant.tip_rotation, plant.base_position,
                  plant.tip_velocity)
        if observed:
            plant.step(result.force[first + k])
        elif plant.base == "controlled":
            plant.step_collocated(c.c0, c.c1, c.force_limit)
        else:
            plant.step(0.0)
    return first, out


def write_simulation_log(result: SimulationResult, path: str | Path, *,
                         metadata: Mapping[str, str] | None = None,
                         compression: str = "zstd", overwrite: bool = False) -> int:
    """Write an offline run as a beamrig MCAP log; returns the number of ``/step`` records.

    An existing ``path`` is refused (:class:`~beamrig.errors.OutputExistsError`)
    unless ``overwrite``.
    """
    cfg = result.config
    scale = cfg.scaling
    first, meas = plant_measurements(result)
    w_hat = result.extra.get("observer_w_hat")
    v_hat = result.extra.get("observer_energy")
    measured_velocity = cfg.observer.tip_velocity == "measured"
    layout = ShapeLayout(result.x) if w_hat is not None else None
    start_ns = time.time_ns()
    with atomic_output(path, overwrite=overwrite) as tmp:
        sink = McapSink(SinkSetup(
            path=str(tmp), config_json=json.dumps(config_dict(cfg)), start_time_ns=start_ns,
            metadata={"node": "simulate", "scheme": result.scheme, "base": result.base,
                      **({"observer_kind": result.extra["observer_kind"]}
                         if "observer_kind" in result.extra else {}),
                      "law": cfg.control.law,
                      **dict(metadata or {})},
            compression=compression, overwrite=True))
        try:
            batch = bytearray()
            for k in range(meas.shape[0]):
                j = first + k
                t_s = scale.time_to_si(float(result.t[j]))
                log_time = start_ns + round(t_s * 1e9)
                w0, phi0, base, wt0 = (float(v) for v in meas[k])
                u = float(result.force[j])
                step = {
                    "cycle": j, "t": t_s,
                    "w0_m": scale.length_to_si(w0), "phi0_rad": phi0, "base_w_m": scale.length_to_si(base),
                    "wt0_mps": scale.velocity_to_si(wt0) if measured_velocity else math.nan,
                    "w0": w0, "phi0": phi0, "base_w": base,
                    "tip_velocity": wt0 if measured_velocity else math.nan,
                    "tip_status": 0, "encoder_status": 0, "drive_status": int(DriveState.ENABLED),
                    "phase": int(Phase.RUNNING), "u": u, "u_n": scale.force_to_si(u),
                    "saturated": abs(u) >= cfg.control.force_limit, "slew_limited": False,
                    "w_hat_1": math.nan, "w_hat_t_1": math.nan, "v_hat": math.nan,
                    "lateness_us": 0.0, "latency_us": 0.0, "compute_us": 0.0,
                    "frames_ok": 0, "frames_lost": 0, "frames_bad": 0, "overrun": False,
                }
                if w_hat is not None:
                    # rows before the observer was primed hold its initial estimate (equal rows)
                    step["w_hat_1"] = float(w_hat[j, -1])
                    step["w_hat_t_1"] = float((w_hat[j, -1] - w_hat[max(j - 1, 0), -1]) / cfg.time.dt)
                    step["v_hat"] = float(v_hat[j])
                batch += RECORD_HEADER.pack(log_time, STEP_STRUCT.size, TOPIC_ID["/step"])
                batch += STEP_STRUCT.pack(CDR_HEADER, *StepRecord(**step))
                if layout is not None:
                    batch += RECORD_HEADER.pack(log_time, layout.size, TOPIC_ID["/observer/shape"])
                    batch += layout.pack(w_hat[j])
                if (k + 1) % _BATCH_LEVELS == 0:
                    sink.write_batch(bytes(batch))
                    batch.clear()
            sink.write_batch(bytes(batch))
            sink.finish("closed")
        except BaseException:
            sink.abandon()
            raise
    return int(meas.shape[0])
