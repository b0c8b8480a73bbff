"""Predictive-corrective incompressible SPH (Solenthaler & Pajarola 2009; thesis 2.2.8,
algorithm 4.4): predict positions, correct the pressure by delta times the predicted
density error, until the maximum compression error is below ``max_error``.

delta comes from a prototype particle with a full neighbourhood on the initial
lattice (their eq. 8): delta = rho0^2 / (2 dt^2 m^2 (|sum grad W|^2 + sum |grad W|^2)).
"""

from __future__ import annotations

import math

import numpy as np

from ..loops.elementwise import make_zero_body
from ..loops.pcisph import make_pcisph_correct_body, make_predict_positions_body
from ..physics import params as P
from ..physics.kernels import kernel_shape
from .incompressible import IncompressibleSolver


def prototype_stiffness(kernel: str, dim: int, h_over_dx: float, dx: float,
                        g_norm: float) -> float:
    """|sum_j grad W_ij|^2 + sum_j |grad W_ij|^2 [1/m^(2d+2)] for a particle with a full
    cubic-lattice neighbourhood of spacing ``dx`` [m] (``g_norm``: grad W = g_norm g(q) r)."""
    shape = kernel_shape(kernel, dim, np.float64)
    reach = int(math.ceil(shape.support * h_over_dx)) + 1
    r = np.arange(-reach, reach + 1, dtype=float)
    pts = np.stack([g.ravel() for g in np.meshgrid(*([r] * dim), indexing="ij")]) * dx
    dist = np.sqrt(np.sum(pts**2, axis=0))
    keep = (dist > 0) & (dist < shape.support * h_over_dx * dx)
    pts, q = pts[:, keep], dist[keep] / (h_over_dx * dx)
    grad = g_norm * np.array([shape.g(v) for v in q]) * pts
    s = grad.sum(axis=1)
    return float(s @ s + np.sum(grad * grad))


class PCISPH(IncompressibleSolver):
    """PCISPH: options max_error (max compression, default 1 %), max_iterations (50),
    min_iterations (3, as in Solenthaler & Pajarola)."""

    name = "pcisph"
    warm_pressure = False
    error_kind = "max"
    # the hydrostatic difference over the pair makes the wall carry the weight of a
    # column at rest exactly (wall force / weight 0.973 -> 1.000 at H/dx = 40), which
    # removes a +7 % bottom-pressure bias of plain mirroring under PCISPH
    wall_model = "hydrostatic_mirror"
    defaults = {"max_error": 1e-2, "max_iterations": 50, "min_iterations": 3}

    def __init__(self, sim, **options):
        super().__init__(sim, **options)
        feat = self._features()
        be, dim = sim.be, sim.dim
        self.predict_positions = be.compile_body(make_predict_positions_body(dim, sim.dtype))
        self.correct = be.compile_body(make_pcisph_correct_body(
            dim, feat["dtype"], feat["kernel"], feat["traversal"], feat["has_boundary"],
            **self.pressure_kw))
        self.zero = be.compile_body(make_zero_body(dim, sim.dtype))
        self.add_scratch("pos_pred", vector=True)
        sc = sim.scene
        k = prototype_stiffness(sc.kernel, dim, sc.h_factor, sc.dx, sim.prm_host[P.G_NORM])
        m = sc.fluid.rho0 * sc.dx**dim
        self.delta_dt2 = sc.fluid.rho0**2 / (2.0 * m * m * k)  # delta * dt^2 [Pa s^2 m^d/kg]

    def solve_pressure(self, dt) -> tuple[int, float, float]:
        """Predict-correct until the max compression error <= max_error."""
        s = self.sim
        f = s.fluid
        o = self.options
        grid, walls = self.grid_args, self.boundary_args
        delta = s.dtype(self.delta_dt2 / (float(dt) ** 2))
        self.zero(f.n, self.acc_p)
        s.be.fill(f["p"], s.dtype(0))
        it = 0
        while True:
            it += 1
            self.predict_positions(f.n, dt, f["pos"], f["vel"], f["acc"], self.acc_p,
                                   self.pos_pred)
            self.correct(f.n, s.prm, delta, self.pos_pred, f["m"], f["p"], self.p_new,
                         self.err, *grid, *walls)
            mean, top = self.errors()
            done = it >= o["min_iterations"] and top <= o["max_error"]
            if done or it >= o["max_iterations"] or not math.isfinite(top):
                # acc_p and p are those of the prediction whose error was measured
                return it, mean, top
            self.swap_pressure()
            self.pressure_acceleration()
