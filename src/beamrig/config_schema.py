"""The config's JSON Schema, generated from the dataclasses of :mod:`beamrig.config`.

Types (Literal → ``enum``, ``X | None`` → also ``null``), defaults, descriptions (the
``#:`` comments beside each field and the class docstrings), units (``x-unit``: SI
where a key says so, ``model`` for the paper's nondimensional units) and the bounds
the validation enforces (``_POSITIVE`` → ``exclusiveMinimum: 0``, ``_NON_NEGATIVE``,
``_AT_MOST`` …).  Rules that tie keys together (``model.eps`` or ``model.physical``,
the CFL bound on ``time.dt``) are in the descriptions; :func:`beamrig.config.load`
checks them.  The schema describes a config file and also the logged ``/config``
(``Config.to_dict()``: every key, derived ones filled in), whose channel uses it
(``log/config.schema.json`` is this schema, kept equal by a test).
"""

from __future__ import annotations

import dataclasses
import inspect
import re
import types
import typing
from typing import Any, Literal, NamedTuple, Union, get_args, get_origin

from . import config as C
from .config_version import CONFIG_VERSION

SCHEMA_DIALECT = "https://json-schema.org/draft/2020-12/schema"
TITLE = "beamrig.Config"

#: Units of keys whose name does not say it; every other float is in model units.
UNITS = {
    "model.eps": "1", "model.physical.length": "m", "model.physical.rho_A": "kg/m",
    "model.physical.kappa_G_A": "N", "model.physical.EI": "N m²",
    "model.physical.base_mass": "kg", "control.physical.stiffness_N_per_m": "N/m",
    "control.physical.damping_Ns_per_m": "N s/m", "control.physical.force_limit_N": "N",
    "rig.collect_window": "1 (fraction of the period)", "rig.sensor_timeout_cycles": "cycles",
    "rig.cia402.counts_per_m": "counts/m", "rig.cia402.velocity_units_per_mps": "units/(m/s)",
    "rig.cia402.max_speed": "velocity units", "plant.friction.regularisation_m_per_s": "m/s",
    "plant.actuator.force_resolution": "N", "observer.initial_scale": "1",
    "plant.damping.kelvin_voigt": "s", "plant.damping.modal_ratio": "1",
    "plant.friction.viscous_Ns_per_m": "N s/m", "rig.slew_limit_N_per_s": "N/s",
    "rig.speed_limit_m_per_s": "m/s",
    "control.lqr.q_modes": "1", "control.lqr.q_base": "1", "control.lqr.r": "1",
    **{f"plant.sensor.{kind}.{ch}": u for kind in ("noise", "bias", "quantisation")
       for ch, u in (("w0", "m"), ("phi0", "rad"), ("W", "m"))},
}
#: Descriptions of the fields that have no ``#:`` comment in their dataclass.
DESCRIPTIONS = {
    "model.eps": "shear parameter ε = EI/(κGA L²) (or give model.physical)",
    "model.base_mass": "moving-base mass m in model units (or give model.physical)",
    "control.c0": "law gain on the base position: U = −c0·W − c1·W_t (or give control.physical)",
    "control.c1": "law gain on the base velocity (or give control.physical)",
    "control.force_limit": "|U| ≤ this, model units (or give control.physical)",
    "observer.c0_tilde": "the observer's boundary gain c̃0 (paper (38))",
    "observer.variant": "complete: the observer with every term; paper: as printed in the paper",
    "observer.kernel_method": "how the backstepping kernel is solved: march or characteristics",
    "observer.tip_velocity": "estimated: the observer's ŵ_t(0); measured: the sensor's w_t(0)",
    "observer.noise_seed": "seed of the measurement-noise generator",
    "sim.scheme": "paper: the explicit scheme (CFL Δt ≤ Δx√ε); energy: the implicit energy-conserving one",
    "sim.base": "controlled (the law drives it), free (no force) or clamped (W = 0)",
}
_CHANNELS = {"w0": "tip displacement w(0)", "phi0": "tip rotation φ(0)", "W": "base position W"}
DESCRIPTIONS.update({f"{block}.{ch}": f"{what} of the {text}" for block, what in (
    ("observer.noise", "σ of the white Gaussian noise added to the measurement"),
    ("observer.quantisation", "quantisation step of the measurement"),
    ("plant.sensor.noise", "σ of the plant sensor's white Gaussian noise"),
    ("plant.sensor.bias", "the plant sensor's constant offset"),
    ("plant.sensor.quantisation", "the plant sensor's quantisation step"))
    for ch, text in _CHANNELS.items()})
