"""The background grid shared by every neighbour strategy.

Cells are cubes of side ``cell`` (the kernel support plus an optional skin).
Cells are numbered linearly, ``cx + nx * (cy + ny * cz)``, and ranked once in
Morton order: particles sorted by the rank of their cell lie in Z-order, and the
per-cell tables (``start``/``count`` or ``head``) are indexed by rank.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .morton import morton_rank_table

STRATEGIES = ("linked_list", "zsort", "brute")
MAX_CELLS = 2**31 - 1


@dataclass
class Grid:
    """Cell grid over the domain box ``[lo, hi)`` [m] with cubic cells of side ``cell`` [m]."""

    dim: int
    lo: tuple[float, ...]
    hi: tuple[float, ...]
    cell: float
    dims: tuple[int, int, int] = field(init=False)
    rank: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        if self.cell <= 0 or not math.isfinite(self.cell):
            raise ValueError(f"grid cell size must be positive and finite, got {self.cell}")
        n = [max(1, math.ceil((h - l) / self.cell)) for l, h in zip(self.lo, self.hi, strict=True)]
        if self.dim == 2:
            n.append(1)
        total = n[0] * n[1] * n[2]
        if total > MAX_CELLS:
            raise ValueError(
                f"the domain needs {total} grid cells (over {MAX_CELLS}); shrink the domain box "
                "or increase dx"
            )
        self.dims = (n[0], n[1], n[2])
        self.rank = morton_rank_table(self.dims[: self.dim])

    @property
    def ncells(self) -> int:
        """Number of cells."""
        return self.dims[0] * self.dims[1] * self.dims[2]

    def float_params(self, dtype) -> np.ndarray:
        """[ox, oy, oz, 1/cell] in ``dtype``."""
        lo = list(self.lo) + [0.0] * (3 - self.dim)
        return np.array([lo[0], lo[1], lo[2], 1.0 / self.cell], dtype=dtype)

    def int_params(self) -> np.ndarray:
        """[nx, ny, nz] as int32."""
        return np.array(self.dims, dtype=np.int32)

    def cell_of(self, pos: np.ndarray) -> np.ndarray:
        """Linear cell index of each position (``pos`` shape (dim, n)), host-side, clamped."""
        c = np.floor((pos - np.asarray(self.lo)[:, None]) / self.cell).astype(np.int64)
        for a in range(self.dim):
            np.clip(c[a], 0, self.dims[a] - 1, out=c[a])
        lin = c[0] + self.dims[0] * c[1]
        if self.dim == 3:
            lin = lin + self.dims[0] * self.dims[1] * c[2]
        return lin
