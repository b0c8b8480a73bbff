"""Smoothing kernels W(r, h) in the form W = sigma_d / h^d * f(q), q = r / h.

Each kernel is a pair of dtype-typed scalar functions: ``f(q)`` (the shape) and
``g(q) = f'(q) / q``, so that grad W = sigma_d / h^(d+2) * g(q) * r_vec stays
finite at r = 0. Both kernels here have support 2h.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cache

from .._jit import physics, typed

KERNELS = ("cubic_spline", "wendland_c2")


@dataclass(frozen=True)
class KernelShape:
    """A compiled kernel shape: ``f(q)``, ``g(q) = f'(q)/q``, normalisation, support."""

    name: str
    dim: int
    f: object
    g: object
    sigma: float  # normalisation sigma_d (W = sigma / h^d f(q))
    support: float  # support radius in units of h

    def w_norm(self, h: float) -> float:
        """sigma_d / h^d [1/m^d]."""
        return self.sigma / h**self.dim

    def g_norm(self, h: float) -> float:
        """sigma_d / h^(d+2) [1/m^(d+2)]."""
        return self.sigma / h ** (self.dim + 2)


def _cubic_spline(dtype):
    """Monaghan (1992) M4 cubic spline, support 2h (Annu. Rev. Astron. Astrophys. 30:543)."""
    zero, one, two, c075, c15, c225, c3, c025 = typed(dtype, 0, 1, 2, 0.75, 1.5, 2.25, 3, 0.25)

    @physics
    def f(q):
        if q < one:
            return one - c15 * q * q + c075 * q * q * q
        if q < two:
            t = two - q
            return c025 * t * t * t
        return zero

    @physics
    def g(q):
        if q < one:
            return -c3 + c225 * q
        if q < two:
            t = two - q
            return -c075 * t * t / q
        return zero

    return f, g


def _wendland_c2(dtype):
    """Wendland (1995) C2 kernel, support 2h: f = (1 - q/2)^4 (2q + 1).

    Wendland, Adv. Comput. Math. 4:389 (1995)."""
    zero, one, two, half, c5 = typed(dtype, 0, 1, 2, 0.5, 5)

    @physics
    def f(q):
        if q < two:
            t = one - half * q
            t2 = t * t
            return t2 * t2 * (two * q + one)
        return zero

    @physics
    def g(q):
        if q < two:
            t = one - half * q
            return -c5 * t * t * t
        return zero

    return f, g


_SIGMA = {
    ("cubic_spline", 1): 2.0 / 3.0,
    ("cubic_spline", 2): 10.0 / (7.0 * math.pi),
    ("cubic_spline", 3): 1.0 / math.pi,
    ("wendland_c2", 2): 7.0 / (4.0 * math.pi),
    ("wendland_c2", 3): 21.0 / (16.0 * math.pi),
}


@cache
def kernel_shape(name: str, dim: int, dtype: type) -> KernelShape:
    """Return the compiled kernel ``name`` ("cubic_spline" | "wendland_c2") for ``dim`` (2 | 3)."""
    if name not in KERNELS:
        raise ValueError(f"unknown kernel {name!r}; choose one of {', '.join(KERNELS)}")
    if (name, dim) not in _SIGMA:
        raise ValueError(f"kernel {name!r} is not defined in {dim}D; use dim 2 or 3")
    f, g = {"cubic_spline": _cubic_spline, "wendland_c2": _wendland_c2}[name](dtype)
    return KernelShape(name, dim, f, g, _SIGMA[(name, dim)], 2.0)


def lattice_moments(shape: KernelShape, h_over_dx: float) -> tuple[float, float]:
    """Discrete moments of the kernel on the particle lattice of spacing dx (host-side).

    Returns (sum_j W_ij dx^d, -1/d sum_j (x_j - x_i) . grad W_ij dx^d) for a particle of
    a full cubic lattice. Both are 1 for the continuous kernel; on a lattice they differ
    by O(1 %) at h ~ 1.2-1.3 dx (cubic spline, 2D, h = 1.3 dx: 1.0000, 1.0105), which
    biases the SPH pressure gradient by the same fraction at every resolution.
    """
    import numpy as np

    reach = int(math.ceil(shape.support * h_over_dx)) + 1
    r = np.arange(-reach, reach + 1, dtype=float)
    pts = np.stack([g.ravel() for g in np.meshgrid(*([r] * shape.dim), indexing="ij")])
    q = np.sqrt(np.sum(pts**2, axis=0)) / h_over_dx
    w = np.array([shape.f(v) for v in q]) * shape.w_norm(h_over_dx)
    g = np.array([shape.g(v) for v in q]) * shape.g_norm(h_over_dx)
    return float(w.sum()), float(np.sum(pts**2 * g) / -shape.dim)
