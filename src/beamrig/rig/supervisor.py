"""The controller's safety rules: a pure function of the cycle's state → a fault or None.

:class:`CycleState` is what one cycle knows when the loop supervises it: the latest
measurements and drive state (written by :mod:`.intake` as frames come in), the frame
bookkeeping of the cycle (samples missing in a row, cycles without drive status,
cycles with repeated frames) and what the loop adds just before it asks (the phase,
whether the observer state is not finite, the bus-failure verdict of
:meth:`~beamrig.rig.node.BusNode.bus_failure`).  :class:`Limits` are the run's
thresholds, fixed before the loop.

Each rule is one function ``rule(state) -> Fault | None`` in :data:`RULES`, checked in
that order (the first fault is the cause of the stop; a cycle in which the bus fails
and the samples time out reports the bus).  A rule runs in the phases it names: most
guard ARMING and RUNNING; the latched ones (e-stop, a sensor at its range) also
STOPPING, so a run that ends by its duration and then sees an e-stop still reports
it.  A new rule is a function and one :class:`Rule` line in the table; nothing in the
controller changes.  The supervisor never touches the bus, a clock or a log: each
rule is unit-tested on a hand-made state (``tests/rig/test_supervisor.py``).
"""

from __future__ import annotations

import operator
from dataclasses import dataclass
from typing import Callable, NamedTuple

from ..protocol import frames as F
from .phase import Phase

__all__ = ["CycleState", "Fault", "Limits", "Rule", "RULES", "Supervisor", "supervise"]

_FAULT = F.DriveState.FAULT
#: drive fault codes that name the run's cause: a CiA 402 drive that left OPERATION ENABLED by
#: itself (DRIVE_DISABLED), a drive that saw a second master's stream before this controller
#: did (SECOND_MASTER: the same cause, whichever side sees it first); any other is DRIVE_FAULT
_DRIVE_CAUSES = {F.FaultCode.DRIVE_DISABLED: F.FaultCode.DRIVE_DISABLED,
                 F.FaultCode.SECOND_MASTER: F.FaultCode.SECOND_MASTER}


class Fault(NamedTuple):
    """Why the loop stops: the fault code (the event's name) and a message for people."""

    code: F.FaultCode
    message: str


@dataclass(frozen=True)
class Limits:
    """The run's thresholds (from the config and the protocol, fixed before the loop)."""

    sensor_timeout: int  #: cycles without fresh tip + encoder samples (PROTOCOL.md §7)
    status_timeout: int  #: cycles without DRIVE_STATUS while RUNNING
    travel_limit_m: float  #: |W − W_ref| beyond this is TRAVEL_LIMIT (``rig.travel_limit`` in m)
    duplicate_node_cycles: int  #: cycles in a row with repeated frames: a second node
    speed_limit_mps: float = float("inf")  #: |W_t| beyond this is TRAVEL_LIMIT (``rig.speed_limit_m_per_s``)
    start_window_m: float = float("inf")  #: arming travel beyond this refuses ENABLE (``rig.start_window_m``)
    reference: str = "absolute"  #: ``rig.reference``, for the messages
    #: |W_ref| beyond this refuses ENABLE (``rig.reference_limit_m``, unset: the travel limit)
    reference_limit_m: float = float("inf")


@dataclass(slots=True)
class CycleState:
    """What the supervisor sees of one cycle (mutated in place: no allocation per cycle)."""

    limits: Limits
    phase: Phase = Phase.ARMING
    # latest measurements (SI), as the intake took them
    w0_m: float = 0.0
    phi0_rad: float = 0.0
    wt0_mps: float = float("nan")  #: NaN: no TIP_RATE heard
    base_m: float = 0.0
    base_mps: float = float("nan")  #: W_t as the encoder or drive measured it (NaN: not measured)
    reference_m: float = 0.0  #: W_ref (rig/stage.py): the law and the travel limit act on W − W_ref
    base_speed_mps: float = 0.0  #: |W_t| of the latest fresh encoder sample
    arming_span_m: float = 0.0  #: the stage's peak-to-peak travel over the arming samples
    arming_samples: int = 0  #: fresh encoder samples taken while arming (``rig.arming_s`` counts them)
    # the drive, as its last status (or backend) reported it; None: nothing heard yet
    drive_state: F.DriveState | None = None
    drive_fault: F.FaultCode = F.FaultCode.NONE
    drive_armed: bool = False
    drive_fault_detail: str = ""  #: the backend's more-on-the-fault text (set on FAULT)
    # frame bookkeeping of the cycles so far
    sampling: bool = False  #: a fresh sample has come (the sensor timeout counts after it)
    missing: int = 0  #: the tip + encoder sample's age: SYNCs since the newest one both answered (rig/intake.py)
    status_age: int = 0  #: SYNCs since the newest one a DRIVE_STATUS answered
    duplicate_cycles: int = 0  #: cycles in a row with a repeated cycle frame
    disabled_cycles: int = 0  #: RUNNING cycles in a row with a fresh drive status not ENABLED
    second_master: str = ""  #: what the intake saw of another master, once established (rig/masters.py)
    conflicts: int = 0  #: repeated frames whose payload differed from the one taken
    # latched by the intake: acted on whatever else happens
    estop: bool = False  #: an ESTOP frame came (acted on by ID alone, PROTOCOL.md §4)
    saturation: str = ""  #: "<FRAME>: <flags>" of the first sensor at its range
    # set by the loop just before it asks
    non_finite: bool = False  #: the observer state (or the command) is not finite
    bus_failure: str | None = None  #: :meth:`BusNode.bus_failure`'s verdict

    @property
    def timed_out(self) -> bool:
        """The samples have been missing for the sensor timeout (after the first one)."""
        return self.sampling and self.missing >= self.limits.sensor_timeout


