"""Skin lists (Verlet lists) for the k-th search that keeps pairs, on one rank: for
each particle, the candidates within its kept reach grown by a skin, found by one
group gather and then reused while no particle has moved, nor any h grown, by more
than the skin allows. An evaluation served by them computes about 80 distances a
particle instead of a tree walk and about 300 distances (the 64,000 box).

The kept pairs of :mod:`parsph.tree.kept_pairs` for target i are the j with
d_ij < max(g_i, c f(h_i, h_j)), f(a, b) = a + b + spread |a - b| (spread <= 1, so f
grows with both arguments, and f(s a, s b) = s f(a, b)); g the radius guess, h last
step's smoothing lengths. The skin list of i, built at positions x0 with h0 and g0,
holds every j with

    d0_ij < (1 + SIGMA) max(g0_i, c f(h0_i, h0_j)) + XI (h0_i + h0_j) / 2.

While every particle has moved less than XI h0 / 2 from x0 (so that d0_ij <= d_ij
+ XI (h0_i + h0_j) / 2) and no h nor g has grown by more than 1 + SIGMA, it holds
every pair kept now. The kept pairs are then the same test on the same distance
bits, put back in key order (the rows are sorted afresh each step: the lists are
kept by the rows of their build and mapped through the particle ids), so the same
pairs; and the k-th distance is exact either way: the same bits.
"""
from __future__ import annotations

import numpy as np
from numba import njit, prange

from parsph.tree.groups import ZERO, candidate_distances2, copy_coordinates
from parsph.tree.kept_pairs import keep_row
from parsph.tree.octree import min_image
from parsph.tree.search import kth_neighbour_distance_guess
from parsph.tree.selection import select_near

#: how far an h (and its radius guess) may grow, and how far a particle may move (XI / 2
#: of its h), before the lists are built again
SIGMA = 0.03
XI = 0.2
#: the checks allow a little less than the lists were built for (rounding)
SLACK = 0.999
#: lists that served fewer evaluations than MIN_LIFE cost more than they save: the
#: group search then serves the next PAUSE evaluations
MIN_LIFE = 3
PAUSE = 16


@njit(cache=True)
def skin_holds(pos, h, guess, x0, h0, g0, build_of_cur, period, grow, move) -> bool:
    """Whether the lists built at x0, h0, g0 hold every pair kept now: every row b
    of the build (now row i) moved less than move h0_b, and its h and guess are at
    most grow times their values at the build. False on a NaN too."""
    for i in range(build_of_cur.size):
        b = build_of_cur[i]
        if b < 0 or not (h[i] <= grow * h0[b]) or not (guess[i] <= grow * g0[b]):
            return False
        d2 = 0.0
        for k in range(3):
            dx = min_image(pos[i, k] - x0[b, k], period[k])
            d2 += dx * dx
        lim = move * h0[b]
        if not d2 < lim * lim:
            return False
    return True


@njit(cache=True)
def kth_from_skin(pos, hp, kk, guess, coef, spread, vstart, vend, vidx, cur_of_build,
                  build_of_cur, period, out, kstart, kend, kidx, kd2, start, end, nxt, leaf,
                  box_lo, box_hi) -> int:
    """out[i] = the k-th-neighbour distance of particle i and its kept pairs in
    kidx/kd2[kstart[i]:kend[i]], as :func:`parsph.tree.kept_pairs.group_kth_keeping`
    (rows 0..n-1 of one rank, no ghosts), from the skin lists vidx[vstart[b]:vend[b]]
    of build row b = build_of_cur[i]. Returns the entries kept, -1 if kidx is full."""
    return _skin_range(ZERO, build_of_cur.size, ZERO, kidx.size, pos, hp, kk, guess, coef,
                       spread, vstart, vend, vidx, cur_of_build, build_of_cur, period, out,
                       kstart, kend, kidx, kd2, start, end, nxt, leaf, box_lo, box_hi)


@njit(cache=True, parallel=True)
def kth_from_skin_threaded(chunks, pos, hp, kk, guess, coef, spread, vstart, vend, vidx,
                           cur_of_build, build_of_cur, period, out, kstart, kend, kidx, kd2,
                           start, end, nxt, leaf, box_lo, box_hi) -> int:
    """:func:`kth_from_skin` over ``chunks`` runs of rows at once, each keeping into its
    own share of kidx: the same pairs and distances."""
    n = build_of_cur.size
    stop = np.empty(chunks, np.int64)
    for c in prange(chunks):
        r0, r1 = c * n // chunks, (c + 1) * n // chunks
        stop[c] = _skin_range(r0, r1, kidx.size * r0 // max(n, 1), kidx.size * r1 // max(n, 1),
                              pos, hp, kk, guess, coef, spread, vstart, vend, vidx,
                              cur_of_build, build_of_cur, period, out, kstart, kend, kidx,
                              kd2, start, end, nxt, leaf, box_lo, box_hi)
    return stop.min() if stop.min() < 0 else stop.sum()


