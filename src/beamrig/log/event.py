"""The one event record of beamrig: made by a live node, written to ``/events``, read back.

:class:`Event` is what a node's :class:`~beamrig.rig.events.EventLog` records and what
:func:`beamrig.log.read_log` returns; :class:`EventName` is the vocabulary of its
``name``: the fixed names, and the families a name is built from a code —
``DRIVE_<fault>`` (the native drive's EMCY), ``CIA402_EMCY_<code>`` (the simulated
CiA 402 drive's), and the controller's faults, named by their protocol fault code
(``SENSOR_TIMEOUT`` …).  Names are a contract of the log format (``docs/log-format.md``):
a log keeps them as plain strings, so an older log's names read back unchanged, known or
not (:attr:`Event.kind` is None for a name outside the vocabulary).
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum

__all__ = ["Event", "EventName", "event_name"]


class EventName(str, Enum):
    """The fixed event names (``/events`` ``name``), one per kind of event."""

    REALTIME = "REALTIME"  #: the real-time settings a run got (one line)
    DRIVE = "DRIVE"  #: the drive backend's start-up report
    ENABLED = "ENABLED"  #: the drive confirmed ENABLE
    DONE = "DONE"  #: the run's duration was reached
    STOP = "STOP"  #: a stop was requested
    DISABLE_UNCONFIRMED = "DISABLE_UNCONFIRMED"  #: the drive did not confirm DISABLE
    TUNED = "TUNED"  #: a live gain change
    LOG_FAILED = "LOG_FAILED"  #: the run's log stopped; the run went on
    SEND_ERROR = "SEND_ERROR"
    RECEIVE_ERROR = "RECEIVE_ERROR"
    ERROR_FRAME = "ERROR_FRAME"  #: a bus error frame
    EMCY = "EMCY"  #: an EMCY frame the controller received
    DUPLICATE_FRAMES = "DUPLICATE_FRAMES"
    DRIVE_LEFT_ENABLED = "DRIVE_LEFT_ENABLED"  #: a CiA 402 drive left OPERATION ENABLED on its own
    HEARTBEAT_LOST = "HEARTBEAT_LOST"  #: a CiA 402 drive's heartbeat stopped
    ORPHANED = "ORPHANED"  #: a plant's parent process is gone
    SECOND_MASTER = "SECOND_MASTER"  #: the plant saw two masters
    PERIOD = "PERIOD"  #: a lockstep plant adopted the SYNC's period
    PERIOD_MISMATCH = "PERIOD_MISMATCH"
    DISABLED_AT_STOP = "DISABLED_AT_STOP"  #: the plant stopped with its drive enabled
    INTERNAL = "INTERNAL"  #: a node stopped on an internal error
    OPERATOR_STOP = "OPERATOR_STOP"  #: the live view's operator
    OPERATOR_REFUSED = "OPERATOR_REFUSED"
    OPERATOR_TOKEN = "OPERATOR_TOKEN"
    TUNE_REQUEST = "TUNE_REQUEST"
    TUNE_REFUSED = "TUNE_REFUSED"  #: a granted parameter change the run could not apply
    REFERENCE = "REFERENCE"  #: the run's position reference W_ref (rig.reference)
    LOG_DROPPED = "log.dropped"  #: the log writer dropped messages (log/schema.py's DROPPED_EVENT)

    @classmethod
    def drive_emcy(cls, fault_name: str) -> str:
        """The native drive's EMCY event: ``DRIVE_<fault>``."""
        return f"{_DRIVE_PREFIX}{fault_name}"

    @classmethod
    def cia402_emcy(cls, code: int) -> str:
        """The simulated CiA 402 drive's EMCY event: ``CIA402_EMCY_<code, 4 hex digits>``."""
        return f"{_CIA402_PREFIX}{code:04X}"


_DRIVE_PREFIX, _CIA402_PREFIX = "DRIVE_", "CIA402_EMCY_"


def event_name(name: str | EventName) -> str:
    """The plain string of a name (what a log stores); an EventName member gives its value."""
    return name.value if isinstance(name, EventName) else name


@dataclass(frozen=True)
class Event:
    """One event.

    ``t_ns``: nanoseconds since the node started (a live node's event) or since the Unix
    epoch (one read from a log: its log time, :attr:`log_time_ns`).
    """

    t_ns: int
    level: str  #: "debug", "info", "warning", "error", "fatal"
    name: str
    message: str

    @property
    def t(self) -> float:
        """:attr:`t_ns` in seconds."""
        return self.t_ns / 1e9

    @property
    def log_time_ns(self) -> int:
        """The log time of an event read from a log (ns since the Unix epoch)."""
        return self.t_ns

    @property
    def kind(self) -> EventName | None:
        """The fixed name it is, None for a family's name (``DRIVE_…``, a fault code) or an unknown one."""
        try:
            return EventName(self.name)
        except ValueError:
            return None

    def line(self) -> str:
        """The event as a printout line (a live event's time since its node started)."""
        return f"{self.t:8.3f} s {self.level:<7} {self.name}: {self.message}"

    __str__ = line
