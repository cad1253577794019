"""Each safety rule of the controller on a hand-made cycle state: no bus, no loop."""

import math

import pytest

from beamrig.protocol import frames as F
from beamrig.rig import supervisor as S
from beamrig.rig.phase import Phase
from beamrig.rig.supervisor import CycleState, Fault, Limits, RULES, supervise

LIMITS = Limits(sensor_timeout=20, status_timeout=20, travel_limit_m=0.01, duplicate_node_cycles=10,
                speed_limit_mps=0.5, start_window_m=0.005, reference_limit_m=0.05)


def _state(**fields) -> CycleState:
    """A healthy RUNNING cycle (fresh samples, drive ENABLED), with ``fields`` changed."""
    state = CycleState(LIMITS, phase=Phase.RUNNING, drive_state=F.DriveState.ENABLED,
                       drive_armed=True, sampling=True)
    for name, value in fields.items():
        setattr(state, name, value)
    return state


#: (rule, the state that breaks it, the fault code, words of the message)
BROKEN = [
    ("emergency_stop", dict(estop=True), F.FaultCode.EMERGENCY_STOP, "e-stop"),
    ("sensor_at_range", dict(saturation="TIP_SENSOR: tip_displacement_saturated"),
     F.FaultCode.TRAVEL_LIMIT, "tip_displacement_saturated (sensor at its range)"),
    ("bus_failed", dict(bus_failure="bus receive failed 3 times"), F.FaultCode.INTERNAL, "receive failed"),
    ("second_master", dict(second_master="12 frames on master IDs this controller did not send"),
     F.FaultCode.SECOND_MASTER, "did not send: a second master on the bus"),
    ("sensor_timeout", dict(missing=20), F.FaultCode.SENSOR_TIMEOUT, "for 20 cycles"),
    ("non_finite_state", dict(non_finite=True), F.FaultCode.NON_FINITE_STATE, "not finite"),
    ("travel_limit", dict(base_m=-0.0101), F.FaultCode.TRAVEL_LIMIT,
     "-0.010100 m from W_ref +0.000000 m (rig.reference: absolute), beyond the travel limit 0.010000"),
    ("speed_limit", dict(base_speed_mps=0.51), F.FaultCode.TRAVEL_LIMIT,
     "base speed 0.5100 m/s beyond the speed limit 0.5 m/s (rig.speed_limit_m_per_s)"),
    ("start_window", dict(arming_span_m=0.0061), F.FaultCode.ENABLE_REJECTED,
     "enabling refused: the stage moved 6.100 mm while arming (the force zero), more than "
     "rig.start_window_m 5 mm"),
    ("reference_limit", dict(reference_m=0.0601, base_m=0.0601), F.FaultCode.ENABLE_REJECTED,
     "enabling refused: W_ref +0.060100 m (where the stage rests, rig.reference: absolute) is farther "
     "from encoder zero than rig.reference_limit_m 0.050000 m"),
    ("drive_fault", dict(drive_state=F.DriveState.FAULT, drive_fault=F.FaultCode.COMMAND_TIMEOUT,
                         drive_fault_detail=" (more)"), F.FaultCode.DRIVE_FAULT, "FAULT COMMAND_TIMEOUT (more)"),
    ("drive_status_timeout", dict(status_age=20), F.FaultCode.DRIVE_FAULT, "no drive status for 20"),
    ("drive_disabled", dict(drive_state=F.DriveState.DISABLED, disabled_cycles=20), F.FaultCode.DRIVE_DISABLED,
     "drive reports DISABLED, not ENABLED, for 20 cycles while running"),
    ("duplicate_node", dict(duplicate_cycles=10, conflicts=4), F.FaultCode.DUPLICATE_NODE, "(4 conflicting)"),
]


def test_a_healthy_cycle_has_no_fault_in_any_phase():
    for phase in Phase:
        assert supervise(_state(phase=phase)) is None


def test_every_rule_of_the_table_is_tested_here():
    assert [rule.name for rule in RULES] == [name for name, *_ in BROKEN]


@pytest.mark.parametrize("name, fields, code, words", BROKEN, ids=[b[0] for b in BROKEN])
def test_each_rule_fires_on_its_condition_alone(name, fields, code, words):
    rule = next(r for r in RULES if r.name == name)
    assert rule.check(_state()) is None
    fault = rule.check(_state(**fields))
    assert isinstance(fault, Fault) and fault.code is code and words in fault.message
    phase = min(rule.until, Phase.RUNNING)  # a state of a phase the rule guards
    assert supervise(_state(phase=phase, **fields)) == fault  # no other rule fires on this state


@pytest.mark.parametrize("name, fields, code, words", BROKEN, ids=[b[0] for b in BROKEN])
def test_each_rule_guards_only_its_phases(name, fields, code, words):
    rule = next(r for r in RULES if r.name == name)
    for phase in Phase:
        fault = supervise(_state(phase=phase, **fields))
        if phase <= rule.until and not (name == "drive_status_timeout" and phase is Phase.ARMING):
            assert fault is not None and fault.code is code, phase
        else:
            assert fault is None, phase


def test_the_latched_rules_also_guard_stopping_and_the_others_not():
    latched = {rule.name for rule in RULES if rule.until is Phase.STOPPING}
    assert latched == {"emergency_stop", "sensor_at_range"}
    assert {rule.name for rule in RULES if rule.until is Phase.ARMING} == {"start_window", "reference_limit"}
    assert all(rule.until in (Phase.ARMING, Phase.RUNNING, Phase.STOPPING) for rule in RULES)


