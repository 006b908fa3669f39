"""Self-gravity summation kernels: the Barnes-Hut group walk over the tree
(serial and threaded) and direct summation over all pairs.

A node is accepted (its multipoles used) when the particle lies outside its
h-box by more than the kernel overlap h_i + hmax_node, and the opening
criterion holds (tested for a group of particles at once, see tree_gravity):
geometric, l / d < theta (l the node's largest box side, d the distance to
its centre of mass), or relative (GADGET-2), G M l^2 / d^4 < alpha |a_old|.
Otherwise it is opened; leaves are summed particle by particle in key order.
The force laws are those of :mod:`parsph.physics.gravity_laws`.
"""
from __future__ import annotations

import numpy as np
from numba import njit, prange

from parsph.physics.gravity_laws import (GAUSS_KERNEL, KERNEL, PLUMMER, kernel_pair_field,
                                         multipole_field, newton_pair_field, pair_field)
from parsph.tree.groups import NO, ZERO, row_on
from parsph.tree.octree import box_dist2, boxes_dist2

GEOMETRIC, RELATIVE = 0, 1
#: the group sums' vector width (8 doubles: AVX-512; measured best of 4, 8 and 16)
LANES = 8


@njit(cache=True, inline="always")
def multipoles_serve(l2: float, d2: float, M, node: int, amin: float, th2: float,
                     criterion: int, alpha: float, G: float) -> bool:
    """The opening criterion, the one definition of it: a node of size^2 ``l2`` at
    squared distance ``d2`` from the nearest point of the particles it would serve
    is accepted geometrically (l/d < theta) or, relatively, when its estimated
    force error G M l^2 / d^4 is below alpha times the smallest last |a|."""
    if criterion == GEOMETRIC:
        return l2 < th2 * d2
    return G * M[node] * l2 < alpha * amin * d2 * d2


@njit(cache=True, inline="always")
def accepts(glo, ghi, g, reach, amin, hbox_lo, hbox_hi, node, com, size, M, th2, criterion,
            alpha, G, zero):
    """Whether node's multipoles serve every particle of the box g of (glo, ghi):
    no kernel overlap (the box is farther than ``reach`` from the node's h-box)
    and the opening criterion at the box's point nearest to the centre of mass.
    Monotone: a box inside g, with a smaller reach and a larger amin, accepts too.
    The walk in :func:`_walk_range` makes the same two tests in line, with the same
    :func:`multipoles_serve`."""
    if boxes_dist2(glo, ghi, g, hbox_lo, hbox_hi, node) <= reach * reach:
        return False
    d2 = box_dist2(com[node, 0], com[node, 1], com[node, 2], glo, ghi, g, zero)
    return multipoles_serve(size[node] * size[node], d2, M, node, amin, th2, criterion, alpha, G)


