"""Periodic boundaries: positions brought back into the period after each step.

The neighbour side of periodicity (wrapped cells, minimum image) is compiled into the
traversal (``sphnumba.loops.traversal``); this body keeps every position inside the
box [lo, lo + L) along the periodic axes, so that binning and the minimum image (one
shift by L) stay exact.
"""

from __future__ import annotations

from functools import cache

from .._jit import physics
from .traversal import GF_PERIOD, check_periodic


@cache
def make_wrap_body(dim: int, dtype: type, periodic: tuple[int, ...]):
    """x <- x + L if x < lo, then x - L if x >= lo + L, along each periodic axis (a step
    moves a particle far less than a period). Signature ``(i, pos, gf)``, ``gf`` the
    periodic grid's parameters (origin and period [m] per axis)."""
    if not periodic or check_periodic(periodic, dim) != tuple(periodic):
        raise ValueError(f"make_wrap_body needs a sorted tuple of periodic axes, got "
                         f"{periodic!r}")
    px, py, pz = (a in periodic for a in range(3))

    @physics
    def wrap1(x, lo, period):
        if x < lo:
            x += period
        if x >= lo + period:  # also catches lo - tiny + period rounding up to lo + period
            x -= period
        return x

    @physics
    def wrap_positions(i, pos, gf):
        if px:
            pos[0, i] = wrap1(pos[0, i], gf[0], gf[GF_PERIOD])
        if py:
            pos[1, i] = wrap1(pos[1, i], gf[1], gf[GF_PERIOD + 1])
        if pz:
            pos[2, i] = wrap1(pos[2, i], gf[2], gf[GF_PERIOD + 2])

    return wrap_positions
