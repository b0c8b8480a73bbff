"""IISPH bodies (Ihmsen et al. 2014, "Implicit incompressible SPH"; thesis 2.2.9,
algorithm 4.5), in the pressure-acceleration form of the pressure Poisson equation.

The discrete continuity equation over one step with v = v_adv + dt a_p gives, for
every fluid particle i (static boundary particles b of mass psi_b),

    rho_i + dt sum_j m_j (v_adv,i - v_adv,j).gradW_ij + dt sum_b psi_b v_adv,i.gradW_ib
          = rho_adv,i                                                  (Ihmsen eq. 4)
    (A p)_i = dt^2 [sum_j m_j (a_p,i - a_p,j).gradW_ij + sum_b psi_b a_p,i.gradW_ib]
    (A p)_i = rho0 - rho_adv,i                                         (Ihmsen eq. 8)

with a_p the symmetric pressure acceleration and boundary pressure mirrored
(p_b = p_i, rho_b = rho_i; Band et al. 2018). The diagonal of A (Ihmsen eq. 9 in
this form) is

    a_ii = dt^2 [d_i.(G_f + G_b) - m_i/rho_i^2 sum_j m_j |gradW_ij|^2],
    d_i = -(G_f + 2 G_b)/rho_i^2,  G_f = sum_j m_j gradW_ij,  G_b = sum_b psi_b gradW_ib,

and relaxed Jacobi updates p_i <- max(0, p_i + omega (rho0 - rho_adv,i - (A p)_i)/a_ii)
(Ihmsen eq. 10). ``clamp=False`` (a fluid without free surface, e.g. a periodic box)
drops the max(0, .) and counts expansion as error too.

``relax`` = gamma < 1 relaxes the density-invariance part of the source (Asai, Aly,
Sonoda and Sakai 2012, "A stabilized incompressible SPH method by relaxing the density
invariance condition", Journal of Applied Mathematics): the step removes the fraction
gamma of the present density deviation instead of all of it,

    rho_adv,i = rho0 + gamma (rho_i - rho0) + dt sum_j m_j (v_adv,i - v_adv,j).gradW_ij
                + dt sum_b psi_b v_adv,i.gradW_ib,

so that summation-density noise of relative size e asks for a pressure gamma e rho0 /
(dt^2 ...) rather than e rho0 / (dt^2 ...), which at small dt drove the wall rows of a
tank at rest into growing oscillations. The error a sweep reports is divided by gamma:
at rest it is the present compression, in motion the present compression plus the rate
of compression times dt / gamma (the relaxation horizon), so the tolerance still bounds
the density error.

Signatures::

    predict(i, prm, dt, warm, pos, vel, acc, rho, m, p, rho_adv, aii,
            gf, gi, rank, ca, cb, bpos, bpsi, bca, bcb)
    solve(i, prm, dt, omega, pos, rho, m, acc_p, rho_adv, aii, p, p_new, err, w, p_prev,
          gf, gi, rank, ca, cb, bpos, bpsi, bca, bcb)
"""

from __future__ import annotations

import math
from functools import cache

from .._jit import physics, typed
from ..physics import params as P
from ..physics.kernels import kernel_shape
from .traversal import make_traversal, wall_traversal


