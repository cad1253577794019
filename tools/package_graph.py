#!/usr/bin/env python3
"""The package import graph of ``src/beamrig`` as docs/architecture.md shows it.

``tools/package_graph.py`` prints the graph; ``--write`` puts it into
docs/architecture.md's "Package graph" block (``tests/test_architecture.py`` checks that
block is current, and that the graph keeps the rules the document states).

A node is a subpackage (``rig``) or a root module (``config``); an edge is any import of
one by another, also inside a function; ``*`` marks an edge that exists only as a
function-local (lazy) import or one under ``if TYPE_CHECKING:``.  ``__version__`` stands for the package root's version.
"""

from __future__ import annotations

import ast
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / "src" / "beamrig"
DOC = ROOT / "docs" / "architecture.md"
WIDTH = 100


def _node_of(path: Path) -> str:
    rel = path.relative_to(SRC)
    return rel.parts[0] if len(rel.parts) > 1 else rel.stem


def _targets(node: ast.ImportFrom | ast.Import, path: Path) -> set[str]:
    """The beamrig nodes one import statement of ``path`` names."""
    depth = len(path.relative_to(SRC).parts) - 1  # 0: a root module, 1: in a subpackage, …
    if isinstance(node, ast.Import):
        return {a.name.split(".")[1] for a in node.names if a.name.startswith("beamrig.")}
    if node.level == 0:
        if node.module and node.module.startswith("beamrig."):
            return {node.module.split(".")[1]}
        if node.module == "beamrig":
            return {a.name for a in node.names}
        return set()
    up = node.level - 1  # levels above the module's own package
    if up < depth:  # within the same subpackage (from .x import …)
        return set()
    if node.module:
        return {node.module.split(".")[0]}
    return {a.name for a in node.names}


def _type_checking_only(stmt: ast.stmt) -> bool:
    """``if TYPE_CHECKING:``: its imports never run (the type checker's only), so they count
    as lazy edges, like a function-local import."""
    return isinstance(stmt, ast.If) and isinstance(stmt.test, ast.Name) and stmt.test.id == "TYPE_CHECKING" \
        and not stmt.orelse


def graph() -> dict[str, dict[str, bool]]:
    """node → {imported node: lazy only}."""
    edges: dict[str, dict[str, bool]] = {}
    for path in sorted(SRC.rglob("*.py")):
        source = _node_of(path)
        tree = ast.parse(path.read_text())
        top = {id(n) for n in tree.body}
        top |= {id(n) for stmt in tree.body if isinstance(stmt, (ast.If, ast.Try))
                and not _type_checking_only(stmt) for n in ast.walk(stmt)}
        for node in ast.walk(tree):
            if not isinstance(node, (ast.Import, ast.ImportFrom)):
                continue
            for target in _targets(node, path) - {source}:
                lazy = id(node) not in top
                mine = edges.setdefault(source, {})
                mine[target] = mine.get(target, True) and lazy
    return edges


def render(edges: dict[str, dict[str, bool]]) -> str:
    lines = []
    for source in sorted(edges):
        names = [f"{t}{'*' if lazy else ''}" for t, lazy in sorted(edges[source].items())]
        head = f"{source:<15}-> "
        line = head
        for i, name in enumerate(names):
            piece = name + (", " if i < len(names) - 1 else "")
            if len(line) + len(piece.rstrip()) > WIDTH and line.strip() != head.strip():
                lines.append(line.rstrip())
                line = " " * len(head)
            line += piece
        lines.append(line.rstrip())
    return "\n".join(lines) + "\n"


def _block(doc: str) -> tuple[int, int]:
    """Start and end offsets of the graph's code block in docs/architecture.md."""
    section = doc.index("## Package graph")
    start = doc.index("```\n", section) + 4
    return start, doc.index("```", start)


def documented() -> str:
    doc = DOC.read_text()
    start, end = _block(doc)
    return doc[start:end]


def main(argv: list[str]) -> int:
    text = render(graph())
    if "--write" in argv:
        doc = DOC.read_text()
        start, end = _block(doc)
        DOC.write_text(doc[:start] + text + doc[end:])
    else:
        sys.stdout.write(text)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
