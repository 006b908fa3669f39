"""Each pair once: the mirror of the fused force loop's pair terms.

The force loop (parsph.physics.pairloop) sums, for every target i, the terms of
its list in list order. The lists are symmetric and in row order
(parsph.tree.neighbour_lists), and a run takes its targets in row order. So a
pair (i, j) whose j is a later target of the same run can be computed once, at
i: the loop adds i's term, and j's term into j's running sums (``msum[tj]`` for
j = targets[tj]), provided every entry of j's list before i was summed already.
The entries of j's list before its first target of the run (rows below the run,
leading ghosts) are summed in a first pass over the run (``mpre[tj]``: where
they end); after that the condition holds while i lies below j's next entry
that is no target of the run (``mgap[tj]``: a ghost, an inactive row, which add
nothing to j before j's own turn). When the run reaches j it continues after
the entries summed so far (``mcur[tj]``): every target still receives exactly
its own terms in its own list order, so the bits are those of the loop that
visits every pair from both sides (``tools/run_hashes.py`` and
``tests/test_pair_mirror.py``). Pairs across runs (of other threads) and with
ghosts are computed from both sides, as before.

j's term is the text of i's term with the roles exchanged (:func:`mirrored`):
i and j swapped, the pair offset and velocity difference negated (exact:
min_image is odd, so pair_offset(j, i) is -pair_offset(i, j) bit for bit),
grad W(r, h_i) and grad W(r, h_j) swapped; r, h_ij, the mean gradient and
v_ij . x_ij are the same bits from either side, and so are the values a term
declares ``shared``. The target's own sums (the names its ``target_start`` sets
to a number) become ``msum[tj, k]``, and what it computes per target from i
alone is computed for j beside the mirror. A term takes part only if it says
so (``PairTerm.mirrors``): its snippets must name the pair only through these
names and arrays indexed by i, j and t.
"""
from __future__ import annotations

import ast
import re
import textwrap

import numpy as np

#: the loop variables as seen from j: the exchange that turns i's term into j's
GEOMETRY_MIRROR = {"i": "j", "j": "i", "t": "tj", "dx": "(-dx)", "dy": "(-dy)", "dz": "(-dz)",
                   "vx": "(-vx)", "vy": "(-vy)", "vz": "(-vz)", "gwi": "gwj", "gwj": "gwi"}
#: names of the loop the mirror must not rename (the same from either side)
SHARED = ("r2", "r", "hij", "gw", "vdotr", "n", "tj", "paired")
_NAME = re.compile(r"(?<![\w.])([A-Za-z_]\w*)")
#: the loop's arguments after the terms' (see FusedLoop.mirror_arguments)
MIRROR_ARGS = ("target_of", "msum", "mcur", "mgap", "mpre")
#: a target whose every list entry is a target of the run
NO_GAP = np.iinfo(np.int64).max
#: per target of the run: its first list entries that are no targets of the run (rows
#: below the run, ghosts), whose terms the loop's first phase adds before any mirror
#: (``mpre``: where they end), and its next list entry below its own row that is no
#: target of the run (``mgap``: no mirror can arrive in order from there on; entries
#: above its row send none). When the run's rows are contiguous there is none such.
RUN_START = """\
whole = t1 > t0 and targets[t1 - 1] - targets[t0] == t1 - 1 - t0
for t in range(t0, t1):
    mgap[t] = NO_GAP
SUMS
    mn = off[t]
    while mn < off[t + 1] and target_of[idx[mn]] < t0:
        mn += 1
    mpre[t] = mn
    mcur[t] = mn
    if whole:
        continue
    for mn in range(mpre[t], off[t + 1]):
        mr = idx[mn]
        if mr >= targets[t]:
            break
        if target_of[mr] < t0:  # a row below, no target of the run (ghost rows: -1)
            mgap[t] = mr
            break
"""


