"""Fast encoders and decoders for the beamrig frames (precompiled :mod:`struct`, no cantools).

Built once before a control loop starts; each call then packs or unpacks one frame
with a handful of integer operations, so an encode plus a checked decode stays
around a microsecond in CPython.  Scaling, ranges and clamping rules come from
:mod:`beamrig.protocol.frames`:

* measurements (tip displacement/rotation/velocity, base position/velocity) are
  **saturated** at their range and the frame's ``*_saturated`` flag is set;
* force command, applied force, enums and the SYNC period are **rejected** out of
  range (:class:`~beamrig.errors.ProtocolError`): a controller must saturate itself;
* counters (SYNC cycle, the command's cycle echo, heartbeat) **wrap**;
* NaN is rejected everywhere.

The decoder returns ``(kind, values, status)``: ``values`` is a tuple in the order
of the frame's payload signals (``frames.<FRAME>.signals``), in SI units, or None
when the frame cannot be trusted (``WRONG_CRC``, ``WRONG_DLC``, ``UNKNOWN_ID``).
"""

from __future__ import annotations

import struct
from collections.abc import Callable, Mapping
from enum import IntEnum
from typing import Any, TypeVar

from ..errors import ProtocolError
from . import frames as F
from .e2e import E2EChecker, E2EProtector, FrameStatus, SequenceChecker

_OK = FrameStatus.OK
_REPEATED = FrameStatus.REPEATED
_WRONG_DLC = FrameStatus.WRONG_DLC
_WRONG_CRC = FrameStatus.WRONG_CRC
_OUT_OF_RANGE = FrameStatus.OUT_OF_RANGE

# Bytes 1..7 of the protected frames; an int24 is packed as low uint16 + high int8.
_TWO_INT24 = struct.Struct("<BHbHb")  # counter|flags, a.lo, a.hi, b.lo, b.hi
_ONE_INT24 = struct.Struct("<BHb3x")
_COMMAND = struct.Struct("<BiH")  # counter, force, cycle
_STATUS = struct.Struct("<BBBi")  # counter|flags, state, fault, applied force
_CONTROL = struct.Struct("<BB5x")  # counter, request
# Whole frames, for decoding (byte 0 = CRC).
_TWO_INT24_FRAME = struct.Struct("<BBHbHb")
_ONE_INT24_FRAME = struct.Struct("<BBHb3x")
_COMMAND_FRAME = struct.Struct("<BBiH")
_STATUS_FRAME = struct.Struct("<BBBBi")
_CONTROL_FRAME = struct.Struct("<BBB5x")
_SYNC = struct.Struct("<IH")
_ESTOP = struct.Struct("<BB")
_EMCY = struct.Struct("<BBHI")
_HEARTBEAT = struct.Struct("<BBB")

_FLAG_A = 0x10  # byte 1 bit 4: first flag of the frame
_FLAG_B = 0x20  # byte 1 bit 5: second flag


def _signal(frame: F.Frame, name: str) -> F.Signal:
    return next(sig for sig in frame.signals if sig.name == name)


# Scales and limits from the frame table (the struct layouts above mirror its bit positions;
# tests/protocol checks both against the DBC through cantools).
_LENGTH = _signal(F.TIP_SENSOR, "tip_displacement")  # same for base_position
_ANGLE = _signal(F.TIP_SENSOR, "tip_rotation")
_VELOCITY = _signal(F.BASE_ENCODER, "base_velocity")  # same for tip_velocity
_FORCE = _signal(F.FORCE_COMMAND, "force")  # same for applied_force


def _maximum(signal: F.Signal) -> float:
    """The signal's valid maximum (every measured and force signal has one)."""
    if signal.maximum is None:
        raise ValueError(f"frames.py: {signal.name} needs a maximum")
    return signal.maximum


_L_SCALE, _L_LIMIT, _L_RAW = _LENGTH.scale, _maximum(_LENGTH), _LENGTH.raw_maximum
_A_SCALE, _A_LIMIT, _A_RAW = _ANGLE.scale, _maximum(_ANGLE), _ANGLE.raw_maximum
_V_SCALE, _V_LIMIT, _V_RAW = _VELOCITY.scale, _maximum(_VELOCITY), _VELOCITY.raw_maximum
_F_SCALE, _F_LIMIT, _F_RAW = _FORCE.scale, _maximum(_FORCE), _FORCE.raw_maximum

