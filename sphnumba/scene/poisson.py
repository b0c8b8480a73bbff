"""Greedy Poisson-disk acceptance and nearest-point queries on point sets (set-up code,
numba, serial).

Cell lists live in an open-addressing hash of the occupied cells (cubes of side
``cell``), so memory follows the points, not their bounding box. A cell key packs the
cell's three coordinates, counted from a corner ``lo`` padded by two cells, in
``BITS`` bits each.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

BITS = 21  # bits per axis in a cell key
EMPTY = -1


@njit(cache=False)
def neighbour_cell_key(cx, cy, cz, k):
    """Key of the k-th (0 .. 26) cell around (cx, cy, cz); k = 0 is the cell itself."""
    ox = (k + 1) % 3 - 1
    oy = ((k // 3) + 1) % 3 - 1
    oz = ((k // 9) + 1) % 3 - 1
    return (cx + ox) | ((cy + oy) << BITS) | ((cz + oz) << (2 * BITS))


@njit(cache=False)
def slot(keys, key):
    """Slot of ``key`` in the open-addressing table ``keys``, or the empty slot where it
    belongs."""
    mask = keys.size - 1
    h = key * 2654435761
    h ^= h >> 29
    s = h & mask
    while keys[s] != EMPTY and keys[s] != key:
        s = (s + 1) & mask
    return s


def table_size(n: int) -> int:
    """Hash table size (a power of two) for up to ``n`` occupied cells: at most half full."""
    return 1 << max(4, int(math.ceil(math.log2(2 * n + 2))))


# -- greedy Poisson-disk acceptance ----------------------------------------------------
@njit(cache=False)
def _conflict(x, y, z, cx, cy, cz, kept_pos, r2, keys, head, nxt):
    """Whether a kept point lies within sqrt(r2) of (x, y, z) in cell (cx, cy, cz); the
    point's own cell is searched first, where a conflict is likeliest."""
    for k in range(27):
        s = slot(keys, neighbour_cell_key(cx, cy, cz, k))
        if keys[s] == EMPTY:
            continue
        j = head[s]
        while j >= 0:
            dx = x - kept_pos[j, 0]
            dy = y - kept_pos[j, 1]
            dz = z - kept_pos[j, 2]
            if dx * dx + dy * dy + dz * dz < r2:
                return True
            j = nxt[j]
    return False


@njit(cache=False)
def _greedy_accept(pts, order, forced, radius, lo, keys, head, kept_pos, nxt):
    """Visit ``pts[order[k]]`` for k = 0, 1, ...; keep each that lies at least ``radius``
    from every point kept before it (all of ``forced`` are kept first, unconditionally).
    ``keys``/``head`` are an empty cell table (cells of side ``radius``); ``kept_pos`` and
    ``nxt`` have room for every kept point. Returns (kept mask over pts, number kept), or
    (mask, -1) when the table ran full."""
    kept = np.zeros(pts.shape[0], np.bool_)
    inv_cell = 1.0 / radius
    r2 = radius * radius
    n_kept = 0
    n_used = 0
    limit = (keys.size * 7) // 10
    nf = forced.shape[0]
    for k in range(nf + order.shape[0]):
        is_forced = k < nf
        x = forced[k, 0] if is_forced else pts[order[k - nf], 0]
        y = forced[k, 1] if is_forced else pts[order[k - nf], 1]
        z = forced[k, 2] if is_forced else pts[order[k - nf], 2]
        cx = int(math.floor((x - lo[0]) * inv_cell))
        cy = int(math.floor((y - lo[1]) * inv_cell))
        cz = int(math.floor((z - lo[2]) * inv_cell))
        if not is_forced and _conflict(x, y, z, cx, cy, cz, kept_pos, r2, keys, head, nxt):
            continue
        if not is_forced:
            kept[order[k - nf]] = True
        key = cx | (cy << BITS) | (cz << (2 * BITS))
        s = slot(keys, key)
        if n_kept >= kept_pos.shape[0]:
            return kept, -1
        if keys[s] == EMPTY:
            if n_used >= limit:
                return kept, -1
            keys[s] = key
            head[s] = -1
            n_used += 1
        kept_pos[n_kept, 0] = x
        kept_pos[n_kept, 1] = y
        kept_pos[n_kept, 2] = z
        nxt[n_kept] = head[s]
        head[s] = n_kept
        n_kept += 1
    return kept, n_kept


