"""The per-point tasks of a study, and the summary ``beamrig simulate`` prints.

A task is a picklable callable ``task(values) -> dict``: it applies ``values`` (dotted
config keys) to its base config with :func:`beamrig.config.replaced`, runs, and returns
the summary.  Anything a point raises becomes that point's ``error`` line, so one bad
point never sinks the grid (:mod:`beamrig.study.runner`).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from ..config import Config, replaced
from ..errors import BeamrigError
from ..units import Scaling


def simulation_summary(cfg: Config, result) -> dict[str, Any]:
    """The ``beamrig simulate --json`` summary of a run (the one place that builds it)."""
    summary = result.summary()
    summary.update(Scaling.gains_summary(cfg))
    summary.update(Scaling.run_summary(cfg))  # SI and model units side by side
    return summary


def error_line(exc: BaseException) -> str:
    """One line naming what went wrong (an unexpected exception names its type)."""
    text = " ".join(str(exc).split())
    return text if isinstance(exc, BeamrigError) else f"internal error: {type(exc).__name__}: {text}"


class SimulatePoint:
    """One offline ``simulate`` run per point: the JSON summary of ``beamrig simulate``."""

    def __init__(self, cfg: Config) -> None:
        self.cfg = cfg

    def __call__(self, values: dict[str, Any]) -> dict[str, Any]:
        from ..offline import simulate_configured  # numba: imported in the worker

        try:
            cfg = replaced(self.cfg, values)
            return simulation_summary(cfg, simulate_configured(cfg))
        except Exception as exc:  # noqa: BLE001 - a failing point is a row, not the end
            return {"error": error_line(exc)}


class ReplayPoint:
    """One what-if replay of a log per point: the scalar entries of ``beamrig replay --json``.

    ``values`` go over the logged config (with ``base``, a partial tree, under them);
    keys a replay cannot change fail that point with the reason.
    """

    def __init__(self, log: str | Path, base: dict[str, Any] | None = None) -> None:
        self.log = str(log)
        self.base = base or {}
        self._contents = None  # read once per worker

    def __getstate__(self) -> dict[str, Any]:
        return {"log": self.log, "base": self.base, "_contents": None}

    def __call__(self, values: dict[str, Any]) -> dict[str, Any]:
        from ..log.reader import read_log
        from ..replay import replay

        try:
            if self._contents is None:
                self._contents = read_log(self.log)
            tree = _merge(self.base, _nested(values))
            summary = replay(self._contents, override=tree).summary()
            return {k: v for k, v in summary.items() if v is None or isinstance(v, (bool, int, float, str))}
        except Exception as exc:  # noqa: BLE001 - a failing point is a row, not the end
            return {"error": error_line(exc)}


def _nested(values: dict[str, Any]) -> dict[str, Any]:
    tree: dict[str, Any] = {}
    for key, value in values.items():
        node = tree
        *parents, leaf = key.split(".")
        for part in parents:
            node = node.setdefault(part, {})
        node[leaf] = value
    return tree


def _merge(base: dict[str, Any], over: dict[str, Any]) -> dict[str, Any]:
    out = dict(base)
    for key, value in over.items():
        out[key] = _merge(out[key], value) if isinstance(value, dict) and isinstance(out.get(key), dict) else value
    return out
