"""The parts of the density loop (parsph.physics.density), each compiled once
whatever optional outputs a scene asks for: the kernel sums on unit-stride rows, the
velocity divergence, curl and corrected gradient, the grad-h softening sum, and the
matrix-corrected gradient itself."""
from __future__ import annotations

import math

from numba import njit

from parsph.kernels import CUBIC, GAUSS_CUT, cubic_w_dwdh, kernel_dw, kernel_dwdh, kernel_w
from parsph.physics.gravity_laws import softened
from parsph.tree.octree import min_image, pair_offset


@njit(cache=True, inline="always")
def corrected_gradient(b, m, dim, rho, inv, out):
    """out = b m^-1 on the first ``dim`` axes: the gradient that is exact for a linear
    field. m is close to -rho * identity; where it is nearly singular (too few or
    coplanar neighbours) out falls back to the plain SPH gradient -b / rho.
    inv: 3x3 scratch."""
    out[:, :] = 0.0
    if dim == 1:
        det = m[0, 0]
    elif dim == 2:
        det = m[0, 0] * m[1, 1] - m[0, 1] * m[1, 0]
    else:
        det = (m[0, 0] * (m[1, 1] * m[2, 2] - m[1, 2] * m[2, 1])
               - m[0, 1] * (m[1, 0] * m[2, 2] - m[1, 2] * m[2, 0])
               + m[0, 2] * (m[1, 0] * m[2, 1] - m[1, 1] * m[2, 0]))
    if not abs(det) > 1e-3 * rho ** dim:
        for a in range(dim):
            for c in range(dim):
                out[a, c] = -b[a, c] / rho
        return
    if dim == 1:
        inv[0, 0] = 1.0 / det
    elif dim == 2:
        inv[0, 0], inv[0, 1] = m[1, 1] / det, -m[0, 1] / det
        inv[1, 0], inv[1, 1] = -m[1, 0] / det, m[0, 0] / det
    else:
        for a in range(3):
            a1, a2 = (a + 1) % 3, (a + 2) % 3
            for c in range(3):
                c1, c2 = (c + 1) % 3, (c + 2) % 3
                inv[c, a] = (m[a1, c1] * m[a2, c2] - m[a1, c2] * m[a2, c1]) / det
    for a in range(dim):
        for c in range(dim):
            acc = 0.0
            for d in range(dim):
                acc += b[a, d] * inv[d, c]
            out[a, c] = acc


@njit(cache=True, inline="always", error_model="numpy")
def kernel_terms(pos, i, h_i, nx, ny, nz, nh, nm, nk, period, dim, norm, kernel, gradh, w, wh):
    """(sum_j m_j W(r_ij, h), and with grad-h sum_j m_j dW/dh(r_ij, h)) over the
    neighbours at nx, ny, nz (their h and m in nh, nm), h = h_ij or (grad-h) h_i: the
    operations of the pair loop (the same bits) on unit-stride rows, one loop per case
    without branches, so that they run in vector lanes (w, wh: scratch of nk); then
    summed in list order, the canonical sums."""
    x0, x1, x2 = pos[i, 0], pos[i, 1], pos[i, 2]
    p0, p1, p2 = period[0], period[1], period[2]
    if kernel == CUBIC and not gradh:
        for k in range(nk):
            r = math.sqrt(_dist2(x0 - nx[k], x1 - ny[k], x2 - nz[k], p0, p1, p2))
            w[k] = nm[k] * cubic_w_dwdh(r, 0.5 * (h_i + nh[k]), dim, norm)[0]
    elif kernel == CUBIC:
        for k in range(nk):
            r = math.sqrt(_dist2(x0 - nx[k], x1 - ny[k], x2 - nz[k], p0, p1, p2))
            wk, whk = cubic_w_dwdh(r, h_i, dim, norm)
            w[k] = nm[k] * wk
            wh[k] = nm[k] * whk
    else:
        for k in range(nk):
            r = math.sqrt(_dist2(x0 - nx[k], x1 - ny[k], x2 - nz[k], p0, p1, p2))
            hk = h_i if gradh else 0.5 * (h_i + nh[k])
            w[k] = nm[k] * kernel_w(r, hk, dim, norm, kernel)
            if gradh:
                wh[k] = nm[k] * kernel_dwdh(r, hk, dim, norm, kernel)
    s = 0.0
    for k in range(nk):
        s += w[k]
    dsh = 0.0
    if gradh:
        for k in range(nk):
            dsh += wh[k]
    return s, dsh


@njit(cache=True, inline="always")
def _dist2(dx, dy, dz, p0, p1, p2) -> float:
    """The squared minimum-image length of (dx, dy, dz): pair_offset's operations."""
    dx = min_image(dx, p0)
    dy = min_image(dy, p1)
    dz = min_image(dz, p2)
    return dx * dx + dy * dy + dz * dz


@njit(cache=True, error_model="numpy")
def zeta_sum(n0, n1, idx, i, pos, mass, h, period, kernel, soft, gscale) -> float:
    """-sum_j m_j dphi/dh_ij over the list idx[n0:n1] of particle i (grad-h gravity):
    the potential has no self term, and beyond the softening dphi/dh = 0."""
    sreach = 2.0 if kernel == CUBIC else GAUSS_CUT  # the softening's reach in h_ij
    zs = 0.0
    for n in range(n0, n1):
        j = idx[n]
        dx, dy, dz = pair_offset(pos, i, j, period)
        r = math.sqrt(dx * dx + dy * dy + dz * dz)
        hij = 0.5 * (h[i] + h[j])
        if j != i and r < sreach * hij:
            # dphi/dh = -(phi + r dphi/dr) / h for any law phi = g(r/h) / h
            fr, ph = softened(r, gscale * hij, soft, 0.0)
            zs += mass[j] * (ph + r * r * fr) / hij
    return zs


@njit(cache=True, error_model="numpy")
def velocity_terms(n0, n1, idx, i, pos, vel, mass, h, period, dim, norm, kernel, gradh,
                    gradient, b, m):
    """-sum m_j (v_i - v_j) . grad W and the three components of sum m_j (v_i - v_j) x
    grad W over the list idx[n0:n1] of particle i (h_ij, or with grad-h h_i); with
    ``gradient``, b and m get the sums of the corrected velocity gradient."""
    dv = 0.0
    cx = 0.0
    cy = 0.0
    cz = 0.0
    if gradient:
        b[:, :] = 0.0
        m[:, :] = 0.0
    for n in range(n0, n1):
        j = idx[n]
        dx, dy, dz = pair_offset(pos, i, j, period)
        r = math.sqrt(dx * dx + dy * dy + dz * dz)
        hk = h[i] if gradh else 0.5 * (h[i] + h[j])
        if r > 0.0:
            g = mass[j] * kernel_dw(r, hk, dim, norm, kernel) / r
            vx = vel[i, 0] - vel[j, 0]
            vy = vel[i, 1] - vel[j, 1]
            vz = vel[i, 2] - vel[j, 2]
            dv -= g * (vx * dx + vy * dy + vz * dz)
            cx += g * (vy * dz - vz * dy)
            cy += g * (vz * dx - vx * dz)
            cz += g * (vx * dy - vy * dx)
            if gradient:
                # b = sum g v_ij (x) x_ij, m = sum g x_ij (x) x_ij: the signs of
                # B and M above cancel in B M^-1
                d = (dx, dy, dz)
                v = (vx, vy, vz)
                for a in range(3):
                    for c in range(3):
                        b[a, c] += g * v[a] * d[c]
                        m[a, c] += g * d[a] * d[c]
    return dv, cx, cy, cz
