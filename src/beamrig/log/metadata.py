"""What a log records about the run besides its messages: versions, host, config."""

from __future__ import annotations

import datetime
import importlib.metadata
import platform
import socket
import os
import subprocess
import sys
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from .environment import environment


def config_dict(config: Any) -> dict[str, Any]:
    """A JSON-able dict of a run's config: a ``Config`` (``to_dict()``) or a mapping."""
    if hasattr(config, "to_dict"):
        return dict(config.to_dict())
    if isinstance(config, Mapping):
        return dict(config)
    raise TypeError(f"config must be a Config or a mapping, not {type(config).__name__}")


def flatten(tree: Mapping[str, Any], prefix: str = "") -> dict[str, str]:
    """``{"a": {"b": 1}}`` → ``{"a.b": "1"}``: MCAP metadata values are strings."""
    flat: dict[str, str] = {}
    for key, value in tree.items():
        name = f"{prefix}{key}"
        if isinstance(value, Mapping):
            flat.update(flatten(value, name + "."))
        else:
            flat[name] = str(value)
    return flat


def _git_revision() -> str:
    """``git describe`` of the source tree beamrig runs from, or "" outside a checkout."""
    here = Path(__file__).resolve().parent
    try:
        # GIT_OPTIONAL_LOCKS=0: --dirty must not rewrite .git/index under a user's
        # concurrent git command (or from a VM sharing the tree)
        out = subprocess.run(["git", "describe", "--always", "--dirty", "--abbrev=12"],
                             cwd=here, capture_output=True, text=True, timeout=5, check=True,
                             env={**os.environ, "GIT_OPTIONAL_LOCKS": "0"})
    except (OSError, subprocess.SubprocessError):
        return ""
    return out.stdout.strip()


def run_metadata(start_time_ns: int, extra: Mapping[str, str]) -> dict[str, str]:
    """The ``beamrig`` metadata record: versions (beamrig and every runtime dependency),
    git revision, host, kernel and CPU facts (:mod:`.environment`), start time, ``extra``."""
    try:
        meta = {"version.beamrig": importlib.metadata.version("beamrig")}
    except importlib.metadata.PackageNotFoundError:
        meta = {"version.beamrig": ""}
    meta.update(environment())
    meta["version.python"] = platform.python_version()
    meta["git_revision"] = _git_revision()
    meta["host"] = socket.gethostname()
    meta["platform"] = platform.platform()
    meta["executable"] = sys.executable
    meta["start_time_ns"] = str(start_time_ns)
    meta["start_time"] = datetime.datetime.fromtimestamp(
        start_time_ns / 1e9, datetime.timezone.utc).isoformat()
    meta.update({str(k): str(v) for k, v in extra.items()})
    return meta
