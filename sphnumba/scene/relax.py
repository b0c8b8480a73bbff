"""Lloyd relaxation of surface samples on a triangle mesh (set-up code, numba).

Each iteration gives every dense candidate point of the surface to its nearest sample
and moves each free sample to the centroid of its candidates (a discrete centroidal
Voronoi step), then back onto the mesh by walking from the sample's triangle to the one
the centroid lies over. The samples spread into a near-hexagonal arrangement.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .poisson import EMPTY, cell_lists, neighbour_cell_key, slot

WALK_STEPS = 64  # triangles a sample may cross in one move


@njit(cache=False)
def _barycentric(px, py, pz, t, points, tris):
    """Barycentric weights of (px, py, pz) projected onto the plane of triangle t."""
    a, b, c = tris[t, 0], tris[t, 1], tris[t, 2]
    ax, ay, az = points[a, 0], points[a, 1], points[a, 2]
    v0x, v0y, v0z = points[b, 0] - ax, points[b, 1] - ay, points[b, 2] - az
    v1x, v1y, v1z = points[c, 0] - ax, points[c, 1] - ay, points[c, 2] - az
    v2x, v2y, v2z = px - ax, py - ay, pz - az
    d00 = v0x * v0x + v0y * v0y + v0z * v0z
    d01 = v0x * v1x + v0y * v1y + v0z * v1z
    d11 = v1x * v1x + v1y * v1y + v1z * v1z
    d20 = v2x * v0x + v2y * v0y + v2z * v0z
    d21 = v2x * v1x + v2y * v1y + v2z * v1z
    den = d00 * d11 - d01 * d01
    wb = (d11 * d20 - d01 * d21) / den
    wc = (d00 * d21 - d01 * d20) / den
    return 1.0 - wb - wc, wb, wc


@njit(cache=False)
def _on_segment(px, py, pz, a, b, points):
    """Closest point to p on the segment between vertices a and b, and its squared
    distance."""
    ax, ay, az = points[a, 0], points[a, 1], points[a, 2]
    ex, ey, ez = points[b, 0] - ax, points[b, 1] - ay, points[b, 2] - az
    L2 = ex * ex + ey * ey + ez * ez
    s = 0.0
    if L2 > 0:
        s = min(1.0, max(0.0, ((px - ax) * ex + (py - ay) * ey + (pz - az) * ez) / L2))
    qx, qy, qz = ax + s * ex, ay + s * ey, az + s * ez
    return qx, qy, qz, (px - qx) ** 2 + (py - qy) ** 2 + (pz - qz) ** 2


@njit(cache=False)
def _weights_point(wa, wb, wc, t, points, tris):
    a, b, c = tris[t, 0], tris[t, 1], tris[t, 2]
    return (wa * points[a, 0] + wb * points[b, 0] + wc * points[c, 0],
            wa * points[a, 1] + wb * points[b, 1] + wc * points[c, 1],
            wa * points[a, 2] + wb * points[b, 2] + wc * points[c, 2])


@njit(cache=False)
def project(px, py, pz, t, points, tris, nbr):
    """The point of the mesh near p reached by walking from triangle ``t`` across the
    sides whose ``nbr`` (m, 3) entry is a triangle (>= 0): returns (x, y, z, triangle).
    Side s joins corners s and s + 1. A walk that meets a blocked side (a feature edge or
    the rim) or turns back stops at the current triangle's closest point."""
    prev = -1
    for _ in range(WALK_STEPS):
        wa, wb, wc = _barycentric(px, py, pz, t, points, tris)
        m = min(wa, min(wb, wc))
        if m >= 0:
            x, y, z = _weights_point(wa, wb, wc, t, points, tris)
            return x, y, z, t
        k = 0 if wa == m else (1 if wb == m else 2)
        nb = nbr[t, (k + 1) % 3]  # the side opposite corner k
        if nb < 0 or nb == prev:
            break
        prev = t
        t = nb
    a, b, c = tris[t, 0], tris[t, 1], tris[t, 2]
    bx, by, bz, d = _on_segment(px, py, pz, a, b, points)
    qx, qy, qz, dq = _on_segment(px, py, pz, b, c, points)
    if dq < d:
        bx, by, bz, d = qx, qy, qz, dq
    qx, qy, qz, dq = _on_segment(px, py, pz, c, a, points)
    if dq < d:
        bx, by, bz, d = qx, qy, qz, dq
    return bx, by, bz, t