Check = Callable[[CycleState], "Fault | None"]


class Rule(NamedTuple):
    """One safety rule: its name (for docs and tests), the check, the last phase it guards
    (from ARMING on), and the state field it ``watches``: when that field is at rest
    (falsy: 0, False, "", None) the rule cannot fire and the supervisor does not call it.
    A healthy cycle then costs a C-level ``getattr`` per watched rule instead of a Python
    call (on the loop thread, after a sleep, each call costs microseconds); a rule that
    watches nothing (None) is called every cycle.  ``tests/rig/test_supervisor.py``
    checks that no rule fires with its watched field at rest."""

    name: str
    check: Check
    until: Phase = Phase.RUNNING
    watches: str | None = None


# ------------------------------------------------------------------ the rules

def emergency_stop(s: CycleState) -> Fault | None:
    if s.estop:
        return Fault(F.FaultCode.EMERGENCY_STOP, "e-stop frame received")
    return None


def sensor_at_range(s: CycleState) -> Fault | None:
    if s.saturation:  # PROTOCOL.md §8: a sensor's saturated flag is a travel-limit event
        return Fault(F.FaultCode.TRAVEL_LIMIT, f"{s.saturation} (sensor at its range)")
    return None


def bus_failed(s: CycleState) -> Fault | None:
    if s.bus_failure:  # the cause of a sensor timeout, when both
        return Fault(F.FaultCode.INTERNAL, s.bus_failure)
    return None


def second_master(s: CycleState) -> Fault | None:
    if s.second_master:  # before the timeouts and the drive faults a second master causes
        return Fault(F.FaultCode.SECOND_MASTER, f"{s.second_master}: a second master on the bus")
    return None


def sensor_timeout(s: CycleState) -> Fault | None:
    if s.sampling and s.missing >= s.limits.sensor_timeout:  # CycleState.timed_out, without a call
        return Fault(F.FaultCode.SENSOR_TIMEOUT,
                     f"no valid tip-sensor and encoder frames for {s.missing} cycles")
    return None


def non_finite_state(s: CycleState) -> Fault | None:
    if s.non_finite:
        return Fault(F.FaultCode.NON_FINITE_STATE, "observer state is not finite")
    return None


def travel_limit(s: CycleState) -> Fault | None:
    if abs(s.base_m - s.reference_m) > s.limits.travel_limit_m:
        return Fault(F.FaultCode.TRAVEL_LIMIT,
                     f"base at {s.base_m:+.6f} m, {s.base_m - s.reference_m:+.6f} m from W_ref "
                     f"{s.reference_m:+.6f} m (rig.reference: {s.limits.reference}), beyond the travel "
                     f"limit {s.limits.travel_limit_m:.6f} m")
    return None


def speed_limit(s: CycleState) -> Fault | None:
    if s.base_speed_mps > s.limits.speed_limit_mps:
        return Fault(F.FaultCode.TRAVEL_LIMIT, f"base speed {s.base_speed_mps:.4f} m/s beyond the speed "
                                               f"limit {s.limits.speed_limit_mps:g} m/s (rig.speed_limit_m_per_s)")
    return None


def start_window(s: CycleState) -> Fault | None:
    # guards ARMING only (its Rule); not while frames repeat: two encoders' readings are not a
    # motion of the stage, and the duplicate_node rule names that cause
    if s.arming_span_m > s.limits.start_window_m and not s.duplicate_cycles:
        return Fault(F.FaultCode.ENABLE_REJECTED,
                     f"enabling refused: the stage moved {s.arming_span_m * 1e3:.3f} mm while arming "
                     f"(the force zero), more than rig.start_window_m {s.limits.start_window_m * 1e3:g} mm")
    return None


def reference_limit(s: CycleState) -> Fault | None:
    # guards ARMING only: W_ref is fixed at enable; a stage resting far off encoder zero
    # would travel ±travel_limit about that far point
    if abs(s.reference_m) > s.limits.reference_limit_m:
        return Fault(F.FaultCode.ENABLE_REJECTED,
                     f"enabling refused: W_ref {s.reference_m:+.6f} m (where the stage rests, rig.reference: "
                     f"{s.limits.reference}) is farther from encoder zero than rig.reference_limit_m "
                     f"{s.limits.reference_limit_m:.6f} m (unset: the travel limit)")
    return None