@cache
def make_iisph_predict_body(dim: int, dtype: type, kernel: str, traversal: str,
                            has_boundary: bool, periodic: tuple = (), relax: float = 1.0):
    """Advected density rho_adv [kg/m^d] (its density-invariance part relaxed by
    ``relax``) and the diagonal a_ii [kg/m^d per Pa] of A from the non-pressure
    accelerations in ``acc``; scales the warm-start pressure ``p`` by ``warm``
    (Ihmsen et al. 2014 use 0.5)."""
    g = kernel_shape(kernel, dim, dtype).g
    t = make_traversal(traversal, dim, dtype, periodic)
    tb = make_traversal(wall_traversal(traversal), dim, dtype, periodic)
    load, cell_of, ncells, _, _, more, advance = t.unpack()
    b_ncells, _, _, b_more, b_advance = tb.unpack()[2:]
    first, who, b_first, b_who = t.first, t.who, tb.first, tb.who
    delta = t.delta
    wraps = bool(periodic)  # False: the bounded code, unchanged
    zero, one, two = typed(dtype, 0, 1, 2)
    relaxed = relax != 1.0  # False: the classic IISPH source, unchanged
    (gamma,) = typed(dtype, relax)

    @physics
    def predict(i, prm, dt, warm, pos, vel, acc, rho, m, p, rho_adv, aii, gf, gi, rank, ca,
                cb, bpos, bpsi, bca, bcb):
        xi, yi, zi = load(pos, i)
        ui, vi, wi = load(vel, i)
        ai, bi, ci = load(acc, i)
        ui += dt * ai
        vi += dt * bi
        wi += dt * ci
        cx, cy, cz = cell_of(xi, yi, zi, gf, gi)
        inv_h = prm[P.INV_H]
        s2 = prm[P.SUPPORT2]
        gnorm = prm[P.G_NORM]
        div = zero
        gfx = zero
        gfy = zero
        gfz = zero
        sg2 = zero
        for k in range(ncells):
            q, stop = first(i, k, cx, cy, cz, gi, rank, ca, cb)
            while more(q, stop):
                j = who(cb, i, q)
                xj, yj, zj = load(pos, j)
                dx = xi - xj
                dy = yi - yj
                dz = zi - zj
                if wraps:
                    dx, dy, dz = delta(dx, dy, dz, gf)
                r2 = dx * dx + dy * dy + dz * dz
                if r2 < s2 and j != i:
                    gw = m[j] * gnorm * g(math.sqrt(r2) * inv_h)
                    uj, vj, wj = load(vel, j)
                    aj, bj, cj = load(acc, j)
                    div += gw * ((ui - uj - dt * aj) * dx + (vi - vj - dt * bj) * dy
                                 + (wi - wj - dt * cj) * dz)
                    gfx += gw * dx
                    gfy += gw * dy
                    gfz += gw * dz
                    sg2 += gw * gw * r2 / m[j]
                q = advance(cb, q)
        gbx = zero
        gby = zero
        gbz = zero
        if has_boundary:
            for k in range(b_ncells):
                q, stop = b_first(i, k, cx, cy, cz, gi, rank, bca, bcb)
                while b_more(q, stop):
                    j = b_who(bcb, i, q)
                    xj, yj, zj = load(bpos, j)
                    dx = xi - xj
                    dy = yi - yj
                    dz = zi - zj
                    if wraps:
                        dx, dy, dz = delta(dx, dy, dz, gf)
                    r2 = dx * dx + dy * dy + dz * dz
                    if r2 < s2:
                        gw = bpsi[j] * gnorm * g(math.sqrt(r2) * inv_h)
                        div += gw * (ui * dx + vi * dy + wi * dz)
                        gbx += gw * dx
                        gby += gw * dy
                        gbz += gw * dz
                    q = b_advance(bcb, q)
        rho_i = rho[i]
        inv_r2 = one / (rho_i * rho_i)
        d_dot = -((gfx + two * gbx) * (gfx + gbx) + (gfy + two * gby) * (gfy + gby)
                  + (gfz + two * gbz) * (gfz + gbz))
        if relaxed:
            rho0 = prm[P.RHO0]
            rho_adv[i] = rho0 + gamma * (rho_i - rho0) + dt * div
        else:
            rho_adv[i] = rho_i + dt * div
        aii[i] = dt * dt * inv_r2 * (d_dot - m[i] * sg2)
        p[i] = warm * p[i]

    return predict


