"""The CiA 402 drive state machine, both sides, as pure non-blocking logic.

Drive side (:class:`DriveStateTable`): the states and transitions 0–16 of CiA 402
(figure "state machine of the drive"), driven by the controlword (0x6040), local faults
and the quick-stop option code (0x605A); :meth:`DriveStateTable.statusword` gives 0x6041
with the bits of :data:`canopen.profiles.p402.State402.SW_MASK` for every state.

Master side (:func:`next_controlword`): the one controlword that moves the drive one
transition towards the target state (READY TO SWITCH ON: shutdown; OPERATION ENABLED:
shutdown → switch on → enable operation; SWITCH ON DISABLED: quick stop from OPERATION
ENABLED, else disable voltage).  It never waits:
the loop sends it in this cycle's RPDO and looks at the statusword the next TPDO brings.
Fault reset is not in it (a rising edge of bit 7: :data:`CW_FAULT_RESET`, sent only when
a person asks, ``beamrig control --clear-fault``).

Commands (controlword bits 7, 3, 2, 1, 0; x = ignored):

=================  ============  =======================
command            bits          transitions
=================  ============  =======================
shutdown           0 x 1 1 0     2, 6, 8
switch on          0 0 1 1 1     3 (and 5: disable operation)
enable operation   0 1 1 1 1     4, 16 (3 + 4 from READY TO SWITCH ON)
disable voltage    0 x x 0 x     7, 9, 10, 12
quick stop         0 x 0 1 x     7, 10, 11
fault reset        0 → 1         15
=================  ============  =======================
"""

from __future__ import annotations

from enum import IntEnum

from canopen.profiles.p402 import State402


class State(IntEnum):
    NOT_READY_TO_SWITCH_ON = 0
    SWITCH_ON_DISABLED = 1
    READY_TO_SWITCH_ON = 2
    SWITCHED_ON = 3
    OPERATION_ENABLED = 4
    QUICK_STOP_ACTIVE = 5
    FAULT_REACTION_ACTIVE = 6
    FAULT = 7

    @property
    def label(self) -> str:
        """The state's name as canopen's p402 spells it (``'OPERATION ENABLED'``)."""
        return self.name.replace("_", " ")


CW_SHUTDOWN = State402.CW_SHUTDOWN
CW_SWITCH_ON = State402.CW_SWITCH_ON
CW_ENABLE_OPERATION = State402.CW_OPERATION_ENABLED
CW_DISABLE_VOLTAGE = State402.CW_DISABLE_VOLTAGE
CW_QUICK_STOP = State402.CW_QUICK_STOP
CW_FAULT_RESET = State402.CW_SWITCH_ON_DISABLED  #: 0x80: bit 7, acted on at its rising edge

#: 0x6041 of each state: the SW_MASK value, plus "voltage enabled" (bit 4) where the power
#: stage is on, "remote" (bit 9: the controlword is obeyed) always, and in CST mode bit 12
#: ("target torque used") while the operation is enabled.
SW_VOLTAGE, SW_WARNING, SW_REMOTE, SW_LIMIT, SW_FOLLOWS = 1 << 4, 1 << 7, 1 << 9, 1 << 11, 1 << 12
_POWERED = (State.READY_TO_SWITCH_ON, State.SWITCHED_ON, State.OPERATION_ENABLED,
            State.QUICK_STOP_ACTIVE, State.FAULT_REACTION_ACTIVE)
STATUSWORD = {state: State402.SW_MASK[state.label][1] | (SW_VOLTAGE if state in _POWERED else 0)
              | SW_REMOTE | (SW_FOLLOWS if state is State.OPERATION_ENABLED else 0)
              for state in State}
#: canopen's SW_MASK as (mask, value, state), most specific mask first.
_DECODE = sorted(((mask, value, State[label.replace(" ", "_")])
                  for label, (mask, value) in State402.SW_MASK.items()), key=lambda m: -m[0])


def decode_statusword(sw: int) -> State | None:
    """The state a statusword reports (None: no state matches: a malformed word)."""
    for mask, value, state in _DECODE:
        if sw & mask == value:
            return state
    return None


def _command(cw: int) -> str:
    """The command a controlword carries (bits 7 handled by the caller)."""
    if cw & 0x82 == 0x00:
        return "disable_voltage"
    if cw & 0x86 == 0x02:
        return "quick_stop"
    if cw & 0x87 == 0x06:
        return "shutdown"
    if cw & 0x8F == 0x07:
        return "switch_on"
    if cw & 0x8F == 0x0F:
        return "enable_operation"
    return "none"  # bit 7 set: fault reset only