@njit(cache=False)
def _nearest_in_cells(cand, pos, cell, lo, keys, head, nxt, owner):
    """owner[c] = index of the sample nearest to candidate c within ``cell``, or -1."""
    inv = 1.0 / cell
    for c in range(cand.shape[0]):
        x, y, z = cand[c, 0], cand[c, 1], cand[c, 2]
        cx = int(math.floor((x - lo[0]) * inv))
        cy = int(math.floor((y - lo[1]) * inv))
        cz = int(math.floor((z - lo[2]) * inv))
        best = cell * cell
        who = -1
        for k in range(27):
            s = slot(keys, neighbour_cell_key(cx, cy, cz, k))
            if keys[s] == EMPTY:
                continue
            j = head[s]
            while j >= 0:
                d2 = (x - pos[j, 0]) ** 2 + (y - pos[j, 1]) ** 2 + (z - pos[j, 2]) ** 2
                if d2 < best:
                    best = d2
                    who = j
                j = nxt[j]
        owner[c] = who


@njit(cache=False)
def _neighbour_lists(pos, cell, lo, keys, head, nxt):
    """CSR lists (start, index) of the samples within ``cell`` of each sample, itself
    included."""
    n = pos.shape[0]
    inv = 1.0 / cell
    c2 = cell * cell
    start = np.zeros(n + 1, np.int64)
    for sweep in range(2):
        if sweep == 1:
            for i in range(n):
                start[i + 1] += start[i]
            index = np.empty(start[n], np.int64)
            fill = start[:-1].copy()
        for i in range(n):
            x, y, z = pos[i, 0], pos[i, 1], pos[i, 2]
            cx = int(math.floor((x - lo[0]) * inv))
            cy = int(math.floor((y - lo[1]) * inv))
            cz = int(math.floor((z - lo[2]) * inv))
            for k in range(27):
                s = slot(keys, neighbour_cell_key(cx, cy, cz, k))
                if keys[s] == EMPTY:
                    continue
                j = head[s]
                while j >= 0:
                    if (x - pos[j, 0]) ** 2 + (y - pos[j, 1]) ** 2 + (z - pos[j, 2]) ** 2 < c2:
                        if sweep == 0:
                            start[i + 1] += 1
                        else:
                            index[fill[i]] = j
                            fill[i] += 1
                    j = nxt[j]
    return start, index


@njit(cache=False)
def _lloyd_step(cand, owner, pos, tri, moving, start, index, points, tris, nbr):
    """Give each candidate to the nearest of its previous owner's neighbours, then move
    every free sample to the centroid of its candidates, projected onto the mesh."""
    n = pos.shape[0]
    sums = np.zeros((n, 3))
    counts = np.zeros(n, np.int64)
    for c in range(cand.shape[0]):
        o = owner[c]
        if o < 0:
            continue
        x, y, z = cand[c, 0], cand[c, 1], cand[c, 2]
        best = np.inf
        for k in range(start[o], start[o + 1]):
            j = index[k]
            d2 = (x - pos[j, 0]) ** 2 + (y - pos[j, 1]) ** 2 + (z - pos[j, 2]) ** 2
            if d2 < best:
                best = d2
                owner[c] = j
        o = owner[c]
        sums[o, 0] += x
        sums[o, 1] += y
        sums[o, 2] += z
        counts[o] += 1
    for i in range(n):
        if moving[i] and counts[i] > 0:
            inv = 1.0 / counts[i]
            x, y, z, t = project(sums[i, 0] * inv, sums[i, 1] * inv, sums[i, 2] * inv, tri[i],
                                 points, tris, nbr)
            pos[i, 0] = x
            pos[i, 1] = y
            pos[i, 2] = z
            tri[i] = t


def lloyd(pos: np.ndarray, tri: np.ndarray, moving: np.ndarray, cand: np.ndarray,
          points: np.ndarray, tris: np.ndarray, nbr: np.ndarray, reach: float,
          iterations: int) -> tuple[np.ndarray, np.ndarray]:
    """Lloyd iterations (see the module docstring) of the ``moving`` samples (pos (n, 3)
    [m] on triangles ``tri``) over the candidate points ``cand`` (k, 3) [m], each given
    to its nearest sample within ``reach`` [m] (a candidate farther from every sample is
    ignored). Returns the new (pos, tri)."""
    pos = np.ascontiguousarray(pos, dtype=np.float64).copy()
    tri = np.ascontiguousarray(tri, dtype=np.int64).copy()
    moving = np.ascontiguousarray(moving, dtype=np.bool_)
    cand = np.ascontiguousarray(cand, dtype=np.float64)
    owner = np.empty(cand.shape[0], np.int64)
    lo, keys, head, nxt = cell_lists(pos, reach)
    _nearest_in_cells(cand, pos, float(reach), lo, keys, head, nxt, owner)
    for _ in range(iterations):
        # a candidate's nearest sample lies within 2 reach of its previous owner
        lo, keys, head, nxt = cell_lists(pos, 2 * reach, lo)
        start, index = _neighbour_lists(pos, 2 * reach, lo, keys, head, nxt)
        _lloyd_step(cand, owner, pos, tri, moving, start, index, points, tris, nbr)
    return pos, tri
