"""Density bodies: summation (thesis eq. 2.16), its Shepard-normalised form (eq. 2.19),
and the Akinci et al. (2012) boundary volume psi_b.

Signature shared by the fluid density bodies::

    body(i, prm, pos, m, rho_in, rho_out, p, gf, gi, rank, ca, cb, bpos, bpsi, bca, bcb)
"""

from __future__ import annotations

import math
from functools import cache

from .._jit import physics, typed
from ..physics import params as P
from ..physics.eos import make_tait
from ..physics.kernels import kernel_shape
from .traversal import make_traversal, wall_traversal


@cache
def make_density_body(
    dim: int, dtype: type, kernel: str, traversal: str, has_boundary: bool,
    normalise: bool, clamp_negative: bool, eos: bool = True, periodic: tuple = (),
):
    """Density of fluid particle i, then (if ``eos``) its Tait pressure into ``p``.

    normalise=False: rho_i = sum_j m_j W_ij + sum_b psi_b W_ib (``rho_in`` unused).
    normalise=True:  rho_i = (sum_j m_j W_ij + sum_b psi_b W_ib)
                             / (sum_j m_j/rho_j W_ij + sum_b psi_b/rho0 W_ib),
    with rho_j = ``rho_in`` from a summation pass (Shepard filter, thesis eq. 2.19).
    ``periodic``: the axes that wrap around (``sphnumba.loops.traversal``).
    """
    f = kernel_shape(kernel, dim, dtype).f
    t = make_traversal(traversal, dim, dtype, periodic)
    tb = make_traversal(wall_traversal(traversal), dim, dtype, periodic)
    load, cell_of, ncells, _, _, more, advance = t.unpack()
    b_ncells, _, _, b_more, b_advance = tb.unpack()[2:]
    first, who, b_first, b_who = t.first, t.who, tb.first, tb.who
    delta = t.delta
    wraps = bool(periodic)  # False: the bounded code, unchanged
    tait = make_tait(dtype, clamp_negative)
    (zero,) = typed(dtype, 0)

    @physics
    def density(i, prm, pos, m, rho_in, rho_out, p, gf, gi, rank, ca, cb, bpos, bpsi, bca, bcb):
        xi, yi, zi = load(pos, i)
        cx, cy, cz = cell_of(xi, yi, zi, gf, gi)
        inv_h = prm[P.INV_H]
        s2 = prm[P.SUPPORT2]
        num = zero
        den = zero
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
                if r2 < s2:
                    w = m[j] * f(math.sqrt(r2) * inv_h)
                    num += w
                    if normalise:
                        den += w / rho_in[j]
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
                        w = bpsi[j] * f(math.sqrt(r2) * inv_h)
                        num += w
                        if normalise:
                            den += w * prm[P.INV_RHO0]
                    q = b_advance(bcb, q)
        rho = num * prm[P.W_NORM]
        if normalise:
            rho = num / den
        rho_out[i] = rho
        if eos:
            p[i] = tait(rho, prm[P.INV_RHO0], prm[P.TAIT_B])

    return density


@cache
def make_boundary_volume_body(dim: int, dtype: type, kernel: str, periodic: tuple = ()):
    """psi_b = rho0 / sum_k W_bk over boundary neighbours k, self included
    (Akinci et al. 2012, eq. 4-5). Signature ``(i, prm, bpos, bpsi, gf, gi, rank, bca, bcb)``;
    ``periodic``: the axes that wrap around."""
    f = kernel_shape(kernel, dim, dtype).f
    tb = make_traversal("ranges", dim, dtype, periodic)
    load, cell_of, b_ncells, b_cell_rank_at, b_span, b_more, b_advance = tb.unpack()
    delta = tb.delta
    wraps = bool(periodic)  # False: the bounded code, unchanged
    (zero,) = typed(dtype, 0)

    @physics
    def boundary_volume(i, prm, bpos, bpsi, gf, gi, rank, bca, bcb):
        xi, yi, zi = load(bpos, i)
        cx, cy, cz = cell_of(xi, yi, zi, gf, gi)
        inv_h = prm[P.INV_H]
        s2 = prm[P.SUPPORT2]
        acc = zero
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
                    acc += f(math.sqrt(r2) * inv_h)
                j = b_advance(bcb, j)
        bpsi[i] = prm[P.RHO0] / (acc * prm[P.W_NORM])

    return boundary_volume


