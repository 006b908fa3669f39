"""Self-gravity force laws: the softened pull of one particle on another and
the multipole field of a tree node, with the node moments it uses.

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

  With the Gaussian kernel (internal code ``GAUSS_KERNEL``) j is the truncated,
  renormalised Gaussian of the density, of width h_G; its support 3 h_G is
  carried as the walk's h = 1.5 h_G (:data:`GAUSS_H`), so that the overlap reach
  h_i + h_j and "Newtonian beyond 2h" hold as for M4. With q = r / h_G and
  P9 = P(3/2, 9) = erf(3) - 6 e^-9 / sqrt(pi), for q < 3:

      M(<r) = (erf(q) - 2 q e^(-q^2) / sqrt(pi)) / P9
      dphi/dr = M(<r) / r^2,  phi = -M(<r) / r - 2 (e^(-q^2) - e^-9) / (sqrt(pi) P9 h_G)

Tree nodes carry mass, centre of mass, the second moment P_ab = sum m 3 d_a d_b
about it and their size (largest box side), combined bottom-up in a fixed order
(:func:`node_moments`, and :func:`combine_top` for the distributed top tree).
P holds the traceless quadrupole Q = P - T delta (T = sum m d^2 = tr P / 3) and
the trace T, which the Plummer expansion needs (:func:`multipole_field`).
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

NONE, PLUMMER, KERNEL, GAUSS_KERNEL = 0, 1, 2, 3
SOFTENING_CODES = {"none": NONE, "plummer": PLUMMER, "kernel": KERNEL}
#: the walk's h per Gaussian h: half the Gaussian's support 3 h_G
GAUSS_H = 1.5
_P9 = math.erf(3.0) - 6.0 * math.exp(-9.0) / math.sqrt(math.pi)
_E9 = math.exp(-9.0)


def softening_code(softening: str, kernel: str) -> int:
    """The law of ``gravity.softening`` for the density kernel ``hydro.kernel``."""
    if softening == "kernel" and kernel == "gaussian":
        return GAUSS_KERNEL
    return SOFTENING_CODES[softening]


def walk_h(h: np.ndarray, soft: int) -> np.ndarray:
    """The gravitational h of the walk and the laws (half the softening support)
    from the kernel's h."""
    return GAUSS_H * h if soft == GAUSS_KERNEL else h


@njit(cache=True, inline="always", error_model="numpy")
def softened(r: float, h: float, soft: int, eps: float) -> tuple[float, float]:
    """(dphi/dr / r, phi) of a unit mass at distance r (h: the pair's h_ij)."""
    if soft == KERNEL:
        return _kernel_law(r * r, h)
    if soft == GAUSS_KERNEL:
        return _gauss_law(r, h / GAUSS_H)
    if soft == PLUMMER:
        s2 = r * r + eps * eps
        sinv = 1.0 / math.sqrt(s2)
        return sinv * sinv * sinv, -sinv
    rinv = 1.0 / r
    return rinv * rinv * rinv, -rinv


#: the closed forms above as phi~'(q) / q = sum a_n q^n + a_4 / q^3 and phi~(q) = b_0 +
#: q^2 (b_2 + b_3 q + b_4 q^2 + b_5 q^3) + b_6 / q, inside (q < 1) and outside; one of
#: each is evaluated, with the coefficients of its piece, and the divisions by 6, 15 and
#: 30 are products (a pair in vector lanes: 3.1-3.7 ns against 3.7-4.5 with both pieces
#: and seven divisions, docs/performance.md)
_FR_IN = (4.0 / 3.0, 0.0, -1.2, 0.5, 0.0)
_FR_OUT = (8.0 / 3.0, -3.0, 1.2, -1.0 / 6.0, -1.0 / 15.0)
_PH_IN = (-1.4, 2.0 / 3.0, 0.0, -0.3, 0.1, 0.0)
_PH_OUT = (-1.6, 4.0 / 3.0, -1.0, 0.3, -1.0 / 30.0, 1.0 / 15.0)


@njit(cache=True, inline="always", error_model="numpy")
def _kernel_law(r2: float, h: float) -> tuple[float, float]:
    """(dphi/dr / r, phi) of a unit M4 mass of width h at squared distance r2 (the
    closed forms above). The piece inside the kernel and the Newtonian law are
    evaluated and one is selected, without branches, so that a loop over pairs
    runs in vector lanes; the piece's coefficients are selects too. Two divisions
    and a root: at r = 0 the Newtonian law divides by zero unused (harmless under
    numpy's error model, which every caller uses), and 1 / q is dropped inside."""
    r = math.sqrt(r2)
    rinv = 1.0 / r
    hinv = 1.0 / h
    q = r * hinv
    out = q >= 1.0
    qinv = h * rinv if out else 0.0
    a0, a1, a2, a3, a4 = _FR_OUT if out else _FR_IN
    b0, b2, b3, b4, b5, b6 = _PH_OUT if out else _PH_IN
    fr_k = (a0 + q * (a1 + q * (a2 + q * a3)) + a4 * qinv * qinv * qinv) * (hinv * hinv * hinv)
    ph_k = (b0 + q * q * (b2 + q * (b3 + q * (b4 + q * b5))) + b6 * qinv) * hinv
    newton = r2 >= 4.0 * h * h or q >= 2.0
    fr = rinv * rinv * rinv if newton else fr_k
    ph = -rinv if newton else ph_k
    return fr, ph


