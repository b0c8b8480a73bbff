"""The vortex force field as a per-particle formula (definition in
``sphnumba.scene.vortex``)."""

from __future__ import annotations

import math
from functools import cache

from .._jit import physics
from . import params as P


@cache
def make_vortex(dtype: type):
    """``vortex_acc(prm, x, y, z, u, v, w) -> (ax, ay, az)`` [m/s^2]:
    |Omega| exp(-|r_perp|^2/R^2) (Omega axis x r_perp - v_perp)."""

    @physics
    def vortex_acc(prm, x, y, z, u, v, w):
        om = prm[P.VORTEX_OMEGA]
        ex = prm[P.VORTEX_AX]
        ey = prm[P.VORTEX_AY]
        ez = prm[P.VORTEX_AZ]
        rx = x - prm[P.VORTEX_CX]
        ry = y - prm[P.VORTEX_CY]
        rz = z - prm[P.VORTEX_CZ]
        ra = rx * ex + ry * ey + rz * ez
        rx -= ra * ex
        ry -= ra * ey
        rz -= ra * ez
        va = u * ex + v * ey + w * ez
        k = abs(om) * math.exp(-(rx * rx + ry * ry + rz * rz) * prm[P.VORTEX_INV_R2])
        return (k * (om * (ey * rz - ez * ry) - (u - va * ex)),
                k * (om * (ez * rx - ex * rz) - (v - va * ey)),
                k * (om * (ex * ry - ey * rx) - (w - va * ez)))

    return vortex_acc
