"""Self-gravity: Barnes-Hut on the hydro tree, or direct summation.

Softening of the pull of j on i (G = 1 below; ``q = r / h``):

* ``none``     point masses: phi = -m / r
* ``plummer``  phi = -m / sqrt(r^2 + eps^2)
* ``kernel``   particle-sphere (thesis): j is an M4 mass distribution of width
  h; i feels the kernel mass enclosed within r_ij, so the force is exactly
  Newtonian beyond 2h and finite at r = 0. With h = h_ij = (h_i + h_j) / 2 the
  pair force is antisymmetric. The closed forms (Price & Monaghan 2007):

      phi(r) = phi~(q) / h,  dphi/dr = phi~'(q) / h^2
      0 <= q < 1:  phi~ = 2/3 q^2 - 3/10 q^4 + 1/10 q^5 - 7/5
                   phi~'= 4/3 q - 6/5 q^3 + 1/2 q^4
      1 <= q < 2:  phi~ = 4/3 q^2 - q^3 + 3/10 q^4 - 1/30 q^5 - 8/5 + 1/(15 q)
                   phi~'= 8/3 q - 3 q^2 + 6/5 q^3 - 1/6 q^4 - 1/(15 q^2)
      q >= 2:      phi~ = -1/q,  phi~' = 1/q^2

Tree nodes carry mass, centre of mass, the traceless quadrupole
Q_ab = sum m (3 d_a d_b - d^2 delta_ab) and the largest gravitational h below
them. A node is accepted (its multipoles used) when the particle lies outside
its box by more than the kernel overlap h_i + hmax_node, and the opening
criterion holds (tested for a group of particles at once, see tree_gravity):
geometric, l / d < theta (l the node's largest box side, d the distance to
its centre of mass), or relative (GADGET-2), G M l^2 / d^4 < alpha |a_old|.
Otherwise it is opened; leaves are summed particle by particle in key order.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from parsph.effects import Effect
from parsph.tree.octree import boxes_dist2, box_dist2
from parsph.tree.search import GROUP_SIZE  # noqa: F401  (the walk groups; still read from here)

NONE, PLUMMER, KERNEL = 0, 1, 2
SOFTENING_CODES = {"none": NONE, "plummer": PLUMMER, "kernel": KERNEL}
GEOMETRIC, RELATIVE = 0, 1


@njit(cache=True, inline="always", error_model="numpy")
def softened(r: float, h: float, soft: int, eps: float) -> tuple[float, float]:
    """(dphi/dr / r, phi) of a unit mass at distance r (h: the pair's h_ij)."""
    if soft == KERNEL:
        return _kernel_law(r * r, h)
    if soft == PLUMMER:
        s2 = r * r + eps * eps
        sinv = 1.0 / math.sqrt(s2)
        return sinv * sinv * sinv, -sinv
    rinv = 1.0 / r
    return rinv * rinv * rinv, -rinv


@njit(cache=True, inline="always", error_model="numpy")
def _kernel_law(r2: float, h: float) -> tuple[float, float]:
    """(dphi/dr / r, phi) of a unit M4 mass of width h at squared distance r2 (the
    closed forms above). Both pieces inside the kernel and the Newtonian law are
    evaluated and one is selected, without branches, so that a loop over pairs
    runs in vector lanes; at r = 0 the unused pieces divide by zero (harmless
    under numpy's error model, which every caller uses)."""
    r = math.sqrt(r2)
    rinv = 1.0 / r
    hinv = 1.0 / h
    q = r * hinv
    h3inv = hinv * hinv * hinv
    q2 = q * q
    q3 = q2 * q
    qinv = 1.0 / q
    fr_in = (4.0 / 3.0 - 1.2 * q2 + 0.5 * q2 * q) * h3inv
    ph_in = (2.0 / 3.0 * q2 - 0.3 * q2 * q2 + 0.1 * q2 * q2 * q - 1.4) * hinv
    fr_out = (8.0 / 3.0 - 3.0 * q + 1.2 * q2 - q3 / 6.0 - qinv * qinv * qinv / 15.0) * h3inv
    ph_out = (4.0 / 3.0 * q2 - q3 + 0.3 * q2 * q2 - q2 * q3 / 30.0 - 1.6 + qinv / 15.0) * hinv
    newton = r2 >= 4.0 * h * h or q >= 2.0
    fr = rinv * rinv * rinv if newton else (fr_in if q < 1.0 else fr_out)
    ph = -rinv if newton else (ph_in if q < 1.0 else ph_out)
    return fr, ph


@njit(cache=True, inline="always")
def _kernel_pair(dx, dy, dz, hi, hj, mj, G):
    """The kernel-softened pull of j on i at offset (dx, dy, dz) and the potential
    (:func:`_kernel_law` with h_ij = (h_i + h_j) / 2)."""
    fr, ph = _kernel_law(dx * dx + dy * dy + dz * dz, 0.5 * (hi + hj))
    gm = G * mj
    return -gm * fr * dx, -gm * fr * dy, -gm * fr * dz, gm * ph


@njit(cache=True, inline="always")
def _pair(dx, dy, dz, hi, hj, mj, soft, eps, G):
    """Acceleration on i and potential at i from particle j at offset (dx, dy, dz):
    the law of :func:`softened`."""
    if soft == KERNEL:
        return _kernel_pair(dx, dy, dz, hi, hj, mj, G)
    r2 = dx * dx + dy * dy + dz * dz
    if soft == NONE and r2 == 0.0:
        return 0.0, 0.0, 0.0, 0.0
    fr, ph = softened(math.sqrt(r2), 0.5 * (hi + hj), soft, eps)
    gm = G * mj
    return -gm * fr * dx, -gm * fr * dy, -gm * fr * dz, gm * ph


@njit(cache=True)
def node_moments(start, end, nxt, leaf, box_lo, box_hi, pos, mass):
    """Mass, centre of mass, traceless quadrupole (xx, yy, zz, xy, xz, yz) and
    size (largest box side) of every node, bottom-up in a fixed order."""
    nn = start.size
    M = np.zeros(nn)
    com = np.zeros((nn, 3))
    Q = np.zeros((nn, 6))
    size = np.empty(nn)
    for i in range(nn - 1, -1, -1):
        size[i] = _node_size(box_lo, box_hi, i)
        if not leaf[i]:
            combine_children(i, nxt, M, com, Q)
            continue
        m = 0.0
        cx = 0.0
        cy = 0.0
        cz = 0.0
        for j in range(start[i], end[i]):
            m += mass[j]
            cx += mass[j] * pos[j, 0]
            cy += mass[j] * pos[j, 1]
            cz += mass[j] * pos[j, 2]
        M[i] = m
        if m > 0.0:
            com[i, 0], com[i, 1], com[i, 2] = cx / m, cy / m, cz / m
        for j in range(start[i], end[i]):
            _add_quad(Q, i, mass[j], pos[j, 0] - com[i, 0], pos[j, 1] - com[i, 1],
                      pos[j, 2] - com[i, 2])
    return M, com, Q, size


@njit(cache=True, inline="always")
def _node_size(box_lo, box_hi, i):
    return max(box_hi[i, 0] - box_lo[i, 0], box_hi[i, 1] - box_lo[i, 1],
               box_hi[i, 2] - box_lo[i, 2])


@njit(cache=True, inline="always")
def combine_children(i, nxt, M, com, Q):
    """Moments of internal node i from its children's, in child order: the one
    formula for nodes of a rank's own subtrees and of the top tree, so both
    carry the serial tree's bits."""
    m = 0.0
    cx = 0.0
    cy = 0.0
    cz = 0.0
    c = i + 1
    while c < nxt[i]:
        m += M[c]
        cx += M[c] * com[c, 0]
        cy += M[c] * com[c, 1]
        cz += M[c] * com[c, 2]
        c = nxt[c]
    M[i] = m
    if m > 0.0:
        com[i, 0], com[i, 1], com[i, 2] = cx / m, cy / m, cz / m
    c = i + 1
    while c < nxt[i]:
        for k in range(6):
            Q[i, k] += Q[c, k]
        _add_quad(Q, i, M[c], com[c, 0] - com[i, 0], com[c, 1] - com[i, 1],
                  com[c, 2] - com[i, 2])
        c = nxt[c]


@njit(cache=True)
def combine_top(nxt, given, M, com, Q, size, box_lo, box_hi, hbox_lo, hbox_hi, hgmax):
    """Fill every node not marked ``given`` from its children, bottom-up (the
    top tree over allgathered top-leaf records)."""
    for i in range(nxt.size - 1, -1, -1):
        if given[i]:
            continue
        for k in range(3):
            box_lo[i, k] = np.inf
            box_hi[i, k] = -np.inf
            hbox_lo[i, k] = np.inf
            hbox_hi[i, k] = -np.inf
        hgmax[i] = 0.0
        c = i + 1
        while c < nxt[i]:
            for k in range(3):
                box_lo[i, k] = min(box_lo[i, k], box_lo[c, k])
                box_hi[i, k] = max(box_hi[i, k], box_hi[c, k])
                hbox_lo[i, k] = min(hbox_lo[i, k], hbox_lo[c, k])
                hbox_hi[i, k] = max(hbox_hi[i, k], hbox_hi[c, k])
            hgmax[i] = max(hgmax[i], hgmax[c])
            c = nxt[c]
        size[i] = _node_size(box_lo, box_hi, i)
        combine_children(i, nxt, M, com, Q)


@njit(cache=True, inline="always")
def _add_quad(Q, i, m, dx, dy, dz):
    d2 = dx * dx + dy * dy + dz * dz
    Q[i, 0] += m * (3.0 * dx * dx - d2)
    Q[i, 1] += m * (3.0 * dy * dy - d2)
    Q[i, 2] += m * (3.0 * dz * dz - d2)
    Q[i, 3] += m * 3.0 * dx * dy
    Q[i, 4] += m * 3.0 * dx * dz
    Q[i, 5] += m * 3.0 * dy * dz


@njit(cache=True, inline="always")
def _multipole(dx, dy, dz, m, q0, q1, q2, q3, q4, q5, quadrupole, G):
    """Acceleration and potential at offset (dx, dy, dz) from a node's centre of mass,
    for its mass m and quadrupole (q0..q5 = Q_xx, Q_yy, Q_zz, Q_xy, Q_xz, Q_yz)."""
    r2 = dx * dx + dy * dy + dz * dz
    rinv = 1.0 / math.sqrt(r2)
    rinv2 = rinv * rinv
    gm3 = G * m * rinv * rinv2
    ax = -gm3 * dx
    ay = -gm3 * dy
    az = -gm3 * dz
    ph = -G * m * rinv
    if quadrupole:
        qx = q0 * dx + q3 * dy + q4 * dz
        qy = q3 * dx + q1 * dy + q5 * dz
        qz = q4 * dx + q5 * dy + q2 * dz
        dqd = dx * qx + dy * qy + dz * qz
        r5 = rinv2 * rinv2 * rinv
        c7 = 2.5 * dqd * r5 * rinv2
        ax += G * (qx * r5 - c7 * dx)
        ay += G * (qy * r5 - c7 * dy)
        az += G * (qz * r5 - c7 * dz)
        ph -= 0.5 * G * dqd * r5
    return ax, ay, az, ph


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
def _sum_group(pos, mass, hg, lanes, ng, nodes, nnod, parts, npart, com, M, Q, quadrupole, soft,
               eps, G, x, y, z, hh, ax, ay, az, ph, acc, phi):
    """Add the interaction list (nodes, then particles) to particles lanes[:ng].

    The loops run over the group's particles innermost, each with its own
    accumulator: every particle still sums its terms in list order (the bits of
    a particle-by-particle loop), while the independent particles fill the
    vector lanes."""
    for k in range(ng):
        x[k] = pos[lanes[k], 0]
        y[k] = pos[lanes[k], 1]
        z[k] = pos[lanes[k], 2]
        hh[k] = hg[lanes[k]]
        ax[k] = 0.0
        ay[k] = 0.0
        az[k] = 0.0
        ph[k] = 0.0
    for c in range(nnod):
        nd = nodes[c]
        # the node's data as scalars: loads inside the lane loop would block vectorising
        c0, c1, c2, m = com[nd, 0], com[nd, 1], com[nd, 2], M[nd]
        q0, q1, q2, q3, q4, q5 = Q[nd, 0], Q[nd, 1], Q[nd, 2], Q[nd, 3], Q[nd, 4], Q[nd, 5]
        for k in range(ng):
            fx, fy, fz, fp = _multipole(x[k] - c0, y[k] - c1, z[k] - c2, m, q0, q1, q2, q3, q4,
                                        q5, quadrupole, G)
            ax[k] += fx
            ay[k] += fy
            az[k] += fz
            ph[k] += fp
    for c in range(npart):
        j = parts[c]
        xj, yj, zj, hj, mj = pos[j, 0], pos[j, 1], pos[j, 2], hg[j], mass[j]
        if soft == KERNEL:
            for k in range(ng):
                fx, fy, fz, fp = _kernel_pair(x[k] - xj, y[k] - yj, z[k] - zj, hh[k], hj, mj, G)
                other = lanes[k] != j  # a select, not a branch: the loop stays vectorised
                ax[k] += fx if other else 0.0
                ay[k] += fy if other else 0.0
                az[k] += fz if other else 0.0
                ph[k] += fp if other else 0.0
        else:
            for k in range(ng):
                if lanes[k] != j:
                    fx, fy, fz, fp = _pair(x[k] - xj, y[k] - yj, z[k] - zj, hh[k], hj, mj, soft,
                                           eps, G)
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

    One walk per group (:func:`parsph.tree.search.walk_groups`): a node is
    accepted for the whole group by :func:`accepts` with the group's box and
    largest gravitational h as the kernel overlap, so every
    particle of the group meets the criterion at least as strictly as it would
    alone. The walk yields an interaction list (accepted nodes, then particles
    of opened leaves, in walk order) that each particle of the group sums."""
    return _walk_range(0, groups.shape[0], pos, mass, hg, groups, start, end, nxt, leaf, pruned,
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
    biggest = 1
    for g in range(g0, g1):  # a leaf of coincident particles can exceed GROUP_SIZE
        biggest = max(biggest, groups[g, 1] - groups[g, 0])
    # coordinates and accumulators of one group, as separate arrays (see _sum_group)
    x, y, z, hh = np.empty(biggest), np.empty(biggest), np.empty(biggest), np.empty(biggest)
    ax, ay, az, ph = np.empty(biggest), np.empty(biggest), np.empty(biggest), np.empty(biggest)
    glo = np.empty((1, 3))
    ghi = np.empty((1, 3))
    missing = 0
    lanes = np.empty(biggest, np.int64)
    for g in range(g0, g1):
        # the group's particles to sum for: all, or (block steps) the active ones,
        # whose box alone sets the walk
        ng = 0
        for i in range(groups[g, 0], groups[g, 1]):
            if active is None or active[i]:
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
        reach = hgroup if soft == KERNEL else 0.0
        nnod = 0
        npart = 0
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
                    npart += 1
                node = nxt[node]
            else:
                node += 1
        _sum_group(pos, mass, hg, lanes, ng, nodes, nnod, parts, npart, com, M, Q,
                   quadrupole, soft, eps, G, x, y, z, hh, ax, ay, az, ph, acc, phi)
        for c in range(ng):
            inter[lanes[c]] = nnod + npart
    return missing


@njit(cache=True, error_model="numpy")  # the kernel law divides by r = 0 in unused lanes
def direct_gravity(pos, mass, hg, targets, soft, eps, G, acc, phi):
    """Direct summation over all pairs (reference and small N); same pair law.
    Adds to acc[t] and sets phi[t] for particle targets[t]."""
    n = pos.shape[0]
    for t in range(targets.size):
        i = targets[t]
        ax = 0.0
        ay = 0.0
        az = 0.0
        ph = 0.0
        for j in range(n):
            if j == i:
                continue
            fx, fy, fz, fp = _pair(pos[i, 0] - pos[j, 0], pos[i, 1] - pos[j, 1],
                                   pos[i, 2] - pos[j, 2], hg[i], hg[j], mass[j], soft, eps, G)
            ax += fx
            ay += fy
            az += fz
            ph += fp
        acc[t, 0] += ax
        acc[t, 1] += ay
        acc[t, 2] += az
        phi[t] = ph


class SelfGravity(Effect):
    """Effect ``gravity.<method>``: accelerations and potentials; the softened
    potential energy Omega = 1/2 sum m_i phi_i, and Omega integrated in time
    by dOmega/dt = -sum m_i v_i . a_grav,i (the thesis's check of total energy
    when h varies)."""

    table = "gravity"
    reads = ("pos", "mass", "h")

    def __init__(self, scene) -> None:
        self.scene = scene
        self.p = p = scene.gravity
        self.name = f"gravity.{p.method}"
        self.soft = SOFTENING_CODES[p.softening]
        # block time steps: each particle's m v . a_grav at its last step boundary
        self.block = scene.integrator.block_levels > 0
        self.fields = ("phi", "agrav") + (("wgrav",) if self.block else ())
        self.writes = {"gravity": ("phi", "agrav")}
        self.accumulates = ("acc",)
        self.omega_int = 0.0
        self.work_prev = 0.0

    def stages(self):
        return {"gravity": self.gravity}

    def grav_h(self, ctx) -> np.ndarray:
        p, s = self.p, ctx.store
        if self.soft != KERNEL:
            return np.zeros(s.n)
        if p.h_grav == "constant":
            return np.full(s.n, p.h_const)
        return np.maximum(s["h"], p.h_floor) if p.h_floor > 0 else s["h"]

    def gravity(self, ctx) -> None:
        p, s, own = self.p, ctx.store, ctx.own
        hg = self.grav_h(ctx)[own]
        pos, mass = s["pos"][own], s["mass"][own]
        n = pos.shape[0]
        ag = np.zeros((n, 3))
        phi = np.empty(n)
        inter = np.zeros(n, np.int64)
        if p.method == "direct":
            allpos, allmass, allhg, first = ctx.gather_all(pos, mass, hg)
            targets = first + (np.arange(n) if ctx.active is None else ctx.active)
            ag, phi, inter = ag[:targets.size], phi[:targets.size], inter[:targets.size]
            direct_gravity(allpos, allmass, allhg, targets, self.soft, p.epsilon, p.G, ag, phi)
            inter[:] = allmass.size
        else:
            crit = GEOMETRIC if p.criterion == "geometric" else RELATIVE
            aold = np.sqrt(np.einsum("ij,ij->i", s["agrav"][own], s["agrav"][own]))
            if crit == RELATIVE and not ctx.evaluated:
                # first evaluation: no |a_old| yet; a geometric walk provides it
                self._walk(ctx, pos, mass, hg, aold, 0.5, GEOMETRIC, ag, phi, inter)
                aold = np.sqrt(np.einsum("ij,ij->i", ag, ag))
                ag[:] = 0.0
            self._walk(ctx, pos, mass, hg, aold, p.theta, crit, ag, phi, inter)
            if ctx.active is not None:  # block steps: the walked groups' active rows
                ag, phi, inter = ag[ctx.active], phi[ctx.active], inter[ctx.active]
        ctx.out("phi")[:] = phi
        ctx.out("agrav")[:] = ag
        ctx.out("acc")[:] += ag
        ctx.cost[ctx.rows] += inter

    def _walk(self, ctx, pos, mass, hg, aold, theta, crit, ag, phi, inter) -> None:
        p = self.p
        t = ctx.essential_tree(pos, mass, hg, aold, (theta, crit, p.alpha, p.G,
                                                     self.soft == KERNEL))
        n = pos.shape[0]
        groups = t.groups
        if ctx.active_mask is not None:  # block steps: walk only groups with active particles
            c = np.concatenate(([0], np.cumsum(ctx.active_mask)))
            groups = np.ascontiguousarray(groups[c[groups[:, 1]] > c[groups[:, 0]]])
        acc = np.zeros((t.pos.shape[0], 3))
        pot = np.zeros(t.pos.shape[0])
        cnt = np.zeros(t.pos.shape[0], np.int64)
        args = (t.pos, t.mass, t.hg, groups, t.start, t.end, t.next, t.leaf, t.pruned,
                t.hbox_lo, t.hbox_hi, t.M, t.com, t.Q, t.size, theta, crit, p.alpha, aold,
                p.quadrupole, self.soft, p.epsilon, p.G, acc, pot, cnt, ctx.active_mask)
        missing = ctx.run_kernel(tree_gravity, tree_gravity_threaded, *args)
        if missing:
            raise AssertionError(f"{missing} gravity walks needed tree nodes that were not "
                                 "imported (essential-tree invariant broken)")
        ag += acc[:n]
        phi[:] = pot[:n]
        inter[:] = cnt[:n]

    def timesteps(self, ctx) -> np.ndarray | None:
        """C_f sqrt(eps / |a|) with eps the softening length (gravitational h or epsilon)."""
        s, own = ctx.store, ctx.own
        if self.soft == NONE:
            return None
        eps = self.grav_h(ctx)[own] if self.soft == KERNEL else np.full(own.stop - own.start,
                                                                        self.p.epsilon)
        a = np.sqrt(np.einsum("ij,ij->i", s["acc"][own], s["acc"][own]))
        with np.errstate(divide="ignore"):
            dt = np.where(a > 0, np.sqrt(eps / a), np.inf)
        return self.scene.integrator.force_factor * dt

    def _work(self, ctx, rows=None) -> np.ndarray:
        """m v . a_grav of the own particles (or of the own rows ``rows``)."""
        s = ctx.store
        rows = ctx.own if rows is None else ctx.lo + rows
        return s["mass"][rows] * np.einsum("ij,ij->i", s["vel"][rows], s["agrav"][rows])

    def start(self, ctx) -> None:
        """Omega_int(0) = Omega(0) (this rank's share; the diagnostics sum the ranks)."""
        self.omega_int = self.energies(ctx)["potential"]
        work = self._work(ctx)
        self.work_prev = float(np.sum(work))
        if self.block:
            ctx.store["wgrav"][ctx.own] = work

    def after_particle_steps(self, ctx, rows, dt) -> None:
        """The trapezoid rule per particle over each step that ended."""
        work = self._work(ctx, rows)
        self.omega_int -= float(np.sum(0.5 * dt * (ctx.store["wgrav"][ctx.lo + rows] + work)))
        ctx.store["wgrav"][ctx.lo + rows] = work

    def after_step(self, ctx, dt: float) -> None:
        """Advance the time-integrated Omega by the trapezoid rule in time."""
        work = float(np.sum(self._work(ctx)))
        self.omega_int -= 0.5 * dt * (self.work_prev + work)
        self.work_prev = work

    def state(self) -> dict:
        return {"omega_int": self.omega_int, "work_prev": self.work_prev}

    def set_state(self, state: dict) -> None:
        self.omega_int, self.work_prev = state["omega_int"], state["work_prev"]

    def energies(self, ctx) -> dict:
        s, own = ctx.store, ctx.own
        omega = 0.5 * float(np.sum(s["mass"][own] * s["phi"][own]))
        return {"potential": omega, "potential_int": self.omega_int}
