"""Layers: every import inside ``planet_nn`` points down the data flow, and no import cycles.

The imports are read with ``ast`` from the source (imports inside functions and under
``TYPE_CHECKING`` included), so the check needs no optional dependency and sees the lazy
imports that keep the CLI fast. A room is a subpackage (``planet_nn/world/``) or a top-level
module (``planet_nn/viz.py``); a module may import its own room, a room of the same rank
(the foundation rooms use each other) or a room of lower rank.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

import planet_nn

PACKAGE = "planet_nn"
PACKAGE_DIR = Path(planet_nn.__file__).parent  # the tree on PYTHONPATH, e.g. a worktree

# Rank of every room along the data flow; an import may only point to an equal or lower rank.
RANKS: dict[str, int] = {
    "__init__": 0,  # the package itself: version and the error base class
    "errors": 0,  # foundation: the PlanetNNError family
    "config": 0,  # foundation: YAML -> typed dataclasses, overrides, hashes
    "fileio": 0,  # foundation: atomic writes, hashes, JSON
    "metrics": 0,  # foundation: Best N, recall@k
    "viz": 0,  # foundation: figures
    "base": 0,  # foundation: sun, photometry, raster, map georeference, camera rig
    "world": 1,  # procedural terrain, zones, orbital maps, twin worlds
    "render": 2,  # rover views from a world
    "geometry": 3,  # rover views -> top-down query
    "data": 4,  # datasets of (query, map) pairs
    "models": 5,  # Siamese networks, their checkpoints
    "search": 6,  # numpy core (grid, ranking, index file) + torch searches and scorers
    "train": 7,  # training loop (validating with the search, train/search_val.py)
    "evaluation": 8,  # Best N evaluation of models and baselines
    "evaluation_sets": 8,  # one table over the in-distribution zone and the held-out sets
    "evaluation_reuse": 8,  # a sets evaluation reads back members evaluated alike before
    "stored_scores": 8,  # ensembles ranked from the score matrices evaluations keep
    "model_selection": 8,  # what the selection scripts share: evaluate once, refuse held-out data
    "evaluation_v1": 8,  # v1: first pass over pre-rendered candidates, + offset, hybrid search
    "comparison": 8,  # two evaluations of the same queries, paired query by query
    "trend": 8,  # several sets evaluations of one config in one figure (an ablation)
    "sun_sweep": 8,  # each model's result per world against its sun, one figure
    "export": 8,  # ONNX export
    "analysis": 8,  # co-registration of two rasters, realism report (synthetic vs real maps)
    "runtime": 9,  # the rover's onnxruntime localiser
    "demo": 10,  # from nothing to a localised rover
    "demo_v1": 10,  # the demo's v1 path: twin-world candidates, the offset correction
    "cli": 10,  # the `planet-nn` command
}

# Known exceptions, each with its reason; empty when the package is clean. Strict, like an
# xfail: an entry that no longer occurs fails the test, so it gets removed.
KNOWN_UPWARD: set[tuple[str, str]] = set()
KNOWN_CYCLES: set[frozenset[str]] = set()


def module_names(package_dir: Path, package: str) -> dict[str, Path]:
    """Dotted name -> source file of every module under ``package_dir`` (packages by __init__)."""
    names = {}
    for path in sorted(package_dir.rglob("*.py")):
        parts = [package, *path.relative_to(package_dir).with_suffix("").parts]
        if parts[-1] == "__init__":
            parts = parts[:-1]
        names[".".join(parts)] = path
    return names


def imports_of(name: str, path: Path, modules: dict[str, Path], package: str) -> set[str]:
    """The modules of ``package`` that ``name`` (source ``path``) imports, anywhere in the file."""
    is_package = path.name == "__init__.py"
    found = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            targets = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:  # relative: resolve against this module's package
                base = name.split(".")[: len(name.split(".")) - node.level + is_package]
                origin = ".".join(base + ([node.module] if node.module else []))
            else:
                origin = node.module or ""
            # `from a import b` imports the module a.b when there is one, else names of a.
            targets = [
                f"{origin}.{alias.name}" if f"{origin}.{alias.name}" in modules else origin
                for alias in node.names
            ]
        else:
            continue
        for target in targets:
            while target and target not in modules:  # `import a.b.c` of an attribute: its module
                target = target.rpartition(".")[0]
            if target.split(".")[0] == package and target != name:
                found.add(target)
    return found


def import_graph(package_dir: Path, package: str) -> dict[str, set[str]]:
    """Module -> modules of the package it imports."""
    modules = module_names(package_dir, package)
    return {name: imports_of(name, path, modules, package) for name, path in modules.items()}


def room(module: str) -> str:
    """``planet_nn.world.build`` -> ``world``; ``planet_nn.viz`` -> ``viz``; the package -> __init__."""
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else "__init__"


def room_graph(graph: dict[str, set[str]]) -> dict[str, set[str]]:
    """Room -> the other rooms its modules import."""
    rooms: dict[str, set[str]] = {room(m): set() for m in graph}
    for a, targets in graph.items():
        rooms[room(a)] |= {room(b) for b in targets} - {room(a)}
    return rooms


def upward_imports(graph: dict[str, set[str]], ranks: dict[str, int]) -> set[tuple[str, str]]:
    """(importer, imported) pairs whose target room ranks above the importer's."""
    return {(a, b) for a, targets in graph.items() for b in targets if ranks[room(b)] > ranks[room(a)]}


