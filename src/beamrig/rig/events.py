"""Events of a live node, rate-limited: a flood of one kind costs a counter, not memory.

A hostile or broken peer can make one event per frame (an EMCY flood at 2 kHz made
6308 events in 3 s).  :class:`EventLog` records the first event of each name, then at
most one per name every :data:`REPEAT_WINDOW_S`; the ones in between are only counted,
and the next recorded one (or :meth:`EventLog.flush` at the end of the run) says how
many were left out and when the last of them happened.  The recorded list is capped at
:data:`MAX_EVENTS`; beyond it events are counted per name only.  Names come from a
fixed vocabulary (:class:`beamrig.log.event.EventName`: a few event kinds, and names
built from fault codes), so the per-name table is small.  The record itself is
:class:`beamrig.log.event.Event`, the one event type (the log reads the same back).
"""

from __future__ import annotations

from typing import Callable

from ..log.event import Event, EventName, event_name

__all__ = ["Event", "EventLog", "EventName", "MAX_EVENTS", "REPEAT_WINDOW_S", "event_name"]

REPEAT_WINDOW_S = 1.0  #: at most one recorded event per name in this time
MAX_EVENTS = 500  #: recorded events kept in memory (and sent to the log) per run


class _Tally:
    __slots__ = ("count", "first_t", "last_t", "recorded_t", "held", "held_level")

    def __init__(self, t: float) -> None:
        self.count = 0  #: every occurrence, recorded or not
        self.first_t = self.last_t = t
        self.recorded_t = -float("inf")  #: when the last one was recorded
        self.held = 0  #: occurrences since then that were only counted
        self.held_level = "info"


class EventLog:
    """The events of one node: recorded ones in :attr:`events`, all of them counted.

    Parameters
    ----------
    sink : callable, optional
        ``sink(level, name, message)`` for every recorded event (the run's log).
    window_s, max_events
        See :data:`REPEAT_WINDOW_S`, :data:`MAX_EVENTS`.
    """

    def __init__(self, sink: Callable[[str, str, str], None] | None = None, *,
                 window_s: float = REPEAT_WINDOW_S, max_events: int = MAX_EVENTS) -> None:
        self.sink = sink
        self.window_s = window_s
        self.max_events = max_events
        self.events: list[Event] = []
        self._tallies: dict[str, _Tally] = {}

    def add(self, t: float, level: str, name: str | EventName, message: str) -> Event | None:
        """Count one event at ``t`` s; record it (and return it) unless it is a too-close repeat."""
        name = event_name(name)
        tally = self._tallies.get(name)
        if tally is None:
            tally = self._tallies[name] = _Tally(t)
        tally.count += 1
        tally.last_t = t
        if t - tally.recorded_t < self.window_s or len(self.events) >= self.max_events:
            tally.held += 1
            if level == "error" or tally.held_level == "info":
                tally.held_level = level
            return None
        if tally.held:
            message += f" (+{tally.held} more since {tally.recorded_t:.3f} s)"
            tally.held = 0
        tally.recorded_t = t
        return self._record(Event(round(t * 1e9), level, name, message))

    def flush(self) -> None:
        """Record one closing line per name with occurrences that were only counted."""
        for name, tally in self._tallies.items():
            if tally.held:
                self._record(Event(round(tally.last_t * 1e9), tally.held_level, name,
                                   f"{tally.held} more between {tally.recorded_t:.3f} s and "
                                   f"{tally.last_t:.3f} s ({tally.count} in all)"), force=True)
                tally.held = 0

    def counts(self) -> dict[str, int]:
        """Occurrences per event name, recorded or not."""
        return {name: tally.count for name, tally in self._tallies.items()}

    def _record(self, event: Event, force: bool = False) -> Event | None:
        if len(self.events) >= self.max_events and not force:
            return None
        self.events.append(event)
        if self.sink is not None:
            self.sink(event.level, event.name, event.message)
        return event
