"""The Simulation: a scene on a backend, advanced by a solver, watched by observers."""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass

import numpy as np

from .backends import get_backend
from .neighbours.grid import Grid
from .neighbours.search import NeighbourSearch, static_cell_ranges, validate_strategy
from .periodic import domain_check_bounds, periodic_wrap
from .physics import params as P
from .physics.eos import tait_stiffness
from .physics.kernels import kernel_shape, lattice_moments
from .scene.scene import Scene
from .shifting import check_shifting, particle_shifting
from .solvers import solver_class
from .start_checks import check_coincident, check_start_density
from .state import ParticleSet
from .steplog import StepLog

DTYPES = {"float32": np.float32, "float64": np.float64}
DENSITY = ("summation", "shepard")


class SimulationError(RuntimeError):
    """The run cannot continue (NaN, particles leaving the domain); the message says where."""


@dataclass
class _Observer:
    fn: Callable
    every_steps: int | None
    every_time: float | None
    next_time: float = 0.0


def _dtype(dtype, backend: str) -> type:
    if dtype is None:
        return np.float32 if backend == "cuda" else np.float64
    if isinstance(dtype, str):
        if dtype not in DTYPES:
            raise ValueError(f"dtype must be 'float32' or 'float64', got {dtype!r}")
        return DTYPES[dtype]
    dt = np.dtype(dtype).type
    if dt not in (np.float32, np.float64):
        raise ValueError(f"dtype must be float32 or float64, got {dtype!r}")
    return dt


def _step_to(remaining: float, dt: float) -> float:
    """The step [s] towards an end ``remaining`` seconds away, given the stable step
    ``dt`` [s]: the remaining time split into the fewest equal steps no longer than dt
    (to 1e-9), so that the run lands on its end without a sliver of a last step.
    PCISPH and IISPH remove a step's density error within that step, by a pressure that
    grows as 1/dt^2: a last step of 3 % of dt left a pressure tens of times hydrostatic
    in a tank at rest. While the stable step holds, the steps stay equal from step to
    step, each at least (n - 1)/n of dt for n steps to go."""
    if remaining <= dt:
        return max(remaining, 1e-12)
    return remaining / math.ceil(remaining / dt - 1e-9)


