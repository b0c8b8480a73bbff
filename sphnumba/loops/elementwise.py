"""Per-particle bodies that read no neighbours (vector fields shaped (dim, n))."""

from __future__ import annotations

from functools import cache

from .._jit import physics, typed


@cache
def make_add_body(dim: int, dtype: type):
    """a += b, signature ``(i, a, b)`` (one body per dtype, so that each compiled
    kernel has a single signature)."""

    @physics
    def add(i, a, b):
        for k in range(dim):
            a[k, i] += b[k, i]

    return add


@cache
def make_add_scalar_body(dtype: type):
    """a += c for a scalar field ``a`` and a number ``c`` of ``dtype``, signature
    ``(i, a, c)``."""

    @physics
    def add_scalar(i, a, c):
        a[i] += c

    return add_scalar


@cache
def make_zero_body(dim: int, dtype: type):
    """a = 0, signature ``(i, a)``."""
    (zero,) = typed(dtype, 0)

    @physics
    def zero_vector(i, a):
        for k in range(dim):
            a[k, i] = zero

    return zero_vector
