"""One arrow direction (DESIGN.md): cli -> pipeline -> gcode / dxf -> core, never upward."""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
RANK = {"core": 0, "gcode": 1, "dxf": 1, "pipeline": 2, "cli": 3}


def _targets(path: Path, pkg: str):
    """``(line, top-level package)`` of every project import in ``path``."""
    parts = path.relative_to(ROOT).parts[:-1]          # e.g. ("pipeline", "posts")
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.ImportFrom) and node.level:
            base = list(parts[:len(parts) - node.level + 1])
            full = base + (node.module.split(".") if node.module else [])
            if full:
                yield node.lineno, full[0]
        elif isinstance(node, (ast.ImportFrom, ast.Import)):
            names = [node.module or ""] if isinstance(node, ast.ImportFrom) else \
                [a.name for a in node.names]
            for n in names:
                if n.startswith("nurbspost."):
                    yield node.lineno, n.split(".")[1]


def test_imports_point_down_only():
    seen, bad = 0, []
    for pkg, rank in RANK.items():
        for f in sorted((ROOT / pkg).rglob("*.py")):
            for line, target in _targets(f, pkg):
                if target not in RANK:
                    continue
                seen += 1
                if RANK[target] > rank or (RANK[target] == rank and target != pkg):
                    bad.append(f"{f.relative_to(ROOT)}:{line}: {pkg} imports {target}")
    assert seen > 200          # the walk found the project's imports
    assert bad == []
