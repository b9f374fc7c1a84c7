"""The package's shape: import graph floors, circles, upward imports, sizes.

Prints JSON. A "floor" is a file's height in the import graph: a file that
imports nothing of geodem stands on floor 1, any other one floor above the
highest file it imports (circles are reported and broken for the count).
An "upward" import is one from a package to a package the layer table of
DESIGN.md puts above it.

    python benchmarks/architecture.py [--package geodem]
"""
from __future__ import annotations

import argparse
import ast
import json
import sys
from pathlib import Path

# The layers, lowest first (DESIGN.md's table, made exact): a module may import
# its own layer and those below. A module belongs to the longest prefix listed.
LAYERS = [
    ("errors", "data", ""),
    ("runtime",),
    ("geometry",),
    ("specimen",),
    ("scene.kinds",),   # the test kinds' declarations: the scene's choices
    ("scene",),                # the schema, its fields, units and presets
    ("solver",),
    ("construct",),
    ("loadcases",),
    ("scene.compile",),        # resolved scene + specimen -> the contract
    ("engines",),
    ("analysis",),
    ("report",),
    ("workflows",),
    ("cli",),
    ("__main__",),
]


def module_name(path: Path, root: Path) -> str:
    rel = path.relative_to(root.parent).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def imports_of(path: Path, name: str, modules: set[str], eager_only=False) -> set[str]:
    """The geodem modules ``path`` imports (``eager_only``: at module level, not inside a
    function: what importing it runs)."""
    tree = ast.parse(path.read_text(), filename=str(path))
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found = set()
    nodes = ast.walk(tree)
    if eager_only:
        nodes = [n for top in tree.body if not isinstance(top, (ast.FunctionDef, ast.ClassDef,
                                                                  ast.AsyncFunctionDef))
                 for n in ast.walk(top)]
    for node in nodes:
        targets = []
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")
                anchor = anchor[: len(anchor) - node.level + 1]
                base = ".".join(anchor + ([base] if base else []))
            targets = [base] + [f"{base}.{a.name}" for a in node.names]
        for t in targets:
            while t and t not in modules:
                t = t.rpartition(".")[0]
            if t and t != name:
                found.add(t)
    return found


def layer_of(name: str) -> int:
    rest = name.partition(".")[2]
    best, where = -1, len(LAYERS)
    for i, group in enumerate(LAYERS):
        for prefix in group:
            if (rest == prefix or rest.startswith(prefix + ".") or prefix == "") \
                    and len(prefix) > best:
                best, where = len(prefix), i
    return where


def strongly_connected(graph: dict[str, set[str]]) -> list[list[str]]:
    index, low, stack, on, out = {}, {}, [], set(), []
    counter = [0]

    def visit(v):  # recursion depth is bounded by the package's size
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in graph[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            out.append(comp)

    for v in graph:
        if v not in index:
            visit(v)
    return out


def measure(root: Path) -> dict:
    files = {module_name(p, root): p for p in sorted(root.rglob("*.py"))}
    out = _graph_measures({m: imports_of(p, m, set(files)) for m, p in files.items()})
    eager = _graph_measures({m: imports_of(p, m, set(files), True) for m, p in files.items()})
    longest, most_params = _function_sizes(files)
    return {
        "files": len(files),
        "lines": sum(len(p.read_text().splitlines()) for p in files.values()),
        **out,
        "eager_imports_only": {k: eager[k] for k in ("floors", "longest_chain", "circles")},
        "top_level_files": sorted(p.name for p in root.glob("*.py")),
        "longest_function": longest,
        "most_parameters": most_params,
    }


def _graph_measures(graph):
    """Floors (with the longest chain), circles and upward imports of an import graph."""
    # an import of a package means its __init__; importing a submodule also
    # runs the parent __init__s, but that is not a dependency the author wrote
    circles = [sorted(c) for c in strongly_connected(graph) if len(c) > 1]
    component = {}
    for i, c in enumerate(strongly_connected(graph)):
        for m in c:
            component[m] = i
    floors: dict[str, int] = {}

    def floor(m, seen=()):
        if m in floors:
            return floors[m]
        deps = [d for d in graph[m] if component[d] != component[m]]
        f = 1 + max((floor(d) for d in deps), default=0)
        floors[m] = f
        return f

    for m in graph:
        floor(m)
    upward = sorted(
        f"{m} -> {d}" for m, deps in graph.items() for d in deps
        if layer_of(d) > layer_of(m)
    )
    top = max(floors, key=floors.get)
    chain = [top]
    while floors[chain[-1]] > 1:
        chain.append(max((d for d in graph[chain[-1]]
                          if component[d] != component[chain[-1]]), key=floors.get))
    return {"floors": floors[top], "longest_chain": chain, "circles": circles,
            "upward_imports": upward}


def _function_sizes(files: dict[str, Path]):
    longest = (0, "")
    most = (0, "")
    for m, p in files.items():
        for node in ast.walk(ast.parse(p.read_text())):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                n = node.end_lineno - node.lineno + 1
                if n > longest[0]:
                    longest = (n, f"{m}.{node.name}")
                a = node.args
                names = [x.arg for x in a.posonlyargs + a.args + a.kwonlyargs]
                names = [x for x in names if x not in ("self", "cls")]
                if len(names) > most[0]:
                    most = (len(names), f"{m}.{node.name}")
    return ({"lines": longest[0], "where": longest[1]},
            {"parameters": most[0], "where": most[1]})


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--package", default=str(Path(__file__).resolve().parents[1] / "geodem"))
    args = ap.parse_args(argv)
    json.dump(measure(Path(args.package)), sys.stdout, indent=1)
    print()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
