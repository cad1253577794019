"""Cross-checks that keep a damaged or edited log from replaying as "exact".

A log carries its config three times (the first ``/config`` message, the
``config.json`` attachment, the flattened ``config`` metadata record) and, per
step, what the loop computed from it: U, ŵ(1), V̂ and the shape ŵ.  Two kinds of
check follow:

* **The log against itself** (any replay): the three copies of the config agree,
  and the logged shape has the node count of the logged grid.  A copy that is
  absent (a log truncated in its head) is not compared.
* **The log against the replay** (exact replays only): with the logged config the
  replay recomputes what the loop computed, so U, ŵ(1), V̂ and ‖ŵ‖ agree at every
  step.  Equal means within :data:`RELATIVE_TOLERANCE` of the series' largest
  magnitude: bit-equal on the machine that ran the loop, and the margin absorbs
  another CPU's rounding, while an edited parameter moves them by far more.
  A quantity the log does not carry (all NaN: an offline run without observer) is
  skipped.  The loop refreshes V̂ only every few cycles, so a logged V̂ is compared
  with the replayed V̂ of the step at which the logged value last changed.

Each finding is a :class:`Mismatch` naming the quantity and the first differing step.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..log.metadata import flatten
from ..log.reader import LogContents

#: Relative tolerance of the log-against-replay comparison (of the series' max |value|).
RELATIVE_TOLERANCE = 1e-9


@dataclass(frozen=True)
class Mismatch:
    """One way the log disagrees with itself or with its replay."""

    quantity: str  #: what differs: ``config``, ``shape nodes``, ``U``, ``ŵ(1)``, ``V̂``, ``‖ŵ‖``
    detail: str  #: which copy or key, or the values at the first differing step
    step: int | None = None  #: index of the first differing ``/step`` record
    cycle: int | None = None  #: its logged cycle counter

    @property
    def message(self) -> str:
        where = "" if self.step is None else f" at step {self.step} (cycle {self.cycle})"
        return f"{self.quantity} differs{where}: {self.detail}"

    def to_dict(self) -> dict[str, Any]:
        return {"quantity": self.quantity, "step": self.step, "cycle": self.cycle,
                "detail": self.detail, "message": self.message}


def log_mismatches(contents: LogContents, nodes: int) -> list[Mismatch]:
    """The log against itself: config copies, and shape nodes against ``nodes`` (the logged grid)."""
    found = []
    logged = contents.config
    attachment = contents.attachments.get("config.json")
    if logged is not None and attachment is not None:
        try:
            copy = json.loads(attachment)
        except (ValueError, UnicodeDecodeError):
            found.append(Mismatch("config", "the config.json attachment is not JSON"))
        else:
            key = _first_difference(_flat(logged), _flat(copy))
            if key is not None:
                found.append(Mismatch("config", f"/config and the config.json attachment disagree "
                                                f"on {key} ({_flat(logged).get(key)!r} vs "
                                                f"{_flat(copy).get(key)!r})"))
    meta = contents.metadata.get("config")
    if logged is not None and meta is not None:
        flat = flatten(logged)
        key = _first_difference(flat, meta)
        if key is not None:
            found.append(Mismatch("config", f"/config and the config metadata disagree on {key} "
                                            f"({flat.get(key)!r} vs {meta.get(key)!r})"))
    if contents.shape_x is not None and contents.shape_x.size != nodes:
        found.append(Mismatch("shape nodes", f"the logged ŵ has {contents.shape_x.size} nodes, "
                                             f"the logged grid {nodes}"))
    return found


def trace_mismatches(steps: np.ndarray, logged_norm: np.ndarray | None, replayed: Any) -> list[Mismatch]:
    """The log against an exact replay: the first differing step of U, ŵ(1), V̂ and ‖ŵ‖.

    ``steps`` are the logged ``/step`` records, ``logged_norm`` ‖ŵ‖ of the logged
    shapes (None: not one per step), ``replayed`` the replay's
    :class:`~beamrig.replay.run.Trace`.
    """
    cycles = steps["cycle"]
    pairs = [("U", "U [N]", steps["u_n"], replayed.u_n),
             ("ŵ(1)", "ŵ(1)", steps["w_hat_1"], replayed.w_hat_1),
             ("V̂", "V̂", steps["v_hat"], _as_refreshed(steps["v_hat"], replayed.v_hat))]
    if logged_norm is not None and replayed.w_hat_norm is not None:
        pairs.append(("‖ŵ‖", "‖ŵ‖", logged_norm, replayed.w_hat_norm[:logged_norm.size]))
    found = []
    for quantity, label, logged, recomputed in pairs:
        k = _first_differing(np.asarray(logged, float), np.asarray(recomputed, float))
        if k is not None:
            found.append(Mismatch(quantity, f"logged {label} = {logged[k]:.17g}, "
                                            f"replayed {recomputed[k]:.17g}",
                                  step=k, cycle=int(cycles[k])))
    return found


def _as_refreshed(logged: np.ndarray, replayed: np.ndarray) -> np.ndarray:
    """The replayed V̂ as the loop logged it: held from the step its logged value last changed."""
    if logged.size == 0:
        return replayed
    changed = np.ones(logged.size, bool)
    changed[1:] = logged[1:] != logged[:-1]
    changed[1:] &= ~(np.isnan(logged[1:]) & np.isnan(logged[:-1]))
    start = np.maximum.accumulate(np.where(changed, np.arange(logged.size), 0))
    return replayed[start]


def _first_differing(logged: np.ndarray, recomputed: np.ndarray) -> int | None:
    """First index where the two differ beyond the tolerance; None if equal (or not logged)."""
    n = min(logged.size, recomputed.size)
    logged, recomputed = logged[:n], recomputed[:n]
    if n == 0 or np.all(np.isnan(logged)):
        return None  # the log does not carry this quantity
    finite = logged[np.isfinite(logged)]
    scale = float(np.max(np.abs(finite))) if finite.size else 0.0
    tolerance = RELATIVE_TOLERANCE * max(scale, math.ulp(1.0))
    with np.errstate(invalid="ignore"):
        same = (np.abs(logged - recomputed) <= tolerance) | (np.isnan(logged) & np.isnan(recomputed))
    bad = np.flatnonzero(~same)
    return int(bad[0]) if bad.size else None


def _flat(tree: Any, prefix: str = "") -> dict[str, Any]:
    if not isinstance(tree, dict):
        return {prefix.rstrip(".") or "(top level)": tree}
    out: dict[str, Any] = {}
    for key, value in tree.items():
        if isinstance(value, dict):
            out.update(_flat(value, f"{prefix}{key}."))
        else:
            out[f"{prefix}{key}"] = value
    return out


def _first_difference(a: dict[str, Any], b: dict[str, Any]) -> str | None:
    return next((k for k in sorted(set(a) | set(b)) if a.get(k, ...) != b.get(k, ...)), None)
