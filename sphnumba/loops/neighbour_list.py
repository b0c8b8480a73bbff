"""Neighbour lists built from the cell structure, for solvers that walk the same
neighbourhood many times a step (the Jacobi sweeps of IISPH).

For fluid particle i the build body walks the 3^d cells around it (any cell traversal,
``sphnumba.loops.traversal``) and keeps the fluid particles j (i itself included, as the
cell walk meets it) and the boundary particles b with |x_i - x_j|^2 < support^2, in the
order the cell walk meets them, so a body written for cells walks the list unchanged
and adds the same terms in the same order (the same result, bit for bit on the CPU).
It writes the counts ``nf[i]``, ``nb[i]`` even when they exceed the list's capacity K
(then only the first K are stored): the caller reads the largest count, and grows K and
builds again before anything walks the list.

Layouts (``layout``): ``list``, a row per particle (``lf[i, q]``, the CPU's: one
particle's neighbours are contiguous), or ``list_t``, a column per particle
(``lf[q, i]``, the GPU's: neighbouring threads read neighbouring words).

Signature::

    build(i, prm, pos, gf, gi, rank, ca, cb, bpos, bca, bcb, nf, lf, nb, lb)
"""

from __future__ import annotations

from functools import cache

from .._jit import physics
from ..physics import params as P
from .traversal import LIST_KINDS, make_traversal


@cache
def make_neighbour_list_body(dim: int, dtype: type, traversal: str, has_boundary: bool,
                             periodic: tuple = (), layout: str = "list"):
    """The list build over the cell traversal ``traversal`` (ranges | linked | brute),
    into ``layout`` (list | list_t)."""
    if layout not in LIST_KINDS:
        raise ValueError(f"layout must be one of {LIST_KINDS}, got {layout!r}")
    if traversal in LIST_KINDS:
        raise ValueError("a neighbour list is built from a cell traversal, not from a list")
    t = make_traversal(traversal, dim, dtype, periodic)
    tb = make_traversal("ranges", dim, dtype, periodic)
    rows = layout == "list"

    @physics
    def put(lst, i, c, j):
        if rows:
            lst[i, c] = j
        else:
            lst[c, i] = j

    @physics
    def capacity(lst):
        if rows:
            return lst.shape[1]
        return lst.shape[0]

    def make_collect(tr):
        """The walk over ``tr``'s cells around point (xi, yi, zi) in cell (cx, cy, cz),
        storing into list ``lst`` the particles of ``pos`` within the support; returns
        how many there are (more than the list holds, if so)."""
        load, _, ncells, _, _, more, advance = tr.unpack()
        first, who, delta = tr.first, tr.who, tr.delta
        wraps = bool(periodic)

        @physics
        def collect(i, xi, yi, zi, cx, cy, cz, s2, pos, gf, gi, rank, ca, cb, lst):
            kmax = capacity(lst)
            c = 0
            for k in range(ncells):
                q, stop = first(i, k, cx, cy, cz, gi, rank, ca, cb)
                while more(q, stop):
                    j = who(cb, i, q)
                    xj, yj, zj = load(pos, j)
                    dx = xi - xj
                    dy = yi - yj
                    dz = zi - zj
                    if wraps:
                        dx, dy, dz = delta(dx, dy, dz, gf)
                    if dx * dx + dy * dy + dz * dz < s2:
                        if c < kmax:
                            put(lst, i, c, j)
                        c += 1
                    q = advance(cb, q)
            return c

        return collect

    collect_fluid, collect_walls = make_collect(t), make_collect(tb)
    load, cell_of = t.load, t.cell_of

    @physics
    def build(i, prm, pos, gf, gi, rank, ca, cb, bpos, bca, bcb, nf, lf, nb, lb):
        xi, yi, zi = load(pos, i)
        cx, cy, cz = cell_of(xi, yi, zi, gf, gi)
        s2 = prm[P.SUPPORT2]
        nf[i] = collect_fluid(i, xi, yi, zi, cx, cy, cz, s2, pos, gf, gi, rank, ca, cb, lf)
        c = 0
        if has_boundary:
            c = collect_walls(i, xi, yi, zi, cx, cy, cz, s2, bpos, gf, gi, rank, bca, bcb, lb)
        nb[i] = c

    return build
