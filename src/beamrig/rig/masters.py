"""One master per bus: telling a second SYNC source or command stream from a restart.

A master's SYNC cycle counter runs +1 per SYNC (PROTOCOL.md §4), and its FORCE_COMMAND
carries the low 16 bits of the cycle it answers.  A plant follows one such counter
stream (:class:`StreamWatch`): a frame a few counts ahead is the same stream after a
loss, a repeat of the last one a duplicate (not acted on: a twin master counting the
same cycles, when it keeps coming); any other is *not ours*.  Two masters interleave, so the followed stream and
the other one alternate: :data:`SWITCHES` changes between them within
:data:`WINDOW` frames is a second master (an interleaving one makes them in about
:data:`SWITCHES` + 1 frames: three or four cycles).  A restarted master (the first one gone, the
new one counting from 1) is a run of :data:`ADOPT_AFTER` consecutive foreign frames with
none of the followed stream between them: the watch adopts it as the stream to follow.

A controller sees the other side of it: frames on the master's own IDs (SYNC,
FORCE_COMMAND, DRIVE_CONTROL; a CiA 402 drive's RPDO) that it did not send
(:class:`OwnFrames`: udp_multicast echoes its own, which are not foreign), and ends the
run when they come in :data:`FOREIGN_CYCLES` of the last :data:`WINDOW` cycles
(:class:`ForeignCycles`).
"""

from __future__ import annotations

from collections import deque
from collections.abc import Iterable
from enum import Enum

__all__ = ["ADOPT_AFTER", "FOREIGN_CYCLES", "ForeignCycles", "MAX_GAP", "OwnFrames", "SWITCHES",
           "Seen", "StreamWatch", "WINDOW"]

MAX_GAP = 8  #: frames of the followed stream that may be lost between two that arrive
WINDOW = 10  #: frames over which changes of stream are counted
#: changes of stream within the window that make a second master: an interleaving one
#: changes it on nearly every frame (a lost frame changes nothing; a repeated one, a
#: duplicate, makes two: one now and then is not a second master)
SWITCHES = 4
ADOPT_AFTER = 5  #: consecutive frames of a new stream, none of the old: a restart
#: controller: cycles (of the last WINDOW) with a master frame it did not send: a second
#: master (one stray frame is not; a master sends several every cycle)
FOREIGN_CYCLES = 3
OWN_DEPTH = 4  #: frames remembered per ID (an echo may come a few cycles late)
_WINDOW_MASK = (1 << WINDOW) - 1


class Seen(Enum):
    OURS = "ours"  #: the followed stream (or the first frame, or an adopted restart)
    FOREIGN = "foreign"  #: another counter: not acted on


class StreamWatch:
    """Follow one counter stream of ``bits`` bits; :attr:`second` once another interleaves."""

    def __init__(self, bits: int) -> None:
        self._modulus = 1 << bits
        self.last: int | None = None  #: the followed stream's last counter
        self._other: int | None = None
        self._other_run = 0
        self._recent = 0  #: one bit per frame of the window, 1: foreign, the newest lowest
        self._count = 0  #: frames in the window so far (up to WINDOW)
        self.second = False  #: a second stream interleaves with the followed one (now)
        self.foreign = 0  #: frames not of the followed stream

    def feed(self, counter: int) -> Seen:
        """Classify one frame by its counter."""
        if self.last is None:
            self.last = counter
            return self._seen(False)
        step = (counter - self.last) % self._modulus
        if step == 0:  # a duplicate of the last frame: never acted on twice; a twin master's
            self.foreign += 1  # (two masters counting the same cycles) when it keeps coming
            return self._seen(True)
        if 1 <= step <= MAX_GAP:
            self.last = counter
            self._other_run = 0
            return self._seen(False)
        self.foreign += 1
        consecutive = self._other is not None and (counter - self._other) % self._modulus == 1
        self._other_run = self._other_run + 1 if consecutive else 1
        self._other = counter
        last = (1 << (ADOPT_AFTER - 1)) - 1  # the frames before this one, up to ADOPT_AFTER - 1
        if self._other_run >= ADOPT_AFTER and self._recent & last == last:
            self.last, self._other_run = counter, 0  # the old stream stopped: a restart
            self._recent = self._count = 0
            return Seen.OURS
        return self._seen(True)

    def _seen(self, foreign: bool) -> Seen:
        recent = self._recent = ((self._recent << 1) | foreign) & _WINDOW_MASK
        self._count = count = min(self._count + 1, WINDOW)
        # changes between neighbouring frames of the window: the bits that differ from the next
        pairs = (1 << (count - 1)) - 1
        self.second = ((recent ^ (recent >> 1)) & pairs).bit_count() >= SWITCHES
        return Seen.FOREIGN if foreign else Seen.OURS


class OwnFrames:
    """The payloads this master sent lately on each of its ``ids``, with the copies of each
    received: ``echoes`` per frame are the bus's (udp_multicast: 1), any more another
    master's identical frame (two controllers started together send the same cycles)."""

    def __init__(self, ids: Iterable[int], echoes: int = 0) -> None:
        #: per ID: payload → copies received, and the payloads in the order sent (the oldest goes)
        self._copies: dict[int, dict[bytes, int]] = {i: {} for i in ids}
        self._order: dict[int, deque[bytes]] = {i: deque() for i in ids}
        self.ids = frozenset(self._copies)
        self.echoes = echoes

    def sent(self, can_id: int, data: bytes | bytearray) -> None:
        copies = self._copies.get(can_id)
        if copies is None:
            return
        payload = bytes(data)
        order = self._order[can_id]
        if payload not in copies:
            order.append(payload)
            if len(order) > OWN_DEPTH:
                del copies[order.popleft()]
        copies[payload] = 0

    def foreign(self, can_id: int, data: bytes | bytearray) -> bool:
        """Whether a received frame on one of :attr:`ids` is not (only) this master's."""
        copies = self._copies[can_id]
        payload = bytes(data)
        seen = copies.get(payload)
        if seen is None:
            return True
        copies[payload] = seen + 1
        return seen >= self.echoes


class ForeignCycles:
    """Cycles with a foreign master frame among the last :data:`WINDOW`."""

    def __init__(self) -> None:
        self._bits = 0  #: one bit per cycle of the window, the newest lowest (per cycle: no allocation)
        self._this_cycle = 0
        self.frames = 0  #: foreign master frames seen in all
        self.last_id: int | None = None

    def frame(self, can_id: int) -> None:
        self._this_cycle = 1
        self.frames += 1
        self.last_id = can_id

    def end_cycle(self) -> bool:
        """Close the cycle; True when a second master is established."""
        bits = self._bits = ((self._bits << 1) | self._this_cycle) & _WINDOW_MASK
        self._this_cycle = 0
        return bits != 0 and bits.bit_count() >= FOREIGN_CYCLES

    @property
    def cycles(self) -> int:
        """Cycles of the window with a foreign master frame."""
        return self._bits.bit_count()