@njit(cache=True, error_model="numpy")
def _sum_group(pos, mass, hg, lanes, ng, nodes, nnod, parts, far, npart, com, M, Q, quadrupole,
               soft, eps, G, x, y, z, hh, ax, ay, az, ph, acc, phi):
    """Add the interaction list (nodes, then particles) to particles lanes[:ng].
    far[c]: particle parts[c] lies beyond the kernel overlap of every lane (kernel
    softening), so its pull is Newtonian for all of them.

    The loops run over the group's particles innermost, each with its own
    accumulator: every particle still sums its terms in list order (the bits of
    a particle-by-particle loop), while the independent particles fill the
    vector lanes."""
    # accepted nodes of Plummer spheres pull with the softened expansion; there is
    # no overlap reach (no length in the walk's opening test) to keep them far off
    eps2 = eps * eps if soft == PLUMMER else 0.0
    for k in range(ng):
        x[k] = pos[lanes[k], 0]
        y[k] = pos[lanes[k], 1]
        z[k] = pos[lanes[k], 2]
        hh[k] = hg[lanes[k]]
        ax[k] = 0.0
        ay[k] = 0.0
        az[k] = 0.0
        ph[k] = 0.0
    # padded to whole vectors with copies of the first particle (discarded): a group's
    # last few lanes would otherwise run in the scalar remainder loop, at the cost of
    # a whole vector each
    nv = ng
    while nv % LANES:
        x[nv], y[nv], z[nv], hh[nv] = x[0], y[0], z[0], hh[0]
        ax[nv], ay[nv], az[nv], ph[nv] = 0.0, 0.0, 0.0, 0.0
        lanes[nv] = -1
        nv += 1
    for c in range(nnod):
        nd = nodes[c]
        # the node's data as scalars: loads inside the lane loop would block vectorising
        c0, c1, c2, m = com[nd, 0], com[nd, 1], com[nd, 2], M[nd]
        q0, q1, q2, q3, q4, q5 = Q[nd, 0], Q[nd, 1], Q[nd, 2], Q[nd, 3], Q[nd, 4], Q[nd, 5]
        for k in range(nv):
            fx, fy, fz, fp = multipole_field(x[k] - c0, y[k] - c1, z[k] - c2, m, q0, q1, q2, q3,
                                             q4, q5, quadrupole, eps2, G)
            ax[k] += fx
            ay[k] += fy
            az[k] += fz
            ph[k] += fp
    for c in range(npart):
        j = parts[c]
        xj, yj, zj, hj, mj = pos[j, 0], pos[j, 1], pos[j, 2], hg[j], mass[j]
        if soft == KERNEL and far[c]:
            for k in range(nv):
                fx, fy, fz, fp = newton_pair_field(x[k] - xj, y[k] - yj, z[k] - zj, mj, G)
                ax[k] += fx
                ay[k] += fy
                az[k] += fz
                ph[k] += fp
        elif soft == KERNEL:
            for k in range(nv):
                fx, fy, fz, fp = kernel_pair_field(x[k] - xj, y[k] - yj, z[k] - zj, hh[k], hj,
                                                   mj, G)
                other = lanes[k] != j  # a select, not a branch: the loop stays vectorised
                ax[k] += fx if other else 0.0
                ay[k] += fy if other else 0.0
                az[k] += fz if other else 0.0
                ph[k] += fp if other else 0.0
        else:
            for k in range(ng):
                if lanes[k] != j:
                    fx, fy, fz, fp = pair_field(x[k] - xj, y[k] - yj, z[k] - zj, hh[k], hj, mj,
                                                soft, eps, G)
                    ax[k] += fx
                    ay[k] += fy
                    az[k] += fz
                    ph[k] += fp
    for k in range(ng):
        acc[lanes[k], 0] += ax[k]
        acc[lanes[k], 1] += ay[k]
        acc[lanes[k], 2] += az[k]
        phi[lanes[k]] = ph[k]


@njit(cache=True, error_model="numpy")  # no zero-division checks: they block SIMD
def tree_gravity(pos, mass, hg, groups, start, end, nxt, leaf, pruned, hbox_lo, hbox_hi, M, com,
                 Q, size, theta, criterion, alpha, aold, quadrupole, soft, eps, G, acc, phi,
                 inter, active):
    """Accelerations (added to acc[i]) and potentials phi[i] of the particles
    of ``groups`` (rows of particle ranges first, last; aold: last |a_grav| per
    particle, for the relative criterion);
    inter[i] receives the number of interactions. Returns the number of
    walks that needed a ``pruned`` node's contents (0 unless the essential
    tree is incomplete).

    One walk per group (:func:`parsph.tree.groups.walk_groups`): a node is
    accepted for the whole group by :func:`accepts` with the group's box and
    largest gravitational h as the kernel overlap, so every
    particle of the group meets the criterion at least as strictly as it would
    alone. The walk yields an interaction list (accepted nodes, then particles
    of opened leaves, in walk order) that each particle of the group sums."""
    return _walk_range(ZERO, groups.shape[0], pos, mass, hg, groups, start, end, nxt, leaf, pruned,
                       hbox_lo, hbox_hi, M, com, Q, size, theta, criterion, alpha, aold,
                       quadrupole, soft, eps, G, acc, phi, inter, active)


