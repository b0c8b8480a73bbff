"""Morton (Z-order) codes of integer cell coordinates, on the host (numpy).

Codes are 64-bit: 21 bits per axis in 3D, 32 in 2D. The project never indexes a
table by Morton code; it ranks the grid's cells in Morton order once, so any
grid up to 2^21 cells per axis is handled without wrap-around.
"""

from __future__ import annotations

import numpy as np

MAX_BITS = {2: 32, 3: 21}


def _spread3(v: np.ndarray) -> np.ndarray:
    v = v.astype(np.uint64) & np.uint64(0x1FFFFF)
    v = (v | (v << np.uint64(32))) & np.uint64(0x1F00000000FFFF)
    v = (v | (v << np.uint64(16))) & np.uint64(0x1F0000FF0000FF)
    v = (v | (v << np.uint64(8))) & np.uint64(0x100F00F00F00F00F)
    v = (v | (v << np.uint64(4))) & np.uint64(0x10C30C30C30C30C3)
    v = (v | (v << np.uint64(2))) & np.uint64(0x1249249249249249)
    return v


def _spread2(v: np.ndarray) -> np.ndarray:
    v = v.astype(np.uint64) & np.uint64(0xFFFFFFFF)
    v = (v | (v << np.uint64(16))) & np.uint64(0x0000FFFF0000FFFF)
    v = (v | (v << np.uint64(8))) & np.uint64(0x00FF00FF00FF00FF)
    v = (v | (v << np.uint64(4))) & np.uint64(0x0F0F0F0F0F0F0F0F)
    v = (v | (v << np.uint64(2))) & np.uint64(0x3333333333333333)
    v = (v | (v << np.uint64(1))) & np.uint64(0x5555555555555555)
    return v


def morton_encode(cx: np.ndarray, cy: np.ndarray, cz: np.ndarray | None = None) -> np.ndarray:
    """Interleave the bits of cell coordinates into Morton codes (uint64)."""
    dim = 2 if cz is None else 3
    for c in (cx, cy) if cz is None else (cx, cy, cz):
        if np.any(np.asarray(c) < 0) or np.any(np.asarray(c) >= 2 ** MAX_BITS[dim]):
            raise ValueError(f"cell coordinate outside the {MAX_BITS[dim]}-bit Morton range")
    if cz is None:
        return _spread2(np.asarray(cx)) | (_spread2(np.asarray(cy)) << np.uint64(1))
    return (
        _spread3(np.asarray(cx))
        | (_spread3(np.asarray(cy)) << np.uint64(1))
        | (_spread3(np.asarray(cz)) << np.uint64(2))
    )


def morton_rank_table(dims: tuple[int, ...]) -> np.ndarray:
    """rank[linear cell] = position of that cell in Morton order (int32, a permutation).

    Linear cell index is ``cx + nx * (cy + ny * cz)``.
    """
    axes = [np.arange(n, dtype=np.int64) for n in dims]
    grids = np.meshgrid(*axes, indexing="ij")
    # linear index order: x fastest
    flat = [g.transpose().ravel() for g in grids]
    codes = morton_encode(*flat)
    order = np.argsort(codes, kind="stable")
    rank = np.empty(order.size, dtype=np.int32)
    rank[order] = np.arange(order.size, dtype=np.int32)
    return rank
