"""``log/`` is a leaf (issue 11): file format, writer and reader only.

No module of ``beamrig.log`` imports the live loop, the numerics or what builds on the
log (``rig``, ``model``, ``observer``, ``offline``, ``replay``, ``plots``, ``config``),
not even inside a function: a log is read without numba, and the format has one owner.
"""

from __future__ import annotations

import ast
from pathlib import Path

import beamrig.log

FORBIDDEN = {"rig", "model", "observer", "offline", "replay", "plots", "config", "control",
             "protocol", "cia402", "identify", "study"}
LOG_DIR = Path(beamrig.log.__file__).parent


def _imported_packages(path: Path) -> set[str]:
    """The ``beamrig`` subpackages a module of ``log/`` imports, anywhere in it."""
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom):
            if node.level >= 2 and node.module:  # from ..X import …
                found.add(node.module.split(".")[0])
            elif node.level >= 2:  # from .. import X
                found.update(alias.name for alias in node.names)
            elif node.level == 0 and node.module and node.module.startswith("beamrig."):
                found.add(node.module.split(".")[1])
        elif isinstance(node, ast.Import):
            found.update(a.name.split(".")[1] for a in node.names if a.name.startswith("beamrig."))
    return found


def test_log_imports_nothing_above_it():
    offenders = {path.name: sorted(_imported_packages(path) & FORBIDDEN)
                 for path in sorted(LOG_DIR.glob("*.py"))}
    assert {k: v for k, v in offenders.items() if v} == {}
    assert len(offenders) >= 8  # the check did read the package