def poisson_disk(pts: np.ndarray, radius: float, order: np.ndarray | None = None,
                 forced: np.ndarray | None = None, max_kept: int | None = None,
                 box: tuple[np.ndarray, np.ndarray] | None = None) -> np.ndarray:
    """Mask of the points kept by greedy Poisson-disk acceptance (see ``_greedy_accept``).

    pts: (n, 3) [m]; radius: smallest distance between kept points [m]; order: the order
    in which the points are visited (default: as given); forced: (k, 3) points kept before
    all others whatever their distances (not part of the mask); max_kept: an upper bound
    on the number kept (sizes the cell table; default n); box: (lo, hi) corners [m] of a
    box holding every point (default: found from the points).
    """
    pts = np.ascontiguousarray(pts, dtype=np.float64)
    forced = np.zeros((0, 3)) if forced is None else np.ascontiguousarray(forced, np.float64)
    order = (np.arange(pts.shape[0]) if order is None else np.asarray(order)).astype(np.int64)
    if pts.shape[0] == 0:
        return np.zeros(0, bool)
    if box is None:
        lo = _padded_lo(np.concatenate([pts, forced]) if len(forced) else pts, radius)
    else:
        lo = _padded_lo(np.stack(box), radius)
    total = len(forced) + pts.shape[0]
    cap = min(total, len(forced) + (pts.shape[0] if max_kept is None else max_kept))
    while True:
        size = table_size(cap)
        keys = np.full(size, EMPTY, np.int64)
        head = np.full(size, -1, np.int64)
        kept_pos = np.empty((cap, 3))
        nxt = np.empty(cap, np.int64)
        kept, n = _greedy_accept(pts, order, forced, float(radius), lo, keys, head, kept_pos,
                                 nxt)
        if n >= 0:
            return kept
        # cap = total always succeeds: nothing more can be kept, and the table stays
        # under half full
        cap = min(total, 2 * cap)


@njit(cache=False)
def _nearest(query, pts, cell, lo, keys, head, nxt):
    """Distance from each query point to the nearest of ``pts`` within ``cell`` (inf if
    none); ``keys``/``head``/``nxt`` hold the cell lists of ``pts``."""
    out = np.full(query.shape[0], np.inf)
    inv_cell = 1.0 / cell
    c2 = cell * cell
    for i in range(query.shape[0]):
        x, y, z = query[i, 0], query[i, 1], query[i, 2]
        cx = int(math.floor((x - lo[0]) * inv_cell))
        cy = int(math.floor((y - lo[1]) * inv_cell))
        cz = int(math.floor((z - lo[2]) * inv_cell))
        best = c2
        for k in range(27):
            s = slot(keys, neighbour_cell_key(cx, cy, cz, k))
            if keys[s] == EMPTY:
                continue
            j = head[s]
            while j >= 0:
                dx = x - pts[j, 0]
                dy = y - pts[j, 1]
                dz = z - pts[j, 2]
                d2 = dx * dx + dy * dy + dz * dz
                if d2 < best:
                    best = d2
                j = nxt[j]
        if best < c2:
            out[i] = math.sqrt(best)
    return out


@njit(cache=False)
def _insert_all(pts, cell, lo, keys, head, nxt):
    inv_cell = 1.0 / cell
    for i in range(pts.shape[0]):
        cx = int(math.floor((pts[i, 0] - lo[0]) * inv_cell))
        cy = int(math.floor((pts[i, 1] - lo[1]) * inv_cell))
        cz = int(math.floor((pts[i, 2] - lo[2]) * inv_cell))
        key = cx | (cy << BITS) | (cz << (2 * BITS))
        s = slot(keys, key)
        if keys[s] == EMPTY:
            keys[s] = key
            head[s] = -1
        nxt[i] = head[s]
        head[s] = i