_E = TypeVar("_E", bound=IntEnum)


def _lookup(enum: type[_E]) -> dict[int, _E]:
    return {int(member): member for member in enum}


_DRIVE_STATES = _lookup(F.DriveState)
_FAULTS = _lookup(F.FaultCode)
_REQUESTS = _lookup(F.DriveRequest)
_SEVERITIES = _lookup(F.Severity)
_NMT_STATES = _lookup(F.NmtState)


def _saturate(value: float, limit: float, name: str) -> float:
    """Clamp an out-of-range ``value`` to ±limit (NaN, which fails every comparison, raises)."""
    if value > limit:
        return limit
    if value < -limit:
        return -limit
    raise ProtocolError(f"{name}: NaN cannot be encoded")


def _member(table: Mapping[int, IntEnum], value: int, name: str) -> int:
    try:
        return int(table[value])
    except (KeyError, TypeError) as exc:
        raise ProtocolError(f"{name}: {value!r} is not one of {sorted(table)}") from exc


class Encoder:
    """Packs the frames one node sends; keeps that node's alive and heartbeat counters.

    Build it once before the loop; each ``encode_*`` returns the payload bytes of one
    frame (its ID: ``frames.<FRAME>.can_id``).

    Parameters
    ----------
    node
        The sending node: fixes the IDs of its EMCY and heartbeat frames
        (:attr:`emcy_id`, :attr:`heartbeat_id`) and the e-stop source.
    """

    def __init__(self, node: F.Node) -> None:
        self.node = F.Node(node)
        self.emcy_id = F.EMCY[self.node].can_id
        self.heartbeat_id = F.HEARTBEAT[self.node].can_id
        #: One alive counter per protected frame stream, by kind.
        self.protectors: dict[F.FrameKind, E2EProtector] = {
            frame.kind: E2EProtector(frame.data_ids) for frame in F.FRAMES if frame.protected}
        self._tip = self.protectors[F.FrameKind.TIP_SENSOR]
        self._rate = self.protectors[F.FrameKind.TIP_RATE]
        self._base = self.protectors[F.FrameKind.BASE_ENCODER]
        self._command = self.protectors[F.FrameKind.FORCE_COMMAND]
        self._status = self.protectors[F.FrameKind.DRIVE_STATUS]
        self._control = self.protectors[F.FrameKind.DRIVE_CONTROL]
        self._heartbeat_counter = 0

    # -- cyclic, protected -------------------------------------------------------

    def encode_tip_sensor(self, displacement_m: float, rotation_rad: float,
                          cycle: int | None = None) -> bytes:
        """TIP_SENSOR from w(0) [m] and φ(0) [rad]; both saturate (flagged).

        ``cycle``: the SYNC cycle this sample answers; its low 4 bits become the alive
        counter (PROTOCOL.md §4, SYNC), so the controller knows which SYNC a sample belongs to.
        """
        flags = 0
        if not -_L_LIMIT <= displacement_m <= _L_LIMIT:
            displacement_m = _saturate(displacement_m, _L_LIMIT, "tip_displacement")
            flags |= _FLAG_A
        if not -_A_LIMIT <= rotation_rad <= _A_LIMIT:
            rotation_rad = _saturate(rotation_rad, _A_LIMIT, "tip_rotation")
            flags |= _FLAG_B
        w = round(displacement_m / _L_SCALE)
        phi = round(rotation_rad / _A_SCALE)
        protector = self._tip
        counter = protector.next_counter(cycle)
        body = _TWO_INT24.pack(counter | flags, w & 0xFFFF, w >> 16, phi & 0xFFFF, phi >> 16)
        return protector.seal(body, counter)

    def encode_tip_rate(self, velocity_mps: float, cycle: int | None = None) -> bytes:
        """TIP_RATE from w_t(0) [m/s]; saturates (flagged); ``cycle`` as for TIP_SENSOR."""
        flags = 0
        if not -_V_LIMIT <= velocity_mps <= _V_LIMIT:
            velocity_mps = _saturate(velocity_mps, _V_LIMIT, "tip_velocity")
            flags |= _FLAG_A
        v = round(velocity_mps / _V_SCALE)
        protector = self._rate
        counter = protector.next_counter(cycle)
        return protector.seal(_ONE_INT24.pack(counter | flags, v & 0xFFFF, v >> 16), counter)

    def encode_base_encoder(self, position_m: float, velocity_mps: float,
                            cycle: int | None = None) -> bytes:
        """BASE_ENCODER from W [m] and W_t [m/s]; both saturate (flagged); ``cycle`` as for
        TIP_SENSOR."""
        flags = 0
        if not -_L_LIMIT <= position_m <= _L_LIMIT:
            position_m = _saturate(position_m, _L_LIMIT, "base_position")
            flags |= _FLAG_A
        if not -_V_LIMIT <= velocity_mps <= _V_LIMIT:
            velocity_mps = _saturate(velocity_mps, _V_LIMIT, "base_velocity")
            flags |= _FLAG_B
        w = round(position_m / _L_SCALE)
        v = round(velocity_mps / _V_SCALE)
        protector = self._base
        counter = protector.next_counter(cycle)
        body = _TWO_INT24.pack(counter | flags, w & 0xFFFF, w >> 16, v & 0xFFFF, v >> 16)
        return protector.seal(body, counter)

    def encode_force_command(self, force_n: float, cycle: int = 0) -> bytes:
        """FORCE_COMMAND; ``|force_n|`` > FORCE_LIMIT_N or NaN raises ProtocolError.

        ``cycle`` is the SYNC cycle the command answers (its low 16 bits are sent).
        """
        if not -_F_LIMIT <= force_n <= _F_LIMIT:
            raise ProtocolError(f"force: {force_n!r} N outside ±{_F_LIMIT:g} N")
        protector = self._command
        counter = protector.next_counter()
        return protector.seal(_COMMAND.pack(counter, round(force_n / _F_SCALE), cycle & 0xFFFF),
                              counter)

    def encode_drive_status(self, state: int, fault: int, applied_force_n: float, *,
                            limited: bool = False, armed: bool = False,
                            cycle: int | None = None) -> bytes:
        """DRIVE_STATUS; unknown state/fault or ``|applied_force_n|`` > limit raise;
        ``cycle`` as for TIP_SENSOR."""
        if not -_F_LIMIT <= applied_force_n <= _F_LIMIT:
            raise ProtocolError(f"applied_force: {applied_force_n!r} N outside ±{_F_LIMIT:g} N")
        state = _member(_DRIVE_STATES, state, "state")
        fault = _member(_FAULTS, fault, "fault")
        protector = self._status
        counter = protector.next_counter(cycle)
        flags = (_FLAG_A if limited else 0) | (_FLAG_B if armed else 0)
        body = _STATUS.pack(counter | flags, state, fault, round(applied_force_n / _F_SCALE))
        return protector.seal(body, counter)

    def encode_drive_control(self, request: int) -> bytes:
        """DRIVE_CONTROL carrying an ENABLE / DISABLE / CLEAR_FAULT request."""
        request = _member(_REQUESTS, request, "request")
        protector = self._control
        counter = protector.next_counter()
        return protector.seal(_CONTROL.pack(counter, request), counter)

    # -- unprotected ---------------------------------------------------------------

    def encode_sync(self, cycle: int, period_us: int) -> bytes:
        """SYNC; ``cycle`` wraps at 2^32, ``period_us`` must be 1..65535."""
        if not 1 <= period_us <= 0xFFFF:
            raise ProtocolError(f"period_us: {period_us!r} outside 1..65535")
        return _SYNC.pack(cycle & 0xFFFFFFFF, period_us)

    def encode_heartbeat(self, state: int) -> bytes:
        """This node's heartbeat (ID :attr:`heartbeat_id`); the counter advances per call."""
        state = _member(_NMT_STATES, state, "state")
        counter = self._heartbeat_counter
        self._heartbeat_counter = (counter + 1) & 0xFF
        return _HEARTBEAT.pack(state, F.PROTOCOL_VERSION, counter)

    def encode_estop(self, reason: int = F.FaultCode.EMERGENCY_STOP) -> bytes:
        """ESTOP from this node (ID ``frames.ESTOP.can_id``)."""
        return _ESTOP.pack(int(self.node), _member(_FAULTS, reason, "reason"))

    def encode_emcy(self, fault: int, severity: int = F.Severity.FAULT, detail: int = 0,
                    cycle: int = 0) -> bytes:
        """This node's EMCY (ID :attr:`emcy_id`); ``detail`` is 0..65535."""
        if not 0 <= detail <= 0xFFFF:
            raise ProtocolError(f"detail: {detail!r} outside 0..65535")
        return _EMCY.pack(_member(_FAULTS, fault, "fault"),
                          _member(_SEVERITIES, severity, "severity"), detail, cycle & 0xFFFFFFFF)


