"""The live run's phases: the drive's enable and disable handshakes, and the end of the run.

:class:`PhaseSequencer` moves a run ARMING → RUNNING → STOPPING → DONE
(:class:`~beamrig.rig.phase.Phase`), once per cycle after the command is sent:

* ARMING: zero commands until the samples are fresh and the drive reports armed, then
  ENABLE (at most ``CONTROL_RETRY_CYCLES`` requests) until it reports ENABLED; not
  enabled within the enable timeout (or refused) is an ``ENABLE_REJECTED`` fault;
* RUNNING: until the run's duration (counted in cycles from the enable);
* STOPPING: zero force and DISABLE until the drive confirms, at most :data:`STOP_CYCLES`
  cycles; a drive still ENABLED after :data:`DISABLE_CONFIRM_CYCLES` DISABLE requests cannot
  be stopped by disabling it: the loop asserts ESTOP (``estop``) and says so in the event
  (PROTOCOL.md §8).

It decides from the cycle's :class:`~beamrig.rig.supervisor.CycleState` and returns the
next phase and a fault (or None); it sends only the drive requests.
"""

from __future__ import annotations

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
STOP_CYCLES = 20  #: cycles of zero force / DISABLE before the loop ends
#: DISABLE requests (one a cycle) without a DISABLED status before the loop sends ESTOP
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
    """

    def __init__(self, drive: _Requests, event: Callable[[str, str, str], object], *,
                 rate_hz: float, duration_s: float | None,
                 estop: Callable[[], str] = lambda: "no ESTOP sender") -> None:
        self.drive = drive
        self.event = event
        self.estop = estop
        self.rate_hz = rate_hz
        self.duration_s = duration_s
        enable_s = ENABLE_TIMEOUT_S if duration_s is None else min(ENABLE_TIMEOUT_S, duration_s)
        self.enable_timeout_cycles = max(round(enable_s * rate_hz), ENABLE_MIN_CYCLES)
        self._run_cycles = None if duration_s is None else duration_s * rate_hz
        self.run_start_cycle = 0  #: the cycle the drive reported ENABLED
        self.enable_requests = self.disable_requests = 0  #: DRIVE_CONTROL requests sent
        self.stop_left = STOP_CYCLES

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
        if state.sampling and state.missing == 0 and state.drive_armed:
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
        if enabled and self.disable_requests < DISABLE_CONFIRM_CYCLES:
            self.drive.request(F.DriveRequest.DISABLE)
            self.disable_requests += 1
        elif enabled and self.disable_requests == DISABLE_CONFIRM_CYCLES:
            self.disable_requests += 1  # once: the loop keeps ESTOP asserted while it stops
            message = (f"drive still ENABLED after {DISABLE_CONFIRM_CYCLES} DISABLE requests "
                       f"(one a cycle): {self.estop()}")
            self.event("error", EventName.DISABLE_UNCONFIRMED, message)
            fault = Fault(F.FaultCode.DRIVE_FAULT, message)  # the run's fault, unless it has one
        self.stop_left -= 1
        if self.stop_left <= 0 or (not enabled and self.stop_left < STOP_CYCLES - 2):
            return _DONE, fault
        return _STOPPING, fault


def _name(state: F.DriveState | None) -> str:
    return "unknown: no DRIVE_STATUS" if state is None else state.name
