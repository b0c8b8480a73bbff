"""What a Simulation does differently along periodic axes (host side).

The domain check of the integrator skips periodic axes (a particle crossing a period's
face is no error), and a wrap pass brings positions back into the period after each
step (``sphnumba.loops.periodic``). A scene without periodic axes gets neither.
"""

from __future__ import annotations

import numpy as np

from .loops.periodic import make_wrap_body


def domain_check_bounds(lo: np.ndarray, hi: np.ndarray, periodic: tuple[int, ...]
                        ) -> tuple[np.ndarray, np.ndarray]:
    """The box [lo, hi) [m] the integrator flags particles outside of: the domain, open
    (-inf, inf) along periodic axes, where NaN is still caught."""
    lo = np.array(lo, dtype=np.float64)
    hi = np.array(hi, dtype=np.float64)
    for a in periodic:
        lo[a], hi[a] = -np.inf, np.inf
    return lo, hi


def periodic_wrap(sim):
    """The compiled wrap pass ``launch(n, pos, gf)`` of ``sim``'s periodic axes, or None
    when it has none."""
    axes = sim.grid.periodic
    if not axes:
        return None
    return sim.be.compile_body(make_wrap_body(sim.dim, sim.dtype, axes))
