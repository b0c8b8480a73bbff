"""How a body walks the particles near particle i.

Three kinds share one interface, so every body is written once:

- ``ranges``: particles sorted by cell; cell r holds ``start[r] .. start[r]+count[r]``
  (``ca`` = start, ``cb`` = count); the Z-sort path on both backends.
- ``linked``: ``ca`` = head of each cell's list, ``cb`` = next particle (-1 ends);
  the thesis's pointer method.
- ``brute``: one pseudo-cell holding all particles (``ca = [0]``, ``cb = [n]``).

The loop in a body reads::

    for k in range(ncells):
        r = cell_rank_at(k, cx, cy, cz, gi, rank)
        j, stop = span(ca, cb, r)
        while more(j, stop):
            ...
            j = advance(cb, j)
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cache

from .._jit import physics, typed

KINDS = ("ranges", "linked", "brute")


@physics
def particle_cell(pos, i, gf, gi):
    """Linear index of the grid cell holding particle i (coordinates clamped to the grid)."""
    cx = min(max(int(math.floor((pos[0, i] - gf[0]) * gf[3])), 0), gi[0] - 1)
    cy = min(max(int(math.floor((pos[1, i] - gf[1]) * gf[3])), 0), gi[1] - 1)
    cz = 0
    if pos.shape[0] == 3:
        cz = min(max(int(math.floor((pos[2, i] - gf[2]) * gf[3])), 0), gi[2] - 1)
    return cx + gi[0] * (cy + gi[1] * cz)


@dataclass(frozen=True)
class Traversal:
    """Compiled helpers of one traversal kind in one dimension."""

    kind: str
    dim: int
    ncells: int
    load: object
    cell_of: object
    cell_rank_at: object
    span: object
    more: object
    advance: object

    def unpack(self) -> tuple:
        """(load, cell_of, ncells, cell_rank_at, span, more, advance): numba closures can
        capture functions and numbers but not this object, so factories bind these names."""
        return (self.load, self.cell_of, self.ncells, self.cell_rank_at, self.span, self.more,
                self.advance)


@cache
def make_traversal(kind: str, dim: int, dtype: type) -> Traversal:
    """Build the traversal helpers (``kind`` in ranges | linked | brute, ``dim`` 2 | 3)."""
    if kind not in KINDS:
        raise ValueError(f"unknown traversal {kind!r}; choose one of {KINDS}")
    (zero,) = typed(dtype, 0)
    three_d = dim == 3

    @physics
    def load(pos, i):
        """Position of particle i as (x, y, z); z = 0 in 2D."""
        if three_d:
            return pos[0, i], pos[1, i], pos[2, i]
        return pos[0, i], pos[1, i], zero

    @physics
    def cell_of(x, y, z, gf, gi):
        """Integer cell coordinates of a point, clamped to the grid."""
        cx = min(max(int(math.floor((x - gf[0]) * gf[3])), 0), gi[0] - 1)
        cy = min(max(int(math.floor((y - gf[1]) * gf[3])), 0), gi[1] - 1)
        cz = 0
        if three_d:
            cz = min(max(int(math.floor((z - gf[2]) * gf[3])), 0), gi[2] - 1)
        return cx, cy, cz

    if kind == "brute":
        ncells = 1

        @physics
        def cell_rank_at(k, cx, cy, cz, gi, rank):
            return 0

    else:
        ncells = 27 if three_d else 9

        @physics
        def cell_rank_at(k, cx, cy, cz, gi, rank):
            """Rank of the k-th cell of the 3^d block around (cx, cy, cz); -1 off the grid."""
            x = cx + k % 3 - 1
            y = cy + (k // 3) % 3 - 1
            z = cz
            if three_d:
                z = cz + k // 9 - 1
            if x < 0 or y < 0 or z < 0 or x >= gi[0] or y >= gi[1] or z >= gi[2]:
                return -1
            return rank[x + gi[0] * (y + gi[1] * z)]

    if kind == "linked":

        @physics
        def span(ca, cb, r):
            if r < 0:
                return -1, -1
            return ca[r], -1

        @physics
        def more(j, stop):
            return j >= 0

        @physics
        def advance(cb, j):
            return cb[j]

    else:

        @physics
        def span(ca, cb, r):
            if r < 0:
                return 0, 0
            s = ca[r]
            return s, s + cb[r]

        @physics
        def more(j, stop):
            return j < stop

        @physics
        def advance(cb, j):
            return j + 1

    return Traversal(kind, dim, ncells, load, cell_of, cell_rank_at, span, more, advance)
