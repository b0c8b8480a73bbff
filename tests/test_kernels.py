"""Kernel properties in 2D and 3D: normalisation, zero gradient sum, first moment -I,
positivity, monotonicity, compact support."""

import numpy as np
import pytest
from numba import njit

from sphnumba.physics.kernels import kernel_shape

CASES = [(k, d) for k in ("cubic_spline", "wendland_c2") for d in (2, 3)]


def _lattice(dim, h, spacing):
    r = np.arange(-2.0 * h, 2.0 * h + spacing / 2, spacing)
    g = np.meshgrid(*([r] * dim), indexing="ij")
    return np.stack([x.ravel() for x in g])


def _evaluate(ks, pos, h):
    f, g = ks.f, ks.g

    @njit
    def ev(pos, h):
        n = pos.shape[1]
        w = np.empty(n)
        gw = np.empty(n)
        for k in range(n):
            r = np.sqrt(np.sum(pos[:, k] ** 2))
            w[k] = f(r / h)
            gw[k] = g(r / h)
        return w, gw

    w, gw = ev(pos, h)
    return ks.w_norm(h) * w, ks.g_norm(h) * gw


@pytest.mark.parametrize("name,dim", CASES)
def test_partition_of_unity_gradient_and_moment(name, dim):
    h = 1.0
    spacing = 0.05 if dim == 2 else 0.1
    ks = kernel_shape(name, dim, np.float64)
    x = _lattice(dim, h, spacing)
    w, gfac = _evaluate(ks, x, h)
    vol = spacing**dim
    # midpoint quadrature of a C1/C2 kernel: error well under 1e-3 at these spacings
    assert abs(np.sum(w) * vol - 1.0) < 2e-3
    grad = gfac * x  # grad W(x) for a particle at the origin, relative position x
    assert np.max(np.abs(np.sum(grad, axis=1) * vol)) < 1e-10
    # sum_j (x_j - x_i) (x) grad_i W_ij dV = -sum x (x) grad W(x) ... = I with x = x_i - x_j
    moment = -(x @ grad.T) * vol
    assert np.allclose(moment, np.eye(dim), atol=5e-3)


@pytest.mark.parametrize("name,dim", CASES)
def test_positive_monotone_compact(name, dim):
    ks = kernel_shape(name, dim, np.float64)
    q = np.linspace(0, 2.5, 501)
    w, g = _evaluate(ks, np.vstack([q] + [np.zeros_like(q)] * (dim - 1)), 1.0)
    inside = q < 2.0
    assert np.all(w[inside] > 0)
    assert np.all(w[~inside] == 0) and np.all(g[~inside] == 0)
    assert np.all(np.diff(w) <= 1e-15)
    assert np.all(np.isfinite(g)) and g[0] < 0


@pytest.mark.parametrize("name", ["cubic_spline", "wendland_c2"])
def test_float32_kernel_stays_float32(name):
    ks = kernel_shape(name, 3, np.float32)
    f = ks.f

    @njit
    def call(q):
        return f(q)

    out = call(np.float32(0.7))
    from numba import float32

    assert call.nopython_signatures[0].return_type == float32
    assert np.isclose(out, kernel_shape(name, 3, np.float64).f(0.7), rtol=1e-6)


def test_unknown_kernel_is_a_clear_error():
    with pytest.raises(ValueError, match="unknown kernel"):
        kernel_shape("gaussian", 2, np.float64)
