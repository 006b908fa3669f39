"""The distributed Barnes-Hut tree: each rank's *essential tree* for one walk.

1. Every rank computes the nodes of its own subtrees (one below each of its
   top leaves, see :mod:`parsph.parallel.decompose`): boxes, h-boxes, the
   largest gravitational h, mass, centre of mass, quadrupole, size.
2. The top-leaf records are allgathered (rank order is key order), and every
   rank fills the spanning top nodes from them with the serial formulas
   (:func:`parsph.physics.gravity_laws.combine_top`): the same bits everywhere.
3. Each rank sends every other the *pruned* subtrees its walks may open: the
   sender walks its own subtrees against each top leaf of the receiver and
   descends a node unless :func:`parsph.physics.gravity_sums.accepts` holds
   for that whole top leaf (box, largest h, smallest |a_old|). Acceptance is
   monotone, so a node accepted for a top leaf is accepted for every walk
   group inside it: the receiver never needs what is not sent. Opened leaves
   come with their particles (position, mass, gravitational h). A subtree
   whose root every walk of the receiver accepts is not sent at all: the
   receiver makes that pruned root from the allgathered record, which holds
   the same numbers. Only rank pairs with something opened exchange a
   message (point to point; the counts go by one Alltoall of 2 P integers).
4. The receiver lays out top nodes, own subtrees and imported subtrees in the
   serial depth-first order. A walk over it visits the serial tree's nodes
   in the serial order and sums the same terms in the same order. Imported
   nodes whose contents were not sent are marked ``pruned``; a walk that
   reaches into one reports it (a broken invariant, never a silent error).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from parsph.physics.gravity_laws import combine_top, node_moments
from parsph.physics.gravity_sums import accepts
from parsph.tree.octree import node_hboxes, node_hmax
from parsph.tree.groups import GROUP_SIZE, walk_groups

#: per node sent: M, com (3), Q (6), hbox_lo (3), hbox_hi (3), size
NODE_REC = 17
#: per top leaf allgathered: the above plus box_lo (3), box_hi (3), hgmax, amin
TOP_REC = NODE_REC + 8
PRUNED, EXPANDED, WITH_PARTICLES = 0, 1, 2


@dataclass
class EssentialTree:
    start: np.ndarray
    end: np.ndarray
    next: np.ndarray
    leaf: np.ndarray
    pruned: np.ndarray
    box_lo: np.ndarray
    box_hi: np.ndarray
    hbox_lo: np.ndarray
    hbox_hi: np.ndarray
    hgmax: np.ndarray
    M: np.ndarray
    com: np.ndarray
    Q: np.ndarray
    size: np.ndarray
    pos: np.ndarray  # own particles, then imported ones
    mass: np.ndarray
    hg: np.ndarray
    groups: np.ndarray  # walk groups: rows of own-particle ranges (first, last)
    imported_nodes: int = 0
    imported_particles: int = 0


@njit(cache=True)
def export_walk(r0, r1, nxt, leaf, hbox_lo, hbox_hi, M, com, size, tlo, thi, treach, tamin, th2,
                criterion, alpha, G, emit, opened):
    """Pre-order nodes of the subtree r0..r1-1 some walk inside the boxes
    (tlo, thi) may visit; opened[k]: some box does not accept emit[k]."""
    zero = np.zeros(3)
    k = 0
    node = r0
    while node < r1:
        emit[k] = node
        op = False
        for t in range(tlo.shape[0]):
            if not accepts(tlo, thi, t, treach[t], tamin[t], hbox_lo, hbox_hi, node, com, size,
                           M, th2, criterion, alpha, G, zero):
                op = True
                break
        opened[k] = op
        k += 1
        node = node + 1 if op and not leaf[node] else nxt[node]
    return k


@njit(cache=True)
def export_segments(own_top, roots, nxt, leaf, hbox_lo, hbox_hi, M, com, size, tlo, thi,
                    treach, tamin, th2, criterion, alpha, G, emit, opened, top_of, rel):
    """:func:`export_walk` of every own subtree against one receiver's top leaves,
    the emitted nodes of all of them laid one after the other into emit (with
    opened, the top leaf of their subtree in top_of and, in rel, the position in
    their segment of the node after each); subtrees that emit only their accepted
    root are left out (the receiver has their record). Returns the count."""
    n = 0
    for s in range(roots.size):
        r0 = roots[s]
        k = export_walk(r0, nxt[r0], nxt, leaf, hbox_lo, hbox_hi, M, com, size, tlo, thi,
                        treach, tamin, th2, criterion, alpha, G, emit[n:], opened[n:])
        if k == 1 and not opened[n]:
            continue
        seg = emit[n:n + k]
        found = np.searchsorted(seg, nxt[seg])
        for c in range(k):  # a loop: a slice assignment compiles numba's shape-error text
            rel[n + c] = found[c]
        top_of[n:n + k] = own_top[s]
        n += k
    return n


def _ranges(first: np.ndarray, end: np.ndarray) -> np.ndarray:
    """The indices first[0]..end[0]-1, first[1]..end[1]-1, ... (no Python loop)."""
    counts = end - first
    offsets = np.repeat(first - np.concatenate(([0], np.cumsum(counts)[:-1])), counts)
    return np.arange(int(counts.sum()), dtype=np.int64) + offsets


def _node_records(idx, M, com, Q, hbox_lo, hbox_hi, size) -> np.ndarray:
    return np.column_stack([M[idx], com[idx], Q[idx], hbox_lo[idx], hbox_hi[idx], size[idx]])


class GravityExchange:
    """Builds the essential tree of one walk (collective)."""

    def __init__(self, domain) -> None:
        self.domain = domain

    def build(self, top, forest, own_top, roots, pos, mass, hg, aold, walk) -> EssentialTree:
        """top: the TopTree; forest: own subtrees (a Tree whose roots are
        ``roots``, one per own top leaf ``own_top``); walk = (theta, criterion,
        alpha, G, kernel_softening)."""
        dom = self.domain
        theta, criterion, alpha, G, kernel = walk
        f = forest
        n_own = pos.shape[0]
        hlo, hhi = node_hboxes(f.start, f.end, f.next, f.leaf, pos, hg)
        hgmax = np.empty(f.n_nodes)
        node_hmax(f.start, f.end, f.next, f.leaf, hg, hgmax)
        M, com, Q, size = node_moments(f.start, f.end, f.next, f.leaf, f.box_lo, f.box_hi, pos,
                                       mass)
        amin = np.array([aold[f.start[r]:f.end[r]].min(initial=np.inf) for r in roots])
        rec = np.column_stack([_node_records(roots, M, com, Q, hlo, hhi, size), f.box_lo[roots],
                               f.box_hi[roots], hgmax[roots], amin]).reshape(-1, TOP_REC)
        every = dom.allgatherv(rec)
        tl = np.flatnonzero(top.leaf)
        if every.shape[0] != tl.size:
            raise AssertionError("top-leaf records do not match the top tree")
        tt = _top_nodes(top, tl, every)
        send = self._export(top, tl, every, f, roots, own_top, pos, mass, hg, hlo, hhi, M, com, Q,
                            size, theta, criterion, alpha, G, kernel)
        (nodes, cn), (ints, _), (parts, cp) = send
        recv = self.domain.alltoall_counts(np.column_stack([cn, cp]))
        got = dom.send_packed([nodes, ints], cn, recv[:, 0]) + \
            [dom.send_rows(parts, cp, recv[:, 1])]
        return self._assemble(top, tt, f, roots, own_top, pos, mass, hg, hlo, hhi, hgmax, M,
                              com, Q, size, got, every, tl)

    # ---- 3. what each other rank's walks may open -------------------------
    def _export(self, top, tl, every, f, roots, own_top, pos, mass, hg, hlo, hhi, M, com, Q,
                size, theta, criterion, alpha, G, kernel):
        dom = self.domain
        emit, top_of, rel = (np.empty(f.n_nodes, np.int64) for _ in range(3))
        opened = np.empty(f.n_nodes, np.bool_)
        own_top, roots = np.asarray(own_top, np.int64), np.asarray(roots, np.int64)
        nodes, ints, parts = [], [], []
        cn, cp = np.zeros(dom.size, np.int64), np.zeros(dom.size, np.int64)
        owner_of_leaf = top.owner[tl]
        for r in range(dom.size):
            if r == dom.rank:
                continue
            theirs = every[owner_of_leaf == r]
            tlo = np.ascontiguousarray(theirs[:, NODE_REC:NODE_REC + 3])
            thi = np.ascontiguousarray(theirs[:, NODE_REC + 3:NODE_REC + 6])
            treach = theirs[:, NODE_REC + 6].copy() if kernel else np.zeros(theirs.shape[0])
            tamin = theirs[:, NODE_REC + 7].copy()
            k = export_segments(own_top, roots, f.next, f.leaf, hlo, hhi, M, com, size, tlo,
                                thi, treach, tamin, theta * theta, criterion, alpha, G, emit,
                                opened, top_of, rel)
            idx, op = emit[:k], opened[:k]
            kind = np.where(op, np.where(f.leaf[idx], WITH_PARTICLES, EXPANDED), PRUNED)
            npart = np.where(kind == WITH_PARTICLES, f.end[idx] - f.start[idx], 0)
            nodes.append(_node_records(idx, M, com, Q, hlo, hhi, size))
            ints.append(np.column_stack([top_of[:k], rel[:k], kind, npart]))
            opened_leaves = idx[kind == WITH_PARTICLES]
            sel = _ranges(f.start[opened_leaves], f.end[opened_leaves])
            parts.append(np.column_stack([pos[sel], mass[sel], hg[sel]]))
            cn[r] += k
            cp[r] += sel.size
        cat = lambda xs, w, dt: np.concatenate(xs) if xs else np.empty((0, w), dt)  # noqa: E731
        return [(cat(nodes, NODE_REC, float), cn), (cat(ints, 4, np.int64), cn),
                (cat(parts, 5, float), cp)]

    # ---- 4. the serial layout ------------------------------------------------
    def _assemble(self, top, tt, f, roots, own_top, pos, mass, hg, hlo, hhi, hgmax, M, com, Q,
                  size, got, every, tl) -> EssentialTree:
        rnodes, rints, rparts = got
        n_own = pos.shape[0]
        if top.n_nodes == 1 and len(roots) == 1 and roots[0] == 0 and f.next[0] == f.n_nodes:
            # one rank, one subtree under the top tree's only node: the serial layout is
            # the forest itself (the walk only reads it; copying took 4 ms at 50,000)
            return EssentialTree(f.start, f.end, f.next, f.leaf, np.zeros(f.n_nodes, np.bool_),
                                 f.box_lo, f.box_hi, hlo, hhi, hgmax, M, com, Q, size, pos,
                                 mass, hg, walk_groups(f.leaf, f.start, f.end, f.next, 0, n_own,
                                                       GROUP_SIZE))
        seg_of_top = {}
        if rints.shape[0]:
            ti = rints[:, 0]
            cuts = np.flatnonzero(np.diff(ti)) + 1
            firsts = np.concatenate(([0], cuts))
            lasts = np.concatenate((cuts, [ti.size]))
            pstart = np.concatenate(([0], np.cumsum(rints[:, 3])))
            for a, b in zip(firsts, lasts):
                seg_of_top[int(ti[a])] = (a, b, int(pstart[a]))
        own_root = dict(zip((int(t) for t in own_top), (int(r) for r in roots)))
        record_of_leaf = dict(zip((int(i) for i in tl), range(tl.size)))
        pieces, let_of_top, off, p_next = [], np.empty(top.n_nodes, np.int64), 0, 0
        for i in range(top.n_nodes):
            let_of_top[i] = off
            if not top.leaf[i]:
                pieces.append(("top", i, off))
                off += 1
            elif i in own_root:
                r0 = own_root[i]
                r1 = int(f.next[r0])
                pieces.append(("own", (r0, r1), off))
                off += r1 - r0
            elif i in seg_of_top:
                a, b, p0 = seg_of_top[i]
                pieces.append(("imp", (a, b, p0), off))
                off += b - a
                p_next = p0 + int(rints[a:b, 3].sum())
            else:
                pieces.append(("root", (record_of_leaf[i], p_next), off))
                off += 1
        nn = off
        t = _empty_tree(nn)
        for kind, what, o in pieces:
            if kind == "top":
                i = what
                t["leaf"][o] = False
                for k in ("box_lo", "box_hi", "hbox_lo", "hbox_hi", "hgmax", "M", "com", "Q",
                          "size"):
                    t[k][o] = tt[k][i]
                j = top.next[i]
                t["next"][o] = let_of_top[j] if j < top.n_nodes else nn
            elif kind == "own":
                r0, r1 = what
                sl = slice(o, o + r1 - r0)
                t["start"][sl], t["end"][sl] = f.start[r0:r1], f.end[r0:r1]
                t["next"][sl] = f.next[r0:r1] + (o - r0)
                t["leaf"][sl] = f.leaf[r0:r1]
                t["box_lo"][sl], t["box_hi"][sl] = f.box_lo[r0:r1], f.box_hi[r0:r1]
                t["hbox_lo"][sl], t["hbox_hi"][sl] = hlo[r0:r1], hhi[r0:r1]
                t["hgmax"][sl], t["M"][sl], t["com"][sl] = hgmax[r0:r1], M[r0:r1], com[r0:r1]
                t["Q"][sl], t["size"][sl] = Q[r0:r1], size[r0:r1]
            elif kind == "root":
                rec, p0 = every[what[0]:what[0] + 1, :NODE_REC], what[1]
                ints = np.array([[0, 1, PRUNED, 0]], np.int64)
                _imported(t, slice(o, o + 1), rec, ints, o, n_own + p0)
            else:
                a, b, p0 = what
                _imported(t, slice(o, o + b - a), rnodes[a:b], rints[a:b], o, n_own + p0)
        return EssentialTree(
            groups=walk_groups(f.leaf, f.start, f.end, f.next, 0, n_own, GROUP_SIZE),
            pos=np.concatenate([pos, rparts[:, 0:3]]), mass=np.concatenate([mass, rparts[:, 3]]),
            hg=np.concatenate([hg, rparts[:, 4]]), imported_nodes=int(rnodes.shape[0]),
            imported_particles=int(rparts.shape[0]), **t)


def _imported(t: dict, sl: slice, rec: np.ndarray, ints: np.ndarray, o: int, p0: int) -> None:
    """Lay imported node records (and their ints: top leaf, next, kind, particles)
    into rows ``sl`` of the essential tree, their particles from row p0 on."""
    t["M"][sl], t["com"][sl], t["Q"][sl] = rec[:, 0], rec[:, 1:4], rec[:, 4:10]
    t["hbox_lo"][sl], t["hbox_hi"][sl] = rec[:, 10:13], rec[:, 13:16]
    t["box_lo"][sl], t["box_hi"][sl] = rec[:, 10:13], rec[:, 13:16]
    t["size"][sl] = rec[:, 16]
    t["next"][sl] = ints[:, 1] + o
    t["leaf"][sl] = ints[:, 2] != EXPANDED
    t["pruned"][sl] = ints[:, 2] == PRUNED
    first = p0 + np.concatenate(([0], np.cumsum(ints[:, 3])[:-1]))
    t["start"][sl], t["end"][sl] = first, first + ints[:, 3]


def _empty_tree(nn: int) -> dict:
    z3 = lambda: np.zeros((nn, 3))  # noqa: E731
    return {"start": np.zeros(nn, np.int64), "end": np.zeros(nn, np.int64),
            "next": np.zeros(nn, np.int64), "leaf": np.ones(nn, np.bool_),
            "pruned": np.zeros(nn, np.bool_), "box_lo": z3(), "box_hi": z3(), "hbox_lo": z3(),
            "hbox_hi": z3(), "hgmax": np.zeros(nn), "M": np.zeros(nn), "com": z3(),
            "Q": np.zeros((nn, 6)), "size": np.zeros(nn)}


def _top_nodes(top, tl, every) -> dict:
    """Every top node's data: top leaves from their records, the rest combined."""
    t = _empty_tree(top.n_nodes)
    t["M"][tl], t["com"][tl], t["Q"][tl] = every[:, 0], every[:, 1:4], every[:, 4:10]
    t["hbox_lo"][tl], t["hbox_hi"][tl], t["size"][tl] = every[:, 10:13], every[:, 13:16], \
        every[:, 16]
    t["box_lo"][tl], t["box_hi"][tl] = every[:, 17:20], every[:, 20:23]
    t["hgmax"][tl] = every[:, 23]
    combine_top(top.next, top.leaf, t["M"], t["com"], t["Q"], t["size"], t["box_lo"], t["box_hi"],
                t["hbox_lo"], t["hbox_hi"], t["hgmax"])
    return t
