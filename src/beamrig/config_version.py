"""Config format versions: ``config_version`` and the renames between them.

A config (file or logged ``/config``) names the format it was written in; one
without the key predates it and is version 1.  When a key is renamed, the version is
bumped and the rename goes into :data:`RENAMES`, so an older config — a lab's file or
the config inside an old log that ``replay`` re-runs — is migrated on load, key by
key, and still builds.  A version newer than this beamrig's is refused.
"""

from __future__ import annotations

import copy
from typing import Any

from .errors import ConfigError

#: The config format this beamrig writes and reads natively.
CONFIG_VERSION = 1
#: Version k → k + 1: (old dotted key, new dotted key) renames.  Append, never edit:
#: old logs are migrated through every step after their own version.
RENAMES: dict[int, tuple[tuple[str, str], ...]] = {}


def _pop(tree: dict[str, Any], dotted: str) -> tuple[bool, Any]:
    *parents, leaf = dotted.split(".")
    node = tree
    for part in parents:
        node = node.get(part) if isinstance(node, dict) else None
    if not isinstance(node, dict) or leaf not in node:
        return False, None
    return True, node.pop(leaf)


def _put(tree: dict[str, Any], dotted: str, value: Any) -> None:
    *parents, leaf = dotted.split(".")
    node = tree
    for part in parents:
        child = node.get(part)
        if not isinstance(child, dict):
            child = node[part] = {}
        node = child
    if leaf in node:
        raise ConfigError(f"{dotted}: given twice (also under its old name; config_version "
                          "migration)")
    node[leaf] = value


def migrate(tree: dict[str, Any]) -> tuple[dict[str, Any], list[str]]:
    """``tree`` (a raw config) in today's format, and the renames applied (as text).

    Raises
    ------
    ConfigError
        ``config_version`` is not an integer from 1 to :data:`CONFIG_VERSION`, or a
        key is given under both its old and its new name.
    """
    version = tree.get("config_version", 1)
    if isinstance(version, bool) or not isinstance(version, int) or not 1 <= version <= CONFIG_VERSION:
        newer = isinstance(version, int) and not isinstance(version, bool) and version > CONFIG_VERSION
        raise ConfigError(f"config_version: must be an integer from 1 to {CONFIG_VERSION}, got "
                          f"{str(version)[:40]!r}" + (" (written by a newer beamrig)" if newer else ""))
    if version == CONFIG_VERSION and "config_version" in tree:
        return tree, []
    tree = copy.deepcopy(tree)
    applied = []
    for step in range(version, CONFIG_VERSION):
        for old, new in RENAMES.get(step, ()):
            found, value = _pop(tree, old)
            if found:
                _put(tree, new, value)
                applied.append(f"{old} → {new} (config_version {step} → {step + 1})")
    tree["config_version"] = CONFIG_VERSION
    return tree, applied
