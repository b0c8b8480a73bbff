"""Implicit incompressible SPH (Ihmsen et al. 2014; thesis 2.2.9, algorithm 4.5):
relaxed Jacobi on the pressure Poisson equation, warm-started from the last step's
pressure, iterated until the mean compression error is below ``max_error``; the
density-invariance part of the source relaxed as in Asai et al. 2012 and the walls'
pressure mirrored hydrostatically (Band et al. 2018).

The bodies and the equations are in ``sphnumba.loops.iisph``.
"""

from __future__ import annotations

import math

from ..loops.elementwise import make_add_scalar_body
from ..loops.iisph import (
    make_iisph_predict_body,
    make_iisph_pressure_acc_body,
    make_iisph_solve_body,
)
from .incompressible import IncompressibleSolver
from .pcisph import worst_mode_ratio


class IISPH(IncompressibleSolver):
    """IISPH: options max_error (mean compression, default 0.1 %), max_iterations (300),
    min_iterations (2), omega (Jacobi relaxation; default min(0.5, 1.5 / R), R the worst
    lattice mode's response: 0.5 in 2D and 0.31 in 3D at h = 1.3 dx),
    warm_start (factor on the last step's pressure, 0.5 as in Ihmsen et al.),
    relaxation (gamma in (0, 1]: the fraction of the present density deviation one step
    removes, Asai et al. 2012; default 0.3; 1 is the classic IISPH source),
    neighbour_list (True: the solver's bodies walk neighbour lists built once a step, the
    same sums in the same order as the cells, ~5 times fewer candidates in 3D; False:
    they walk the cells), chebyshev (rho in (0, 1): Chebyshev semi-iterative acceleration
    of the Jacobi sweeps for an iteration matrix of spectral radius rho, default 0.95;
    None: plain relaxed Jacobi), pressure_cfl (dt <= pressure_cfl h / sqrt(g D0), D0 the
    starting fluid's depth; default 0.5, None: off; ``IncompressibleSolver.time_step``)."""

    name = "iisph"
    warm_pressure = True
    error_kind = "mean"
    # hydrostatic mirroring (Band et al. 2018): with plain mirroring (p_b = p_i) the first
    # fluid row must carry the missing rho g dx/2 itself, which read +1.3 % on the floor
    # of the 2D tank and, with the unrelaxed source, its wall rows oscillated. Measured
    # in the 2D tank at rest (H/dx = 40, 2 s, CPU, float64 and float32, dt 1.4 ms to
    # the default): hydrostatic mirroring with relaxation 0.3 kept kinetic energy at
    # 3e-4 J and the floor within 0.7 %; either change alone left 0.04-4 J and -33..+15 %
    wall_model = "hydrostatic_mirror"
    # omega None: min(0.5, 1.5 / R) with R the worst pressure mode's response on the full
    # lattice (``worst_mode_ratio``): on that lattice a_ii = -dt^2 m^2/rho^2 sum|gradW|^2
    # and the mode p_i = cos(k.x_i) is an eigenvector of A with eigenvalue
    # -dt^2 m^2/rho^2 |sum_j gradW_ij sin(k.r_ij)|^2, so one Jacobi sweep multiplies it
    # by 1 - omega R(k); 1.5 / R damps the worst by -0.5 per sweep. Cubic spline, h = 1.3
    # dx: 0.5 in 2D (Ihmsen et al.'s value; R = 2.88), 0.31 in 3D (R = 4.91), where 0.5
    # diverged in the first steps of the 3D dam break (above 2 / R = 0.41).
    # chebyshev: p_k+1 = w_k+1 (J(p_k) - p_k-1) + p_k-1 with J the relaxed Jacobi sweep,
    # w_1 = 1, w_2 = 2 / (2 - rho^2), w_k+1 = 4 / (4 - rho^2 w_k) (Golub & Varga 1961's
    # semi-iterative method; Wang 2015 uses it for position-based dynamics). The sweep's
    # true spectral radius, 1 - omega R(k) at the column's smoothest mode, is 0.997 for
    # the 2D tank (H/dx = 40) and 0.998 for thesis scene 3, but with the pressure clamp
    # and few sweeps a smaller rho is safer. Measured (CPU): 2D tank at rest, 2 s, mean
    # sweeps per step 48 (Jacobi) -> 21.5 / 15.6 / 12.3 / 9.0 at rho 0.9 / 0.95 / 0.97 /
    # 0.99, floor pressure -0.23 % -> -0.73 / +0.22 / -1.15 / -2.00 %, kinetic energy
    # 3.4e-4 J -> 3.7e-4 / 3.8e-4 / 5.8e-4 / 8.4e-3 J; scene 3's first 12 steps 77 -> 29
    # sweeps per step at 0.95 (18 at 0.98); the 32k 3D dam break 8.5 -> 3.8
    # max_iterations 300: a 1 m column at rest started from p = 0 (H/dx = 80, the
    # deep-column-at-rest stability case) needs 142 sweeps in its fourth step, after the
    # diluted mean criterion let the first three stop at 2-4 sweeps; with 100 it missed
    # the 0.1 % once (0.112 %). A converged step stops where it did, so the cap costs only
    # steps that would otherwise miss the tolerance.
    defaults = {**IncompressibleSolver.defaults, "omega": None, "warm_start": 0.5,
                "relaxation": 0.3, "neighbour_list": True, "chebyshev": 0.95,
                "max_iterations": 300}

    @classmethod
    def validate_options(cls, options: dict) -> None:
        super().validate_options(options)
        w = options["omega"]
        if w is not None and not (isinstance(w, (int, float)) and math.isfinite(w)
                                  and 0 < w <= 1):
            raise ValueError(f"omega (Jacobi relaxation) must lie in (0, 1], got {w!r}")
        ws = options["warm_start"]
        if not (isinstance(ws, (int, float)) and math.isfinite(ws) and 0 <= ws <= 1):
            raise ValueError(f"warm_start (factor on the last pressure) must lie in [0, 1], "
                             f"got {ws!r}")
        c = options["chebyshev"]
        if c is not None and not (isinstance(c, (int, float)) and not isinstance(c, bool)
                                  and math.isfinite(c) and 0 < c < 1):
            raise ValueError(f"chebyshev (spectral radius of the Jacobi sweep) must lie in "
                             f"(0, 1), or be None for plain Jacobi; got {c!r}")
        g = options["relaxation"]
        if not (isinstance(g, (int, float)) and not isinstance(g, bool) and math.isfinite(g)
                and 0 < g <= 1):
            raise ValueError(f"relaxation (fraction of the density deviation removed per "
                             f"step) must lie in (0, 1], got {g!r}; 1 is the classic IISPH "
                             "source, 0.3 the default")

    def __init__(self, sim, **options):
        super().__init__(sim, **options)
        if self.options["omega"] is None:
            sc = sim.scene
            r = worst_mode_ratio(sc.kernel, sim.dim, sc.h_factor)
            self.options["omega"] = min(0.5, 1.5 / r)
        feat = self._features()
        key = (feat["dim"], feat["dtype"], feat["kernel"], self.walk, feat["has_boundary"])
        relax = float(self.options["relaxation"])
        self.predict = sim.be.compile_body(
            make_iisph_predict_body(*key, **self.periodic_kw, relax=relax))
        self.pressure_acc = sim.be.compile_body(
            make_iisph_pressure_acc_body(*key, **self.periodic_kw, walls=self.wall_model))
        self.cheb = self.options["chebyshev"]
        self.solve = sim.be.compile_body(
            make_iisph_solve_body(*key[:4], **self.pressure_kw, relax=relax,
                                  chebyshev=self.cheb is not None))
        if self.cheb is not None:
            self.add_scratch("p_prev")
        self.add_scratch("rho_adv")
        self.add_scratch("aii")
        # the step's fixed sums G_f and G_f + G_b, and the per-neighbour factors of the
        # sweeps, m p/rho^2 (ping-pong with the pressure) and m a_p
        self.add_scratch("sf", vector=True)
        self.add_scratch("st", vector=True)
        self.add_scratch("mpr2")
        self.add_scratch("mpr2_new")
        self.add_scratch("macc", vector=True)
        # the error of the first sweeps is read only from one sweep before the count of
        # the last step (each reading waits for the device): see ``solve_pressure``
        self._last_iterations = 0
        # a fluid without free surface (clamp off) fills a closed or periodic domain,
        # where pressure is defined up to a constant: the density source must have zero
        # mean, or the Jacobi sweeps move the pressure level without bound
        self.closed = not sim.clamp_negative_pressure
        if self.closed:
            self.add_scalar = sim.be.compile_body(make_add_scalar_body(sim.dtype))

    def solve_pressure(self, dt) -> tuple[int, float, float]:
        """Relaxed Jacobi sweeps (Chebyshev-accelerated unless ``chebyshev`` is None)
        until the mean compression error <= max_error."""
        s = self.sim
        f = s.fluid
        o = self.options
        grid, walls = self.walk_grid_args, self.walk_boundary_args
        omega = s.dtype(o["omega"])
        self.predict(f.n, s.prm, dt, s.dtype(o["warm_start"]), f["pos"], f["vel"], f["acc"],
                     f["rho"], f["m"], f["p"], self.rho_adv, self.aii, self.sf, self.st,
                     self.mpr2, *grid, *walls)
        if self.closed:
            # rho_adv += rho0 - mean(rho_adv): in a closed domain the mean of the advected
            # density is fixed by the volume, so its departure from rho0 is the summation's
            # bias on the current particle arrangement, not a compression to remove
            total, _ = s.be.sum_and_max(self.rho_adv, f.n)
            self.add_scalar(f.n, self.rho_adv, s.dtype(s.scene.fluid.rho0 - total / f.n))
        it = 0
        w = 1.0
        r2 = 0.0 if self.cheb is None else float(self.cheb) ** 2
        # reading the error waits for the device (and costs a reduction): the first one
        # is read at half the last step's count, which consecutive steps rarely undercut
        # (an extra sweep costs more than the reading it saves); a step that would have
        # converged earlier does the sweeps up to there all the same, ending more accurate
        check_from = max(o["min_iterations"], self._last_iterations // 2)
        while True:
            it += 1
            if self.cheb is not None:
                w = 1.0 if it == 1 else (2.0 / (2.0 - r2) if it == 2 else 4.0 / (4.0 - r2 * w))
            prev = f["p"] if it == 1 or self.cheb is None else self.p_prev
            self.sweep(dt, omega, s.dtype(w), prev)
            if it >= check_from or it >= o["max_iterations"]:
                mean, top = self.errors()
                done = it >= o["min_iterations"] and mean <= o["max_error"]
                if done or it >= o["max_iterations"] or not math.isfinite(mean):
                    # p and acc_p are the iterate whose error was measured
                    self._last_iterations = it
                    return it, mean, top
            self.mpr2, self.mpr2_new = self.mpr2_new, self.mpr2
            if self.cheb is None:
                self.swap_pressure()
            else:
                old = f.replace("p", self.p_new)
                self.p_new, self.p_prev = self.p_prev, old

    def state_dict(self) -> dict:
        """The last step's sweep count, which sets where the next step starts reading
        its errors (a restart then takes the same sweeps as the run it continues)."""
        return {**super().state_dict(), "last_iterations": int(self._last_iterations)}

    def load_state_dict(self, state: dict) -> None:
        """Restore ``state_dict``'s sweep count (0 if the checkpoint has none)."""
        super().load_state_dict(state)
        self._last_iterations = int(state.get("last_iterations", 0))

    def sweep(self, dt, omega, w, prev) -> None:
        """One sweep: the pressure acceleration of the current pressures, then the
        Jacobi update (weight ``w`` on it against the iterate ``prev``) into ``p_new`` and
        its errors into ``err``; ``dt`` [s], ``omega``, ``w`` in the run's dtype."""
        s = self.sim
        f = s.fluid
        self.pressure_acceleration()
        self.solve(f.n, s.prm, dt, omega, f["pos"], f["rho"], f["m"], self.acc_p, self.macc,
                   self.st, self.rho_adv, self.aii, f["p"], self.p_new, self.mpr2_new,
                   self.err, w, prev, *self.walk_grid_args)

    def pressure_acceleration(self) -> None:
        """acc_p = -sum_j m_j (p_i/rho_i^2 + p_j/rho_j^2) grad W_ij with the walls'
        pressure mirrored hydrostatically, from the step's G_f and the pressures' m p/rho^2
        (``sphnumba.loops.iisph``); also m acc_p for the sweep."""
        s = self.sim
        f = s.fluid
        self.pressure_acc(f.n, s.prm, f["pos"], f["rho"], f["p"], f["m"], self.mpr2, self.sf,
                          self.acc_p, self.macc, *self.walk_grid_args,
                          *self.walk_boundary_args)
