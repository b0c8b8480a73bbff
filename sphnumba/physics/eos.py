"""Equation of state: Tait (Becker & Teschner 2007, eq. 6; thesis eq. 2.28)."""

from __future__ import annotations

from functools import cache

from .._jit import physics, typed

GAMMA = 7


@cache
def make_tait(dtype: type, clamp_negative: bool):
    """p = B ((rho/rho0)^7 - 1) [Pa]; clamped at 0 for free surfaces when asked."""
    zero, one = typed(dtype, 0, 1)

    @physics
    def tait_pressure(rho, inv_rho0, b):
        x = rho * inv_rho0
        x2 = x * x
        x4 = x2 * x2
        p = b * (x4 * x2 * x - one)
        if clamp_negative and p < zero:
            return zero
        return p

    return tait_pressure


def tait_stiffness(rho0: float, c0: float) -> float:
    """B = rho0 c0^2 / gamma [Pa]."""
    return rho0 * c0 * c0 / GAMMA


def hydrostatic_density(rho0: float, c0: float, depth: float, g: float) -> float:
    """Density that gives p = rho0 g depth under the Tait equation [kg/m^d]."""
    b = tait_stiffness(rho0, c0)
    return rho0 * (1.0 + rho0 * g * depth / b) ** (1.0 / GAMMA)
