"""Akinci et al. (2012) boundary volume psi_b = rho0 / sum_k W_bk, kept for sampled surfaces."""

import numpy as np

from sphnumba import cpu
from sphnumba.loops.density import make_boundary_volume_body
from sphnumba.neighbours.grid import Grid
from sphnumba.neighbours.search import static_cell_ranges
from sphnumba.physics import params as P
from sphnumba.physics.kernels import kernel_shape, lattice_moments


def test_volume_of_a_full_lattice_is_the_lattice_cell_and_a_plane_gets_more():
    dx, h, rho0 = 0.1, 0.13, 1000.0
    ks = kernel_shape("cubic_spline", 3, np.float64)
    axes = [np.arange(-1.0, 1.0 + 1e-9, dx)] * 3
    g = np.meshgrid(*axes, indexing="ij")
    pos = np.stack([x.ravel() for x in g])
    grid = Grid(3, (-1.2,) * 3, (1.2,) * 3, 2 * h)
    order, start, count = static_cell_ranges(grid, pos)
    pos = pos[:, order]
    prm = np.zeros(P.COUNT)
    prm[P.INV_H], prm[P.SUPPORT2], prm[P.RHO0] = 1 / h, (2 * h) ** 2, rho0
    prm[P.W_NORM] = ks.w_norm(h)
    psi = np.zeros(pos.shape[1])
    body = cpu.compile_body(make_boundary_volume_body(3, np.float64, "cubic_spline"))
    body(pos.shape[1], prm, pos, psi, grid.float_params(np.float64), grid.int_params(),
         grid.rank, start, count)
    centre = np.argmin(np.sum(pos**2, axis=0))
    w_sum, _ = lattice_moments(ks, h / dx)
    # interior particle: psi = rho0 dx^3 / (lattice sum of W dx^3)
    assert np.isclose(psi[centre], rho0 * dx**3 / w_sum, rtol=1e-12)
    # a particle on a face sees only the half-space x >= 0 (its own plane included), so
    # its volume is larger by the ratio of the full lattice sum to the half-space sum
    face = np.argmin(np.sum((pos - np.array([[-1.0], [0.0], [0.0]])) ** 2, axis=0))
    r = np.arange(-3, 4) * dx
    X, Y, Z = np.meshgrid(r, r, r, indexing="ij")
    q = np.sqrt(X**2 + Y**2 + Z**2).ravel() / h
    w = np.array([ks.f(v) for v in q])
    ratio = w.sum() / w[X.ravel() >= -1e-12].sum()
    assert ratio > 1.2
    assert np.isclose(psi[face] / psi[centre], ratio, rtol=1e-12)
