"""The CiA 402 state machine: every transition of the state table, both directions, the
fault-reset edge, the statusword of every state, and the master's controlword steps."""

import pytest
from canopen.profiles.p402 import State402

from beamrig.cia402.state import (CW_DISABLE_VOLTAGE, CW_ENABLE_OPERATION, CW_FAULT_RESET,
                                  CW_QUICK_STOP, CW_SHUTDOWN, CW_SWITCH_ON, STATUSWORD,
                                  DriveStateTable, State, decode_statusword, next_controlword)

SOD, RTSO, SO, OE = State.SWITCH_ON_DISABLED, State.READY_TO_SWITCH_ON, State.SWITCHED_ON, State.OPERATION_ENABLED
QSA, FRA, FAULT, NRTSO = State.QUICK_STOP_ACTIVE, State.FAULT_REACTION_ACTIVE, State.FAULT, State.NOT_READY_TO_SWITCH_ON
_PATH = {SOD: [], RTSO: [CW_SHUTDOWN], SO: [CW_SHUTDOWN, CW_SWITCH_ON],
         OE: [CW_SHUTDOWN, CW_SWITCH_ON, CW_ENABLE_OPERATION],
         QSA: [CW_SHUTDOWN, CW_SWITCH_ON, CW_ENABLE_OPERATION, CW_QUICK_STOP]}


def table_in(state: State, quick_stop_option: int = 2) -> DriveStateTable:
    table = DriveStateTable(quick_stop_option)
    assert table.state is NRTSO
    table.tick()  # transitions 0, 1: power-on, self-test
    if state in (FRA, FAULT):
        table.fault(0x2310)
        if state is FAULT:
            table.tick()
    for cw in _PATH.get(state, []):
        table.controlword(cw)
    assert table.state is state
    return table


# (number, from, controlword, to); bits 7 3 2 1 0 per CiA 402, other bits set to show they are ignored
TRANSITIONS = [
    (2, SOD, CW_SHUTDOWN, RTSO),
    (3, RTSO, CW_SWITCH_ON, SO),
    (4, SO, CW_ENABLE_OPERATION, OE),
    (5, OE, CW_SWITCH_ON, SO),  # disable operation
    (6, SO, CW_SHUTDOWN, RTSO),
    (7, RTSO, CW_DISABLE_VOLTAGE, SOD),
    (7, RTSO, CW_QUICK_STOP, SOD),
    (8, OE, CW_SHUTDOWN, RTSO),
    (9, OE, CW_DISABLE_VOLTAGE, SOD),
    (10, SO, CW_DISABLE_VOLTAGE, SOD),
    (10, SO, CW_QUICK_STOP, SOD),
    (11, OE, CW_QUICK_STOP, QSA),
    (12, QSA, CW_DISABLE_VOLTAGE, SOD),
    (3, RTSO, CW_ENABLE_OPERATION, OE),  # 3 + 4: "switch on + enable operation" at once
]


@pytest.mark.parametrize("number, start, cw, end", TRANSITIONS,
                         ids=[f"{n}:{a.name}->{b.name}:0x{c:02X}" for n, a, c, b in TRANSITIONS])
def test_each_transition(number, start, cw, end):
    table = table_in(start)
    table.controlword(cw | 0x7F70)  # manufacturer and mode bits do not change the command
    assert table.state is end


@pytest.mark.parametrize("start", [SOD, RTSO, SO, OE, QSA])
@pytest.mark.parametrize("cw", [CW_SHUTDOWN, CW_SWITCH_ON, CW_ENABLE_OPERATION, CW_DISABLE_VOLTAGE, CW_QUICK_STOP])
def test_commands_outside_the_table_leave_the_state(start, cw):
    allowed = {(a, c): b for _, a, c, b in TRANSITIONS}
    table = table_in(start, quick_stop_option=6)  # QSA stays (no 12 by itself, 16 allowed)
    table.controlword(cw)
    expected = allowed.get((start, cw), start)
    if (start, cw) == (QSA, CW_ENABLE_OPERATION):
        expected = OE  # 16
    if start is OE and cw == CW_ENABLE_OPERATION or start is SOD and cw in (CW_DISABLE_VOLTAGE, CW_QUICK_STOP):
        expected = start
    assert table.state is expected


