"""The background grid shared by every neighbour strategy.

Cells are cubes of side ``cell`` (the kernel support plus an optional skin).
Cells are numbered linearly, ``cx + nx * (cy + ny * cz)``, and ranked once in
Morton order: particles sorted by the rank of their cell lie in Z-order, and the
per-cell tables (``start``/``count`` or ``head``) are indexed by rank.

Along a periodic axis the box [lo, hi) is the period and the cells tile it exactly:
the cell side is the smallest one >= the requested ``cell`` that divides every period
into a whole number of cells, at least 3 (so that the 3 cells around a cell along that
axis are distinct and the minimum image is unambiguous).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..loops.traversal import check_periodic
from .morton import morton_rank_table

STRATEGIES = ("linked_list", "zsort", "brute")
MAX_CELLS = 2**31 - 1
AXES = "xyz"
#: periods whose cell counts agree with a common cell side to this relative rounding
#: count as tiled exactly
TILE_RTOL = 1e-9


def periodic_cell(periods: dict[int, float], cell: float) -> float:
    """The smallest cell side >= ``cell`` [m] that tiles every period (axis -> length [m])
    with a whole number of cells, at least 3 per period; ValueError saying what to change
    when there is none."""
    axes = sorted(periods)
    first = periods[axes[0]]
    for a in axes:
        n = math.floor(periods[a] / cell * (1 + TILE_RTOL))
        if n < 3:
            raise ValueError(
                f"periodic axis {AXES[a]}: its period {periods[a]:.6g} m (the domain's hi - lo)"
                f" holds only {n} neighbour cell(s) of at least {cell:.6g} m (kernel support "
                f"2h plus skin); a periodic axis needs 3 for the minimum image: make the "
                f"period at least {3 * cell:.6g} m, or reduce dx, h_factor or the skin")
    counts = np.arange(math.floor(first / cell * (1 + TILE_RTOL)), 2, -1, dtype=np.float64)
    ok = np.ones(counts.size, dtype=bool)
    for a in axes[1:]:
        n = counts * (periods[a] / first)
        ok &= (np.abs(n - np.round(n)) <= TILE_RTOL * n) & (np.round(n) >= 3)
    if not ok.any():
        lengths = " and ".join(f"{AXES[a]}: {periods[a]:.6g} m" for a in axes)
        raise ValueError(
            f"the periods ({lengths}) have no common cell side >= {cell:.6g} m (kernel "
            "support 2h plus skin) that divides each into whole cells; make the periods "
            "whole multiples of one length (e.g. 1 m and 2 m)")
    return first / float(counts[np.argmax(ok)])


@dataclass
class Grid:
    """Cell grid over the domain box ``[lo, hi)`` [m] with cubic cells of side ``cell`` [m].

    periodic: the axes (0 = x) along which [lo, hi) is a period; ``cell`` then grows to
    the smallest side that tiles the periods (see the module docstring).
    """

    dim: int
    lo: tuple[float, ...]
    hi: tuple[float, ...]
    cell: float
    periodic: tuple[int, ...] = ()
    dims: tuple[int, int, int] = field(init=False)
    rank: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        if self.cell <= 0 or not math.isfinite(self.cell):
            raise ValueError(f"grid cell size must be positive and finite, got {self.cell}")
        self.periodic = check_periodic(self.periodic, self.dim)
        if self.periodic:
            self.cell = periodic_cell({a: self.hi[a] - self.lo[a] for a in self.periodic},
                                      self.cell)
        n = [max(1, math.ceil((h - l) / self.cell)) for l, h in zip(self.lo, self.hi, strict=True)]
        for a in self.periodic:
            n[a] = round((self.hi[a] - self.lo[a]) / self.cell)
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
        """[ox, oy, oz, 1/cell] in ``dtype``; a periodic grid appends the periods
        [Lx, Ly, Lz] and their halves (0 along bounded axes), read by the traversal's
        minimum image (``sphnumba.loops.traversal``)."""
        lo = list(self.lo) + [0.0] * (3 - self.dim)
        out = [lo[0], lo[1], lo[2], 1.0 / self.cell]
        if self.periodic:
            period = [self.hi[a] - self.lo[a] if a in self.periodic else 0.0 for a in range(3)]
            out += period + [0.5 * p for p in period]
        return np.array(out, dtype=dtype)

    def int_params(self) -> np.ndarray:
        """[nx, ny, nz] as int32."""
        return np.array(self.dims, dtype=np.int32)

    def cell_of(self, pos: np.ndarray) -> np.ndarray:
        """Linear cell index of each position (``pos`` shape (dim, n)), host-side, clamped
        (wrapped along periodic axes)."""
        c = np.floor((pos - np.asarray(self.lo)[:, None]) / self.cell).astype(np.int64)
        for a in range(self.dim):
            if a in self.periodic:
                np.mod(c[a], self.dims[a], out=c[a])
            else:
                np.clip(c[a], 0, self.dims[a] - 1, out=c[a])
        lin = c[0] + self.dims[0] * c[1]
        if self.dim == 3:
            lin = lin + self.dims[0] * self.dims[1] * c[2]
        return lin