@njit(cache=True, error_model="numpy", parallel=True)
def tree_gravity_threaded(chunks, pos, mass, hg, groups, start, end, nxt, leaf, pruned, hbox_lo,
                          hbox_hi, M, com, Q, size, theta, criterion, alpha, aold, quadrupole, soft,
                          eps, G, acc, phi, inter, active):
    """:func:`tree_gravity` with the groups cut into ``chunks`` consecutive runs
    that numba threads walk at once: a group writes only its own particles and
    sums exactly as in the serial walk, so every thread count gives the same bits."""
    ng = groups.shape[0]
    missing = np.zeros(chunks, np.int64)
    for c in prange(chunks):
        missing[c] = _walk_range(c * ng // chunks, (c + 1) * ng // chunks, pos, mass, hg, groups,
                                 start, end, nxt, leaf, pruned, hbox_lo, hbox_hi, M, com, Q, size,
                                 theta, criterion, alpha, aold, quadrupole, soft, eps, G, acc,
                                 phi, inter, active)
    return missing.sum()


@njit(cache=True, error_model="numpy")
def _walk_range(g0, g1, pos, mass, hg, groups, start, end, nxt, leaf, pruned, hbox_lo, hbox_hi,
                M, com, Q, size, theta, criterion, alpha, aold, quadrupole, soft, eps, G, acc, phi,
                inter, active):
    """The walks and sums of groups g0..g1-1 (see :func:`tree_gravity`), with
    their own scratch arrays."""
    nn = start.size
    th2 = theta * theta
    zero = np.zeros(3)
    nodes = np.empty(nn, np.int64)
    parts = np.empty(pos.shape[0], np.int64)
    far = np.empty(pos.shape[0], np.bool_)
    biggest = 1
    for g in range(g0, g1):  # a leaf of coincident particles can exceed GROUP_SIZE
        biggest = max(biggest, groups[g, 1] - groups[g, 0])
    biggest += LANES  # room for the padding lanes
    # coordinates and accumulators of one group, as separate arrays (see _sum_group)
    x, y, z, hh = np.empty(biggest), np.empty(biggest), np.empty(biggest), np.empty(biggest)
    ax, ay, az, ph = np.empty(biggest), np.empty(biggest), np.empty(biggest), np.empty(biggest)
    glo = np.empty((1, 3))
    ghi = np.empty((1, 3))
    missing = 0
    lanes = np.empty(biggest, np.int64)
    for g in range(g0, g1):
        # the group's particles to sum for: all, or (block steps) the active ones,
        # whose box alone sets the walk. (Counters passed to _sum_group start as int64:
        # a literal 0 has numba compile it a second time, for the type Literal[int](0).)
        ng = np.int64(0)
        for i in range(groups[g, 0], groups[g, 1]):
            if row_on(active, i):
                lanes[ng] = i
                ng += 1
        amin = np.inf
        hgroup = 0.0
        for k in range(3):
            glo[0, k] = np.inf
            ghi[0, k] = -np.inf
        for c in range(ng):
            i = lanes[c]
            amin = min(amin, aold[i])
            hgroup = max(hgroup, hg[i])
            for k in range(3):
                glo[0, k] = min(glo[0, k], pos[i, k])
                ghi[0, k] = max(ghi[0, k], pos[i, k])
        # with no kernel softening the h-boxes are the plain boxes: no overlap reach
        reach = hgroup if soft == KERNEL or soft == GAUSS_KERNEL else 0.0
        nnod = 0
        npart = np.int64(0)
        node = 0
        while node < nn:
            # :func:`accepts` with its tests in line (a call of it per visited node
            # measured 12-34% slower in the gravity phase); the criterion itself is
            # the one :func:`multipoles_serve`. A node holding group particles
            # overlaps the group's box, so it is never accepted for the group.
            ok = boxes_dist2(glo, ghi, 0, hbox_lo, hbox_hi, node) > reach * reach
            if ok:
                d2 = box_dist2(com[node, 0], com[node, 1], com[node, 2], glo, ghi, 0, zero)
                ok = multipoles_serve(size[node] * size[node], d2, M, node, amin, th2,
                                      criterion, alpha, G)
            if ok:
                nodes[nnod] = node
                nnod += 1
                node = nxt[node]
            elif leaf[node]:
                if pruned[node]:
                    missing += 1
                for j in range(start[node], end[node]):
                    parts[npart] = j
                    far[npart] = soft == KERNEL and _beyond(pos, j, glo, ghi, reach + hg[j])
                    npart += 1
                node = nxt[node]
            else:
                node += 1
        _sum_group(pos, mass, hg, lanes, ng, nodes, nnod, parts, far, npart, com, M, Q,
                   quadrupole, soft, eps, G, x, y, z, hh, ax, ay, az, ph, acc, phi)
        for c in range(ng):
            inter[lanes[c]] = nnod + npart
    return missing


