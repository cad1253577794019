"""``beamrig robustness``: a sweep whose points report how well the loop copes with the plant.

One closed-loop run per point (the configured law and observer on the ``plant:`` the
point sets), on :mod:`beamrig.study`'s grid and runner.  Per point:

``settling_time_s``
    The paper's settling time of the plant's grid norm, in seconds (model time × the
    time unit; model units without ``model.physical``); None if it never settles.
``max_abs_force``
    max |U| commanded (model units, as ``simulate``).
``energy_ratio``
    E(T)/E(0) of the plant's own energy (rotary inertia and tip mass included).
``stable``
    The run decays or sits at its noise floor: no divergence; the largest energy of the
    last quarter of the run at most :data:`GROWTH_LIMIT` × that of the third quarter (or
    below :data:`FLOOR` × E(0)); the force not at its limit in the last quarter (a limit
    cycle on the saturated drive is bounded, not stable); and E(T) < E(0) unless the
    linear loop is stable (a noise-driven floor above E(0) with a negative spectral
    abscissa is stable; ``energy_ratio`` shows it).
``spectral_abscissa``
    max Re λ of the plant's linear model under the collocated law
    (:func:`beamrig.model.modes.spectral_abscissa`: drive lag, Padé delay, damping); None
    with Coulomb friction (not linear).  The observer-based law feeds back ŵ(1) ≡ W, so
    this is its loop too up to the observer's velocity estimate and the sampling.

:func:`boundaries` reads, along each varied key (the others fixed), the last stable
value before the first unstable one and the first value whose settling time exceeds
twice the nominal run's.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..config import Config, replaced
from ..errors import DivergenceError
from .points import error_line

GROWTH_LIMIT = 1.2  #: growth of the largest energy, last quarter over third quarter, still called stable
FLOOR = 1e-4  #: an energy below this fraction of E(0) (1 % amplitude) counts as settled whatever it does
METRICS = ("settling_time_s", "max_abs_force", "energy_ratio", "stable", "spectral_abscissa")


def point_metrics(cfg: Config) -> dict[str, Any]:
    """Run ``cfg`` (as ``simulate`` does) and return :data:`METRICS`."""
    from ..model.modes import spectral_abscissa
    from ..offline import simulate_configured

    with np.errstate(over="ignore", invalid="ignore"):
        abscissa = spectral_abscissa(cfg, cfg.control.c0, cfg.control.c1)
    out: dict[str, Any] = {"spectral_abscissa": abscissa}
    try:
        result = simulate_configured(cfg)
    except DivergenceError as exc:
        out.update(settling_time_s=None, max_abs_force=None, energy_ratio=None, stable=False,
                   diverged=" ".join(str(exc).split()))
        return out
    energy = np.asarray(result.storage)
    e0 = float(energy[0])
    ratio = float(energy[-1] / e0) if e0 > 0 else None
    q = max(energy.size // 4, 1)
    last, third = float(np.max(energy[-q:])), float(np.max(energy[-2 * q:-q] if energy.size >= 2 * q else energy))
    bounded = bool(np.all(np.isfinite(energy)))
    saturated = bool(np.max(np.abs(result.force[-q:])) >= cfg.control.force_limit)
    linear_stable = abscissa is not None and abscissa < 0
    stable = (bounded and e0 > 0 and not saturated and (last <= GROWTH_LIMIT * third or last <= FLOOR * e0)
              and (ratio < 1.0 or linear_stable))
    settle = result.settling_time
    out.update(settling_time_s=cfg.scaling.time_to_si(settle) if math.isfinite(settle) else None,
               max_abs_force=float(np.max(np.abs(result.force))), energy_ratio=ratio, stable=bool(stable))
    return out


class RobustnessPoint:
    """The grid task: ``values`` over the base config, then :func:`point_metrics`."""

    def __init__(self, cfg: Config) -> None:
        self.cfg = cfg

    def __call__(self, values: dict[str, Any]) -> dict[str, Any]:
        try:
            return point_metrics(replaced(self.cfg, values))
        except Exception as exc:  # noqa: BLE001 - a failing point is a row, not the end
            return {"error": error_line(exc)}


def boundaries(keys: list[str], rows: list[dict[str, Any]], nominal_settling: float | None) -> list[dict[str, Any]]:
    """Per varied key and per combination of the other keys: where stability and settling give way.

    Each entry: ``key``, ``fixed`` (the other keys' values), ``stability_changes`` and
    ``settling_2x_changes``: ``[a, b]`` pairs of neighbouring values of ``key`` between which the
    run turns stable ↔ unstable, or its settling time crosses twice ``nominal_settling``
    (a run that does not settle counts as slower), and ``unstable_at``, the unstable values.
    """
    out = []
    for key in keys:
        others = [k for k in keys if k != key]
        groups: dict[tuple, list[dict]] = {}
        for row in rows:
            groups.setdefault(tuple(row["values"][k] for k in others), []).append(row)
        for fixed, group in groups.items():
            group = sorted(group, key=lambda r: _order(r["values"][key]))
            ok = [r.get("stable") is True for r in group]
            slow = [_slow(r, nominal_settling) for r in group]
            values = [r["values"][key] for r in group]
            out.append({"key": key, "fixed": dict(zip(others, fixed)),
                        "stability_changes": _changes(values, ok),
                        "settling_2x_changes": _changes(values, slow),
                        "unstable_at": [v for v, good in zip(values, ok) if not good]})
    return out


def _order(value: Any) -> tuple:
    """Sort key: numbers by value (YAML 1.1 reads ``1e-4`` as a string), then the rest as text."""
    try:
        return (0, float(value), "")
    except (TypeError, ValueError):
        return (1, 0.0, str(value))


def _slow(row: dict[str, Any], nominal: float | None) -> bool:
    settle = row.get("settling_time_s")
    return nominal is not None and (settle is None or settle > 2.0 * nominal)


def _changes(values: list, flags: list[bool]) -> list[list]:
    return [[values[i], values[i + 1]] for i in range(len(values) - 1) if flags[i] != flags[i + 1]]
