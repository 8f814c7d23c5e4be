"""The layers import one way (docs/architecture.md): each package may import only the
packages below it, read from the code itself (every ``import`` and ``from ... import``,
at module level or inside a function). A new edge upward fails here, naming the file."""

from __future__ import annotations

import ast
from pathlib import Path

APP = Path(__file__).resolve().parents[1] / "app"

ALLOWED = {
    # package: the app packages and modules it may import (besides itself)
    "graph": {"memory"},
    "synthesis": {"profile"},
    "energy": {"profile", "synthesis"},
    "routing": {
        "graph",
        "synthesis",
        "energy",
        "profile",
        "parallel",
        "memory",
        "timing",
        "deadline",
    },
    "api": {
        "graph",
        "synthesis",
        "energy",
        "routing",
        "profile",
        "settings",
        "timing",
        "deadline",
        "__version__",
    },
    "batch": {"api", "graph", "routing", "memory", "cli"},
}
"""Top-level modules (cli, main, settings, profile, ...) are not constrained here: the
command line and the app factory sit on top; profile, parallel, memory, timing and
deadline below everything."""


def _imports(path: Path) -> set[str]:
    out = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.ImportFrom) and node.module:
            if node.module == "app":
                out |= {a.name for a in node.names}
            elif node.module.startswith("app."):
                out.add(node.module.split(".")[1])
        elif isinstance(node, ast.Import):
            out |= {a.name.split(".")[1] for a in node.names if a.name.startswith("app.")}
    return out


def test_each_package_imports_only_the_layers_below_it():
    wrong = []
    for package, allowed in ALLOWED.items():
        for path in sorted((APP / package).rglob("*.py")):
            extra = _imports(path) - allowed - {package}
            if extra:
                wrong.append(f"{path.relative_to(APP.parent)} imports {sorted(extra)}")
    assert not wrong, wrong


def test_the_api_package_has_no_import_cycle():
    """No module of app/api imports one that imports it back (deps and loading did)."""
    mods = {p.stem: p for p in (APP / "api").glob("*.py")}
    graph = {}
    for name, path in mods.items():
        tree = ast.parse(path.read_text(encoding="utf-8"))
        froms = [n.module for n in ast.walk(tree) if isinstance(n, ast.ImportFrom) and n.module]
        graph[name] = {m.split(".")[2] for m in froms if m.startswith("app.api.")}

    def reaches(a, b, seen=()):
        return any(x == b or (x not in seen and reaches(x, b, (*seen, x)))
                   for x in graph.get(a, ()))  # fmt: skip

    cycles = [(a, b) for a in graph for b in graph[a] if reaches(b, a)]
    assert not cycles, cycles