def cycles(graph: dict[str, set[str]]) -> set[frozenset[str]]:
    """Strongly connected components of more than one module (Tarjan, iterative)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: set[frozenset[str]] = set()
    for root in sorted(graph):
        if root in index:
            continue
        work = [(root, iter(sorted(graph[root])))]
        index[root] = low[root] = len(index)
        stack.append(root)
        on_stack.add(root)
        while work:
            node, children = work[-1]
            child = next(children, None)
            if child is not None:
                if child not in index:
                    index[child] = low[child] = len(index)
                    stack.append(child)
                    on_stack.add(child)
                    work.append((child, iter(sorted(graph.get(child, ())))))
                elif child in on_stack:
                    low[node] = min(low[node], index[child])
                continue
            work.pop()
            if work:
                low[work[-1][0]] = min(low[work[-1][0]], low[node])
            if low[node] == index[node]:
                component = set()
                while True:
                    member = stack.pop()
                    on_stack.discard(member)
                    component.add(member)
                    if member == node:
                        break
                if len(component) > 1:
                    found.add(frozenset(component))
    return found


@pytest.fixture(scope="module")
def graph() -> dict[str, set[str]]:
    return import_graph(PACKAGE_DIR, PACKAGE)


def test_every_room_has_a_rank(graph):
    unranked = sorted({room(m) for m in graph} - set(RANKS))
    assert not unranked, f"rooms missing from RANKS in tests/test_layers.py: {unranked}"


def test_imports_point_down_the_flow(graph):
    upward = upward_imports(graph, RANKS)
    new = sorted(upward - KNOWN_UPWARD)
    assert not new, "imports pointing up the flow (importer -> imported):\n" + "\n".join(
        f"  {a} ({room(a)}, rank {RANKS[room(a)]}) -> {b} ({room(b)}, rank {RANKS[room(b)]})" for a, b in new
    )
    gone = sorted(KNOWN_UPWARD - upward)
    assert not gone, f"known upward imports no longer found, remove them from KNOWN_UPWARD: {gone}"


def test_no_import_cycles(graph):
    found = cycles(graph) | cycles(room_graph(graph))  # between modules, and between rooms
    new = sorted(sorted(c) for c in found - KNOWN_CYCLES)
    assert not new, "import cycles:\n" + "\n".join("  " + " <-> ".join(c) for c in new)
    gone = sorted(sorted(c) for c in KNOWN_CYCLES - found)
    assert not gone, f"known cycles no longer found, remove them from KNOWN_CYCLES: {gone}"


def test_the_checker_sees_lazy_relative_and_cyclic_imports(tmp_path):
    pkg = tmp_path / "pkg"
    (pkg / "low").mkdir(parents=True)
    (pkg / "high").mkdir()
    for init in (pkg, pkg / "low", pkg / "high"):
        (init / "__init__.py").write_text("")
    (pkg / "high" / "a.py").write_text("from pkg.low import b\n")
    (pkg / "low" / "b.py").write_text("def f():\n    from ..high.a import thing\n")
    (pkg / "low" / "c.py").write_text("import pkg.low.b.attr\nfrom . import b\n")
    g = import_graph(pkg, "pkg")
    assert g["pkg.high.a"] == {"pkg.low.b"}
    assert g["pkg.low.b"] == {"pkg.high.a"}  # inside a function, relative
    assert g["pkg.low.c"] == {"pkg.low.b"}
    assert cycles(g) == {frozenset({"pkg.high.a", "pkg.low.b"})}
    ranks = {"__init__": 0, "low": 0, "high": 1}
    assert upward_imports(g, ranks) == {("pkg.low.b", "pkg.high.a")}
