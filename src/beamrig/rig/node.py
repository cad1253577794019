"""What every live node on the bus does the same way: send, receive, count, report.

:class:`BusNode` is the small base of :class:`~beamrig.rig.controller.ControllerNode`
and :class:`~beamrig.rig.plant_node.PlantNode`: it warms the codecs up, sends with
error counting, receives with the bus-failure rule below, keeps the node's rate-limited
:class:`~beamrig.rig.events.EventLog` and freezes the heap before the loop.

Bus-failure rule
----------------
A failed receive (python-can raises: a stray undecodable udp_multicast datagram,
"could not unpack"; ENETDOWN when the interface goes down) is counted and dropped.  The
bus counts as *failed* only when receives keep failing: :data:`RX_FAILURE_CALLS` or more
failing calls in a row, with no successful call (a frame, or a clean timeout) between
them, spanning at least the protocol's sensor timeout max(5 T, 20 ms)
(:func:`beamrig.protocol.frames.timeout_s`).  A node decides what a failed bus means
(the controller stops with a fault; the plant keeps serving and lets the drive's
watchdog make it safe).
"""

from __future__ import annotations

import time

import can

from ..protocol import codec
from ..protocol import frames as F
from ..protocol.bus import frame_message
from .events import Event, EventLog, EventName

__all__ = ["BusNode", "RX_FAILURE_CALLS"]

RX_FAILURE_CALLS = 3  #: failing receive calls in a row before the bus can count as failed


class BusNode:
    """Base of a live node: codec warm-up, counted sends and receives, events.

    Parameters
    ----------
    bus : can.BusABC
    period_s : float
        The node's cycle period T (fixes the bus-failure time, see the module docstring).
    """

    def __init__(self, bus: can.BusABC, period_s: float) -> None:
        codec.warm_up()  # CPython specialises each path on first use: not inside the loop
        self.bus = bus
        self.send_errors = 0
        self.receive_errors = 0
        self.eventlog = EventLog(self._log_event)
        self._t0_ns = time.monotonic_ns()
        self._rx_failures = 0  #: failing receive calls in a row
        self._rx_failing_since_ns = 0
        self._rx_last_error = ""
        self._rx_failed_ns = round(1e9 * F.timeout_s(F.SENSOR_TIMEOUT_CYCLES, period_s))

    # ------------------------------------------------------------------ events

    @property
    def events(self) -> list[Event]:
        """Recorded events (rate-limited: see :class:`~beamrig.rig.events.EventLog`)."""
        return self.eventlog.events

    def event(self, level: str, name: str | EventName, message: str) -> Event | None:
        """Count an event; record it unless it repeats one of the same name too soon."""
        return self.eventlog.add((time.monotonic_ns() - self._t0_ns) / 1e9, level, name, message)

    def _log_event(self, level: str, name: str, message: str) -> None:
        """Hand a recorded event on (the controller logs it); nothing by default."""

    # ------------------------------------------------------------------ bus I/O

    def _transmit(self, msg: can.Message) -> None:
        self.bus.send(msg, timeout=0.0005)

    def _sent(self, msg: can.Message) -> None:
        """Called after each successful send (the controller logs the frame)."""

    def send(self, can_id: int, data: bytes) -> bool:
        """Send one classic frame; a failure is counted and reported, never raised.

        The public door for the drive backends (:mod:`.drive_backend`); it goes through
        the node's own :meth:`_send`, so whatever wraps that (a recorder, a test) sees
        every frame."""
        return self._send(can_id, data)

    def _send(self, can_id: int, data: bytes) -> bool:
        msg = frame_message(can_id, data)
        try:
            self._transmit(msg)
        except (can.CanError, OSError) as exc:  # a full or downed bus drops the frame;
            self.send_errors += 1                # the receivers' E2E checks see the gap
            self.event("warning", EventName.SEND_ERROR, f"send of 0x{can_id:03X} failed: {exc}")
            return False
        self._sent(msg)
        return True

    def _receive(self, timeout: float) -> can.Message | None:
        """One frame, or None on a timeout or a failed receive (counted: :attr:`rx_failing`)."""
        try:
            msg = self.bus.recv(timeout=timeout)
        except (can.CanError, OSError) as exc:
            self.receive_errors += 1
            if self._rx_failures == 0:
                self._rx_failing_since_ns = time.monotonic_ns()
            self._rx_failures += 1
            self._rx_last_error = str(exc) or type(exc).__name__
            self.event("warning", EventName.RECEIVE_ERROR, f"receive failed, frame dropped: {self._rx_last_error}")
            return None
        self._rx_failures = 0
        return msg

    @property
    def rx_failing(self) -> int:
        """Receive calls that failed in a row (0: the last one worked)."""
        return self._rx_failures

    def bus_failure(self, timed_out: bool = False) -> str | None:
        """Why the bus counts as failed (the rule of the module docstring), else None.

        ``timed_out``: the caller's own timeout has already expired (a sensor timeout
        while receives fail is the bus failing), so the time rule is met.
        """
        if self._rx_failures < RX_FAILURE_CALLS:
            return None
        failing_ns = time.monotonic_ns() - self._rx_failing_since_ns
        if failing_ns < self._rx_failed_ns and not timed_out:
            return None
        return (f"bus receive failed {self._rx_failures} times in a row for "
                f"{failing_ns / 1e6:.0f} ms: {self._rx_last_error}")