#: What :meth:`Decoder.decode` returns: ``(kind, values, status)``, ``values`` None when the
#: frame cannot be trusted (each ``decode_*`` method types its own values).
Decoded = tuple[F.FrameKind, tuple[Any, ...] | None, FrameStatus]
_UNKNOWN: Decoded = (F.FrameKind.UNKNOWN, None, FrameStatus.UNKNOWN_ID)


class Decoder:
    """Classifies and unpacks received frames; one E2E checker per frame stream.

    One decoder per receiving node.  :attr:`checkers` maps each protected
    :class:`~beamrig.protocol.frames.FrameKind` to its :class:`E2EChecker` (lost,
    repeated and wrong-CRC counts); :attr:`sync` tracks the SYNC cycle counter and
    :attr:`heartbeats` each node's heartbeat counter.
    """

    def __init__(self) -> None:
        self.checkers: dict[F.FrameKind, E2EChecker] = {
            frame.kind: E2EChecker(frame.data_ids) for frame in F.FRAMES if frame.protected}
        self.sync = SequenceChecker(1 << 32)
        self.heartbeats = {node: SequenceChecker(256) for node in F.Node}
        self._tip = self.checkers[F.FrameKind.TIP_SENSOR]
        self._rate = self.checkers[F.FrameKind.TIP_RATE]
        self._base = self.checkers[F.FrameKind.BASE_ENCODER]
        self._command = self.checkers[F.FrameKind.FORCE_COMMAND]
        self._status = self.checkers[F.FrameKind.DRIVE_STATUS]
        self._control = self.checkers[F.FrameKind.DRIVE_CONTROL]
        handlers: dict[int, Callable[[bytes | bytearray], Decoded]] = {
            F.ESTOP.can_id: self._decode_estop,
            F.SYNC.can_id: self._decode_sync,
            F.TIP_SENSOR.can_id: self.decode_tip_sensor,
            F.TIP_RATE.can_id: self.decode_tip_rate,
            F.BASE_ENCODER.can_id: self.decode_base_encoder,
            F.FORCE_COMMAND.can_id: self.decode_force_command,
            F.DRIVE_STATUS.can_id: self.decode_drive_status,
            F.DRIVE_CONTROL.can_id: self.decode_drive_control,
        }
        for node in F.Node:
            handlers[F.EMCY[node].can_id] = self._decode_emcy
            handlers[F.HEARTBEAT[node].can_id] = self._heartbeat_decoder(self.heartbeats[node])
        self._handlers = handlers

    def reset(self) -> None:
        """Forget all counter history (e.g. after a node restarted)."""
        for checker in (*self.checkers.values(), self.sync, *self.heartbeats.values()):
            checker.reset()

    def decode(self, arbitration_id: int, data: bytes | bytearray) -> Decoded:
        """Classify and unpack one frame.

        An ESTOP is reported with its kind even when its DLC is wrong: receivers stop
        on the ID alone.
        """
        handler = self._handlers.get(arbitration_id)
        if handler is None:
            return _UNKNOWN
        return handler(data)

    # -- protected frames ------------------------------------------------------------
    # Order of checks: DLC, CRC, counter, then range; REPEATED outranks OUT_OF_RANGE.

    def decode_tip_sensor(self, data: bytes | bytearray
                          ) -> tuple[F.FrameKind, tuple[float, float, bool, bool] | None, FrameStatus]:
        """→ (w(0) [m], φ(0) [rad], tip_displacement_saturated, tip_rotation_saturated)."""
        kind = F.FrameKind.TIP_SENSOR
        if len(data) != 8:
            return kind, None, _WRONG_DLC
        status = self._tip.check_frame(data)
        if status is _WRONG_CRC:
            return kind, None, status
        _, flags, w_lo, w_hi, p_lo, p_hi = _TWO_INT24_FRAME.unpack(data)
        w = (w_hi << 16) | w_lo
        phi = (p_hi << 16) | p_lo
        if status is not _REPEATED and not (-_L_RAW <= w <= _L_RAW and -_A_RAW <= phi <= _A_RAW):
            status = _OUT_OF_RANGE
        return kind, (w * _L_SCALE, phi * _A_SCALE, bool(flags & _FLAG_A), bool(flags & _FLAG_B)), status

    def decode_tip_rate(self, data: bytes | bytearray
                        ) -> tuple[F.FrameKind, tuple[float, bool] | None, FrameStatus]:
        """→ (w_t(0) [m/s], tip_velocity_saturated)."""
        kind = F.FrameKind.TIP_RATE
        if len(data) != 8:
            return kind, None, _WRONG_DLC
        status = self._rate.check_frame(data)
        if status is _WRONG_CRC:
            return kind, None, status
        _, flags, v_lo, v_hi = _ONE_INT24_FRAME.unpack(data)
        v = (v_hi << 16) | v_lo
        if status is not _REPEATED and not -_V_RAW <= v <= _V_RAW:
            status = _OUT_OF_RANGE
        return kind, (v * _V_SCALE, bool(flags & _FLAG_A)), status

    def decode_base_encoder(self, data: bytes | bytearray
                            ) -> tuple[F.FrameKind, tuple[float, float, bool, bool] | None, FrameStatus]:
        """→ (W [m], W_t [m/s], base_position_saturated, base_velocity_saturated)."""
        kind = F.FrameKind.BASE_ENCODER
        if len(data) != 8:
            return kind, None, _WRONG_DLC
        status = self._base.check_frame(data)
        if status is _WRONG_CRC:
            return kind, None, status
        _, flags, w_lo, w_hi, v_lo, v_hi = _TWO_INT24_FRAME.unpack(data)
        w = (w_hi << 16) | w_lo
        v = (v_hi << 16) | v_lo
        if status is not _REPEATED and not (-_L_RAW <= w <= _L_RAW and -_V_RAW <= v <= _V_RAW):
            status = _OUT_OF_RANGE
        return kind, (w * _L_SCALE, v * _V_SCALE, bool(flags & _FLAG_A), bool(flags & _FLAG_B)), status

    def decode_force_command(self, data: bytes | bytearray
                             ) -> tuple[F.FrameKind, tuple[float, int] | None, FrameStatus]:
        """→ (force [N], cycle & 0xFFFF)."""
        kind = F.FrameKind.FORCE_COMMAND
        if len(data) != 8:
            return kind, None, _WRONG_DLC
        status = self._command.check_frame(data)
        if status is _WRONG_CRC:
            return kind, None, status
        _, _, force, cycle = _COMMAND_FRAME.unpack(data)
        if status is not _REPEATED and not -_F_RAW <= force <= _F_RAW:
            status = _OUT_OF_RANGE
        return kind, (force * _F_SCALE, cycle), status

    def decode_drive_status(self, data: bytes | bytearray) -> tuple[
            F.FrameKind, tuple[F.DriveState | int, F.FaultCode | int, float, bool, bool] | None, FrameStatus]:
        """→ (state, fault, applied force [N], limited, armed)."""
        kind = F.FrameKind.DRIVE_STATUS
        if len(data) != 8:
            return kind, None, _WRONG_DLC
        status = self._status.check_frame(data)
        if status is _WRONG_CRC:
            return kind, None, status
        _, flags, state, fault, force = _STATUS_FRAME.unpack(data)
        state_member = _DRIVE_STATES.get(state)
        fault_member = _FAULTS.get(fault)
        if state_member is None or fault_member is None or not -_F_RAW <= force <= _F_RAW:
            if status is not _REPEATED:
                status = _OUT_OF_RANGE
        values = (state if state_member is None else state_member,
                  fault if fault_member is None else fault_member, force * _F_SCALE,
                  bool(flags & _FLAG_A), bool(flags & _FLAG_B))
        return kind, values, status

    def decode_drive_control(self, data: bytes | bytearray
                             ) -> tuple[F.FrameKind, tuple[F.DriveRequest | int] | None, FrameStatus]:
        """→ (request,)."""
        kind = F.FrameKind.DRIVE_CONTROL
        if len(data) != 8:
            return kind, None, _WRONG_DLC
        status = self._control.check_frame(data)
        if status is _WRONG_CRC:
            return kind, None, status
        request = data[2]
        member = _REQUESTS.get(request)
        if member is None and status is not _REPEATED:
            status = _OUT_OF_RANGE
        return kind, (request if member is None else member,), status

    # -- unprotected frames ------------------------------------------------------------

    def _decode_estop(self, data: bytes | bytearray
                      ) -> tuple[F.FrameKind, tuple[int, F.FaultCode | int] | None, FrameStatus]:
        kind = F.FrameKind.ESTOP
        if len(data) != 2:
            return kind, None, _WRONG_DLC
        source, reason = _ESTOP.unpack(data)
        member = _FAULTS.get(reason)
        status = _OK if member is not None and 1 <= source <= 15 else _OUT_OF_RANGE
        return kind, (source, reason if member is None else member), status

    def _decode_sync(self, data: bytes | bytearray) -> tuple[F.FrameKind, tuple[int, int] | None, FrameStatus]:
        kind = F.FrameKind.SYNC
        if len(data) != 6:
            return kind, None, _WRONG_DLC
        cycle, period_us = _SYNC.unpack(data)
        status = self.sync.check(cycle)
        if period_us == 0 and status is not _REPEATED:
            status = _OUT_OF_RANGE
        return kind, (cycle, period_us), status

    def _decode_emcy(self, data: bytes | bytearray) -> tuple[
            F.FrameKind, tuple[F.FaultCode | int, F.Severity | int, int, int] | None, FrameStatus]:
        kind = F.FrameKind.EMCY
        if len(data) != 8:
            return kind, None, _WRONG_DLC
        fault, severity, detail, cycle = _EMCY.unpack(data)
        fault_member = _FAULTS.get(fault)
        severity_member = _SEVERITIES.get(severity)
        status = _OK if fault_member is not None and severity_member is not None else _OUT_OF_RANGE
        return kind, (fault if fault_member is None else fault_member,
                      severity if severity_member is None else severity_member, detail, cycle), status

    @staticmethod
    def _heartbeat_decoder(sequence: SequenceChecker) -> Callable[[bytes | bytearray], Decoded]:
        kind = F.FrameKind.HEARTBEAT

        def decode_heartbeat(data: bytes | bytearray
                             ) -> tuple[F.FrameKind, tuple[F.NmtState | int, int, int] | None, FrameStatus]:
            if len(data) != 3:
                return kind, None, _WRONG_DLC
            state, version, counter = _HEARTBEAT.unpack(data)
            status = sequence.check(counter)
            member = _NMT_STATES.get(state)
            if (member is None or version == 0) and status is not _REPEATED:
                status = _OUT_OF_RANGE
            return kind, (state if member is None else member, version, counter), status

        return decode_heartbeat


