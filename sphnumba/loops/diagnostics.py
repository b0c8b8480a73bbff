"""Diagnostic bodies: who are particle i's neighbours (count and id checksums).

Used by the tests to compare neighbour sets across strategies and backends, and
by the benchmark to report the mean neighbour count.
"""

from __future__ import annotations

from functools import cache

from .._jit import physics
from .traversal import make_traversal


@cache
def make_neighbour_stats_body(dim: int, dtype: type, traversal: str, periodic: tuple = ()):
    """count[i] = #{j : |x_i - x_j| < support}, s1[i] = sum (id_j + 1), s2[i] = sum (id_j + 1)^2
    (int64 sums: two different sets of equal size differ in s1 or s2 except by accident).
    Signature ``(i, support2, pos, ids, count, s1, s2, gf, gi, rank, ca, cb)``; ``periodic``:
    the axes that wrap around (distances by minimum image)."""
    t = make_traversal(traversal, dim, dtype, periodic)
    load, cell_of, ncells, cell_rank_at, span, more, advance = t.unpack()
    delta = t.delta
    wraps = bool(periodic)  # False: the bounded code, unchanged

    @physics
    def neighbour_stats(i, support2, pos, ids, count, s1, s2, gf, gi, rank, ca, cb):
        xi, yi, zi = load(pos, i)
        cx, cy, cz = cell_of(xi, yi, zi, gf, gi)
        c = 0
        a = 0
        b = 0
        for k in range(ncells):
            r = cell_rank_at(k, cx, cy, cz, gi, rank)
            j, stop = span(ca, cb, r)
            while more(j, stop):
                xj, yj, zj = load(pos, j)
                dx = xi - xj
                dy = yi - yj
                dz = zi - zj
                if wraps:
                    dx, dy, dz = delta(dx, dy, dz, gf)
                if dx * dx + dy * dy + dz * dz < support2:
                    v = ids[j] + 1
                    c += 1
                    a += v
                    b += v * v
                j = advance(cb, j)
        count[i] = c
        s1[i] = a
        s2[i] = b

    return neighbour_stats
