"""The grid of a study: ``--vary KEY=START:STOP:N`` (or ``KEY=V1,V2,…``) axes and their points."""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import yaml

from ..config import Config, parse_yaml, replaced
from ..errors import ConfigError

#: Most points of one grid: a study beyond this belongs in several runs.
MAX_POINTS = 1_000_000


@dataclass(frozen=True)
class Axis:
    """One varied config key and its values, in order."""

    key: str
    values: tuple[Any, ...]


def _scalar(value: Any) -> Any:
    """A YAML value, with ``1e-4`` (YAML 1.1 reads it as a string) as the number it means."""
    if isinstance(value, str):
        try:
            return float(value)
        except ValueError:
            return value
    return value


def parse_vary(text: str) -> Axis:
    """``KEY=START:STOP:N`` (N values from START to STOP, ``numpy.linspace``; integers
    when START and STOP are integers and every value is one) or ``KEY=V1,V2,…`` (each
    value parsed as YAML).

    Raises
    ------
    ConfigError
        Naming ``--vary`` and what is wrong.
    """
    key, sep, spec = text.partition("=")
    key = key.strip()
    if not sep or not key or not spec:
        raise ConfigError(f"--vary: {text[:80]!r} is not KEY=START:STOP:N or KEY=V1,V2,…")
    parts = spec.split(":")
    if len(parts) == 3:
        try:
            start, stop = (_scalar(parse_yaml(p, f"--vary {key}")) for p in parts[:2])
            count = int(parts[2])
        except (ValueError, yaml.YAMLError):
            raise ConfigError(f"--vary {key}: {spec[:80]!r}: START and STOP must be numbers, "
                              "N an integer") from None
        if not all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
                   for v in (start, stop)):
            raise ConfigError(f"--vary {key}: {spec[:80]!r}: START and STOP must be finite numbers")
        if count < 1:
            raise ConfigError(f"--vary {key}: N must be ≥ 1, got {count}")
        values = np.linspace(float(start), float(stop), count)
        integral = isinstance(start, int) and isinstance(stop, int) and np.all(values == np.round(values))
        return Axis(key, tuple(int(v) for v in values) if integral else tuple(float(v) for v in values))
    if len(parts) == 1:
        try:
            values = tuple(_scalar(parse_yaml(p, f"--vary {key}")) for p in spec.split(","))
        except yaml.YAMLError:
            raise ConfigError(f"--vary {key}: {spec[:80]!r}: a value is not YAML") from None
        return Axis(key, values)
    raise ConfigError(f"--vary {key}: {spec[:80]!r} is not START:STOP:N or V1,V2,…")


def grid_points(axes: list[Axis] | tuple[Axis, ...]) -> list[dict[str, Any]]:
    """Every combination, in grid order (the last axis varies fastest)."""
    keys = [a.key for a in axes]
    if len(set(keys)) != len(keys):
        raise ConfigError(f"--vary: a key is given twice ({', '.join(keys)})")
    count = math.prod(len(a.values) for a in axes)
    if count > MAX_POINTS:
        raise ConfigError(f"--vary: {count} points exceed the limit of {MAX_POINTS}")
    return [dict(zip(keys, combo)) for combo in itertools.product(*(a.values for a in axes))]


def check_keys(cfg: Config, axes: list[Axis] | tuple[Axis, ...]) -> None:
    """An unknown key is a bad input (exit 2), not a failing point: refuse it up front.

    Each key is tried alone with its first value; only an error that names the key as
    unknown is raised (a bad value is that point's failure).
    """
    for axis in axes:
        try:
            replaced(cfg, {axis.key: axis.values[0]})
        except ConfigError as exc:
            if "unknown" in str(exc):
                raise ConfigError(f"--vary {axis.key}: {exc}") from None