#: Name endings that give the unit.
_SUFFIX_UNITS = (("_hz", "Hz"), ("_us", "µs"), ("_ms", "ms"), ("_s", "s"), ("_N", "N"),
                 ("_kg", "kg"), ("_m", "m"))
#: Integer keys that count or name things (no unit).
_UNITLESS_INTS = ("seed", "noise_seed", "modes", "cpu", "realtime_priority", "node_id", "config_version")
#: A number YAML 1.1 reads as a string (exponent, no dot): ``1e-6``, ``1.3e6``.
YAML_EXPONENT_NUMBER = r"^[-+]?(\d+\.?\d*|\.\d+)[eE][-+]?\d+$"
_FIELD_DOC = re.compile(r"^\s+(\w+)\s*:.*?#:\s*(.*)$")
_COMMENT_DOC = re.compile(r"^\s+#:\s*(.*)$")
_FIELD_LINE = re.compile(r"^\s+(\w+)\s*:")


def unit(key: str, tp: Any) -> str | None:
    """The unit of dotted ``key`` (None: not a quantity — a flag, a choice, an index)."""
    if key == "rig.tuning.excite_amplitude_N":
        return "N"
    if key.startswith("rig.tuning."):
        return "model"
    if tp not in (int, float):
        return None
    if key in UNITS:
        return UNITS[key]
    name = key.rsplit(".", 1)[-1]
    if name in _UNITLESS_INTS:
        return None
    for suffix, u in _SUFFIX_UNITS:
        if name.endswith(suffix):
            return u
    if tp is int:
        return "1"
    return "model"


def field_docs(cls: type) -> dict[str, str]:
    """Each field's ``#:`` comment (beside it, or the lines just above it)."""
    try:
        lines = inspect.getsource(cls).splitlines()
    except (OSError, TypeError):
        return {}
    docs, pending = {}, []
    for line in lines:
        if m := _COMMENT_DOC.match(line):
            pending.append(m.group(1))
            continue
        if m := _FIELD_DOC.match(line):
            docs[m.group(1)] = " ".join([*pending, m.group(2)])
        elif (m := _FIELD_LINE.match(line)) and pending:
            docs[m.group(1)] = " ".join(pending)
        pending = []
    return docs


def _bounds(key: str) -> dict[str, Any]:
    out: dict[str, Any] = {}
    if key in C._POSITIVE:
        out["exclusiveMinimum"] = 0
    if key in C._NON_NEGATIVE:
        out["minimum"] = 0
    if key in C._AT_MOST:
        out["maximum"] = C._AT_MOST[key]
    if key == "rig.realtime_priority":
        out["minimum"] = 1
    if key == "rig.collect_window":
        out["exclusiveMaximum"] = 1
    if key == "config_version":
        out.update(minimum=1, maximum=CONFIG_VERSION)
    return out


def _json_default(value: Any) -> Any:
    if dataclasses.is_dataclass(value):
        return dataclasses.asdict(value)
    return value


def _type_schema(tp: Any, key: str) -> dict[str, Any]:
    origin = get_origin(tp)
    if origin in (Union, types.UnionType):
        options = [a for a in get_args(tp) if a is not type(None)]
        inner = _type_schema(options[0], key)
        if len(options) < len(get_args(tp)):
            return {"anyOf": [inner, {"type": "null"}]}
        return inner
    if origin is tuple:
        items = [_type_schema(t, key) for t in get_args(tp)]
        return {"type": "array", "prefixItems": items, "minItems": len(items), "maxItems": len(items)}
    if origin is Literal:
        return {"enum": list(get_args(tp))}
    if dataclasses.is_dataclass(tp):
        return object_schema(tp, key)
    if tp is bool:
        return {"type": "boolean"}
    if tp is int:
        return {"type": "integer", **_bounds(key)}
    if tp is float:  # YAML 1.1 reads 1e-6 (no dot) as a string; the loader takes it as a number
        return {"anyOf": [{"type": "number", **_bounds(key)},
                          {"type": "string", "pattern": YAML_EXPONENT_NUMBER}]}
    if tp is str:
        return {"type": "string"}
    raise TypeError(f"config type {tp!r} at {key} has no JSON Schema")  # programming error


