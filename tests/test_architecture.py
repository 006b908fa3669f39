"""The layout rules of docs and DESIGN.md, read from the source with ``ast``.

* mpi4py is imported only under parsph/parallel/;
* the module import graph of parsph has no cycle;
* parsph.prepare sits above the engine: neither parsph.ics nor parsph.engine,
  nor anything the engine is built from, imports it.

Every ``import`` and ``from ... import`` counts, at module level or inside a
function (a deferred import still ties the two modules together). An edge
goes to the module named, or to ``pkg.name`` when ``from pkg import name``
names a submodule; the implicit import of a parent package's ``__init__`` is
not an edge (it would make every package a cycle with its own modules).
"""
from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1] / "parsph"
MPI_HOME = "parsph.parallel"
PREPARE = "parsph.prepare"
#: the modules that must never reach parsph.prepare (with all they import)
BELOW_PREPARE = ("parsph.engine", "parsph.ics")
#: rooms (docs/architecture.md) and the rooms they must never import
ABOVE = ("parsph.engine", "parsph.prepare", "parsph.cli", "parsph.bench", "parsph.study",
         "parsph.measure", "parsph.warmup", "parsph.api")
FORBIDDEN = {
    "parsph.kernels": ABOVE + ("parsph.physics", "parsph.tree", "parsph.parallel", "parsph.ics",
                               "parsph.io", "parsph.integrate"),
    "parsph.tree": ABOVE + ("parsph.physics", "parsph.parallel", "parsph.ics", "parsph.io",
                            "parsph.integrate"),
    "parsph.physics": ABOVE + ("parsph.parallel", "parsph.ics", "parsph.io", "parsph.integrate"),
    "parsph.ics": ABOVE + ("parsph.physics", "parsph.parallel", "parsph.io", "parsph.integrate"),
    "parsph.integrate": ABOVE + ("parsph.physics", "parsph.parallel", "parsph.ics", "parsph.io"),
    "parsph.io": ABOVE + ("parsph.physics", "parsph.ics", "parsph.integrate"),
    "parsph.parallel": ABOVE + ("parsph.ics", "parsph.io", "parsph.integrate"),
    "parsph.engine": ABOVE[1:],
}


# ---- reading the source ----------------------------------------------------
def module_files(root: Path = ROOT) -> dict[str, Path]:
    """Module name -> file of every module of the package (``__init__`` for packages)."""
    out = {}
    for path in sorted(root.rglob("*.py")):
        if "__pycache__" in path.parts:  # generated (the fused pair loops), not source
            continue
        parts = path.relative_to(root.parent).with_suffix("").parts
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