@njit(cache=True, inline="always")
def _gauss_law(r: float, hg: float) -> tuple[float, float]:
    """(dphi/dr / r, phi) of a unit truncated Gaussian of width hg (the closed forms
    above)."""
    q = r / hg
    if q >= 3.0:
        rinv = 1.0 / r
        return rinv * rinv * rinv, -rinv
    q2 = q * q
    if q < 0.1:
        # M / q^3 by its series (to 1e-16 here): the closed form cancels, losing
        # digits as 1/q^2 (2e-12 of itself at q = 0.01)
        mq3 = 1.0 / 3.0 - q2 * (0.2 - q2 * (1.0 / 14.0 - q2 * (1.0 / 54.0 - q2 * (
            1.0 / 264.0 - q2 / 1560.0))))
        mq3 *= 4.0 / (math.sqrt(math.pi) * _P9)
    else:
        mq3 = (math.erf(q) - 2.0 / math.sqrt(math.pi) * q * math.exp(-q2)) / (_P9 * q2 * q)
    hinv = 1.0 / hg
    return mq3 * hinv * hinv * hinv, -(mq3 * q2 + 2.0 * (math.exp(-q2) - _E9)
                                       / (math.sqrt(math.pi) * _P9)) * hinv


@njit(cache=True, inline="always")
def kernel_pair_field(dx, dy, dz, hi, hj, mj, G):
    """The kernel-softened pull of j on i at offset (dx, dy, dz) and the potential
    (:func:`_kernel_law` with h_ij = (h_i + h_j) / 2)."""
    fr, ph = _kernel_law(dx * dx + dy * dy + dz * dz, 0.5 * (hi + hj))
    gm = G * mj
    return -gm * fr * dx, -gm * fr * dy, -gm * fr * dz, gm * ph


@njit(cache=True, inline="always")
def newton_pair_field(dx, dy, dz, mj, G):
    """:func:`kernel_pair_field` of a pair beyond the kernel overlap (r >= h_i + h_j),
    where it is Newtonian: the same operations as its Newtonian branch, so the same
    bits, without the inner pieces it also evaluates (three divisions fewer)."""
    rinv = 1.0 / math.sqrt(dx * dx + dy * dy + dz * dz)
    fr = rinv * rinv * rinv
    gm = G * mj
    return -gm * fr * dx, -gm * fr * dy, -gm * fr * dz, gm * -rinv


@njit(cache=True, inline="always")
def pair_field(dx, dy, dz, hi, hj, mj, soft, eps, G):
    """Acceleration on i and potential at i from particle j at offset (dx, dy, dz):
    the law of :func:`softened`."""
    if soft == KERNEL:
        return kernel_pair_field(dx, dy, dz, hi, hj, mj, G)
    r2 = dx * dx + dy * dy + dz * dz
    if soft == NONE and r2 == 0.0:
        return 0.0, 0.0, 0.0, 0.0
    fr, ph = softened(math.sqrt(r2), 0.5 * (hi + hj), soft, eps)
    gm = G * mj
    return -gm * fr * dx, -gm * fr * dy, -gm * fr * dz, gm * ph


@njit(cache=True)
def node_moments(start, end, nxt, leaf, box_lo, box_hi, pos, mass):
    """Mass, centre of mass, second moment P (xx, yy, zz, xy, xz, yz) and size
    (largest box side) of every node, bottom-up in a fixed order."""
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
    Q[i, 0] += m * 3.0 * dx * dx
    Q[i, 1] += m * 3.0 * dy * dy
    Q[i, 2] += m * 3.0 * dz * dz
    Q[i, 3] += m * 3.0 * dx * dy
    Q[i, 4] += m * 3.0 * dx * dz
    Q[i, 5] += m * 3.0 * dy * dz


@njit(cache=True, inline="always")
def multipole_field(dx, dy, dz, m, p0, p1, p2, q3, q4, q5, quadrupole, eps2, G):
    """Acceleration and potential at offset (dx, dy, dz) from a node's centre of mass,
    for its mass m and second moment (p0, p1, p2, q3, q4, q5 = P_xx, P_yy, P_zz,
    P_xy, P_xz, P_yz; the off-diagonal ones are the quadrupole's).

    eps2 = epsilon^2 for a node of Plummer spheres, 0 otherwise (point masses, and
    kernel softening, whose accepted nodes lie beyond the kernel overlap). The
    expansion of sum m / sqrt(|d - s|^2 + eps^2) to second order in s is the
    Newtonian one at S^2 = r^2 + eps^2 plus the trace's term, which vanishes for
    eps = 0 (1/r is harmonic):

        phi = -G [m / S + (d.Q.d - T eps^2) / (2 S^5)]"""
    r2 = dx * dx + dy * dy + dz * dz + eps2
    rinv = 1.0 / math.sqrt(r2)
    rinv2 = rinv * rinv
    gm3 = G * m * rinv * rinv2
    ax = -gm3 * dx
    ay = -gm3 * dy
    az = -gm3 * dz
    ph = -G * m * rinv
    if quadrupole:
        t = (p0 + p1 + p2) / 3.0
        q0, q1, q2 = p0 - t, p1 - t, p2 - t
        qx = q0 * dx + q3 * dy + q4 * dz
        qy = q3 * dx + q1 * dy + q5 * dz
        qz = q4 * dx + q5 * dy + q2 * dz
        dqd = dx * qx + dy * qy + dz * qz
        r5 = rinv2 * rinv2 * rinv
        c7 = 2.5 * (dqd - t * eps2) * r5 * rinv2
        ax += G * (qx * r5 - c7 * dx)
        ay += G * (qy * r5 - c7 * dy)
        az += G * (qz * r5 - c7 * dz)
        ph -= 0.5 * G * (dqd - t * eps2) * r5
    return ax, ay, az, ph