@njit(cache=True)
def _skin_range(r0, r1, m0, cap, pos, hp, kk, guess, coef, spread, vstart, vend, vidx,
                cur_of_build, build_of_cur, period, out, kstart, kend, kidx, kd2, start,
                end, nxt, leaf, box_lo, box_hi) -> int:
    """The k-th distances and kept pairs of rows r0..r1-1, kept into kidx[m0:cap]."""
    most = 1
    for i in range(r0, r1):
        most = max(most, vend[build_of_cur[i]] - vstart[build_of_cur[i]])
    cj = np.empty(most, np.int64)
    cpos = np.empty((3, most))
    ch = np.empty(most)
    d2 = np.empty(most)
    flag = np.empty(most, np.int64)
    band = np.empty(most)
    heap = np.empty(most)
    m = m0
    for i in range(r0, r1):
        b = build_of_cur[i]
        e0 = vstart[b]
        nc = vend[b] - e0
        if m + nc > cap:
            return -1
        ordered = _rows_now(vidx, e0, nc, cur_of_build, cj)
        copy_coordinates(pos, cj, nc, cpos)
        for c in range(nc):
            ch[c] = hp[cj[c]]
        candidate_distances2(pos, i, cpos, nc, period, d2)
        m1 = keep_row(d2, cj, ch, nc, hp[i], guess[i], coef, spread, 0.0, kidx, kd2, m, flag)
        if not ordered:
            _sort_pairs(kidx, kd2, m, m1)
        kstart[i], kend[i] = m, m1
        g = guess[i]
        v = select_near(kd2[m:m1], m1 - m, kk, g, band, heap) if m1 - m > kk else np.inf
        if v < g * g:
            out[i] = np.sqrt(v)
        else:  # fewer than k inside the guess: the search of one particle (exact)
            res = np.empty(1)
            kth_neighbour_distance_guess(pos, np.array([i]), kk, guess[i:i + 1], start, end,
                                         nxt, leaf, box_lo, box_hi, period, res)
            out[i] = res[0]
        m = m1
    return m - m0


@njit(cache=True, inline="always")
def _rows_now(vidx, e0, nc, cur_of_build, cj) -> bool:
    """cj[:nc] = the rows now of skin list entries e0..e0+nc-1; whether they are still
    in ascending (key) order."""
    ordered = True
    last = -1
    for c in range(nc):
        j = cur_of_build[vidx[e0 + c]]
        ordered &= j > last
        last = j
        cj[c] = j
    return ordered


@njit(cache=True)
def _sort_pairs(kidx, kd2, a, b) -> None:
    """Sort kidx[a:b] ascending, kd2 alongside (an insertion sort: a row's kept pairs
    are nearly in order, a few particles having swapped places)."""
    for q in range(a + 1, b):
        j, v = kidx[q], kd2[q]
        r = q - 1
        while r >= a and kidx[r] > j:
            kidx[r + 1] = kidx[r]
            kd2[r + 1] = kd2[r]
            r -= 1
        kidx[r + 1] = j
        kd2[r + 1] = v


class SkinLists:
    """The skin lists of one rank's rows, kept from one evaluation to the next, and when
    to build them again (see the module docstring)."""

    def __init__(self) -> None:
        self.vstart: np.ndarray | None = None
        self.served = 0  # evaluations the current lists have served
        self.pause = 0
        self._store: tuple | None = None  # the build buffers

    def buffers(self, n: int, size: int = 0) -> tuple:
        """(vstart, vend, vidx, no distances) for a build of n rows, reused from the last
        build (a first touch of new pages costs more than the build); size: at least that
        many entries (the build found them full). 4 bytes an entry, about 81 a particle
        in the box (the skin lists keep no distances)."""
        size = max(size, 96 * n, 64)
        if self._store is None or self._store[0].size != n or self._store[2].size < size:
            self._store = (np.empty(n, np.int64), np.empty(n, np.int64),
                           np.empty(size, np.int32), np.empty(0))
        return self._store

    def rows_now(self, ids: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
        """(build_of_cur, cur_of_build): the build row of each row now and back, or None
        if the particles are not those of the build."""
        if ids.size != self.ids.size or ids.size == 0 or ids.min() < 0 or \
                ids.max() >= self.row_of_id.size:
            return None
        build_of_cur = self.row_of_id[ids]
        if build_of_cur.min() < 0:
            return None
        cur_of_build = np.empty_like(build_of_cur)
        cur_of_build[build_of_cur] = np.arange(ids.size)
        return build_of_cur, cur_of_build

    @staticmethod
    def id_table(ids: np.ndarray) -> np.ndarray | None:
        """The row of each particle id (-1: none), or None if the ids cannot map rows
        (not unique, or too sparse for a table)."""
        if ids.size == 0 or ids.min() < 0 or ids.max() >= 4 * ids.size + 64:
            return None
        row_of_id = np.full(int(ids.max()) + 1, -1, np.int64)
        row_of_id[ids] = np.arange(ids.size)
        return row_of_id if np.count_nonzero(row_of_id >= 0) == ids.size else None

    def keep_build(self, row_of_id, ids, pos, hp, guess, vstart, vend, vidx, params) -> None:
        """Adopt lists built at these positions and h (row_of_id: :meth:`id_table`)."""
        self.ids, self.row_of_id = ids.copy(), row_of_id
        self.x0, self.h0, self.g0 = pos.copy(), hp.copy(), guess.copy()
        self.vstart, self.vend, self.vidx, self.params = vstart, vend, vidx, params
        self.served = 0

    def holds(self, ids, pos, hp, guess, period, params) -> tuple | None:
        """The row maps of :meth:`rows_now` if the lists serve this evaluation, else None."""
        if self.vstart is None or params != self.params:
            return None
        rows = self.rows_now(ids)
        if rows is None or not skin_holds(pos, hp, guess, self.x0, self.h0, self.g0, rows[0],
                                          period, 1.0 + SLACK * SIGMA, 0.5 * SLACK * XI):
            return None
        return rows

    def retire(self) -> None:
        """The lists no longer hold: drop them, and pause if they did not pay."""
        if self.vstart is not None and self.served < MIN_LIFE:
            self.pause = PAUSE
        self.vstart = self.vend = self.vidx = None

