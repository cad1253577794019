"""Fault injection on the sending side of a node: drop, delay, corrupt, duplicate, go silent.

The simulated plant wraps its outgoing frames with :class:`FaultInjector` so the
tests can exercise every receiver check of the protocol (lost, repeated and
corrupted frames, a node that dies) with a seeded, reproducible random stream.
"""

from __future__ import annotations

import time
from typing import Any
from dataclasses import dataclass

import can
import numpy as np

__all__ = ["FaultInjector", "FaultPlan"]


@dataclass(frozen=True)
class FaultPlan:
    """Probabilities per sent frame, and an optional time after which the node is silent."""

    drop: float = 0.0
    corrupt: float = 0.0  #: flip one random payload bit
    duplicate: float = 0.0  #: send the same frame twice
    delay: float = 0.0  #: hold the frame back for ``delay_s``
    delay_s: float = 0.002
    silent_after_s: float | None = None  #: stop sending anything this long after start
    only_ids: frozenset[int] | None = None  #: restrict faults to these IDs (None: all)
    seed: int = 0

    @property
    def active(self) -> bool:
        return bool(self.drop or self.corrupt or self.duplicate or self.delay
                    or self.silent_after_s is not None)

    @classmethod
    def parse(cls, text: str) -> "FaultPlan":
        """``drop=0.01,corrupt=0.001,silent_after_s=3`` → FaultPlan (CLI ``--faults``)."""
        from ..config import cut, quote  # error messages quote at most 80 characters
        from ..errors import ConfigError

        kwargs: dict[str, Any] = {}
        fields = cls.__dataclass_fields__
        for item in filter(None, (part.strip() for part in text.split(","))):
            key, sep, value = item.partition("=")
            if not sep or key not in fields or key == "only_ids":
                raise ConfigError(f"--faults {quote(item)}: expected one of "
                                  f"{', '.join(k for k in fields if k != 'only_ids')} as key=value")
            try:
                kwargs[key] = int(value) if key == "seed" else float(value)
            except ValueError as exc:
                raise ConfigError(f"--faults {key}: not a number: {quote(value)}") from exc
            if not 0 <= kwargs[key] < float("inf"):  # NaN, inf and a negative seed too
                raise ConfigError(f"--faults {key}: must be a finite number >= 0, got {cut(value)}")
            if key in ("drop", "corrupt", "duplicate", "delay") and not 0 <= kwargs[key] <= 1:
                raise ConfigError(f"--faults {key}: a probability in [0, 1], got {cut(value)}")
        return cls(**kwargs)


class FaultInjector:
    """Sends through ``bus`` applying ``plan``; counts what it did in :attr:`counts`."""

    def __init__(self, bus: can.BusABC, plan: FaultPlan) -> None:
        self.bus = bus
        self.plan = plan
        self._rng = np.random.default_rng(plan.seed)
        self._t0 = time.monotonic()
        self._held: list[tuple[float, can.Message]] = []
        self.counts = {"sent": 0, "dropped": 0, "corrupted": 0, "duplicated": 0, "delayed": 0,
                       "silenced": 0}

    def send(self, msg: can.Message) -> None:
        now = time.monotonic()
        self.flush_delayed(now)
        plan = self.plan
        if plan.silent_after_s is not None and now - self._t0 >= plan.silent_after_s:
            self.counts["silenced"] += 1
            return
        if plan.only_ids is not None and msg.arbitration_id not in plan.only_ids:
            self._send(msg)
            return
        u = self._rng.random(4)
        if u[0] < plan.drop:
            self.counts["dropped"] += 1
            return
        if u[1] < plan.corrupt and msg.dlc:
            data = bytearray(msg.data)
            bit = int(self._rng.integers(8 * len(data)))
            data[bit // 8] ^= 1 << (bit % 8)
            msg = can.Message(arbitration_id=msg.arbitration_id, data=bytes(data),
                              is_extended_id=msg.is_extended_id, is_fd=msg.is_fd)
            self.counts["corrupted"] += 1
        if u[2] < plan.delay:
            self._held.append((now + plan.delay_s, msg))
            self.counts["delayed"] += 1
            return
        self._send(msg)
        if u[3] < plan.duplicate:
            self._send(msg)
            self.counts["duplicated"] += 1

    def flush_delayed(self, now: float | None = None) -> None:
        """Send held-back frames whose delay has passed."""
        if not self._held:
            return
        now = time.monotonic() if now is None else now
        due = [m for t, m in self._held if t <= now]
        self._held = [(t, m) for t, m in self._held if t > now]
        for msg in due:
            self._send(msg)

    def _send(self, msg: can.Message) -> None:
        self.bus.send(msg)
        self.counts["sent"] += 1
