"""Pair terms of the momentum equation, per dtype.

Each returns the scalar that multiplies a vector (grad W or v_ij) for the pair
(i, j), so the loop bodies stay dimension-generic.
"""

from __future__ import annotations

from functools import cache

from .._jit import physics, typed


@cache
def make_terms(dtype: type):
    """Build the pair terms for ``dtype``; returns a dict of compiled functions."""
    zero, half = typed(dtype, 0, 0.5)

    @physics
    def pressure_pair(pi_rho2, pj_rho2, m_j):
        """-m_j (p_i/rho_i^2 + p_j/rho_j^2): the symmetric pressure term
        (Monaghan 1992; thesis eq. 2.20)."""
        return -m_j * (pi_rho2 + pj_rho2)

    @physics
    def artificial_viscosity_pair(vdotr, r2, rho_mean, m_j, alpha, c0, h, eps2):
        """-m_j Pi_ij with Pi_ij = -alpha c0 h (v.r)/(r^2 + eps^2) / rho_mean for approaching pairs
        (Monaghan 1992, eq. 4.1, linear term only); zero for receding pairs."""
        if vdotr >= zero:
            return zero
        mu = h * vdotr / (r2 + eps2)
        return m_j * alpha * c0 * mu / rho_mean

    @physics
    def laminar_viscosity_pair(rdotgradw, r2, rho_i, rho_j, m_j, nu, eps2):
        """Morris, Fox & Zhu (1997) eq. 8 with mu = rho nu:
        m_j nu (rho_i + rho_j)/(rho_i rho_j) (r.gradW)/(r^2 + eps^2), multiplies v_ij."""
        return m_j * nu * (rho_i + rho_j) / (rho_i * rho_j) * rdotgradw / (r2 + eps2)

    @physics
    def boundary_pressure_pair(pi_rho2, psi_b):
        """-2 psi_b p_i/rho_i^2: the symmetric pressure term against a boundary particle of
        mass psi_b (Akinci et al. 2012, eq. 10) with its pressure and density mirrored from
        the fluid particle, p_b = p_i, rho_b = rho_i (Band et al. 2018, sec. 3), so that a
        uniform pressure exerts no net force next to a wall."""
        return -(psi_b + psi_b) * pi_rho2

    @physics
    def hydrostatic_mirror_pair(p_i, rho_i, g_dot_r, psi_b):
        """-psi_b (p_i + p_b)/rho_i^2 against a boundary particle b with rho_b = rho_i and
        the pressure mirrored from i plus the hydrostatic difference over the pair,
        p_b = max(0, p_i - rho_i g.(x_i - x_b)) (``g_dot_r`` = g.(x_i - x_b)): the
        hydrostatic pressure boundary of Band et al. 2018 (sec. 3.2) and Adami et al.
        2012 (eq. 27) applied per pair, so that a fluid at rest in a hydrostatic pressure
        field feels the same push from the wall as from more fluid."""
        p_b = p_i - rho_i * g_dot_r
        if p_b < zero:
            p_b = zero
        return -psi_b * (p_i + p_b) / (rho_i * rho_i)

    @physics
    def mean(a, b):
        """Arithmetic mean."""
        return half * (a + b)

    return {
        "pressure_pair": pressure_pair,
        "artificial_viscosity_pair": artificial_viscosity_pair,
        "laminar_viscosity_pair": laminar_viscosity_pair,
        "boundary_pressure_pair": boundary_pressure_pair,
        "hydrostatic_mirror_pair": hydrostatic_mirror_pair,
        "mean": mean,
    }