def as3(a: np.ndarray) -> np.ndarray:
    """Rows of 2 or 3 coordinates as a contiguous float64 (n, 3) array (z = 0 added)."""
    a = np.asarray(a, dtype=np.float64)
    if a.shape[1] < 3:
        a = np.hstack([a, np.zeros((a.shape[0], 3 - a.shape[1]))])
    return np.ascontiguousarray(a)


def _padded_lo(pts: np.ndarray, cell: float) -> np.ndarray:
    lo = pts.min(axis=0) - 2 * cell
    extent = (pts.max(axis=0) + 2 * cell - lo) / cell
    if extent.max() >= 2 ** (BITS - 1):
        raise ValueError(f"the points span {extent.max():.3g} cells of {cell:g} m along one "
                         f"axis (at most {2 ** (BITS - 1)}); use a larger spacing")
    return lo


def cell_lists(pts: np.ndarray, cell: float, lo: np.ndarray | None = None):
    """Cell lists of ``pts`` (n, 3) [m] in cubes of side ``cell`` [m]: (lo, keys, head,
    nxt), the cell of key keys[s] holding head[s], nxt[head[s]], ... until -1."""
    lo = _padded_lo(pts, cell) if lo is None else lo
    size = table_size(pts.shape[0])
    keys = np.full(size, EMPTY, np.int64)
    head = np.full(size, -1, np.int64)
    nxt = np.full(pts.shape[0], -1, np.int64)
    _insert_all(pts, float(cell), lo, keys, head, nxt)
    return lo, keys, head, nxt


def nearest_distance(query: np.ndarray, pts: np.ndarray, cutoff: float) -> np.ndarray:
    """Distance [m] from each query point (rows, 2 or 3 columns) to the nearest of ``pts``
    (rows), or inf where none lies within ``cutoff`` [m]."""
    query, pts = as3(query), as3(pts)
    if pts.shape[0] == 0 or query.shape[0] == 0:
        return np.full(query.shape[0], np.inf)
    lo = _padded_lo(np.concatenate([query, pts]), cutoff)
    lo, keys, head, nxt = cell_lists(pts, cutoff, lo)
    return _nearest(query, pts, float(cutoff), lo, keys, head, nxt)


@njit(cache=False)
def _tile_order(pts, perm, lo, inv_tile, dims):
    """``perm`` reordered tile by tile (a counting sort on the tile of each point, stable,
    so the order within a tile stays that of ``perm``)."""
    n = perm.shape[0]
    tile = np.empty(n, np.int64)
    counts = np.zeros(dims[0] * dims[1] * dims[2] + 1, np.int64)
    for k in range(n):
        i = perm[k]
        tx = min(int((pts[i, 0] - lo[0]) * inv_tile), dims[0] - 1)
        ty = min(int((pts[i, 1] - lo[1]) * inv_tile), dims[1] - 1)
        tz = min(int((pts[i, 2] - lo[2]) * inv_tile), dims[2] - 1)
        t = tx + dims[0] * (ty + dims[1] * tz)
        tile[k] = t
        counts[t + 1] += 1
    for t in range(1, counts.shape[0]):
        counts[t] += counts[t - 1]
    out = np.empty(n, np.int64)
    for k in range(n):
        t = tile[k]
        out[counts[t]] = perm[k]
        counts[t] += 1
    return out


def local_random_order(pts: np.ndarray, tile: float, rng: np.random.Generator,
                       box: tuple[np.ndarray, np.ndarray] | None = None) -> np.ndarray:
    """A visiting order that is random within cubes of side ``tile`` [m], the cubes taken
    one after another: as random as a global shuffle for the acceptance test (each point
    only sees its neighbours), but with the memory locality of a sweep. box: (lo, hi) [m]
    holding the points (default: found from them)."""
    if len(pts) == 0:
        return np.zeros(0, np.int64)
    lo, hi = (pts.min(axis=0), pts.max(axis=0)) if box is None else box
    ext = hi - lo
    dims = np.maximum(1, np.ceil(ext / tile)).astype(np.int64)
    while int(np.prod(dims)) > 4 * len(pts) + 1000:
        tile *= 2.0
        dims = np.maximum(1, np.ceil(ext / tile)).astype(np.int64)
    return _tile_order(pts, rng.permutation(len(pts)).astype(np.int64), lo, 1.0 / tile, dims)


