"""The live loop's phase, as recorded in every ``/step`` record's ``phase`` field."""

from enum import IntEnum

__all__ = ["Phase"]


class Phase(IntEnum):
    """Where a live run is in its life.

    The integer codes are part of the log format (``docs/log-format.md``): they are the
    ``phase`` field of ``/step``, so they never change.
    """

    ARMING = 0
    """Zero-force commands until the drive reports armed, then ENABLE until ENABLED."""
    RUNNING = 1
    """The control law drives the beam."""
    STOPPING = 2
    """Zero force and DISABLE until the drive reports DISABLED (or the stop times out)."""
    DONE = 3
    """The run is over; nothing more is commanded."""
