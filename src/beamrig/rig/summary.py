"""Typed results of a live run: the controller's, its timing's, its drive backend's.

Each summary is a frozen dataclass; :meth:`JsonSummary.to_json` is the flat dict that
``beamrig control --json`` prints (a nested summary's keys are merged in, in field
order).  The JSON keys are contracts (README, ``tools/bench``, the tests): a field's
name is its key, so renaming a field is a breaking change.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields
from typing import Any

__all__ = ["Cia402DriveSummary", "ControllerSummary", "DriveSummary", "JsonSummary", "TimingSummary"]


class JsonSummary:
    """Base of the typed summaries: one JSON object, nested summaries flattened."""

    def to_json(self) -> dict[str, Any]:
        out: dict[str, Any] = {}
        for f in fields(self):  # type: ignore[arg-type]  # every subclass is a dataclass
            value = getattr(self, f.name)
            if isinstance(value, JsonSummary):
                out.update(value.to_json())
            else:
                out[f.name] = value
        return out


@dataclass(frozen=True)
class TimingSummary(JsonSummary):
    """Percentiles of the loop's per-cycle times (µs) over the ring: NaN with no data."""

    lateness_p50_us: float
    lateness_p99_us: float
    lateness_p999_us: float
    lateness_max_us: float
    latency_p50_us: float  #: sensor to command
    latency_p99_us: float
    latency_p999_us: float
    latency_max_us: float
    compute_p50_us: float  #: observer + law + supervision
    compute_p99_us: float
    compute_p999_us: float
    compute_max_us: float


@dataclass(frozen=True)
class DriveSummary(JsonSummary):
    """The native drive backend adds nothing (its frames are counted by the controller)."""


@dataclass(frozen=True)
class Cia402DriveSummary(DriveSummary):
    """A CiA 402 drive's own figures (``rig.drive: cia402``)."""

    drive: str
    cia402_state: str | None
    cia402_motor: str | None  #: linear or rotary (0x6402), once the start-up read it
    cia402_rated_force_N: float
    cia402_quantisation_step_N: float
    cia402_quantisation_max_N: float
    cia402_limited_commands: int
    cia402_emcy: int


@dataclass(frozen=True)
class ControllerSummary(JsonSummary):
    """What :meth:`~beamrig.rig.controller.ControllerNode.run` returns."""

    rate_hz: float
    observer_kind: str
    cycles: int
    running_cycles: int  #: cycles since the drive was enabled (0: never enabled)
    missed_cycles: int
    missed_cycle_fraction: float
    overruns: int
    frames_ok: int
    frames_lost: int
    frames_bad: int
    sensor_misses: int
    duplicate_frames: int
    foreign_master_frames: int  #: frames on master IDs this controller did not send
    late_commands: int
    lockstep: bool
    lockstep_waits: int
    send_errors: int
    receive_errors: int
    e2e_lost: int
    e2e_repeated: int
    fault: str | None  #: the fault code's name (None: a clean run)
    fault_message: str | None
    log_failure: str | None  #: why the log stopped during the run (LOG_FAILED), else None
    final_v_hat: float
    event_counts: dict[str, int]
    realtime: list[str]
    timing: TimingSummary
    drive: DriveSummary
    estop_sent: int  #: ESTOP frames sent: the drive could not be brought to DISABLED (PROTOCOL.md §8)
    reference: str  #: ``rig.reference``: at_enable or absolute
    #: W_ref [m] the law and the travel limit acted from (rig/stage.py; None: no encoder sample came)
    reference_m: float | None
    arming_span_m: float  #: the stage's peak-to-peak travel over the arming samples [m]
    #: live tuning's applied changes: key, old, new, cycle, client (``--allow-tuning``)
    tuned: list[dict[str, Any]] = field(default_factory=list)
    law: str = "passivity"  #: ``control.law`` of the run
    #: ``rig.stall_record_ms``: the loop's late cycles (rig/stall_recorder.py's Stall.to_json)
    stalls: list[dict[str, Any]] = field(default_factory=list)
    #: cycles after the first sample whose tip and encoder replies missed their window: the
    #: observer ran on a held sample (late replies keep the timeouts from counting: rig/intake.py)
    held_samples: int = 0

    @property
    def ok(self) -> bool:
        """The run ended without a fault."""
        return self.fault is None
