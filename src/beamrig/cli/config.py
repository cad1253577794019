"""``beamrig config schema|show``: the config's JSON Schema, and a config resolved."""

from __future__ import annotations

import argparse
import json

from .common import add_config_arguments, load_config, print_json


def add_subparser(subparsers) -> None:
    parser = subparsers.add_parser(
        "config", help="the config's JSON Schema; a config resolved with defaults and units",
        description="schema: the JSON Schema of a config (types, bounds, units, defaults, "
                    "descriptions), generated from the config dataclasses; show: CONFIG with "
                    "--set applied, every key with its value, unit and default.")
    actions = parser.add_subparsers(title="actions", dest="config_action", metavar="ACTION",
                                    required=True)
    schema = actions.add_parser("schema", help="print the config's JSON Schema (draft 2020-12)",
                                description="Print the JSON Schema of a beamrig config.")
    schema.set_defaults(func=run_schema)
    show = actions.add_parser("show", help="print CONFIG resolved: every key, value, unit, default",
                              description="Load CONFIG (with --set), validate it and print every "
                                          "key with its value, unit and whether it is the default.")
    add_config_arguments(show)
    show.add_argument("--json", action="store_true",
                      help="print the resolved config as one JSON object (Config.to_dict())")
    show.set_defaults(func=run_show)


def run_schema(args: argparse.Namespace) -> int:
    from ..config_schema import json_schema

    print(json.dumps(json_schema(), indent=2, ensure_ascii=False))
    return 0


def _text(value) -> str:
    return "null" if value is None else json.dumps(value, ensure_ascii=False) if isinstance(value, str) \
        else str(value).lower() if isinstance(value, bool) else f"{value:.12g}" if isinstance(value, float) \
        else str(value)


def run_show(args: argparse.Namespace) -> int:
    from ..config_schema import resolved

    cfg = load_config(args)
    if args.json:
        print_json(cfg.to_dict())
        return 0
    rows = resolved(cfg)
    width = max(len(key) for key, *_ in rows)
    for row in rows:
        note = (f"default {_text(row.default)}" if row.source == "given"
                else "given; no default" if row.source == "required" else row.source)
        unit_text = f" [{row.unit}]" if row.unit and row.unit != "1" else ""
        print(f"{row.key:<{width}}  {_text(row.value)}{unit_text}  ({note})")
    return 0
