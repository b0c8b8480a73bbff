"""Solid boxes standing in the flow, made of wall particles like the walls of a tank.

A ``BoxObstacle`` is the box [lo, hi] [m] filled with wall particles on its own
lattice: along each axis n = max(1, round(L / dx)) rows spaced s = L / n, at
lo + s (k + 1/2) (dx <= s <= 1.5 dx for a box dx to 1.5 dx thick, |s - dx| <= dx/3 for a
thicker one). So the first row lies s/2 behind every face, as a tank wall's first row
lies dx/2 behind its inner face, and the fluid rests about dx/2 in front of the face,
as at a tank wall; each particle stands for the volume s_x s_y (s_z) of its lattice
cell. Only the rows within ``layers`` rows of a face are kept (enough to fill the kernel
support); a box thinner than that is solid through. The particles are static and
one-way coupled, as all wall particles.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class BoxObstacle:
    """A solid box of wall particles, faces [lo, hi] [m] (see the module docstring).

    layers: rows kept behind each face (default: enough to fill the kernel support,
    as for a tank's walls).
    """

    lo: tuple[float, ...]
    hi: tuple[float, ...]
    layers: int | None = None


def obstacle_spacing(lo, hi, dx: float) -> tuple[np.ndarray, np.ndarray]:
    """Rows per axis, max(1, round(L / dx)), and the spacing L / rows [m] of the box
    [lo, hi] at particle spacing ``dx`` [m]."""
    length = np.asarray(hi, dtype=np.float64) - np.asarray(lo, dtype=np.float64)
    rows = np.maximum(np.rint(length / dx), 1).astype(np.int64)
    return rows, length / rows


def obstacle_points(lo, hi, dx: float, layers: int) -> tuple[np.ndarray, np.ndarray]:
    """Wall particles of the box [lo, hi]: positions (dim, n) [m] and volumes (n,) [m^d].

    The rows of the box's own lattice (``obstacle_spacing``) within ``layers`` rows of a
    face are kept: a particle is kept when, along some axis, fewer than ``layers`` rows
    separate it from a face.
    """
    lo = np.asarray(lo, dtype=np.float64)
    rows, step = obstacle_spacing(lo, hi, dx)
    index = np.meshgrid(*[np.arange(n) for n in rows], indexing="ij")
    index = np.stack([k.ravel() for k in index])
    from_face = np.minimum(index, rows[:, None] - 1 - index)
    keep = np.any(from_face < layers, axis=0)
    pos = lo[:, None] + step[:, None] * (index[:, keep] + 0.5)
    vol = np.full(pos.shape[1], float(np.prod(step)))
    return pos, vol
