"""The package's layers: every module imports only from layers below its own or from its own group, so
the import graph has no circle (read from the source with `ast`, lazy imports included)."""
from __future__ import annotations

import ast
from pathlib import Path

from tests.conftest import REPO

# (group prefix, layer): a module's group is the longest prefix naming it
LAYERS = {"datamodules": 0, "zoo.registry": 1, "zoo.plots": 1, "zoo.handcrafted": 2, "zoo.models": 2,
          "zoo.descriptors": 3, "zoo.registration": 4, "zoo.evaluation": 5, "zoo.benchmarks": 6, "zoo.cli": 7,
          "zoo": 8}


def module_name(path: Path) -> str:
    parts = path.relative_to(REPO).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def group(name: str) -> str:
    return max((g for g in LAYERS if name == g or name.startswith(g + ".")), key=len)


def imports(path: Path) -> set[str]:
    """Modules of this project that `path` imports anywhere in its body."""
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        names = ([node.module] if isinstance(node, ast.ImportFrom) and node.level == 0 and node.module else
                 [a.name for a in node.names] if isinstance(node, ast.Import) else [])
        found |= {n for n in names if n.split(".")[0] in ("zoo", "datamodules")}
    return found


def graph() -> dict[str, set[str]]:
    files = [p for root in ("zoo", "datamodules") for p in (REPO / root).rglob("*.py")]
    return {module_name(p): imports(p) for p in files}


def test_every_import_points_down_or_within_its_group():
    wrong = [f"{m} -> {t}" for m, targets in graph().items() for t in targets
             if group(t) != group(m) and LAYERS[group(t)] >= LAYERS[group(m)]]
    assert not wrong, "imports that reach up or sideways:\n" + "\n".join(sorted(wrong))


def test_no_import_circle():
    edges = graph()
    left = set(edges)
    while True:  # peel off modules that import nothing left: what remains lies on circles
        leaves = {m for m in left if not (edges[m] & left) - {m}}
        if not leaves:
            break
        left -= leaves
    assert not left, f"modules in import circles: {sorted(left)}"
