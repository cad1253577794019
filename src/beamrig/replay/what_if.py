"""Which config a replay runs: the logged one, or the logged one with what-if overrides.

The loop rate cannot change (the samples are fixed), nor can settings that only
the live loop or the plant use; :data:`FIXED_KEYS` lists them with the reason.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import Any

import numpy as np

from ..config import SI_FORMS, ChannelNoise, Config, RigConfig, from_dict, parse_sets, replaced
from ..errors import ConfigError, LogFormatError
from ..plant_config import PlantConfig


def _plant_leaves(tree: Mapping[str, Any] | None = None, prefix: str = "") -> list[str]:
    """The dotted leaf keys of the ``plant:`` block."""
    if tree is None:
        tree = dataclasses.asdict(PlantConfig())
    out: list[str] = []
    for key, value in tree.items():
        out += _plant_leaves(value, f"{prefix}{key}.") if isinstance(value, Mapping) else [f"{prefix}{key}"]
    return out


#: Config keys a replay refuses to change, and why.  Of the ``rig`` section only the slew
#: limit (``slew_limit`` or ``slew_limit_N_per_s``) reaches ControlStep; everything else there
#: drives the live loop (``rig.reference``: the replay takes the logged W_ref).
FIXED_KEYS: dict[str, str] = {
    "rig.rate_hz": "the logged samples are fixed at the rate the loop ran at",
    "time.dt": "it is one loop period, fixed by the logged rate",
    "time.duration": "the log's steps fix the replayed time",
    "time.dt_s": "it is one loop period, fixed by the logged rate",
    "time.duration_s": "the log's steps fix the replayed time",
    **{f"rig.{f.name}": "only the live loop uses it; the logged phase decides when the law acts"
       for f in dataclasses.fields(RigConfig) if f.name not in ("rate_hz", "slew_limit", "slew_limit_N_per_s")},
    **{k: "only the plant or the offline sensors use it; replay reads the logged measurements"
       for k in ("sim.scheme", "sim.base", "initial.velocity", "observer.enabled",
                 "observer.tip_velocity", "observer.noise_seed",
                 *(f"observer.{kind}.{f.name}" for kind in ("noise", "quantisation")
                   for f in dataclasses.fields(ChannelNoise)))},
    "drive.apply": "the drive applied the logged commands as it did; replay reads the logged measurements",
    # the plant: block is the simulated plant's (docs/plant-model.md); a replay has no plant
    **{k: "only the simulated plant uses it; replay reads the logged measurements"
       for k in (f"plant.{leaf}" for leaf in _plant_leaves())},
}
#: Sections a replay refuses to change as a whole (every key below them), and why.
FIXED_SECTIONS: dict[str, str] = {
    "plant": "only the simulated plant uses it; replay reads the logged measurements",
    "rig.cia402": "only the live loop's drive backend uses it",
}


def fixed_reason(key: str) -> str | None:
    """Why a replay cannot change the dotted ``key`` (None: it can)."""
    if key in FIXED_KEYS:
        return FIXED_KEYS[key]
    return next((why for section, why in FIXED_SECTIONS.items()
                 if key == section or key.startswith(section + ".")), None)


def config_tree(logged: Mapping[str, Any]) -> dict[str, Any]:
    """A logged ``Config.to_dict()`` as a tree ``from_dict`` accepts again.

    ``to_dict`` writes the ε and m that a ``model.physical`` block implies next to
    it; a config gives one or the other, so the derived ones are dropped.
    """
    tree = {k: dict(v) if isinstance(v, Mapping) else v for k, v in logged.items()}
    model = tree.get("model")
    if isinstance(model, dict):
        if model.get("physical") is not None:
            model.pop("eps", None)
            model.pop("base_mass", None)
        tree["model"] = {k: v for k, v in model.items() if v is not None}
    for model_key, si_key in SI_FORMS:  # likewise the model-unit value of an SI form
        section = tree.get(model_key.split(".")[0])
        if isinstance(section, dict):
            name, si_name = model_key.split(".")[1], si_key.split(".")[1]
            section.pop(name if section.get(si_name) is not None else si_name, None)
    control = tree.get("control")
    if isinstance(control, dict) and control.get("physical") is not None:
        # c0, c1, force_limit derive from it; the law and its weights stay as logged
        tree["control"] = {k: v for k, v in control.items() if k not in ("c0", "c1", "force_limit")}
    elif isinstance(control, dict):
        control.pop("physical", None)
    return tree


def logged_config(tree: Mapping[str, Any], where: str) -> Config:
    """The :class:`~beamrig.config.Config` of a logged config tree.

    Raises
    ------
    LogFormatError
        The tree is not a valid config for this beamrig (``where`` names the copy).
    """
    if not isinstance(tree, Mapping):
        raise LogFormatError(f"{where} is not a config (a JSON {type(tree).__name__})")
    try:
        return from_dict(config_tree(tree))
    except ConfigError as exc:
        raise LogFormatError(f"{where} is not a valid config for this beamrig: {exc}") from exc


def what_if_config(logged: Config, override: Mapping[str, Any] | None = None,
                   sets: list[str] | tuple[str, ...] = ()) -> tuple[Config, dict[str, tuple]]:
    """The logged config with ``override`` (a partial tree) and then ``sets`` applied.

    Returns the new config and the changed keys (dotted → (logged, new)).  Giving
    ``model.eps``/``base_mass`` replaces a logged ``model.physical`` block and vice
    versa (:func:`beamrig.config.replaced`).

    Raises
    ------
    ConfigError
        The result is invalid, or it changes a key of :data:`FIXED_KEYS` or below
        :data:`FIXED_SECTIONS` (named).
    """
    overrides = _leaves(override or {})
    overrides.update(parse_sets(list(sets)))
    cfg = replaced(logged, overrides)
    before, after = _leaves(logged.to_dict()), _leaves(cfg.to_dict())
    changed = {k: (before.get(k), after.get(k))
               for k in sorted(set(before) | set(after)) if before.get(k) != after.get(k)}
    for model_key, si_key in SI_FORMS:  # model.physical given or dropped: the SI form comes or
        if si_key in changed and model_key not in changed:  # goes, the value stays: no change
            del changed[si_key]
    for key, (a, b) in changed.items():
        why = fixed_reason(key)
        if why is not None:
            raise ConfigError(f"{key}: cannot change in a replay ({a} → {b}): {why}")
    return cfg, changed


def _leaves(tree: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """``{"a": {"b": 1}}`` → ``{"a.b": 1}``."""
    out: dict[str, Any] = {}
    for key, value in tree.items():
        name = f"{prefix}{key}"
        if isinstance(value, Mapping):
            out.update(_leaves(value, f"{name}."))
        else:
            out[name] = value
    return out


def loop_rate(cfg: Config, t: np.ndarray) -> tuple[float, str]:
    """The rate the loop ran at: the config's ``rig.rate_hz`` if the steps' spacing agrees.

    A live log's config is the rig config (``rig_config``: its rate is the loop's).
    An offline run's log steps its config's ``time.dt`` (source ``time.dt``: the
    config's own step is kept, not re-derived from the rate).  A log whose config is
    neither (the user's config with another ``--rate``) falls back to the median spacing of the step times, rounded to
    an integer rate when that reproduces the period to the nanosecond.

    Raises
    ------
    LogFormatError
        The step times do not increase.
    """
    rate = cfg.rig.rate_hz
    if t.size < 2:
        return rate, "config"
    period_ns = round(float(np.median(np.diff(t))) * 1e9)
    if period_ns <= 0:
        raise LogFormatError("the /step times do not increase")
    if abs(round(1e9 / rate) - period_ns) <= 1:
        return rate, "config"
    # an offline run steps the config's own Δt, which need not be a whole number of ns:
    # re-deriving Δt from the rounded spacing would replay another (nearby) observer
    dt_s = cfg.scaling.time_to_si(cfg.time.dt)
    if abs(round(dt_s * 1e9) - period_ns) <= 1:
        return 1.0 / dt_s, "time.dt"
    whole = round(1e9 / period_ns)
    if whole > 0 and round(1e9 / whole) == period_ns:
        return float(whole), "steps"
    return 1e9 / period_ns, "steps"
