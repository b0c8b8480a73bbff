"""Particle shifting (Fickian): move particles down their concentration gradient so
that the distribution stays uniform where the flow stretches it (stagnation points,
shear), the velocity carried along by a first-order Taylor step.

Xu, Stansby & Laurence (2009), J. Comput. Phys. 228, 6703, introduced the shift for ISPH
(Taylor-Green vortex among their tests); Lind, Xu, Stansby & Rogers (2012), J. Comput.
Phys. 231, 1499, wrote it as Fick's law with the concentration C and the Taylor
correction of the fields; Skillen, Lind, Stansby & Rogers (2013), Comput. Methods Appl.
Mech. Engrg. 265, 163, wrote the diffusion coefficient as D = A h |u| dt, so that the
shift per unit time does not depend on dt. Here |u| is the flow's largest speed U (as
Xu et al.'s alpha = U_max dt), not the particle's own: disorder is made at stagnation
points, where the particle's own speed would switch the shift off.

    dr_i = -A h U dt grad C_i,       grad C_i = sum_j (m_j/rho_j) grad W_ij
                                                + sum_b (psi_b/rho0) grad W_ib,
    du_i = (dr_i . grad) u_i,         grad u_i = sum_j (m_j/rho_j) (u_j - u_i) grad W_ij.

h |grad C_i| is capped at 1 (reached only at a free surface, which this form does not
treat: the option is for flows without one), so |dr_i| <= A U dt. Signature::

    shift(i, prm, a_u_dt, pos, vel, rho, m, dpos, dvel, gf, gi, rank, ca, cb,
          bpos, bpsi, bca, bcb)

with ``a_u_dt`` = A U dt [m]; ``dpos`` and ``dvel`` get dr_i [m] and du_i [m/s].
"""

from __future__ import annotations

import math
from functools import cache

from .._jit import physics, typed
from ..physics import params as P
from ..physics.kernels import kernel_shape
from .traversal import make_traversal


@cache
def make_shift_body(dim: int, dtype: type, kernel: str, traversal: str, has_boundary: bool,
                    periodic: tuple = ()):
    """The shift dr_i and velocity correction du_i of fluid particle i (module docstring);
    ``periodic``: the axes that wrap around (``sphnumba.loops.traversal``)."""
    g = kernel_shape(kernel, dim, dtype).g
    t = make_traversal(traversal, dim, dtype, periodic)
    tb = make_traversal("ranges", dim, dtype, periodic)
    load, cell_of, ncells, cell_rank_at, span, more, advance = t.unpack()
    b_ncells, b_cell_rank_at, b_span, b_more, b_advance = tb.unpack()[2:]
    delta = t.delta
    wraps = bool(periodic)  # False: the bounded code, unchanged
    zero, one = typed(dtype, 0, 1)
    three_d = dim == 3

    @physics
    def shift(i, prm, a_u_dt, pos, vel, rho, m, dpos, dvel, gf, gi, rank, ca, cb, bpos, bpsi,
              bca, bcb):
        xi, yi, zi = load(pos, i)
        ui, vi, wi = load(vel, i)
        cx, cy, cz = cell_of(xi, yi, zi, gf, gi)
        inv_h = prm[P.INV_H]
        s2 = prm[P.SUPPORT2]
        gnorm = prm[P.G_NORM]
        # grad C, and G[k][l] = sum_j V_j (u_j - u_i)_k dW/dx_l
        cgx = zero
        cgy = zero
        cgz = zero
        gxx = zero
        gxy = zero
        gxz = zero
        gyx = zero
        gyy = zero
        gyz = zero
        gzx = zero
        gzy = zero
        gzz = zero
        for k in range(ncells):
            r = cell_rank_at(k, cx, cy, cz, gi, rank)
            j, stop = span(ca, cb, r)
            while more(j, stop):
                xj, yj, zj = load(pos, j)
                dx = xi - xj
                dy = yi - yj
                dz = zi - zj
                if wraps:
                    dx, dy, dz = delta(dx, dy, dz, gf)
                r2 = dx * dx + dy * dy + dz * dz
                if r2 < s2 and j != i:
                    vw = m[j] / rho[j] * gnorm * g(math.sqrt(r2) * inv_h)
                    wx = vw * dx
                    wy = vw * dy
                    wz = vw * dz
                    cgx += wx
                    cgy += wy
                    cgz += wz
                    uj, vj, wj = load(vel, j)
                    du = uj - ui
                    dv = vj - vi
                    dw = wj - wi
                    gxx += du * wx
                    gxy += du * wy
                    gxz += du * wz
                    gyx += dv * wx
                    gyy += dv * wy
                    gyz += dv * wz
                    gzx += dw * wx
                    gzy += dw * wy
                    gzz += dw * wz
                j = advance(cb, j)
        if has_boundary:
            for k in range(b_ncells):
                r = b_cell_rank_at(k, cx, cy, cz, gi, rank)
                j, stop = b_span(bca, bcb, r)
                while b_more(j, stop):
                    xj, yj, zj = load(bpos, j)
                    dx = xi - xj
                    dy = yi - yj
                    dz = zi - zj
                    if wraps:
                        dx, dy, dz = delta(dx, dy, dz, gf)
                    r2 = dx * dx + dy * dy + dz * dz
                    if r2 < s2:
                        vw = bpsi[j] * prm[P.INV_RHO0] * gnorm * g(math.sqrt(r2) * inv_h)
                        cgx += vw * dx
                        cgy += vw * dy
                        cgz += vw * dz
                    j = b_advance(bcb, j)
        hc = prm[P.H] * math.sqrt(cgx * cgx + cgy * cgy + cgz * cgz)
        scale = -a_u_dt * prm[P.H]
        if hc > one:
            scale = scale / hc
        sx = scale * cgx
        sy = scale * cgy
        sz = scale * cgz
        dpos[0, i] = sx
        dpos[1, i] = sy
        dvel[0, i] = gxx * sx + gxy * sy + gxz * sz
        dvel[1, i] = gyx * sx + gyy * sy + gyz * sz
        if three_d:
            dpos[2, i] = sz
            dvel[2, i] = gzx * sx + gzy * sy + gzz * sz

    return shift
