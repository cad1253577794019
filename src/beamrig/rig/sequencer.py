"""The live run's phases: the drive's enable and disable handshakes, and the end of the run.

:class:`PhaseSequencer` moves a run ARMING → RUNNING → STOPPING → DONE
(:class:`~beamrig.rig.phase.Phase`), once per cycle after the command is sent:

* ARMING: zero commands until the samples are fresh, the drive reports armed and the
  arming has lasted ``arming_s`` (``rig.arming_s``: that many seconds of encoder samples,
  so the start window judges that long a stretch at any rate), then ENABLE (at most
  ``CONTROL_RETRY_CYCLES`` requests) until it reports ENABLED; not enabled within the
  enable timeout (or refused) is an ``ENABLE_REJECTED`` fault;
* RUNNING: until the run's duration (counted in cycles from the enable);
* STOPPING: zero force and DISABLE until the drive confirms, at most ``stop_cycles``
  cycles (:data:`STOP_CYCLES` beyond the DISABLE requests' 10); a drive still ENABLED after
  ``disable_confirm_cycles`` DISABLE requests — :data:`DISABLE_CONFIRM_CYCLES`, one a cycle,
  but never less than 20 ms of them (PROTOCOL.md §7's timeout floor: at 5 kHz 10 cycles are
  2 ms, less than a drive's own reaction) — cannot be stopped by disabling it: the loop
  asserts ESTOP (``estop``) and says so in the event (PROTOCOL.md §8).

It decides from the cycle's :class:`~beamrig.rig.supervisor.CycleState` and returns the
next phase and a fault (or None); it sends only the drive requests.
"""

from __future__ import annotations

import math
from typing import Callable, Protocol

from ..protocol import frames as F
from .phase import Phase
from .supervisor import CycleState, Fault
from .events import EventName

__all__ = ["DISABLE_CONFIRM_CYCLES", "ENABLE_MIN_CYCLES", "ENABLE_TIMEOUT_S", "PhaseSequencer", "STOP_CYCLES"]

#: Arming + enabling (first samples, armed, ENABLED) must finish within this time, or within
#: the run's duration when that is shorter, but never less than ENABLE_MIN_CYCLES cycles.
ENABLE_TIMEOUT_S = 2.0
ENABLE_MIN_CYCLES = 3 * F.ARM_CYCLES  #: the drive needs ARM_CYCLES zero commands, then ENABLE
STOP_CYCLES = 20  #: cycles of zero force / DISABLE before the loop ends (at rates where 10 cycles ≥ 20 ms)
#: DISABLE requests (one a cycle) without a DISABLED status before the loop sends ESTOP, at
#: least TIMEOUT_FLOOR_S (20 ms) of them: max(10 T, 20 ms)
DISABLE_CONFIRM_CYCLES = F.CONTROL_RETRY_CYCLES
_ENABLED = F.DriveState.ENABLED
_ARMING, _RUNNING, _STOPPING, _DONE = Phase.ARMING, Phase.RUNNING, Phase.STOPPING, Phase.DONE


class _Requests(Protocol):
    def request(self, request: F.DriveRequest) -> None: ...