@cache
def make_wall_pressure_body(dim: int, dtype: type, kernel: str, traversal: str,
                            clamp_negative: bool, periodic: tuple = (),
                            wall_density: str = "tait"):
    """Wall pressure extrapolated from the fluid (Adami, Hu & Adams 2012, eq. 27), for a
    static wall (a_w = 0):

        p_w = (sum_f p_f W_wf + g . sum_f rho_f (x_w - x_f) W_wf) / sum_f W_wf,

    then rho_w from the inverse Tait equation (eq. 28). Writes ``bp[w] = p_w`` and
    ``bpr2[w] = p_w / rho_w^2``, the wall's share of the symmetric pressure term. The wall
    masses stay rho0 V_w: Adami et al. sum a number density, in which a wall particle
    counts as a fluid particle would. Masses rho_w V_w that followed this pressure, used
    by the next step's density sum, made a delayed feedback that pumped energy into
    fluid between walls (docs/theory/wcsph.md, "Walls"). Signature
    ``(i, prm, bpos, bp, bpr2, pos, rho, p, gf, gi, rank, ca, cb)``.
    ``periodic``: the axes that wrap around. ``wall_density``: "tait" (eq. 28, for a
    fluid whose density follows the Tait equation: WCSPH) or "fluid", the Shepard mean
    of the neighbouring fluid densities, sum_f rho_f W_wf / sum_f W_wf, for a solver
    whose density is held near rho0 by its pressure solve rather than tied to the
    pressure (PCISPH): there eq. 28 would give the wall a density below its
    neighbours' compressed one, and the wall term p_w / rho_w^2 pushes harder than the
    fluid's own.
    """
    if wall_density not in ("tait", "fluid"):
        raise ValueError(f"wall_density must be 'tait' or 'fluid', got {wall_density!r}")
    tait = wall_density == "tait"
    f = kernel_shape(kernel, dim, dtype).f
    t = make_traversal(traversal, dim, dtype, periodic)
    load, cell_of, ncells, cell_rank_at, span, more, advance = t.unpack()
    delta = t.delta
    wraps = bool(periodic)  # False: the bounded code, unchanged
    zero, one, inv_gamma = typed(dtype, 0, 1, 1.0 / 7.0)

    @physics
    def wall_pressure(i, prm, bpos, bp, bpr2, pos, rho, p, gf, gi, rank, ca, cb):
        xi, yi, zi = load(bpos, i)
        cx, cy, cz = cell_of(xi, yi, zi, gf, gi)
        inv_h = prm[P.INV_H]
        s2 = prm[P.SUPPORT2]
        gx = prm[P.GX]
        gy = prm[P.GY]
        gz = prm[P.GZ]
        sw = zero
        sp = zero
        sr = zero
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
                if r2 < s2:
                    w = f(math.sqrt(r2) * inv_h)
                    sw += w
                    sp += (p[j] + rho[j] * (gx * dx + gy * dy + gz * dz)) * w
                    if not tait:
                        sr += rho[j] * w
                j = advance(cb, j)
        pw = zero
        if sw > zero:
            pw = sp / sw
        if clamp_negative and pw < zero:
            pw = zero
        if tait:
            rw = prm[P.RHO0] * math.pow(pw / prm[P.TAIT_B] + one, inv_gamma)
        elif sw > zero:
            rw = sr / sw
        else:
            rw = prm[P.RHO0]
        bp[i] = pw
        bpr2[i] = pw / (rw * rw)

    return wall_pressure
