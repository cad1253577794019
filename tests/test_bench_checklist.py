"""Issue 22 item 7: the README's "On the bench rig" is the first day's checklist, in order,
each step naming a config key that exists or a command."""

from __future__ import annotations

import re

from beamrig.cli.main import SUBCOMMANDS
from beamrig.config_schema import json_schema

from .conftest import ROOT

#: what the first day needs, in the order a person does it (a word of each step)
STEPS = ("Wiring", "config", "Limits in SI", "Reference", "Real time", "beam removed", "Low gains")


def _keys(schema: dict, prefix: str = "") -> set[str]:
    out = set()
    for name, prop in schema.get("properties", {}).items():
        full = f"{prefix}{name}"
        out.add(full)
        for option in prop.get("anyOf", [prop]):
            if option.get("type") == "object":
                out |= _keys(option, full + ".")
    return out


def test_the_readme_checklist_names_a_key_or_a_command_in_every_step():
    text = (ROOT / "README.md").read_text()
    section = text.split("## On the bench rig", 1)[1].split("\n## ", 1)[0]
    items = re.findall(r"^\d+\. (.+)$", section, re.M)
    assert len(items) == len(STEPS)
    keys = _keys(json_schema())
    for item, word in zip(items, STEPS):
        assert word in item, (word, item)
        named = re.findall(r"`([^`]+)`", item)
        config_keys = [n.split(":")[0] for n in named if n.split(":")[0] in keys]
        commands = [n for n in named if n.split()[0] in ("beamrig", "sudo", "candump")
                    or n.startswith("--set")]
        assert config_keys or commands, item
        for command in (c for c in commands if c.startswith("beamrig ")):
            assert command.split()[1] in SUBCOMMANDS, command
    for key in ("rig.reference", "rig.start_window_m", "rig.travel_limit_m", "rig.speed_limit_m_per_s",
                "rig.slew_limit_N_per_s", "rig.require_realtime"):
        assert f"`{key}" in section, key
    assert "docs/bench-rig.md#the-first-day" in section