def warm_up() -> None:
    """Run every encoder and decoder path once with throwaway codecs.

    CPython specialises bytecode on first execution, so a node's very first frame
    of each kind is slower; nodes call this before their loop starts.
    """
    sensor, drive, controller, decoder = (Encoder(F.Node.TIP_SENSOR), Encoder(F.Node.DRIVE),
                                          Encoder(F.Node.CONTROLLER), Decoder())
    for can_id, data in ((F.TIP_SENSOR.can_id, sensor.encode_tip_sensor(0.0, 0.0, 1)),
                         (F.TIP_RATE.can_id, sensor.encode_tip_rate(0.0, 1)),
                         (F.BASE_ENCODER.can_id, drive.encode_base_encoder(0.0, 0.0, 1)),
                         (F.DRIVE_STATUS.can_id, drive.encode_drive_status(0, 0, 0.0, cycle=1)),
                         (F.SYNC.can_id, controller.encode_sync(1, 1000)),
                         (F.FORCE_COMMAND.can_id, controller.encode_force_command(0.0, 1)),
                         (F.DRIVE_CONTROL.can_id,
                          controller.encode_drive_control(F.DriveRequest.ENABLE)),
                         (controller.heartbeat_id, controller.encode_heartbeat(F.NmtState.OPERATIONAL))):
        decoder.decode(can_id, data)