def imported_names(path: Path, module: str, is_package: bool) -> list[tuple[str, int]]:
    """(absolute dotted name, line) of everything ``path`` imports, anywhere in it;
    ``from a import b`` gives ``a.b`` (resolved against the module set later)."""
    tree = ast.parse(path.read_text(), filename=str(path))
    here = module.split(".") if is_package else module.split(".")[:-1]
    names = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names += [(a.name, node.lineno) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:  # relative: from .x import y
                anchor = here[:len(here) - node.level + 1]
                base = ".".join(anchor + ([base] if base else []))
            names.append((base, node.lineno))
            names += [(f"{base}.{a.name}", node.lineno) for a in node.names if a.name != "*"]
    return names


def import_graph(root: Path = ROOT) -> tuple[dict[str, dict[str, int]], dict[str, list]]:
    """(edges {module: {imported parsph module: line}}, external {module: [(name, line)]})."""
    files = module_files(root)
    edges: dict[str, dict[str, int]] = {m: {} for m in files}
    external: dict[str, list] = {m: [] for m in files}
    for mod, path in files.items():
        for name, line in imported_names(path, mod, path.name == "__init__.py"):
            if name.split(".")[0] != root.name:
                external[mod].append((name, line))
                continue
            # the longest prefix that is a module: 'from pkg import func' -> pkg
            target = name
            while target and target not in files:
                target = target.rpartition(".")[0]
            if target and target != mod:
                edges[mod].setdefault(target, line)
    return edges, external


# ---- the rules, as functions of the graph ------------------------------------
def within(module: str, package: str) -> bool:
    return module == package or module.startswith(package + ".")


def mpi_outside(external: dict[str, list], home: str = MPI_HOME) -> list[str]:
    """'module:line' of every mpi4py import outside ``home``."""
    return sorted({f"{mod}:{line}" for mod, names in external.items() if not within(mod, home)
                   for name, line in names if within(name, "mpi4py")})


def cycles(edges: dict[str, dict[str, int]]) -> list[list[str]]:
    """Cycles (a -> b -> ... -> a) covering every strongly connected component of more
    than one module: a shortest cycle through each of its modules, repeats dropped."""
    out = []
    for comp in _components(edges):
        if len(comp) < 2:
            continue
        seen = set()
        for start in comp:
            cyc = _shortest_cycle(edges, start, set(comp))
            first = cyc.index(min(cyc[:-1]))  # the same cycle from any start: one entry
            key = tuple(cyc[first:-1] + cyc[:first])
            if key not in seen:
                seen.add(key)
                out.append(list(key) + [key[0]])
    return sorted(out)


def _components(edges: dict[str, dict[str, int]]) -> list[list[str]]:
    """Tarjan's strongly connected components, iteratively (no recursion limit)."""
    index, low, stack, on, comps, counter = {}, {}, [], set(), [], [0]
    for root in sorted(edges):
        if root in index:
            continue
        work = [(root, iter(sorted(edges[root])))]
        index[root] = low[root] = counter[0]
        counter[0] += 1
        stack.append(root)
        on.add(root)
        while work:
            v, it = work[-1]
            for w in it:
                if w not in index:
                    index[w] = low[w] = counter[0]
                    counter[0] += 1
                    stack.append(w)
                    on.add(w)
                    work.append((w, iter(sorted(edges.get(w, {})))))
                    break
                if w in on:
                    low[v] = min(low[v], index[w])
            else:
                work.pop()
                if work:
                    low[work[-1][0]] = min(low[work[-1][0]], low[v])
                if low[v] == index[v]:
                    comp = []
                    while True:
                        w = stack.pop()
                        on.discard(w)
                        comp.append(w)
                        if w == v:
                            break
                    comps.append(sorted(comp))
    return comps


def _shortest_cycle(edges, start: str, comp: set[str]) -> list[str]:
    """Breadth-first from ``start`` back to it, inside the component."""
    prev, frontier = {start: None}, [start]
    while frontier:
        nxt = []
        for v in frontier:
            for w in sorted(edges.get(v, {})):
                if w == start:
                    path = [v]
                    while prev[path[-1]] is not None:
                        path.append(prev[path[-1]])
                    return path[::-1] + [start]
                if w in comp and w not in prev:
                    prev[w] = v
                    nxt.append(w)
        frontier = nxt
    raise AssertionError(f"{start} is in a component but on no cycle")


def reachable(edges: dict[str, dict[str, int]], roots) -> set[str]:
    seen, todo = set(), [m for m in edges if any(within(m, r) for r in roots)]
    while todo:
        v = todo.pop()
        if v not in seen:
            seen.add(v)
            todo += edges.get(v, {})
    return seen


def prepare_importers(edges: dict[str, dict[str, int]], below=BELOW_PREPARE,
                      prepare: str = PREPARE) -> list[str]:
    """'module:line' of every import of ``prepare`` by ``below`` or what they import."""
    lower = reachable(edges, below) - {m for m in edges if within(m, prepare)}
    return [f"{m}:{line} -> {t}" for m in sorted(lower) for t, line in sorted(edges[m].items())
            if within(t, prepare)]


def forbidden_imports(edges: dict[str, dict[str, int]], rules=FORBIDDEN) -> list[str]:
    """'module:line -> target' of every import a room's rule forbids."""
    return [f"{m}:{line} -> {t}" for room, banned in rules.items() for m in sorted(edges)
            if within(m, room) for t, line in sorted(edges[m].items())
            if any(within(t, b) for b in banned)]


def spell(edges, cycle: list[str]) -> str:
    return " -> ".join(f"{a} (line {edges[a][b]})" for a, b in zip(cycle, cycle[1:])) + \
        f" -> {cycle[-1]}"


# ---- the tree as it is ---------------------------------------------------------
@pytest.fixture(scope="module")
def graph():
    return import_graph()


def test_mpi4py_only_in_parallel(graph):
    bad = mpi_outside(graph[1])
    assert not bad, f"mpi4py imported outside {MPI_HOME}/: {', '.join(bad)}"


def test_no_import_cycles(graph):
    edges = graph[0]
    found = cycles(edges)
    assert not found, "import cycles:\n  " + "\n  ".join(spell(edges, c) for c in found)


def test_prepare_above_engine_and_ics(graph):
    bad = prepare_importers(graph[0])
    assert not bad, f"{PREPARE} imported by the engine, ics or below: {', '.join(bad)}"


#: a module is one job: past this many lines it is doing several
MAX_LINES = 320


def test_modules_stay_small():
    big = {m: n for m, path in module_files().items()
           if (n := len(path.read_text().splitlines())) > MAX_LINES}
    assert not big, f"modules over {MAX_LINES} lines: {big}"


def test_rooms_import_only_below(graph):
    bad = forbidden_imports(graph[0])
    assert not bad, "imports the rooms of docs/architecture.md forbid: " + ", ".join(bad)


def test_graph_sees_every_import_form(graph):
    """The reader finds deferred (in-function) imports and 'from pkg import module'."""
    edges, external = graph
    assert "parsph.engine" in edges["parsph.cli"] or "parsph.engine" in \
        reachable(edges, ["parsph.cli"])  # cli imports the engine inside functions
    assert "parsph.tree.octree" in edges["parsph.tree"]
    assert any(within(n, "mpi4py") for n, _ in external["parsph.parallel.domain"])


# ---- the checkers can fail ---------------------------------------------------
def test_checkers_on_a_made_up_graph(tmp_path):
    pkg = tmp_path / "parsph"
    (pkg / "engine").mkdir(parents=True)
    (pkg / "prepare").mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "engine" / "__init__.py").write_text("from parsph.engine import loop\n")
    (pkg / "engine" / "loop.py").write_text("def f():\n    from parsph import units\n")
    (pkg / "units.py").write_text("import mpi4py.MPI\nfrom .prepare import glass\n")
    (pkg / "prepare" / "__init__.py").write_text("")
    (pkg / "prepare" / "glass.py").write_text("from parsph.engine.loop import f\n")
    edges, external = import_graph(pkg)
    assert mpi_outside(external) == ["parsph.units:1"]
    assert cycles(edges) == [["parsph.engine.loop", "parsph.units", "parsph.prepare.glass",
                              "parsph.engine.loop"]]
    assert prepare_importers(edges) == ["parsph.units:2 -> parsph.prepare",
                                        "parsph.units:2 -> parsph.prepare.glass"]
    rules = {"parsph.units": ("parsph.prepare",), "parsph.engine": ("parsph.cli",)}
    assert forbidden_imports(edges, rules) == ["parsph.units:2 -> parsph.prepare",
                                               "parsph.units:2 -> parsph.prepare.glass"]
