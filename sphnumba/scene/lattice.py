"""Regular particle lattices (host-side numpy)."""

from __future__ import annotations

import numpy as np


def lattice_points(lo, hi, dx: float) -> np.ndarray:
    """Cell-centred lattice of spacing ``dx`` filling the box [lo, hi): points lo + dx (k + 1/2).

    Returns shape (dim, n). A side not a multiple of dx keeps the whole cells only.
    """
    lo = np.asarray(lo, dtype=np.float64)
    hi = np.asarray(hi, dtype=np.float64)
    counts = np.floor((hi - lo) / dx + 1e-9).astype(np.int64)
    counts = np.maximum(counts, 0)
    axes = [lo[a] + dx * (np.arange(counts[a]) + 0.5) for a in range(lo.size)]
    grids = np.meshgrid(*axes, indexing="ij")
    return np.stack([g.ravel() for g in grids])


def shell_points(inner_lo, inner_hi, dx: float, layers: int, closed: np.ndarray) -> np.ndarray:
    """Lattice points of a wall ``layers`` deep around the box [inner_lo, inner_hi].

    ``closed`` has shape (dim, 2): whether the low/high side of each axis has a wall.
    Along each axis the wall rows sit at dx/2, 3dx/2, ... outside the face, so a fluid
    lattice filling the box lies dx/2 inside every wall it touches.
    """
    inner_lo = np.asarray(inner_lo, dtype=np.float64)
    inner_hi = np.asarray(inner_hi, dtype=np.float64)
    coords, interior = [], []
    for a in range(inner_lo.size):
        n_in = max(int(np.floor((inner_hi[a] - inner_lo[a]) / dx + 1e-9)), 0)
        inner = inner_lo[a] + dx * (np.arange(n_in) + 0.5)
        low = inner_lo[a] - dx * (np.arange(layers)[::-1] + 0.5) if closed[a, 0] else []
        high = inner_hi[a] + dx * (np.arange(layers) + 0.5) if closed[a, 1] else []
        coords.append(np.concatenate([low, inner, high]))
        interior.append(np.concatenate([np.zeros(len(low), bool), np.ones(n_in, bool),
                                        np.zeros(len(high), bool)]))
    grids = np.meshgrid(*coords, indexing="ij")
    inside = np.ones(grids[0].shape, dtype=bool)
    for m in np.meshgrid(*interior, indexing="ij"):
        inside &= m
    pts = np.stack([g.ravel() for g in grids])
    return pts[:, ~inside.ravel()]
