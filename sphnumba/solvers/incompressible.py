"""What PCISPH and IISPH share: density without an equation of state, the
non-pressure accelerations, the pressure acceleration they iterate on, the
ping-pong pressure buffers, convergence options and per-step diagnostics.

A solver built on this class implements only ``solve_pressure``.
"""

from __future__ import annotations

import math

import numpy as np

from ..loops.elementwise import make_add_body
from .base import Solver


class IncompressibleSolver(Solver):
    """Iterative pressure solver base: ``accelerations`` = a_adv + a_p(p), with p from
    ``solve_pressure``; the time step is limited by the flow speed, not by c0."""

    acoustic_cfl = False
    #: name of the error that ``max_error`` bounds ("mean" or "max" compression)
    error_kind = "mean"
    # pressure_cfl: dt <= pressure_cfl h / sqrt(g D0), D0 the starting fluid's extent along
    # gravity: the velocity limit leaves a column at rest unlimited, and a deep one then
    # rings and blows up (``time_step``)
    defaults = {"max_error": 1e-3, "max_iterations": 100, "min_iterations": 2,
                "pressure_cfl": 0.5}

    @classmethod
    def validate_options(cls, options: dict) -> None:
        me = options["max_error"]
        if not (isinstance(me, (int, float)) and math.isfinite(me) and 0 < me < 1):
            raise ValueError(f"max_error is a relative density error in (0, 1), got {me!r}"
                             " (0.001 means 0.1 %)")
        for k in ("max_iterations", "min_iterations"):
            v = options[k]
            if not isinstance(v, (int, np.integer)) or isinstance(v, bool) or v < 1:
                raise ValueError(f"{k} must be an integer >= 1, got {v!r}")
        pc = options["pressure_cfl"]
        if pc is False:  # a scene file (TOML has no null) switches the limit off so
            pc = options["pressure_cfl"] = None
        if pc is not None and not (isinstance(pc, (int, float)) and not isinstance(pc, bool)
                                   and math.isfinite(pc) and 0 < pc <= 2):
            raise ValueError(f"pressure_cfl (time-step limit on the pressure's speed "
                             f"sqrt(p/rho0)) must lie in (0, 2], or be None (false in a "
                             f"scene file) to switch the limit off; got {pc!r}")
        if options["min_iterations"] > options["max_iterations"]:
            raise ValueError(f"min_iterations ({options['min_iterations']}) exceeds "
                             f"max_iterations ({options['max_iterations']})")

    def __init__(self, sim, **options):
        super().__init__(sim, **options)
        be = sim.be
        self.density = self.compile_density(normalise=False, eos=False)
        self.normalise = self.compile_density(normalise=True, eos=False) if sim.shepard else None
        self.nonpressure = self.compile_forces(pressure=False)
        self.pressure_acc = self.compile_pressure_acceleration()
        self.add = be.compile_body(make_add_body(sim.dim, sim.dtype))
        self.add_scratch("acc_p", vector=True)
        self.add_scratch("p_new")
        self.add_scratch("err")
        self.unconverged_steps = 0
        self._wall_reading = None
        #: the start's hydrostatic head rho0 |g| D0 [Pa], which sets the pressure limit
        self.p_head = self._hydrostatic_head()

    def _hydrostatic_head(self) -> float:
        """rho0 |g| D0 [Pa], D0 [m] the extent of the starting fluid along gravity plus one
        spacing (0 without gravity or fluid)."""
        s = self.sim
        g = np.asarray(s.scene.gravity, dtype=float)
        gn = float(np.linalg.norm(g))
        if gn == 0.0 or s.fluid.n == 0:
            return 0.0
        depth = s.fluid.host("pos").T @ (g / gn)
        extent = float(depth.max() - depth.min()) + s.scene.dx
        return s.scene.fluid.rho0 * gn * extent

    def state_dict(self) -> dict:
        """The start's hydrostatic head (a restart built from the checkpoint's particles
        keeps the time-step limit of the run it continues)."""
        return {**super().state_dict(), "p_head": float(self.p_head)}

    def load_state_dict(self, state: dict) -> None:
        """Restore ``state_dict``'s head (kept as computed where the checkpoint has
        none)."""
        super().load_state_dict(state)
        self.p_head = float(state.get("p_head", self.p_head))

    def time_step(self, vmax: float, amax: float) -> float:
        """The base limits (flow speed, force, viscosity) and the pressure limit
        pressure_cfl h / sqrt(p_head / rho0) = pressure_cfl h / sqrt(|g| D0) [s].

        Measured on a narrow 2D column 1 m deep at rest (``validation/deep_column.py``,
        docs/validation/deep-column-2d-cpu): IISPH blew up at dt sqrt(g D0) / h = 1.25
        and 1.9 (H/dx = 80), stayed at rest at 0.96 and 0.5, and at H/dx = 160 threw
        particles at 1.3 m/s at 0.73 before settling; the default 0.5 keeps a factor 2.
        The head is the start's, fixed: a limit that followed each step's highest
        pressure shrank dt at every pressure peak, the pressure warm-started from the
        longer step kicked the column, and H/dx = 160 blew up at step 100."""
        dt = super().time_step(vmax, amax)
        pc = self.options["pressure_cfl"]
        if pc is None or self.p_head <= 0.0:
            return dt
        speed = math.sqrt(self.p_head / self.sim.scene.fluid.rho0)
        return min(dt, pc * self.sim.scene.h / speed)

    @property
    def pressure_kw(self) -> dict:
        """Keywords of the pressure-solve bodies beyond the features: the periodic axes,
        and ``clamp=False`` when the Simulation lets pressures go negative (a fluid
        without free surface); empty for a bounded scene with the default clamp, so
        that it compiles what it compiled before."""
        kw = dict(self.periodic_kw)
        if not self.sim.clamp_negative_pressure:
            kw["clamp"] = False
        return kw

    def prime(self) -> None:
        """Nothing to prime: each step's solve starts from the state it is given."""

    def refresh_wall_pressure(self) -> None:
        """The walls' pressure as a reading (Adami extrapolation from the fluid, masses
        unchanged), computed only when someone reads it (probes, output)."""
        if self.sim.n_wall == 0:
            return
        if self._wall_reading is None:
            self._wall_reading = self.compile_wall_pressure()
        self.update_wall_pressure(self._wall_reading)

    # -- pieces for solve_pressure -----------------------------------------------------
    def pressure_acceleration(self) -> None:
        """acc_p = -sum_j m_j (p_i/rho_i^2 + p_j/rho_j^2) grad W_ij, walls mirrored."""
        s = self.sim
        f = s.fluid
        self.pressure_acc(f.n, s.prm, f["pos"], f["vel"], f["rho"], f["p"], f["m"], self.acc_p,
                          *self.walk_grid_args, *self.walk_boundary_args, s.walls["pr2"],
                          s.wall_vel)

    def swap_pressure(self) -> None:
        """Make ``p_new`` the pressure (and the old pressure the next scratch buffer)."""
        self.p_new = self.sim.fluid.replace("p", self.p_new)

    def errors(self) -> tuple[float, float]:
        """(mean, max) of the compression errors in ``err`` (one small device copy)."""
        n = self.sim.fluid.n
        total, top = self.sim.be.sum_and_max(self.err, n)
        return total / n, top

    def solve_pressure(self, dt) -> tuple[int, float, float]:
        """Fill the fluid's ``p`` and ``self.acc_p`` (consistent with each other);
        returns (iterations, mean error, max error)."""
        raise NotImplementedError

    # -- the step ----------------------------------------------------------------------
    def accelerations(self, dt: float) -> dict:
        """Density, a_adv, the pressure solve, acc = a_adv + a_p; returns diagnostics,
        among them the step ``dt`` [s] the pressure was solved for (``dt`` halved
        ``halvings`` times where the solve missed its tolerance)."""
        s = self.sim
        f = s.fluid
        self.density_pass()
        s._mark("density")
        self.update_wall_velocity()
        self.nonpressure(f.n, s.prm, f["pos"], f["vel"], f["rho"], f["p"], f["m"], f["acc"],
                         *self.walk_grid_args, *self.walk_boundary_args, s.walls["pr2"],
                         s.wall_vel)
        s._mark("forces")
        # a solve that misses max_error is solved again at half the step, up to
        # ``halvings`` times (an option only of solvers whose solve starts afresh each
        # call, ``warm_pressure = False``; never under a fixed dt): nothing but the
        # pressure depends on dt before the integration
        halvings = self.options.get("halvings", 0) if s.fixed_dt is None else 0
        halved, iterations = 0, 0
        while True:
            it, mean, top = self.solve_pressure(s.dtype(dt))
            iterations += it
            error = mean if self.error_kind == "mean" else top
            if (error <= self.options["max_error"] or halved >= halvings
                    or not (math.isfinite(mean) and math.isfinite(top))):
                break
            dt, halved = 0.5 * dt, halved + 1
        it = iterations
        s._mark("pressure")
        self.add(f.n, f["acc"], self.acc_p)
        s._mark("forces")
        if not (math.isfinite(mean) and math.isfinite(top)):
            from ..simulation import SimulationError

            raise SimulationError(
                f"{self.name}: the pressure solve produced a non-finite density error at "
                f"step {s.step_count + 1} (t = {s.t:.6g} s, dt = {dt:.3g} s) after {it} "
                "iterations. Reduce the time step (cfl) or check the scene for overlapping "
                "or isolated particles.")
        converged = error <= self.options["max_error"]
        if not converged:
            self.unconverged_steps += 1
        return {"iterations": it, "error": error, "error_mean": mean, "error_max": top,
                "converged": converged, "dt": dt, "halvings": halved}
