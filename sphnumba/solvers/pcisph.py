"""Predictive-corrective incompressible SPH (Solenthaler & Pajarola 2009; thesis 2.2.8,
algorithm 4.4): predict positions, correct the pressure by delta times the predicted
density error, until the maximum compression error is below ``max_error``.

delta comes from a prototype particle with a full neighbourhood on the initial
lattice (their eq. 8): delta = rho0^2 / (2 dt^2 m^2 (|sum grad W|^2 + sum |grad W|^2)),
bounded so that the linearised correction damps every pressure mode of that lattice
(``worst_mode_ratio``): delta = rho0^2 / (dt^2 m^2 max(2 S, (2/3) R S)) with
S = sum |grad W|^2 and R the worst mode's response over S. In 2D with the cubic spline
at h = 1.3 dx (R = 2.88) this is their delta unchanged; in 3D (R = 4.91) their delta
amplifies the mode k dx = (0.79, 0.79, 0.79) by -1.45 per iteration, which made the
iteration diverge in the first step of a block at rest (thesis scene 3), and the bound
gives 1.64 x smaller delta.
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
    grad = g_norm * dx * _lattice_gradients(kernel, dim, h_over_dx)[1]
    s = grad.sum(axis=1)
    return float(s @ s + np.sum(grad * grad))


def _lattice_gradients(kernel: str, dim: int, h_over_dx: float) -> tuple[np.ndarray, np.ndarray]:
    """Offsets (dim, n) [dx] of a lattice particle's neighbours and g(q) r there (grad W
    up to the factor g_norm dx)."""
    shape = kernel_shape(kernel, dim, np.float64)
    reach = int(math.ceil(shape.support * h_over_dx)) + 1
    r = np.arange(-reach, reach + 1, dtype=float)
    pts = np.stack([g.ravel() for g in np.meshgrid(*([r] * dim), indexing="ij")])
    dist = np.sqrt(np.sum(pts**2, axis=0))
    keep = (dist > 0) & (dist < shape.support * h_over_dx)
    pts = pts[:, keep]
    return pts, np.array([shape.g(v) for v in dist[keep] / h_over_dx]) * pts


def worst_mode_ratio(kernel: str, dim: int, h_over_dx: float) -> float:
    """max_k |sum_j gradW_ij sin(k.r_ij)|^2 / sum_j |gradW_ij|^2 [-] on the full lattice.

    The linearised PCISPH correction of a pressure mode p_i = cos(k.x_i) on the lattice
    multiplies it by 1 - delta dt^2 m^2 |g(k)|^2 / rho0^2, g(k) = sum_j gradW_ij
    sin(k.r_ij) (the density response of the symmetric pressure force; Solenthaler &
    Pajarola 2009, eqs. 5-7, with the pressure a plane wave instead of uniform). With their
    delta (eq. 8) that is 1 - |g(k)|^2 / (2 sum_j |gradW_ij|^2): a ratio above 4 makes
    the iteration diverge. Cubic spline, h = 1.3 dx: 2.88 in 2D, 4.91 in 3D (at
    k dx = (0.79, 0.79, 0.79)). Found on a grid over the quarter/octant of wave vectors,
    then refined around the best."""
    pts, grad = _lattice_gradients(kernel, dim, h_over_dx)
    s2 = float(np.sum(grad * grad))

    def best(axes):
        k = np.stack([g.ravel() for g in np.meshgrid(*axes, indexing="ij")])
        gk = grad @ np.sin(pts.T @ k)  # (dim, n_k)
        v = np.sum(gk * gk, axis=0)
        i = int(np.argmax(v))
        return float(v[i]), k[:, i]

    n = 33 if dim == 3 else 129
    step = math.pi / (n - 1)
    v, k = best([np.linspace(0.0, math.pi, n)] * dim)
    for _ in range(3):
        v, k = best([np.linspace(c - step, c + step, 9) for c in k])
        step /= 4
    return v / s2


#: delta is at most 1 / (MODE_DAMPING x the worst mode's response): the worst mode is
#: multiplied by 1 - 1/MODE_DAMPING = -0.5 per iteration (S&P's delta gives -0.44 in 2D)
MODE_DAMPING = 2.0 / 3.0


class PCISPH(IncompressibleSolver):
    """PCISPH: options max_error (max compression, default 1 %), max_iterations (50),
    min_iterations (3, as in Solenthaler & Pajarola), pressure_cfl (dt <= pressure_cfl
    h / sqrt(g D0), D0 the starting fluid's depth; default 0.5, None: off), halvings
    (2: a step whose solve misses max_error in max_iterations is solved again, from
    p = 0, at half the step, up to twice; 0: off), walls (the walls' pressure in the
    pressure force: "hydrostatic_mirror", the default, p_b = p_i - rho_i g.(x_i - x_b)
    per pair; "adami", extrapolated from the fluid after every correction, the walls
    taking the density of the fluid beside them)."""

    #: the values of the option ``walls``
    WALLS = ("hydrostatic_mirror", "adami")

    @property
    def wall_model(self) -> str:
        """The walls' pressure in the pressure acceleration: the option ``walls``."""
        return self.options["walls"]

    name = "pcisph"
    warm_pressure = False
    error_kind = "max"
    # walls "hydrostatic_mirror": the hydrostatic difference over the pair makes the
    # wall carry the weight of a column at rest exactly (wall force / weight
    # 0.973 -> 1.000 at H/dx = 40), which removes a +7 % bottom-pressure bias of plain
    # mirroring under PCISPH. "adami": the walls' pressure extrapolated from the fluid
    # (Adami et al. 2012, eq. 27) after every correction, what keeps a narrow deep
    # column at rest (validation/README.md, session 19), with the walls' density the
    # Shepard mean of the fluid's beside them, not eq. 28's Tait inverse: PCISPH's fluid
    # sits up to 1 % compressed whatever its pressure, and the Tait wall, lighter than
    # that, read the 2D tank's floor 0.49 % low at H/dx = 60 (+0.04 % now; session 21)
    # halvings 2: the 3D dam break at a/4 (stability case dam-break-3d-long) met the far
    # wall in a step that reached 1.32 % after 50 iterations (66 to reach 1 %) and
    # raised the kinetic energy by 60 % (100 % at 66); the same run at 0.75 x dt
    # passed. A solve from p = 0 depends on dt alone, so the step is solved again at
    # dt / 2 before anything moves
    defaults = {**IncompressibleSolver.defaults, "max_error": 1e-2, "max_iterations": 50,
                "min_iterations": 3, "halvings": 2, "walls": "hydrostatic_mirror"}

    @classmethod
    def validate_options(cls, options: dict) -> None:
        super().validate_options(options)
        if options["walls"] not in cls.WALLS:
            raise ValueError(f"walls (the walls' pressure in PCISPH's pressure force) must "
                             f"be one of {', '.join(map(repr, cls.WALLS))}, got "
                             f"{options['walls']!r}")
        h = options["halvings"]
        if not isinstance(h, (int, np.integer)) or isinstance(h, bool) or not 0 <= h <= 10:
            raise ValueError(f"halvings (how often a step whose pressure solve misses "
                             f"max_error is solved again at half the time step) must be an "
                             f"integer in 0..10, got {h!r}")

    def __init__(self, sim, **options):
        super().__init__(sim, **options)
        feat = self._features()
        be, dim = sim.be, sim.dim
        self.predict_positions = be.compile_body(make_predict_positions_body(dim, sim.dtype))
        self.correct = be.compile_body(make_pcisph_correct_body(
            dim, feat["dtype"], feat["kernel"], feat["traversal"], feat["has_boundary"],
            **self.pressure_kw))
        self.zero = be.compile_body(make_zero_body(dim, sim.dtype))
        #: the Adami extrapolation run after every correction (walls "adami"), or None
        self.wall_extrapolation = (self.compile_wall_pressure(wall_density="fluid")
                                   if self.wall_model == "adami" else None)
        if self.wall_extrapolation is not None:
            # the walls' reading (probes, output) is the same body: compiled once
            self._wall_reading = self.wall_extrapolation
        self.add_scratch("pos_pred", vector=True)
        sc = sim.scene
        k = prototype_stiffness(sc.kernel, dim, sc.h_factor, sc.dx, sim.prm_host[P.G_NORM])
        m = sc.fluid.rho0 * sc.dx**dim
        # delta * dt^2 [Pa s^2 m^d/kg]: S&P's eq. 8 (2 k) unless a pressure mode of the
        # lattice would be amplified by more than 1/2 per iteration (see worst_mode_ratio)
        stiff = max(2.0 * k, MODE_DAMPING * worst_mode_ratio(sc.kernel, dim, sc.h_factor) * k)
        self.delta_dt2 = sc.fluid.rho0**2 / (m * m * stiff)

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
            self.predict_positions(f.n, dt, f["pos"], s.position_residual(), f["vel"],
                                   f["acc"], self.acc_p, self.pos_pred)
            self.correct(f.n, s.prm, delta, self.pos_pred, f["m"], f["p"], self.p_new,
                         self.err, *grid, *walls)
            mean, top = self.errors()
            done = it >= o["min_iterations"] and top <= o["max_error"]
            if done or it >= o["max_iterations"] or not math.isfinite(top):
                # acc_p and p are those of the prediction whose error was measured
                return it, mean, top
            self.swap_pressure()
            # no-op without walls (the body is None)
            self.update_wall_pressure(self.wall_extrapolation)
            self.pressure_acceleration()
