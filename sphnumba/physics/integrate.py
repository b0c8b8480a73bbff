"""Time integration formula shared by both backends."""

from __future__ import annotations

from .._jit import physics


@physics
def kick_drift(x, v, a, dt):
    """Symplectic Euler: v' = v + a dt, x' = x + v' dt (thesis algorithm 4.2). Returns (x', v')."""
    v1 = v + a * dt
    return x + v1 * dt, v1