class PhaseSequencer:
    """The phase transitions of one run (see the module docstring).

    Parameters
    ----------
    drive : the drive backend (its :meth:`request`)
    event : ``event(level, name, message)`` (the node's rate-limited event log)
    rate_hz : the loop's rate
    duration_s : RUNNING this long (None: until stopped)
    estop : asserts ESTOP on the bus; returns what it did, for the event (default: nothing)
    arming_s : the arming's least duration (``rig.arming_s``); the enable timeout is never shorter
        than it plus ENABLE_MIN_CYCLES
    """

    def __init__(self, drive: _Requests, event: Callable[[str, str, str], object], *,
                 rate_hz: float, duration_s: float | None,
                 estop: Callable[[], str] = lambda: "no ESTOP sender", arming_s: float = 0.0) -> None:
        self.drive = drive
        self.event = event
        self.estop = estop
        self.rate_hz = rate_hz
        self.duration_s = duration_s
        enable_s = ENABLE_TIMEOUT_S if duration_s is None else min(ENABLE_TIMEOUT_S, duration_s)
        #: encoder samples the arming takes at least (rig.arming_s)
        self.arming_samples = max(0, math.ceil(arming_s * rate_hz - 1e-9))
        self.enable_timeout_cycles = max(round(enable_s * rate_hz), ENABLE_MIN_CYCLES + self.arming_samples)
        self._run_cycles = None if duration_s is None else duration_s * rate_hz
        self.run_start_cycle = 0  #: the cycle the drive reported ENABLED
        self.enable_requests = self.disable_requests = 0  #: DRIVE_CONTROL requests sent
        #: DISABLE requests before ESTOP: max(10 cycles, 20 ms) (frames.timeout_cycles)
        self.disable_confirm_cycles = F.timeout_cycles(DISABLE_CONFIRM_CYCLES, 1.0 / rate_hz)
        #: the stop's cycles: the DISABLE requests, then as many more as at low rates
        self.stop_cycles = self.disable_confirm_cycles + STOP_CYCLES - DISABLE_CONFIRM_CYCLES
        self.stop_left = self.stop_cycles

    def advance(self, phase: Phase, cycle: int, state: CycleState) -> tuple[Phase, Fault | None]:
        """The phase after ``cycle`` (in ``phase``), and the fault that ends the run, if any."""
        if phase is _ARMING:
            return self._arming(cycle, state)
        if phase is _RUNNING:
            if self._run_cycles is not None and cycle - self.run_start_cycle >= self._run_cycles:
                self.event("info", EventName.DONE, f"duration {self.duration_s:g} s reached")
                return _STOPPING, None
            return _RUNNING, None
        if phase is _STOPPING:
            return self._stopping(state)
        return phase, None

    def _arming(self, cycle: int, state: CycleState) -> tuple[Phase, Fault | None]:
        drive_state = state.drive_state
        if drive_state is _ENABLED:
            self.run_start_cycle = cycle
            self.event("info", EventName.ENABLED, f"drive enabled at cycle {cycle}")
            return _RUNNING, None
        if self.enable_requests >= F.CONTROL_RETRY_CYCLES:
            return _ARMING, Fault(F.FaultCode.ENABLE_REJECTED,
                                  f"drive did not confirm ENABLE after {self.enable_requests} requests "
                                  f"(state {_name(drive_state)})")
        if (state.sampling and state.missing == 0 and state.drive_armed
                and state.arming_samples >= self.arming_samples):
            self.drive.request(F.DriveRequest.ENABLE)
            self.enable_requests += 1
        if cycle > self.enable_timeout_cycles:
            return _ARMING, Fault(F.FaultCode.ENABLE_REJECTED,
                                  f"drive not enabled within {self.enable_timeout_cycles / self.rate_hz:g} s "
                                  f"(state {_name(drive_state)}, "
                                  f"samples {'yes' if state.sampling else 'none'})")
        return _ARMING, None

    def _stopping(self, state: CycleState) -> tuple[Phase, Fault | None]:
        enabled = state.drive_state is _ENABLED
        fault = None
        confirm = self.disable_confirm_cycles
        if enabled and self.disable_requests < confirm:
            self.drive.request(F.DriveRequest.DISABLE)
            self.disable_requests += 1
        elif enabled and self.disable_requests == confirm:
            self.disable_requests += 1  # once: the loop keeps ESTOP asserted while it stops
            message = (f"drive still ENABLED after {confirm} DISABLE requests "
                       f"(one a cycle, {confirm / self.rate_hz * 1e3:.3g} ms): {self.estop()}")
            self.event("error", EventName.DISABLE_UNCONFIRMED, message)
            fault = Fault(F.FaultCode.DRIVE_FAULT, message)  # the run's fault, unless it has one
        self.stop_left -= 1
        if self.stop_left <= 0 or (not enabled and self.stop_left < self.stop_cycles - 2):
            return _DONE, fault
        return _STOPPING, fault


def _name(state: F.DriveState | None) -> str:
    return "unknown: no DRIVE_STATUS" if state is None else state.name
