"""Live tuning: which parameters a live client may set, and the ``TUNED`` event both the
loop (which applies a change between two cycles) and replay (which applies it at the same
cycle, so the replay of a tuned run stays exact) read and write.

Each tunable parameter is one :class:`Tunable` in :data:`TUNABLE` (its Foxglove name is
the config key it changes; ``rig.tuning.<bound>: [min, max]`` makes it writable): a new
one is one entry here and one bound in ``config.TuningConfig``.  A target is what the
parameter acts on: the loop's (or replay's) ``compute`` (:class:`~beamrig.rig.control_step.ControlStep`)
and ``excitation`` (:class:`~beamrig.rig.excitation.Excitation` or None).

The event's message is ``KEY OLD -> NEW at cycle N (CLIENT)`` with ``repr`` floats,
so the value replay applies is the very float the loop applied.
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from ..errors import ConfigError, LogFormatError

__all__ = ["EVENT", "TUNABLE", "Tunable", "offered", "parse_tuned", "tuned_message"]


@dataclass(frozen=True)
class Tunable:
    """One live-writable parameter."""

    key: str  #: the Foxglove parameter's name and the ``TUNED`` event's key
    bound: str  #: its ``rig.tuning`` field
    #: its value at the start of a run (cfg, excitation spec or None); None: not offered
    start: Callable[[Any, Any], "float | None"]
    get: Callable[[Any], float]  #: the value the target uses now
    set: Callable[[Any, float], None]  #: the value for the target's next step
    replayed: bool = True  #: replay applies it (False: replay does not recompute its effect)


def _backstepping_c0_tilde(cfg: Any, _spec: Any) -> float | None:
    if cfg.observer.kind == "modal":  # the modal observer has no c̃0 (auto: refused at the loop)
        raise ConfigError("rig.tuning.c0_tilde: the modal observer (observer.kind: modal) has no c̃0")
    return float(cfg.observer.c0_tilde)


def _set_c0_tilde(target: Any, value: float) -> None:
    observer = target.compute.observer
    if not hasattr(observer, "set_c0_tilde"):
        raise ConfigError(f"observer.c0_tilde: the {observer.kind} observer has no c̃0")
    observer.set_c0_tilde(value)


def _amplitude(target: Any) -> float:
    return math.nan if target.excitation is None else float(target.excitation.amplitude_n)


def _set_amplitude(target: Any, value: float) -> None:
    if target.excitation is None:
        raise ConfigError("excite.amplitude_N: this run has no excitation (control --excite chirp:…)")
    target.excitation.amplitude_n = value


TUNABLE: dict[str, Tunable] = {t.key: t for t in (
    Tunable("control.c0", "c0", lambda cfg, _: float(cfg.control.c0),
            lambda t: t.compute.law.gain("c0"), lambda t, v: t.compute.law.set_gains(c0=v)),
    Tunable("control.c1", "c1", lambda cfg, _: float(cfg.control.c1),
            lambda t: t.compute.law.gain("c1"), lambda t, v: t.compute.law.set_gains(c1=v)),
    Tunable("observer.c0_tilde", "c0_tilde", _backstepping_c0_tilde,
            lambda t: float(t.compute.observer.c0_tilde), _set_c0_tilde),
    # the chirp's amplitude (control --excite chirp:…): offered only in an excitation run
    Tunable("excite.amplitude_N", "excite_amplitude_N",
            lambda _, spec: None if spec is None or spec.kind != "chirp" else float(spec.amplitude_n),
            _amplitude, _set_amplitude, replayed=False),
)}
EVENT = "TUNED"
_MESSAGE = re.compile(r"^(\S+) (\S+) -> (\S+) at cycle (\d+)")


def offered(cfg: Any, spec: Any = None) -> tuple[tuple[str, float, float, float], ...]:
    """(name, min, max, value at start) of each parameter ``rig.tuning`` bounds for this run.

    Raises
    ------
    ConfigError
        A bound that does not hold the run's starting value, or a parameter this run has not.
    """
    out = []
    for t in TUNABLE.values():
        bounds = getattr(cfg.rig.tuning, t.bound)
        if bounds is None:
            continue
        value = t.start(cfg, spec)
        if value is None:
            raise ConfigError(f"rig.tuning.{t.bound}: {t.key} is not in this run (an excitation "
                              "parameter needs control --excite chirp:…)")
        if not bounds[0] <= value <= bounds[1]:
            raise ConfigError(f"rig.tuning.{t.bound}: [{bounds[0]:g}, {bounds[1]:g}] must hold "
                              f"{t.key} = {value:g}")
        out.append((t.key, float(bounds[0]), float(bounds[1]), value))
    return tuple(out)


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