def test_the_travel_limit_acts_on_w_minus_the_reference():
    """A stage 30 mm off encoder zero with W_ref there is inside a 10 mm limit; 10.1 mm from it is not."""
    assert supervise(_state(base_m=0.030, reference_m=0.030)) is None
    assert supervise(_state(base_m=0.0301, reference_m=0.0201)) is None
    fault = supervise(_state(base_m=0.0403, reference_m=0.0302))
    assert fault is not None and fault.code is F.FaultCode.TRAVEL_LIMIT and "+0.010100 m from W_ref" in fault.message


WATCHED = [b for b in BROKEN if next(r for r in RULES if r.name == b[0]).watches is not None]


@pytest.mark.parametrize("name, fields, code, words", WATCHED, ids=[b[0] for b in WATCHED])
def test_no_rule_fires_with_its_watched_field_at_rest(name, fields, code, words):
    """The supervisor skips a rule whose watched field is falsy: that must be safe."""
    rule = next(r for r in RULES if r.name == name)
    at_rest = {**fields, rule.watches: type(getattr(_state(**fields), rule.watches))()}
    for phase in Phase:
        assert rule.check(_state(phase=phase, **at_rest)) is None


def test_a_watched_rule_is_skipped_and_an_unwatched_one_called():
    calls = []

    def spy(s):
        calls.append(s.missing)

    rules = (S.Rule("watched", spy, watches="missing"), S.Rule("always", spy))
    S.Supervisor(rules)(_state(missing=0))
    S.Supervisor(rules)(_state(missing=3))
    assert calls == [0, 3, 3]


def _every_rule_in_order(state):
    """The reference: every rule that guards the phase called in table order, no skipping."""
    for rule in RULES:
        if state.phase <= rule.until and (fault := rule.check(state)) is not None:
            return fault
    return None


def test_the_supervisor_agrees_with_calling_every_rule_on_random_states():
    """The healthy-cycle shortcut (one attrgetter of the watched fields) and the skipping of
    watched rules at rest give the reference's fault, on states with any rules broken."""
    import random

    rng = random.Random(23)
    for _ in range(3000):
        broken = rng.sample(BROKEN, rng.choice((0, 0, 1, 1, 2, 3)))
        fields = {k: v for _, f, _, _ in broken for k, v in f.items()}
        state = _state(phase=rng.choice(list(Phase)), **fields)
        if rng.random() < 0.2:
            state.sampling = False
        assert supervise(state) == _every_rule_in_order(state), (state.phase, fields)


def test_the_first_rule_in_the_table_is_the_cause():
    both = _state(missing=25, bus_failure="bus receive failed 3 times in a row")
    assert supervise(both).code is F.FaultCode.INTERNAL  # the bus is why the samples stopped
    assert supervise(_state(estop=True, non_finite=True)).code is F.FaultCode.EMERGENCY_STOP


def test_the_sensor_timeout_counts_only_after_the_first_sample():
    assert supervise(_state(sampling=False, missing=1000)) is None
    assert supervise(_state(missing=19)) is None
    assert supervise(_state(missing=20)).code is F.FaultCode.SENSOR_TIMEOUT


def test_the_travel_limit_is_symmetric_and_exclusive():
    assert supervise(_state(base_m=0.01)) is None
    assert supervise(_state(base_m=-0.01)) is None
    assert supervise(_state(base_m=math.nextafter(0.01, 1.0))).code is F.FaultCode.TRAVEL_LIMIT


def test_a_drive_that_left_enabled_by_itself_is_drive_disabled_not_drive_fault():
    left = _state(drive_state=F.DriveState.FAULT, drive_fault=F.FaultCode.DRIVE_DISABLED)
    assert supervise(left).code is F.FaultCode.DRIVE_DISABLED
    assert supervise(_state(disabled_cycles=19, drive_state=F.DriveState.DISABLED)) is None


def test_a_drive_that_saw_the_second_master_first_names_it_too():
    seen = _state(drive_state=F.DriveState.FAULT, drive_fault=F.FaultCode.SECOND_MASTER)
    assert supervise(seen).code is F.FaultCode.SECOND_MASTER
    other = _state(drive_state=F.DriveState.FAULT, drive_fault=F.FaultCode.COMMAND_TIMEOUT)
    assert supervise(other).code is F.FaultCode.DRIVE_FAULT


def test_a_second_master_is_the_cause_before_the_timeouts_it_makes():
    assert supervise(_state(second_master="x", missing=25, status_age=25)).code is F.FaultCode.SECOND_MASTER


def test_nothing_heard_from_the_drive_is_no_drive_fault():
    assert supervise(_state(drive_state=None)) is None
    assert supervise(_state(drive_state=F.DriveState.DISABLED)) is None


def test_a_new_rule_is_one_table_entry():
    def too_hot(s):
        return Fault(F.FaultCode.INTERNAL, "too hot") if s.w0_m > 1.0 else None

    rules = (*RULES, S.Rule("too_hot", too_hot))
    assert supervise(_state(w0_m=2.0), rules).message == "too hot"
    assert supervise(_state(w0_m=2.0)) is None
