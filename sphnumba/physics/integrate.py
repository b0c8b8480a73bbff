"""Time integration formula shared by both backends."""

from __future__ import annotations

from .._jit import physics


@physics
def kick_drift(x, v, a, dt):
    """Symplectic Euler: v' = v + a dt, x' = x + v' dt (thesis algorithm 4.2). Returns (x', v')."""
    v1 = v + a * dt
    return x + v1 * dt, v1


@physics
def kick_drift_compensated(x, e, v, a, dt):
    """Symplectic Euler as ``kick_drift`` with the drift added in compensated form
    (Kahan 1965, Commun. ACM 8, 40): ``e`` [m] holds the part of the position that the
    last rounding of x lost, and is added back to the next drift. The stored x is then
    the exact sum of the drifts rounded once, not the sum of one rounding per step.
    Returns (x', e', v')."""
    v1 = v + a * dt
    y = v1 * dt + e
    x1 = x + y
    return x1, y - (x1 - x), v1
