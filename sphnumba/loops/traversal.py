"""How a body walks the particles near particle i.

Five kinds share one interface, so every body is written once:

- ``ranges``: particles sorted by cell; cell r holds ``start[r] .. start[r]+count[r]``
  (``ca`` = start, ``cb`` = count); the Z-sort path on both backends.
- ``linked``: ``ca`` = head of each cell's list, ``cb`` = next particle (-1 ends);
  the thesis's pointer method.
- ``brute``: one pseudo-cell holding all particles (``ca = [0]``, ``cb = [n]``).
- ``list`` and ``list_t``: a neighbour list built once from one of the above
  (``sphnumba.loops.neighbour_list``): ``ca[i]`` = the number of neighbours of i,
  ``cb[i, q]`` (``list``, a row per particle: the CPU layout) or ``cb[q, i]``
  (``list_t``, a column per particle, so that neighbouring GPU threads read neighbouring
  words) = its q-th neighbour. An iterative pressure solver walks the same
  neighbourhood many times a step; the list visits the ~70 particles of the support
  (3D, h = 1.3 dx) instead of the ~370 candidates of 27 cells.

The loop in a body reads::

    for k in range(ncells):
        q, stop = first(i, k, cx, cy, cz, gi, rank, ca, cb)
        while more(q, stop):
            j = who(cb, i, q)
            xj, yj, zj = load(pos, j)
            dx = xi - xj
            dy = yi - yj
            dz = zi - zj
            if wraps:  # = bool(periodic), a compile-time constant
                dx, dy, dz = delta(dx, dy, dz, gf)
            ...
            q = advance(cb, q)

(``first`` = ``span(ca, cb, cell_rank_at(k, ...))`` and ``who`` the identity for the
cell kinds; older bodies spell those two out and walk cells only.)

Periodic axes (``periodic``, a sorted tuple of axis numbers, 0 = x) are compiled in:
``cell_of`` and ``cell_rank_at`` wrap cell coordinates around those axes instead of
clamping them or leaving the grid, and ``delta`` takes the minimum image of a pair's
separation, with the grid parameters ``gf`` extended by the periods (see
``sphnumba.neighbours.grid.Grid.float_params``). Without periodic axes the helpers are
those of a bounded grid and ``delta`` (the identity) is never called: even an inlined
identity call reorders the machine code, whereas the constant-false branch leaves the
same instructions and bit-identical results (checked on the dam break, WCSPH with both
strategies, and the hydrostatic tank with PCISPH and IISPH, against the code before
periodicity).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cache

from .._jit import physics, typed

KINDS = ("ranges", "linked", "brute", "list", "list_t")
#: the kinds that walk a prebuilt neighbour list instead of cells
LIST_KINDS = ("list", "list_t")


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
    delta: object = None
    periodic: tuple[int, ...] = ()
    first: object = None
    who: object = None

    def unpack(self) -> tuple:
        """(load, cell_of, ncells, cell_rank_at, span, more, advance): numba closures can
        capture functions and numbers but not this object, so factories bind these names."""
        return (self.load, self.cell_of, self.ncells, self.cell_rank_at, self.span, self.more,
                self.advance)


#: gf slots of a periodic grid: the period along x, y, z [m] and half of it [m]
GF_PERIOD = 4
GF_HALF_PERIOD = 7


def check_periodic(periodic, dim: int) -> tuple[int, ...]:
    """``periodic`` as the sorted tuple of distinct axis numbers below ``dim``, or a
    ValueError saying what is wrong."""
    axes = tuple(periodic)
    if any(not isinstance(a, int) or isinstance(a, bool) or not 0 <= a < dim for a in axes) \
            or len(set(axes)) != len(axes):
        raise ValueError(f"periodic must hold distinct axis numbers 0 .. {dim - 1} "
                         f"(0 = x), got {periodic!r}")
    return tuple(sorted(axes))


@cache
def make_traversal(kind: str, dim: int, dtype: type, periodic: tuple[int, ...] = ()
                   ) -> Traversal:
    """Build the traversal helpers (``kind`` in ranges | linked | brute, ``dim`` 2 | 3,
    ``periodic``: the axes that wrap around, a sorted tuple such as (0, 1))."""
    if kind not in KINDS:
        raise ValueError(f"unknown traversal {kind!r}; choose one of {KINDS}")
    if check_periodic(periodic, dim) != tuple(periodic):
        raise ValueError(f"periodic must be a sorted tuple of axis numbers, got {periodic!r}")
    (zero,) = typed(dtype, 0)
    three_d = dim == 3
    px, py, pz = (a in periodic for a in range(3))

    @physics
    def load(pos, i):
        """Position of particle i as (x, y, z); z = 0 in 2D."""
        if three_d:
            return pos[0, i], pos[1, i], pos[2, i]
        return pos[0, i], pos[1, i], zero

    if not periodic:

        @physics
        def cell_of(x, y, z, gf, gi):
            """Integer cell coordinates of a point, clamped to the grid."""
            cx = min(max(int(math.floor((x - gf[0]) * gf[3])), 0), gi[0] - 1)
            cy = min(max(int(math.floor((y - gf[1]) * gf[3])), 0), gi[1] - 1)
            cz = 0
            if three_d:
                cz = min(max(int(math.floor((z - gf[2]) * gf[3])), 0), gi[2] - 1)
            return cx, cy, cz

        @physics
        def delta(dx, dy, dz, gf):
            """Separation of a pair as it is (no periodic axis)."""
            return dx, dy, dz

    else:

        @physics
        def wrap_or_clamp(c, n, wraps):
            if wraps:
                return c % n  # Python semantics: in 0 .. n-1 for any c
            return min(max(c, 0), n - 1)

        @physics
        def cell_of(x, y, z, gf, gi):
            """Integer cell coordinates of a point: wrapped along periodic axes (a point
            moved just past the period, as PCISPH's predicted positions can be, lands in
            the cell its image occupies), clamped along the others."""
            cx = wrap_or_clamp(int(math.floor((x - gf[0]) * gf[3])), gi[0], px)
            cy = wrap_or_clamp(int(math.floor((y - gf[1]) * gf[3])), gi[1], py)
            cz = 0
            if three_d:
                cz = wrap_or_clamp(int(math.floor((z - gf[2]) * gf[3])), gi[2], pz)
            return cx, cy, cz

        @physics
        def image(d, period, half, wraps):
            if wraps:
                if d > half:
                    return d - period
                if d < -half:
                    return d + period
            return d

        @physics
        def delta(dx, dy, dz, gf):
            """Minimum image of a pair's separation along the periodic axes (positions
            within half a period of the box, so one shift suffices)."""
            return (image(dx, gf[GF_PERIOD], gf[GF_HALF_PERIOD], px),
                    image(dy, gf[GF_PERIOD + 1], gf[GF_HALF_PERIOD + 1], py),
                    image(dz, gf[GF_PERIOD + 2], gf[GF_HALF_PERIOD + 2], pz))

    if kind == "brute" or kind in LIST_KINDS:
        ncells = 1

        @physics
        def cell_rank_at(k, cx, cy, cz, gi, rank):
            return 0

    elif not periodic:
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

    else:
        ncells = 27 if three_d else 9

        @physics
        def neighbour_cell(c, n, wraps):
            """c (one step off the grid at most) wrapped around a periodic axis; -1 off a
            bounded one."""
            if wraps:
                if c < 0:
                    return c + n
                if c >= n:
                    return c - n
                return c
            if c < 0 or c >= n:
                return -1
            return c

        @physics
        def cell_rank_at(k, cx, cy, cz, gi, rank):
            """Rank of the k-th cell of the 3^d block around (cx, cy, cz), wrapped along
            periodic axes (at least 3 cells each, so the block has no cell twice); -1 off
            the grid along a bounded axis."""
            x = neighbour_cell(cx + k % 3 - 1, gi[0], px)
            y = neighbour_cell(cy + (k // 3) % 3 - 1, gi[1], py)
            z = cz
            if three_d:
                z = neighbour_cell(cz + k // 9 - 1, gi[2], pz)
            if x < 0 or y < 0 or z < 0:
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

    if kind in LIST_KINDS:
        rows = kind == "list"

        @physics
        def first(i, k, cx, cy, cz, gi, rank, ca, cb):
            """Slots 0 .. ca[i] of particle i's list."""
            return 0, ca[i]

        @physics
        def who(cb, i, q):
            """The particle in slot q of particle i's list."""
            if rows:
                return cb[i, q]
            return cb[q, i]

    else:

        @physics
        def first(i, k, cx, cy, cz, gi, rank, ca, cb):
            """The k-th cell of the block around (cx, cy, cz), as a walk."""
            return span(ca, cb, cell_rank_at(k, cx, cy, cz, gi, rank))

        @physics
        def who(cb, i, q):
            """The walk visits particles themselves."""
            return q

    return Traversal(kind, dim, ncells, load, cell_of, cell_rank_at, span, more, advance,
                     delta, tuple(periodic), first, who)


def wall_traversal(kind: str) -> str:
    """The traversal of the boundary particles for a body whose fluid walk is ``kind``:
    the boundary's own neighbour list with a list kind, else its cell ranges (boundary
    particles are always sorted by cell)."""
    return kind if kind in LIST_KINDS else "ranges"
