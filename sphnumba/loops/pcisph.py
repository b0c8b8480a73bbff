"""PCISPH bodies (Solenthaler & Pajarola 2009, "Predictive-corrective incompressible
SPH"; thesis 2.2.8, algorithm 4.4).

Each iteration predicts positions with the current pressure accelerations,
x*_i = x_i + dt (v_i + dt (a_adv,i + a_p,i)) (their eq. 3 with symplectic Euler), sums
the density at x* over the neighbours found at x (fluid and static boundary), and
corrects the pressure by p_i += delta (rho*_i - rho0) (their eq. 8), clamped at zero
for the free surface. delta is precomputed on a prototype particle with a full
neighbourhood, bounded so that no pressure mode of its lattice grows (the 3D case; see
``sphnumba.solvers.pcisph``).

Signatures::

    predict_positions(i, dt, pos, pos_err, vel, acc, acc_p, pos_pred)
    correct(i, prm, delta, pos_pred, m, p, p_new, err, gf, gi, rank, ca, cb,
            bpos, bpsi, bca, bcb)
"""

from __future__ import annotations

import math
from functools import cache

from .._jit import physics, typed
from ..physics import params as P
from ..physics.kernels import kernel_shape
from .traversal import make_traversal


@cache
def make_predict_positions_body(dim: int, dtype: type):
    """x* = x + dt (v + dt (a_adv + a_p)) [m] into ``pos_pred`` (one body per dtype).
    With the compensated drift (``pos_err`` has columns) its residual joins the drift, so
    that x* is the position the step will store: the pressure corrects the density
    where the particles will be, not one rounding away."""

    @physics
    def predict_positions(i, dt, pos, pos_err, vel, acc, acc_p, pos_pred):
        comp = pos_err.shape[1] > 0
        for a in range(dim):
            drift = dt * (vel[a, i] + dt * (acc[a, i] + acc_p[a, i]))
            if comp:
                drift += pos_err[a, i]
            pos_pred[a, i] = pos[a, i] + drift

    return predict_positions


@cache
def make_pcisph_correct_body(dim: int, dtype: type, kernel: str, traversal: str,
                             has_boundary: bool, periodic: tuple = (), clamp: bool = True):
    """Predicted density at ``pos_pred`` and the pressure correction: writes
    p_new = max(0, p + delta (rho* - rho0)) [Pa] and the compression error
    max(0, rho* - rho0)/rho0 [-] to ``err``. ``clamp=False`` (no free surface):
    p_new = p + delta (rho* - rho0), error |rho* - rho0|/rho0."""
    f = kernel_shape(kernel, dim, dtype).f
    t = make_traversal(traversal, dim, dtype, periodic)
    tb = make_traversal("ranges", dim, dtype, periodic)
    load, cell_of, ncells, cell_rank_at, span, more, advance = t.unpack()
    b_ncells, b_cell_rank_at, b_span, b_more, b_advance = tb.unpack()[2:]
    separation = t.delta  # (the argument delta is PCISPH's stiffness)
    wraps = bool(periodic)  # False: the bounded code, unchanged
    (zero,) = typed(dtype, 0)

    @physics
    def correct(i, prm, delta, pos_pred, m, p, p_new, err, gf, gi, rank, ca, cb, bpos, bpsi,
                bca, bcb):
        xi, yi, zi = load(pos_pred, i)
        cx, cy, cz = cell_of(xi, yi, zi, gf, gi)
        inv_h = prm[P.INV_H]
        s2 = prm[P.SUPPORT2]
        num = zero
        for k in range(ncells):
            r = cell_rank_at(k, cx, cy, cz, gi, rank)
            j, stop = span(ca, cb, r)
            while more(j, stop):
                xj, yj, zj = load(pos_pred, j)
                dx = xi - xj
                dy = yi - yj
                dz = zi - zj
                if wraps:
                    dx, dy, dz = separation(dx, dy, dz, gf)
                r2 = dx * dx + dy * dy + dz * dz
                if r2 < s2:
                    num += m[j] * f(math.sqrt(r2) * inv_h)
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
                        dx, dy, dz = separation(dx, dy, dz, gf)
                    r2 = dx * dx + dy * dy + dz * dz
                    if r2 < s2:
                        num += bpsi[j] * f(math.sqrt(r2) * inv_h)
                    j = b_advance(bcb, j)
        drho = num * prm[P.W_NORM] - prm[P.RHO0]
        e = drho * prm[P.INV_RHO0]
        if not clamp:
            e = abs(e)
        elif e < zero:
            e = zero
        err[i] = e
        pn = p[i] + delta * drho
        if clamp and pn < zero:
            pn = zero
        p_new[i] = pn

    return correct