def _base_type(tp: Any) -> Any:
    if get_origin(tp) in (Union, types.UnionType):
        return next(a for a in get_args(tp) if a is not type(None))
    return tp


def object_schema(cls: type, key: str = "") -> dict[str, Any]:
    """The schema of one config dataclass (at dotted ``key``; "" is the whole config)."""
    hints = typing.get_type_hints(cls)
    docs = field_docs(cls)
    properties, required = {}, []
    for f in dataclasses.fields(cls):
        full = f"{key}.{f.name}" if key else f.name
        prop = _type_schema(hints[f.name], full)
        if docs.get(f.name) or full in DESCRIPTIONS:
            prop["description"] = docs.get(f.name) or DESCRIPTIONS[full]
        u = unit(full, _base_type(hints[f.name]))
        if u is not None:
            prop["x-unit"] = u
        if f.default is not dataclasses.MISSING:
            prop["default"] = _json_default(f.default)
        elif f.default_factory is not dataclasses.MISSING:
            prop["default"] = _json_default(f.default_factory())
        else:
            required.append(f.name)
        properties[f.name] = prop
    schema: dict[str, Any] = {"type": "object", "properties": properties,
                              "additionalProperties": False}
    if required:
        schema["required"] = required
    doc = inspect.getdoc(cls)
    if doc and not doc.startswith(f"{cls.__name__}("):  # not the dataclass's generated signature
        schema["description"] = " ".join(doc.split())
    return schema


def json_schema() -> dict[str, Any]:
    """The whole config's JSON Schema (draft 2020-12)."""
    return {"$schema": SCHEMA_DIALECT, "title": TITLE, **object_schema(C.Config),
            "description": "A beamrig run configuration (YAML file or the logged /config): "
                           "numbers in the paper's nondimensional model units unless x-unit "
                           f"says otherwise; config_version {CONFIG_VERSION}."}


#: Keys filled in from another block when it is given (never both in one config).
DERIVED = {"model.eps": "model.physical", "model.base_mass": "model.physical",
           "control.c0": "control.physical", "control.c1": "control.physical",
           "control.force_limit": "control.physical",
           **{model: si for model, si in C.SI_FORMS}}


class Resolved(NamedTuple):
    """One leaf of a resolved config."""

    key: str
    value: Any
    unit: str | None
    default: Any  #: ``dataclasses.MISSING``: the key is required
    source: str  #: ``given``, ``default``, ``required`` (given, no default) or ``derived from KEY``


def resolved(cfg: C.Config) -> list[Resolved]:
    """Every leaf of ``cfg`` with its unit, default and where its value came from."""
    rows: list[Resolved] = []

    def walk(obj: Any, cls: type, key: str) -> None:
        hints = typing.get_type_hints(cls)
        for f in dataclasses.fields(cls):
            full = f"{key}.{f.name}" if key else f.name
            value = getattr(obj, f.name)
            tp = _base_type(hints[f.name])
            if dataclasses.is_dataclass(tp) and value is not None:
                walk(value, tp, full)
                continue
            if f.default is not dataclasses.MISSING:
                default = f.default
            elif f.default_factory is not dataclasses.MISSING:
                default = f.default_factory()
            else:
                default = dataclasses.MISSING
            source = ("required" if default is dataclasses.MISSING
                      else "default" if value == default else "given")
            if full in DERIVED and C._lookup(cfg, DERIVED[full]) is not None:
                source = f"derived from {DERIVED[full]}"
            rows.append(Resolved(full, value, unit(full, tp), default, source))

    walk(cfg, C.Config, "")
    return rows