def test_quick_stop_ends_by_itself_for_option_codes_0_to_4_and_resumes_for_5_to_8():
    table = table_in(QSA, quick_stop_option=2)
    table.controlword(CW_ENABLE_OPERATION)  # 16 is not allowed with option 2
    assert table.state is QSA
    table.tick()  # 12: the stop is done
    assert table.state is SOD
    table = table_in(QSA, quick_stop_option=6)
    table.tick()
    assert table.state is QSA
    table.controlword(CW_ENABLE_OPERATION)  # 16
    assert table.state is OE


@pytest.mark.parametrize("start", [SOD, RTSO, SO, OE, QSA])
def test_a_fault_from_every_state_goes_through_fault_reaction_to_fault(start):
    table = table_in(start)
    assert table.fault(0x7300)  # 13
    assert table.state is FRA and not table.enabled
    table.controlword(CW_ENABLE_OPERATION)  # nothing is obeyed during the reaction
    assert table.state is FRA
    table.tick()  # 14
    assert table.state is FAULT and table.fault_code == 0x7300
    assert not table.fault(0x2310) and table.fault_code == 0x7300  # the first cause stays


def test_fault_reset_acts_on_the_rising_edge_of_bit_7_only():
    table = table_in(FAULT)
    for cw in (CW_SHUTDOWN, CW_SWITCH_ON, CW_ENABLE_OPERATION, CW_DISABLE_VOLTAGE):
        table.controlword(cw)
        assert table.state is FAULT
    table.controlword(CW_FAULT_RESET)  # 0 → 1: 15
    assert table.state is SOD and table.fault_code == 0
    table = table_in(FAULT)
    table.controlword(CW_FAULT_RESET | CW_SHUTDOWN)  # edge, with other bits: still reset only
    assert table.state is SOD
    table.controlword(CW_FAULT_RESET | CW_SHUTDOWN)  # bit 7 held: not a command
    assert table.state is SOD
    table.fault(0x2310)
    table.tick()
    table.controlword(CW_FAULT_RESET)  # bit 7 still high from before the fault: no edge
    assert table.state is FAULT
    table.controlword(CW_DISABLE_VOLTAGE)
    table.controlword(CW_FAULT_RESET)
    assert table.state is SOD


@pytest.mark.parametrize("state", list(State))
def test_statusword_of_every_state(state):
    sw = STATUSWORD[state]
    mask, value = State402.SW_MASK[state.label]
    assert sw & mask == value
    assert decode_statusword(sw) is state
    assert sw & 1 << 9  # remote
    assert bool(sw & 1 << 4) == (state in (RTSO, SO, OE, QSA, FRA))  # voltage enabled
    assert bool(sw & 1 << 6) == (state is SOD)  # switch on disabled
    if state in (RTSO, SO, OE):
        assert sw & 1 << 5  # quick stop bit: 1 = not stopping
    if state is QSA:
        assert not sw & 1 << 5
    assert bool(sw & 1 << 3) == (state in (FRA, FAULT))
    assert bool(sw & 1 << 12) == (state is OE)  # CST: target torque followed


def test_master_steps_enable_and_stop_the_drive():
    table = table_in(SOD)
    seen = []
    for _ in range(5):
        table.controlword(next_controlword(table.state, OE))
        seen.append(table.state)
    assert seen == [RTSO, SO, OE, OE, OE]
    assert next_controlword(OE, SOD) == CW_QUICK_STOP  # every stop: quick stop first
    table.controlword(next_controlword(table.state, SOD))
    assert table.state is QSA
    table.tick()
    assert next_controlword(table.state, SOD) == CW_DISABLE_VOLTAGE
    assert next_controlword(FAULT, OE) == CW_DISABLE_VOLTAGE  # never a fault reset
    assert next_controlword(None, OE) == CW_DISABLE_VOLTAGE  # a malformed statusword
    assert next_controlword(SOD, RTSO) == CW_SHUTDOWN  # arming
    assert next_controlword(OE, RTSO) == CW_QUICK_STOP


def test_a_malformed_statusword_decodes_to_none():
    assert decode_statusword(0x0001) is None  # "ready" without "switch on disabled" or the others