@cache
def make_iisph_solve_body(dim: int, dtype: type, kernel: str, traversal: str,
                          has_boundary: bool, periodic: tuple = (), clamp: bool = True,
                          relax: float = 1.0, chebyshev: bool = False):
    """One relaxed Jacobi sweep: (A p)_i from the pressure accelerations ``acc_p`` of
    the current pressures ``p``; writes the updated pressure to ``p_new`` [Pa] and the
    compression error of the current pressures, max(0, rho_adv + (A p) - rho0)/(rho0
    relax), to ``err`` [-] (only compression counts, so signed errors cannot cancel).
    ``clamp=False``: pressures may be negative and the error is |rho_adv + (A p) - rho0|
    / (rho0 relax) (no free surface, where expansion is as wrong as compression).
    ``chebyshev=True``: the sweep's result J is combined with the previous iterate
    ``p_prev`` as w (J - p_prev) + p_prev before the clamp (Chebyshev semi-iteration;
    ``w`` = 1 is the plain sweep); False: ``w`` and ``p_prev`` are not read."""
    g = kernel_shape(kernel, dim, dtype).g
    t = make_traversal(traversal, dim, dtype, periodic)
    tb = make_traversal(wall_traversal(traversal), dim, dtype, periodic)
    load, cell_of, ncells, _, _, more, advance = t.unpack()
    b_ncells, _, _, b_more, b_advance = tb.unpack()[2:]
    first, who, b_first, b_who = t.first, t.who, tb.first, tb.who
    delta = t.delta
    wraps = bool(periodic)  # False: the bounded code, unchanged
    zero, inv_gamma = typed(dtype, 0, 1.0 / relax)
    relaxed = relax != 1.0

    @physics
    def solve(i, prm, dt, omega, pos, rho, m, acc_p, rho_adv, aii, p, p_new, err, w, p_prev,
              gf, gi, rank, ca, cb, bpos, bpsi, bca, bcb):
        xi, yi, zi = load(pos, i)
        ai, bi, ci = load(acc_p, i)
        cx, cy, cz = cell_of(xi, yi, zi, gf, gi)
        inv_h = prm[P.INV_H]
        s2 = prm[P.SUPPORT2]
        gnorm = prm[P.G_NORM]
        s = zero
        for k in range(ncells):
            q, stop = first(i, k, cx, cy, cz, gi, rank, ca, cb)
            while more(q, stop):
                j = who(cb, i, q)
                xj, yj, zj = load(pos, j)
                dx = xi - xj
                dy = yi - yj
                dz = zi - zj
                if wraps:
                    dx, dy, dz = delta(dx, dy, dz, gf)
                r2 = dx * dx + dy * dy + dz * dz
                if r2 < s2 and j != i:
                    gw = m[j] * gnorm * g(math.sqrt(r2) * inv_h)
                    aj, bj, cj = load(acc_p, j)
                    s += gw * ((ai - aj) * dx + (bi - bj) * dy + (ci - cj) * dz)
                q = advance(cb, q)
        if has_boundary:
            for k in range(b_ncells):
                q, stop = b_first(i, k, cx, cy, cz, gi, rank, bca, bcb)
                while b_more(q, stop):
                    j = b_who(bcb, i, q)
                    xj, yj, zj = load(bpos, j)
                    dx = xi - xj
                    dy = yi - yj
                    dz = zi - zj
                    if wraps:
                        dx, dy, dz = delta(dx, dy, dz, gf)
                    r2 = dx * dx + dy * dy + dz * dz
                    if r2 < s2:
                        gw = bpsi[j] * gnorm * g(math.sqrt(r2) * inv_h)
                        s += gw * (ai * dx + bi * dy + ci * dz)
                    q = b_advance(bcb, q)
        ap = dt * dt * s
        rho0 = prm[P.RHO0]
        residual = rho0 - rho_adv[i] - ap
        e = -residual * prm[P.INV_RHO0]
        if relaxed:
            e = e * inv_gamma
        if not clamp:
            e = abs(e)
        elif e < zero:
            e = zero
        err[i] = e
        d = aii[i]
        pn = zero
        if d < zero:
            pn = p[i] + omega * residual / d
            if chebyshev:
                pn = w * (pn - p_prev[i]) + p_prev[i]
        if clamp and pn < zero:
            pn = zero
        p_new[i] = pn

    return solve
