"""Live tuning: which gains a live client may set, and the ``TUNED`` event both the loop
(which applies a change between two cycles) and replay (which applies it at the same
cycle, so the replay of a tuned run stays exact) read and write.

The event's message is ``KEY OLD -> NEW at cycle N (CLIENT)`` with ``repr`` floats,
so the value replay applies is the very float the loop applied.
"""

from __future__ import annotations

import re

from ..errors import LogFormatError

__all__ = ["EVENT", "TUNABLE", "parse_tuned", "tuned_message"]

#: Tunable config key → the law's gain (``PassivityLaw.set_gains``).
TUNABLE = {"control.c0": "c0", "control.c1": "c1"}
EVENT = "TUNED"
_MESSAGE = re.compile(r"^(\S+) (\S+) -> (\S+) at cycle (\d+)")


def tuned_message(key: str, old: float, new: float, cycle: int, client: str) -> str:
    return f"{key} {old!r} -> {new!r} at cycle {cycle} ({client or 'unknown client'})"


def parse_tuned(message: str) -> tuple[str, float, int]:
    """(key, new value, cycle) of a ``TUNED`` message.

    Raises
    ------
    LogFormatError
        Not a ``TUNED`` message of a tunable key (an edited or foreign log).
    """
    m = _MESSAGE.match(message)
    if m is None or m.group(1) not in TUNABLE:
        raise LogFormatError(f"TUNED event {message[:80]!r}: not 'KEY OLD -> NEW at cycle N'")
    try:
        return m.group(1), float(m.group(3)), int(m.group(4))
    except ValueError as exc:
        raise LogFormatError(f"TUNED event {message[:80]!r}: {exc}") from exc