@njit(cache=True, inline="always")
def _beyond(pos, j, glo, ghi, reach) -> bool:
    """Whether particle j lies farther than ``reach`` (with a margin far above rounding)
    from the group box glo[0]..ghi[0]: then r_ij >= h_i + h_j for every particle of the
    group, and the kernel law is Newtonian for each."""
    d2 = 0.0
    for k in range(3):
        g = max(glo[0, k] - pos[j, k], pos[j, k] - ghi[0, k], 0.0)
        d2 += g * g
    lim = reach * (1.0 + 1e-9)
    return d2 > lim * lim


#: targets summed at once by the direct summation, in vector lanes
DIRECT_BLOCK = 64


@njit(cache=True, error_model="numpy")  # the kernel law divides by r = 0 in unused lanes
def direct_gravity(pos, mass, hg, targets, soft, eps, G, acc, phi):
    """Direct summation over all pairs (reference and small N); same pair law.
    Adds to acc[t] and sets phi[t] for particle targets[t] (distinct rows).

    The group sums of the tree walk (:func:`_sum_group`) with every particle as the
    list, DIRECT_BLOCK targets at a time in vector lanes: each target sums its pairs
    in the order j = 0, 1, ... (the bits of a loop per target), where a loop per
    target could not use the lanes (a sum in order is one chain)."""
    n = pos.shape[0]
    parts = np.arange(n)
    far = np.zeros(n, np.bool_)
    nodes = np.empty(0, np.int64)
    com, M, Q = np.empty((0, 3)), np.empty(0), np.empty((0, 6))
    lanes = np.empty(DIRECT_BLOCK + LANES, np.int64)  # room for the padding lanes
    x, y, z, hh = (np.empty(lanes.size), np.empty(lanes.size), np.empty(lanes.size),
                   np.empty(lanes.size))
    ax, ay, az, ph = (np.empty(lanes.size), np.empty(lanes.size), np.empty(lanes.size),
                      np.empty(lanes.size))
    acc_rows = np.zeros((n, 3))
    phi_rows = np.zeros(n)
    for t0 in range(0, targets.size, DIRECT_BLOCK):
        nb = min(DIRECT_BLOCK, targets.size - t0)
        for k in range(nb):
            lanes[k] = targets[t0 + k]
        _sum_group(pos, mass, hg, lanes, nb, nodes, ZERO, parts, far, parts.size, com, M, Q,
                   NO, soft, eps, G, x, y, z, hh, ax, ay, az, ph, acc_rows, phi_rows)
        for k in range(nb):
            i = targets[t0 + k]
            for c in range(3):
                acc[t0 + k, c] += acc_rows[i, c]
                acc_rows[i, c] = 0.0
            phi[t0 + k] = phi_rows[i]