class Simulation:
    """Run ``scene`` with ``solver`` on ``backend``.

    solver: "wcsph" (more registered in ``sphnumba.solvers.SOLVERS``); backend: "cpu" |
    "cuda"; neighbours: "zsort" | "linked_list" | "brute"; dtype: float32 | float64
    (default float64 on the CPU, float32 on CUDA); dt: fixed time step [s] or None for
    the adaptive one (``cfl`` on (c0 + |v|max), ``force_cfl`` on sqrt(h/|a|max), viscous
    limit 0.125 h^2/nu, at most ``max_dt``); density: "summation" | "shepard";
    skin [m] / rebuild_every / reorder_every: see ``sphnumba.neighbours.search``;
    lattice_normalise: scale W and grad W so that their discrete moments are exact on the
    initial particle lattice (removes a resolution-independent ~1 % pressure bias);
    clamp_negative_pressure: pressures below zero are set to zero (free surfaces); False
    for a fluid filling a closed or periodic domain, where PCISPH and IISPH then also
    count expansion as density error and IISPH keeps its density source mean-free.
    A scene's emitters (``Scene.add_emitter``) add particles after steps
    (``sphnumba.emission``); ``n_fluid`` is the current count. shifting: particle-shifting
    coefficient A (0: off; for flows without a free surface, see ``sphnumba.shifting``).
    Periodic scene axes (``Scene.set_periodic``) wrap positions after each step
    (``sphnumba.periodic``). compensated: add each step's drift to the positions in
    compensated (Kahan) form, keeping the rounding residual in the fluid field
    ``pos_err`` [m], for float32 runs of slow flows that move a particle by a few units
    in the last place per step. Off by default (None or False): in the float32
    Poiseuille channel it cut IISPH's cross-flow by a quarter to a third but raised
    PCISPH's by half (validation/README.md, session 18).
    """

    #: optional ``mark(phase)`` callable; the benchmark uses it to time phases
    phase_timer: Callable[[str], None] | None = None
    #: optional ``sphnumba.checkpoint.Checkpointer`` (see ``enable_checkpoints``)
    checkpointer = None
    #: the scene's emitters at run time (``sphnumba.emission.EmitterSet``), None without
    emitters = None
    #: the scene's outflow (``sphnumba.outflow.Outflow``), None unless Scene.outflow
    outflow = None

    def __init__(self, scene: Scene, solver: str = "wcsph", backend: str = "cpu",
                 neighbours: str = "zsort", dtype=None, dt: float | None = None,
                 cfl: float = 0.25, force_cfl: float = 0.25, max_dt: float = 1e-2,
                 density: str = "summation", skin: float = 0.0, rebuild_every: int = 1,
                 reorder_every: int = 10, clamp_negative_pressure: bool = True,
                 lattice_normalise: bool = True, solver_options: dict | None = None,
                 shifting: float = 0.0, compensated: bool | None = None):
        # every constructor argument but the scene, so that a checkpoint can rebuild the run
        self.init_args = {k: v for k, v in locals().items() if k not in ("self", "scene")}
        if not isinstance(scene, Scene):
            raise TypeError(f"scene must be a sphnumba.Scene, got {type(scene).__name__}")
        cls = solver_class(solver)
        validate_strategy(neighbours, skin, rebuild_every, reorder_every)
        if density not in DENSITY:
            raise ValueError(f"density must be one of {DENSITY}, got {density!r}")
        for name, v in (("cfl", cfl), ("force_cfl", force_cfl), ("max_dt", max_dt)):
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ValueError(f"{name} must be a positive number, got {v!r}")
        if cfl > 1.0:
            raise ValueError(f"cfl must be <= 1 for stability, got {cfl}")
        if dt is not None and not (math.isfinite(dt) and dt > 0):
            raise ValueError(f"dt must be a positive time step in seconds or None, got {dt!r}")
        self.dtype = _dtype(dtype, backend)
        self.be = get_backend(backend)
        self.backend = backend
        self.scene = scene
        self.solver_name = solver
        self.neighbour_strategy = neighbours
        self.fixed_dt = dt
        self.cfl, self.force_cfl, self.max_dt = float(cfl), float(force_cfl), float(max_dt)
        self.shepard = density == "shepard"
        self.density_method = density
        self.clamp_negative_pressure = clamp_negative_pressure
        self.lattice_normalise = lattice_normalise
        self.shifting = check_shifting(shifting)
        if compensated is not None and not isinstance(compensated, bool):
            raise ValueError(f"compensated must be True, False or None, got {compensated!r}")
        self.compensated = bool(compensated)
        self.options = dict(skin=skin, rebuild_every=rebuild_every, reorder_every=reorder_every)

        built = scene.build(compressible=cls.acoustic_cfl)
        check_coincident(built.fluid_pos, scene.dx)  # before compiling anything
        self.built = built
        self.dim = scene.dim
        self.c0 = built.c0
        self.n_wall = built.n_wall
        self.lo, self.hi = built.lo, built.hi
        self.grid = Grid(self.dim, tuple(self.lo), tuple(self.hi), scene.support + skin,
                         periodic=scene.periodic_axes)
        self._solver_cls = cls
        if getattr(scene, "emitters", None):
            from .emission import EmitterSet

            self.emitters = EmitterSet(scene, built.n_fluid)
        self._setup_state(built)
        if scene.outflow:
            from .outflow import Outflow

            self.outflow = Outflow(self.fluid)
        if self.emitters is not None:
            self.emitters.start(self)
        self.neigh = NeighbourSearch(self.be, self.grid, neighbours, self.fluid, self.dtype,
                                     skin, rebuild_every, reorder_every)
        self._setup_walls(built)
        self._wrap = periodic_wrap(self)
        self.solver = cls(self, **(solver_options or {}))
        self._shift = particle_shifting(self, self.shifting)
        self.t = 0.0
        self.step_count = 0
        self.diagnostics: dict = {}
        self.step_log = StepLog()
        self._observers: list[_Observer] = []
        g = float(np.linalg.norm(scene.gravity))
        v0 = built.fluid_vel
        vmax0 = 0.0 if v0 is None or v0.size == 0 else float(np.sqrt((v0**2).sum(axis=0)).max())
        self.dt = self.fixed_dt or self.solver.time_step(self._speed_bound(vmax0), g)
        self.neigh.update(force=True)
        check_start_density(self)
        self.solver.prime()
        self._wall_time = 0.0

    def _speed_bound(self, vmax: float) -> float:
        """The speed [m/s] the next time step must resolve: vmax, or an emitter's jet."""
        return vmax if self.emitters is None else max(vmax, self.emitters.max_speed)

    @property
    def n_fluid(self) -> int:
        """Number of fluid particles now (emitters add to it)."""
        return self.fluid.n

    def _mark(self, phase: str) -> None:
        if self.phase_timer is not None:
            self.phase_timer(phase)

    # -- set-up ---------------------------------------------------------------------
    def _setup_state(self, built) -> None:
        be, dt, dim, n = self.be, self.dtype, self.dim, built.n_fluid
        room = n + (self.emitters.due_count() if self.emitters is not None else 0)
        f = self.fluid = ParticleSet("fluid", be, n, dim, capacity=room)
        f.register("pos", built.fluid_pos, vector=True, dtype=dt, unit="m")
        f.register("vel", built.fluid_vel, vector=True, dtype=dt, unit="m/s")
        # acc and rho are recomputed every step after the sort and before any use, so a
        # sort need not move them; p too, unless the solver warm-starts from it
        f.register("acc", vector=True, dtype=dt, permuted=False, unit="m/s^2")
        f.register("rho", built.fluid_rho, dtype=dt, permuted=False, unit="kg/m^d")
        f.register("p", dtype=dt, permuted=self._solver_cls.warm_pressure, unit="Pa")
        f.register("m", built.fluid_mass, dtype=dt, unit="kg")
        f.register("id", np.arange(n, dtype=np.int32), dtype=np.int32)
        if self.compensated:
            f.register("pos_err", vector=True, dtype=dt, unit="m")
        self._no_err = be.asarray(np.zeros((dim, 0), dtype=dt))
        if self.shepard:
            f.register("rho_sum", dtype=dt, permuted=False, unit="kg/m^d")
        sc = self.scene
        ks = kernel_shape(sc.kernel, dim, dt)
        prm = np.zeros(P.COUNT)
        prm[P.H] = sc.h
        prm[P.INV_H] = 1.0 / sc.h
        # Normalise W and grad W on the initial lattice (a constant factor per kernel and
        # h/dx; keeps the pair terms symmetric): see docs/theory/wcsph.md
        w_sum, g_moment = lattice_moments(ks, sc.h_factor) if self.lattice_normalise else (1, 1)
        prm[P.W_NORM] = ks.w_norm(sc.h) / w_sum
        prm[P.G_NORM] = ks.g_norm(sc.h) / g_moment
        prm[P.SUPPORT2] = sc.support**2
        prm[P.RHO0] = sc.fluid.rho0
        prm[P.INV_RHO0] = 1.0 / sc.fluid.rho0
        prm[P.TAIT_B] = tait_stiffness(sc.fluid.rho0, self.c0)
        prm[P.C0] = self.c0
        prm[P.ALPHA] = sc.fluid.alpha
        prm[P.WALL_ALPHA] = sc.fluid.wall_alpha_value
        prm[P.NU] = sc.fluid.nu
        prm[P.WALL_NU] = sc.fluid.wall_nu_value
        prm[P.EPS2] = 0.01 * sc.h**2
        prm[P.GX : P.GX + dim] = sc.gravity
        prm[P.VORTEX_AZ] = 1.0
        if sc.vortex is not None:
            v = sc.vortex
            prm[P.VORTEX_CX : P.VORTEX_CX + dim] = v.centre
            if v.axis is not None:
                prm[P.VORTEX_AX : P.VORTEX_AX + 3] = v.axis
            prm[P.VORTEX_OMEGA] = v.strength if v.enabled else 0.0
            prm[P.VORTEX_INV_R2] = 1.0 / v.radius**2
        self.prm_host = prm
        self.prm = be.asarray(prm.astype(dt))
        lo, hi = self._check_bounds = domain_check_bounds(self.lo, self.hi, sc.periodic_axes)
        self.lo_dev = be.asarray(lo.astype(dt))
        self.hi_dev = be.asarray(hi.astype(dt))
        self.stats = be.asarray(np.zeros(3, dtype=dt))

    def _setup_walls(self, built) -> None:
        be, dt, dim = self.be, self.dtype, self.dim
        sc_rho0 = self.scene.fluid.rho0
        w = self.walls = ParticleSet("boundary", be, built.n_wall or 1, dim)
        if built.n_wall:
            order, start, count = static_cell_ranges(self.grid, built.wall_pos)
            w.register("pos", built.wall_pos[:, order], vector=True, dtype=dt, unit="m")
            w.register("vol", built.wall_vol[order], dtype=dt, unit="m^d")
            w.register("mass", sc_rho0 * built.wall_vol[order], dtype=dt, unit="kg")
            w.register("id", order.astype(np.int32), dtype=np.int32)
            w.register("p", dtype=dt, unit="Pa")
            w.register("pr2", dtype=dt, unit="Pa m^6/kg^2")
            self.wall_start = be.asarray(start)
            self.wall_count = be.asarray(count)
        else:
            w.register("pos", np.zeros((dim, 1)), vector=True, dtype=dt)
            w.register("vol", np.zeros(1), dtype=dt)
            w.register("mass", np.zeros(1), dtype=dt)
            w.register("p", np.zeros(1), dtype=dt)
            w.register("pr2", np.zeros(1), dtype=dt)
            self.wall_start = be.asarray(np.zeros(1, np.int32))
            self.wall_count = be.asarray(np.zeros(1, np.int32))
        self.wall_args = (w["pos"], w["mass"], self.wall_start, self.wall_count)
        #: the walls' extrapolated no-slip velocities [m/s] (sphnumba.loops.wall_velocity),
        #: allocated only for a scene whose walls exert viscous stress
        slip = not (built.n_wall and self.scene.fluid.wall_nu_value > 0)
        self.wall_vel = be.asarray(np.zeros((dim, 1 if slip else built.n_wall), dtype=dt))

    def set_vortex(self, enabled: bool | None = None, strength: float | None = None) -> None:
        """Switch the scene's vortex on or off, or change its angular velocity [1/s],
        between steps (no recompilation: one small parameter copy)."""
        v = self.scene.vortex
        if v is None:
            raise ValueError("this scene has no vortex: add one with Scene.set_vortex before "
                             "building the Simulation")
        if enabled is not None:
            if not isinstance(enabled, bool):
                raise ValueError(f"enabled must be True or False, got {enabled!r}")
            v.enabled = enabled
        if strength is not None:
            if isinstance(strength, bool) or not isinstance(strength, (int, float)) \
                    or not math.isfinite(strength):
                raise ValueError(f"strength must be a finite angular velocity [1/s], "
                                 f"got {strength!r}")
            v.strength = float(strength)
        self.prm_host[P.VORTEX_OMEGA] = v.strength if v.enabled else 0.0
        self.be.copy_into(self.prm, self.prm_host.astype(self.dtype))
        if self.fixed_dt is None:
            self.dt = min(self.dt, self.solver.time_step(0.0, 0.0))

    # -- observers -------------------------------------------------------------------
    def add_observer(self, fn: Callable, every_steps: int | None = None,
                     every_time: float | None = None) -> None:
        """Call ``fn(sim)`` every ``every_steps`` steps or every ``every_time`` simulated
        seconds (and once at the start of ``run``)."""
        if (every_steps is None) == (every_time is None):
            raise ValueError("give exactly one of every_steps or every_time")
        if every_steps is not None and (not isinstance(every_steps, int) or every_steps < 1):
            raise ValueError(f"every_steps must be an integer >= 1, got {every_steps!r}")
        if every_time is not None and not (math.isfinite(every_time) and every_time > 0):
            raise ValueError(f"every_time must be a positive time in seconds, got {every_time!r}")
        self._observers.append(_Observer(fn, every_steps, every_time, self.t))

    def _notify(self, force: bool = False) -> None:
        for ob in self._observers:
            if ob.every_steps is not None:
                due = self.step_count % ob.every_steps == 0
            else:
                due = self.t >= ob.next_time - 1e-12 * max(1.0, self.t)
                if due:
                    ob.next_time += ob.every_time * max(
                        1, math.floor((self.t - ob.next_time) / ob.every_time) + 1)
            if due or force:
                ob.fn(self)
        if self.checkpointer is not None:  # last, so that it saves the observers' new state
            self.checkpointer.after_notify(self)

    def position_residual(self) -> object:
        """The compensated drift's residual [m] (the fluid's ``pos_err``, shaped like
        ``pos``), or an array with no columns without compensation: what the integrator
        and PCISPH's position prediction take. Fetch it anew each step: sorts swap the
        fields' arrays."""
        return self.fluid["pos_err"] if self.compensated else self._no_err

    # -- stepping --------------------------------------------------------------------
    def step(self) -> dict:
        """Advance one time step; returns the step's diagnostics."""
        t0 = time.perf_counter()
        dt = self.dt
        self.neigh.phase_timer = self.phase_timer
        self.neigh.update()
        self._mark("neighbours")
        diag = self.solver.accelerations(dt)
        dt = diag.get("dt", dt)  # shorter where the pressure solve had to halve it
        f = self.fluid
        self.be.integrate(f.n, f["pos"], f["vel"], f["acc"], self.dtype(dt), self.lo_dev,
                          self.hi_dev, self.stats, self.position_residual())
        vmax2, amax2, bad = (float(x) for x in self.be.to_host(self.stats))
        self._mark("integrate")
        if bad > 0 or not (math.isfinite(vmax2) and math.isfinite(amax2)):
            if self.outflow is None or not self.outflow.remove(self):
                self._fail(int(bad))
        vmax, amax = math.sqrt(vmax2), math.sqrt(amax2)
        moved = vmax * dt
        if self._shift is not None:
            moved += self._shift.apply(dt, vmax)
            self._mark("shift")
        if self._wrap is not None:
            self._wrap(f.n, f["pos"], self.neigh.gf)
        self.neigh.moved(moved)
        self.t += dt
        self.step_count += 1
        if self.emitters is not None:  # new particles enter between steps
            self.emitters.emit(self, dt)
            self._mark("emit")
        self.dt = self.fixed_dt or self.solver.time_step(self._speed_bound(vmax), amax)
        diag = dict(diag, dt=dt, vmax=vmax, amax=amax)
        self.diagnostics = diag
        self.step_log.append(self.step_count, self.t, diag)
        self._wall_time += time.perf_counter() - t0
        return diag

    def _fail(self, bad: int) -> None:
        pos = self.fluid.host("pos")
        vel = self.fluid.host("vel")
        ids = self.fluid.host("id")
        lo, hi = self._check_bounds[0][:, None], self._check_bounds[1][:, None]
        wrong = ~np.all((pos >= lo) & (pos < hi), axis=0) | ~np.all(np.isfinite(vel), axis=0)
        k = np.flatnonzero(wrong)[:5]

        def fmt(v) -> str:
            return "(" + ", ".join(f"{float(x):.6g}" for x in v) + ")"

        speed = np.sqrt((vel.astype(np.float64) ** 2).sum(axis=0))
        where = "; ".join(f"id {int(ids[i])} at {fmt(pos[:, i])}, {speed[i]:.3g} m/s"
                          for i in k)
        vmax = float(self.diagnostics.get("vmax", float("nan")))  # nan before step 1
        before = ""
        if math.isfinite(vmax) and self.c0:
            before = (f" Before this step the fastest particle moved at {vmax:.3g} m/s, "
                      f"{vmax / self.c0:.2f} c0")
            if self.solver_name == "wcsph" and vmax > 0.1 * self.c0:
                before += ("; weakly compressible SPH assumes under 0.1 c0: raise "
                           "Scene.max_speed (c0 = 10 max_speed) or Scene.c0")
            before += "."
        msg = (
            f"step {self.step_count + 1} (t = {self.t:.6g} s): {int(wrong.sum())} fluid "
            f"particles left the domain {fmt(self.lo)}..{fmt(self.hi)} or became NaN "
            f"({where}).{before} Reduce the time step (cfl) or enlarge Scene.domain."
        )
        if self.checkpointer is not None:
            msg += " " + self.checkpointer.save_failure(self, msg)
        raise SimulationError(msg)

    def run(self, t_end: float, progress: bool | Callable = False) -> Simulation:
        """Advance until simulated time ``t_end`` [s]; observers fire as registered.

        progress: True prints a progress bar to stderr; a callable gets ``(sim, t_end)``
        after every step.
        """
        if not (isinstance(t_end, (int, float)) and math.isfinite(t_end)):
            raise ValueError(f"t_end must be a finite time in seconds, got {t_end!r}")
        if t_end < self.t:
            raise ValueError(f"t_end = {t_end} s lies before the current time {self.t} s")
        if progress is True:
            from .progress import ProgressBar

            progress = ProgressBar()
        if self.step_count == 0:
            self._notify()
        while self.t < t_end - 1e-12 * max(1.0, t_end):
            if self.fixed_dt is None:
                self.dt = _step_to(t_end - self.t, self.dt)
            self.step()
            self._notify()
            if progress:
                progress(self, t_end)
        if progress and hasattr(progress, "close"):
            progress.close()
        return self

    # -- checkpoints -----------------------------------------------------------------
    def checkpoint(self, path, overwrite: bool = False) -> None:
        """Write the complete state to the HDF5 checkpoint ``path`` now (atomically: a
        temporary file renamed over ``path``); see ``sphnumba.checkpoint``."""
        from .checkpoint import save_checkpoint
        from .io.hdf5 import check_writable

        save_checkpoint(self, check_writable(path, overwrite))

    def enable_checkpoints(self, path, every_time: float | None = None,
                           overwrite: bool = False):
        """Write a checkpoint to ``path`` every ``every_time`` simulated seconds (None:
        only when a step fails); returns the ``sphnumba.checkpoint.Checkpointer``."""
        from .checkpoint import Checkpointer

        self.checkpointer = Checkpointer(path, every_time, overwrite=overwrite, start=self.t)
        return self.checkpointer

    @classmethod
    def resume(cls, path, allow_failed: bool = False) -> Simulation:
        """The simulation saved in checkpoint ``path``, state restored bit for bit, its
        HDF5 writers and checkpoints re-attached (see ``sphnumba.checkpoint.restore``)."""
        from .checkpoint import restore

        return restore(path, allow_failed=allow_failed)

    # -- results ---------------------------------------------------------------------
    def fields(self, sort_by_id: bool = True) -> dict[str, np.ndarray]:
        """Host copies of the fluid fields (pos, vel, rho, p, m, id, ...), in id order."""
        out = self.fluid.host_all()
        out.pop("rho_sum", None)
        out.pop("pos_err", None)
        if sort_by_id:
            o = np.argsort(out["id"], kind="stable")
            out = {k: (v[:, o] if v.ndim == 2 else v[o]) for k, v in out.items()}
        return out

    def wall_fields(self) -> dict[str, np.ndarray]:
        """Host copies of the wall particles' position [m], volume [m^d], mass [kg] and
        pressure [Pa] (extrapolated from the fluid, Adami et al. 2012)."""
        if self.n_wall == 0:
            z = np.zeros(0)
            return {"pos": np.zeros((self.dim, 0)), "vol": z, "mass": z, "p": z}
        self.solver.refresh_wall_pressure()
        return {k: self.walls.host(k) for k in ("pos", "vol", "mass", "p")}

    @property
    def wall_time(self) -> float:
        """Wall-clock seconds spent in ``step``."""
        return self._wall_time

    def describe(self) -> dict:
        """Parameters of this run (for files and reports)."""
        return {
            "solver": self.solver_name,
            "backend": self.backend,
            "neighbours": self.neighbour_strategy,
            "dtype": np.dtype(self.dtype).name,
            "density": self.density_method,
            "lattice_normalise": self.lattice_normalise,
            "shifting": self.shifting,
            "solver_options": dict(getattr(self.solver, "options", {})),
            "dt": self.fixed_dt,
            "cfl": self.cfl,
            "force_cfl": self.force_cfl,
            "c0": self.c0,
            "h": self.scene.h,
            "kernel": self.scene.kernel,
            "fluid": asdict(self.scene.fluid),
            "n_fluid": self.n_fluid,
            "n_wall": self.n_wall,
            **({} if self.outflow is None else {
                "outflow_removed": self.outflow.removed,
                "outflow_mass_removed": self.outflow.mass_removed}),
            **self.options,
        }