class DriveStateTable:
    """The drive's 402 state, advanced by controlwords, faults and :meth:`tick`.

    Parameters
    ----------
    quick_stop_option : int
        0x605A: 0–4 end a quick stop in SWITCH ON DISABLED (transition 12, at the next
        :meth:`tick`); 5–8 stay in QUICK STOP ACTIVE (transition 16 may resume).
    """

    def __init__(self, quick_stop_option: int = 2) -> None:
        self.state = State.NOT_READY_TO_SWITCH_ON  # transition 0 at power-on
        self.quick_stop_option = quick_stop_option
        self.fault_code = 0  #: EMCY / 0x603F code of the active fault
        self._last_cw = 0

    @property
    def enabled(self) -> bool:
        """The power stage follows the target torque (OPERATION ENABLED only)."""
        return self.state is State.OPERATION_ENABLED

    @property
    def statusword(self) -> int:
        return STATUSWORD[self.state]

    def tick(self) -> None:
        """The automatic transitions (1, 12 after a quick stop, 14); once per cycle."""
        state = self.state
        if state is State.NOT_READY_TO_SWITCH_ON:
            self.state = State.SWITCH_ON_DISABLED  # 1: self-test done
        elif state is State.FAULT_REACTION_ACTIVE:
            self.state = State.FAULT  # 14: torque is off
        elif state is State.QUICK_STOP_ACTIVE and self.quick_stop_option <= 4:
            self.state = State.SWITCH_ON_DISABLED  # 12: the stop is done (torque mode: zero torque)

    def fault(self, code: int) -> bool:
        """A local fault (13); False if one is already active (the first code stays)."""
        if self.state in (State.FAULT, State.FAULT_REACTION_ACTIVE):
            return False
        self.state = State.FAULT_REACTION_ACTIVE
        self.fault_code = code
        return True

    def quick_stop(self) -> None:
        """Quick stop as a reaction (0x6007 = 3): 11 from OPERATION ENABLED, else 7/10."""
        if self.state is State.OPERATION_ENABLED:
            self.state = State.QUICK_STOP_ACTIVE
        elif self.state in (State.READY_TO_SWITCH_ON, State.SWITCHED_ON):
            self.state = State.SWITCH_ON_DISABLED

    def disable_voltage(self) -> None:
        """Disable voltage as a reaction (0x6007 = 2): 7, 9, 10, 12."""
        if self.state in (State.READY_TO_SWITCH_ON, State.SWITCHED_ON, State.OPERATION_ENABLED,
                          State.QUICK_STOP_ACTIVE):
            self.state = State.SWITCH_ON_DISABLED

    def controlword(self, cw: int) -> None:
        """Apply 0x6040 (an RPDO latched at SYNC, or an SDO write)."""
        rising_reset = cw & 0x80 and not self._last_cw & 0x80
        self._last_cw = cw
        state = self.state
        if state is State.FAULT:
            if rising_reset:
                self.state = State.SWITCH_ON_DISABLED  # 15
                self.fault_code = 0
            return
        if state in (State.FAULT_REACTION_ACTIVE, State.NOT_READY_TO_SWITCH_ON) or cw & 0x80:
            return  # no command is obeyed there; bit 7 set is fault reset only
        command = _command(cw)
        if command == "disable_voltage":
            self.disable_voltage()
        elif command == "quick_stop":
            self.quick_stop()
        elif command == "shutdown":
            if state in (State.SWITCH_ON_DISABLED, State.SWITCHED_ON, State.OPERATION_ENABLED):
                self.state = State.READY_TO_SWITCH_ON  # 2, 6, 8
        elif command == "switch_on":
            if state in (State.READY_TO_SWITCH_ON, State.OPERATION_ENABLED):
                self.state = State.SWITCHED_ON  # 3, 5
        elif command == "enable_operation":
            if state in (State.READY_TO_SWITCH_ON, State.SWITCHED_ON):
                self.state = State.OPERATION_ENABLED  # 3 + 4, 4
            elif state is State.QUICK_STOP_ACTIVE and self.quick_stop_option >= 5:
                self.state = State.OPERATION_ENABLED  # 16


def next_controlword(state: State | None, target: State) -> int:
    """The controlword that moves a drive in ``state`` one step towards ``target``.

    ``target`` is READY TO SWITCH ON (armed: shutdown from SWITCH ON DISABLED, SWITCHED
    ON and OPERATION ENABLED), OPERATION ENABLED (shutdown, switch on, enable operation in
    turn) or SWITCH ON DISABLED (stopped: quick stop from OPERATION ENABLED, disable
    voltage elsewhere).  A drive in FAULT, or one whose statusword is unknown, gets
    disable voltage: a fault reset is a person's decision, not the loop's.
    """
    if state is State.OPERATION_ENABLED and target is not State.OPERATION_ENABLED:
        return CW_QUICK_STOP
    if target is State.SWITCH_ON_DISABLED or state not in _STEPS:
        return CW_DISABLE_VOLTAGE
    if target is State.READY_TO_SWITCH_ON:
        return CW_SHUTDOWN
    return _STEPS[state]


#: The enable sequence: what each state gets on the way to OPERATION ENABLED.
_STEPS = {State.SWITCH_ON_DISABLED: CW_SHUTDOWN, State.READY_TO_SWITCH_ON: CW_SWITCH_ON,
          State.SWITCHED_ON: CW_ENABLE_OPERATION, State.OPERATION_ENABLED: CW_ENABLE_OPERATION}