def drive_fault(s: CycleState) -> Fault | None:
    if s.drive_state is _FAULT:  # the drive's own verdict, where it names the cause
        code = _DRIVE_CAUSES.get(s.drive_fault, F.FaultCode.DRIVE_FAULT)
        return Fault(code, f"drive reports FAULT {s.drive_fault.name}{s.drive_fault_detail}")
    return None


def drive_status_timeout(s: CycleState) -> Fault | None:
    if s.phase is Phase.RUNNING and s.status_age >= s.limits.status_timeout:
        return Fault(F.FaultCode.DRIVE_FAULT, f"no drive status for {s.status_age} cycles")
    return None


def drive_disabled(s: CycleState) -> Fault | None:
    if s.disabled_cycles >= s.limits.status_timeout:
        state = "unknown" if s.drive_state is None else s.drive_state.name
        return Fault(F.FaultCode.DRIVE_DISABLED,
                     f"drive reports {state}, not ENABLED, for {s.disabled_cycles} cycles while running "
                     "(no FAULT)")
    return None


def duplicate_node(s: CycleState) -> Fault | None:
    if s.duplicate_cycles >= s.limits.duplicate_node_cycles:
        return Fault(F.FaultCode.DUPLICATE_NODE,
                     f"repeated or conflicting sensor/drive frames in {s.duplicate_cycles} cycles "
                     f"in a row ({s.conflicts} conflicting): a second node answers SYNC")
    return None


#: Every rule, in the order the first fault wins.
RULES: tuple[Rule, ...] = (
    Rule("emergency_stop", emergency_stop, Phase.STOPPING, "estop"),
    Rule("sensor_at_range", sensor_at_range, Phase.STOPPING, "saturation"),
    Rule("bus_failed", bus_failed, watches="bus_failure"),
    Rule("second_master", second_master, watches="second_master"),
    Rule("sensor_timeout", sensor_timeout, watches="missing"),
    Rule("non_finite_state", non_finite_state, watches="non_finite"),
    Rule("travel_limit", travel_limit),
    Rule("speed_limit", speed_limit),  # (the base speed is never at rest while the stage moves)
    Rule("start_window", start_window, Phase.ARMING, "arming_span_m"),
    Rule("reference_limit", reference_limit, Phase.ARMING, "reference_m"),
    Rule("drive_fault", drive_fault),
    Rule("drive_status_timeout", drive_status_timeout, watches="status_age"),
    Rule("drive_disabled", drive_disabled, watches="disabled_cycles"),
    Rule("duplicate_node", duplicate_node, watches="duplicate_cycles"),
)


class Supervisor:
    """``rules`` as the loop runs them: per phase (picked by index), the rules that guard
    it as (watched field, check) pairs; a rule is called only when its field is not at rest.

    A healthy cycle has every watched field at rest: one C-level ``attrgetter`` reads them
    all, and only the rules that watch nothing are called (in a 1 kHz loop, after its sleep,
    the per-rule Python loop cost 4.2 µs of the compute phase at the median, this 3.0 µs)."""

    def __init__(self, rules: tuple[Rule, ...] = RULES) -> None:
        self.rules = rules
        self._by_phase = [tuple((rule.watches, rule.check) for rule in rules if phase <= rule.until)
                          for phase in Phase]
        self._quiet = [(_watched_getter(guard), tuple(check for watches, check in guard if watches is None))
                       for guard in self._by_phase]

    def __call__(self, state: CycleState) -> Fault | None:
        """The first fault of the rules that holds for ``state`` in its phase, else None."""
        watched, unwatched = self._quiet[state.phase]
        if not any(watched(state)):  # no watched rule can fire: the others, in their order
            for check in unwatched:
                if (fault := check(state)) is not None:
                    return fault
            return None
        for watches, check in self._by_phase[state.phase]:
            if (watches is None or getattr(state, watches)) and (fault := check(state)) is not None:
                return fault
        return None


def _watched_getter(guard: tuple[tuple[str | None, Check], ...]) -> Callable[[CycleState], tuple[object, ...]]:
    """A function of the state that returns the watched fields of ``guard`` as a tuple."""
    fields = [watches for watches, _ in guard if watches is not None]
    if not fields:
        return lambda _state: ()
    getter = operator.attrgetter(*fields)
    return getter if len(fields) > 1 else lambda state: (getter(state),)


_DEFAULT = Supervisor()


def supervise(state: CycleState, rules: tuple[Rule, ...] | None = None) -> Fault | None:
    """The first fault of ``rules`` (default :data:`RULES`) that holds for ``state``, else None."""
    return (_DEFAULT if rules is None else Supervisor(rules))(state)
