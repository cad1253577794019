"""What the controller keeps of each cycle: timing statistics, the status line, ``/step``.

:class:`CycleRecorder` writes one cycle's lateness, sensor-to-command latency and compute
time into the preallocated :class:`~beamrig.rig.cycle_stats.CycleStats` ring, updates the
CLI's :class:`LiveStatus` and hands the ``/step`` record and the ŵ shape to the run's log
(the :class:`~beamrig.log.writer.LogWriter`'s non-blocking hand-off).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable

from ..control import PassivityLaw
from ..log.schema import StepRecord
from ..units import Scaling
from .cycle_stats import CycleStats
from .intake import BASE, TIP, Counters
from .phase import Phase
from .supervisor import CycleState
from .events import EventName

__all__ = ["CycleRecorder", "LiveStatus"]

_SATURATED, _SLEW_LIMITED = PassivityLaw.SATURATED, PassivityLaw.SLEW_LIMITED


@dataclass
class LiveStatus:
    """What the CLI's status line shows; written by the loop, read by the main thread."""

    cycle: int = 0
    phase: Phase = Phase.ARMING
    u_n: float = 0.0
    v_hat: float = 0.0
    frames_lost: int = 0


class CycleRecorder:
    """Records each cycle of one run (see the module docstring)."""

    def __init__(self, compute: Any, state: CycleState, counters: Counters, status: LiveStatus,
                 stats: CycleStats, scale: Scaling, period_ns: int,
                 event: Callable[[str, str, str], object] = lambda *_: None) -> None:
        self.compute = compute
        self.state = state
        self.counters = counters
        self.status = status
        self.stats = stats
        self.scale = scale
        self.period_ns = period_ns
        self.log: Any = None  #: a LogWriter, or None
        self.event = event  #: the node's event log
        self.log_failure: str | None = None  #: why the log stopped during the run (LOG_FAILED)
        self.t0_ns = 0  #: the loop's start (the records' time origin)

    def record(self, cycle: int, deadline: int, late_ns: int, got: int, last_rx: int, phase: Phase,
               t_compute: int, t_computed: int, t_sent: int) -> None:
        """Timing statistics, the status line and the ``/step`` record of this cycle."""
        compute, counters, status, st = self.compute, self.counters, self.status, self.state
        fresh = got & (TIP | BASE) == TIP | BASE
        compute_us = (t_computed - t_compute) / 1e3
        latency_us = (t_sent - last_rx) / 1e3 if fresh else math.nan
        overrun = t_sent - deadline > self.period_ns
        self.stats.record(late_ns / 1e3, latency_us, compute_us, overrun)
        status.cycle, status.u_n, status.v_hat = cycle, compute.u_n, compute.v_hat
        status.frames_lost = counters.frames_lost
        log = self.log
        if log is None:
            return
        if log.failure is not None and self.log_failure is None:
            self._log_failed(log.failure)
        s, flags, drive_state = self.scale, compute.flags, st.drive_state
        log.step_record(StepRecord(
                 cycle=cycle, t=(deadline - self.t0_ns) / 1e9,
                 w0_m=st.w0_m, phi0_rad=st.phi0_rad, base_w_m=st.base_m, wt0_mps=st.wt0_mps,
                 w0=s.length_from_si(st.w0_m), phi0=st.phi0_rad, base_w=s.length_from_si(st.base_m),
                 tip_velocity=compute.observer.tip_velocity_measured,
                 tip_status=0 if got & TIP else 1, encoder_status=0 if got & BASE else 1,
                 drive_status=0 if drive_state is None else int(drive_state), phase=phase,
                 u=compute.u, u_n=compute.u_n,
                 saturated=bool(flags & _SATURATED), slew_limited=bool(flags & _SLEW_LIMITED),
                 w_hat_1=compute.position, w_hat_t_1=compute.velocity, v_hat=compute.v_hat,
                 lateness_us=late_ns / 1e3, latency_us=latency_us, compute_us=compute_us,
                 frames_ok=counters.frames_ok, frames_lost=counters.frames_lost,
                 frames_bad=counters.frames_bad, overrun=overrun, reference_m=st.reference_m), deadline)
        log.shape(compute.observer.shape)

    def _log_failed(self, cause: str) -> None:
        """The log writer stopped (a write error, killed): the loop goes on, unlogged.

        Not a fault: the drive is as safe as before; the verdict (rig/verdict.py) and the
        summary's ``log_failure`` say the record is incomplete."""
        self.log_failure = cause
        self.event("error", EventName.LOG_FAILED, f"{cause}; the run goes on without its log")