def _assigned(code: str) -> list[str]:
    """Names the statements assign, in order of first assignment."""
    names: list[str] = []
    for node in ast.walk(ast.parse(code)):
        if isinstance(node, ast.Name) and isinstance(node.ctx, ast.Store) \
                and node.id not in names:
            names.append(node.id)
    return names


def target_parts(target_start: str) -> tuple[list[tuple[str, str]], list[str]]:
    """The target's running sums (name, initial number) and its other per-target
    statements (computed from i alone), from the terms' ``target_start`` text."""
    sums, others = [], []
    for stmt in ast.parse(textwrap.dedent(target_start)).body:
        value = getattr(stmt, "value", None)
        number = isinstance(value, ast.Constant) or (
            isinstance(value, ast.UnaryOp) and isinstance(value.operand, ast.Constant))
        if isinstance(stmt, ast.Assign) and len(stmt.targets) == 1 \
                and isinstance(stmt.targets[0], ast.Name) and number:
            sums.append((stmt.targets[0].id, ast.unparse(value)))
        else:
            others.append(ast.unparse(stmt))
    return sums, others


def mirrored(code: str, sums: list[str], own: list[str]) -> str:
    """``code`` (statements of i's side) for j's side: the exchange of
    :data:`GEOMETRY_MIRROR`, the running sums as ``msum[tj, k]``, and the names in
    ``own`` (the pair's and the target's locals) suffixed ``_m``."""
    table = dict(GEOMETRY_MIRROR)
    table.update({name: f"msum[tj, {k}]" for k, name in enumerate(sums)})
    table.update({name: f"{name}_m" for name in own if name not in table})
    return _NAME.sub(lambda m: table.get(m.group(1), m.group(1)), code)


def _mirror_statements(pair: str, shared: set[str], sums: list[str], own: list[str]) -> str:
    """j's side of the per-pair statements: each statement of i's side mirrored, but
    those that only set ``shared`` names (the same value from either side, which j
    then reads as they are)."""
    out = []
    for stmt in ast.parse(pair).body:
        text = ast.unparse(stmt)
        targets = _assigned(text)
        if targets and all(t in shared for t in targets):
            continue
        out.append(mirrored(text, sums, own))
    return "\n".join(out)


def mirror_blocks(target_start: str, pair: str, shared: set[str]) -> dict[str, str]:
    """The template slots of the loop that computes each pair once (see
    parsph.physics.pairloop), from the joined ``target_start`` and per-pair text
    (the terms' pair and accumulate snippets) and the terms' ``shared`` names."""
    sums, others = target_parts(target_start)
    names = [s for s, _ in sums]
    keep = set(SHARED) | shared
    own = [n for n in _assigned("\n".join(others) + "\n" + pair) if n not in keep]
    start = "\n".join(f"msum[t, {k}] = {v}" for k, (_, v) in enumerate(sums))
    before = [mirrored(s, names, own) for s in others]
    body = "\n".join(before + [_mirror_statements(pair, shared, names, own)])
    return {
        "run_start": RUN_START.replace("SUMS\n", textwrap.indent(start + "\n", "    ")),
        "phases": "2",
        "skip": "if phase == 0 and mpre[t] == off[t]:\n    continue",
        "load": "\n".join(f"{s} = msum[t, {k}]" for k, s in enumerate(names)),
        "first": "off[t] if phase == 0 else mcur[t]",
        "last": "mpre[t] if phase == 0 else off[t + 1]",
        "save": "if phase == 0:\n"
                + "".join(f"    msum[t, {k}] = {s}\n" for k, s in enumerate(names))
                + "    continue",
        "pair_start": "tj = target_of[j]\npaired = tj > t and tj < t1 and i < mgap[tj]",
        "coincident": "if paired:\n    mcur[tj] += 1",
        "other": "if paired:\n    mcur[tj] += 1\n" + textwrap.indent(body.strip("\n"), "    "),
    }
