"""Stability on hard cases: each case a scene, run with one solver, backend and setting,
and judged by the same pass conditions.

Pass conditions (checked on host snapshots every ``SAMPLE_TRAVEL`` dx of travel at the
scene's expected top speed, and at the end; the first one broken is the run's failure,
and the run goes on until the end or a breakdown, ``BREAKDOWNS``, which stops it):

- finite: no NaN or infinity in position, velocity, density or pressure;
- contained: no fluid particle beyond the first row of wall particles of a tank, i.e.
  more than dx/2 outside the tank's inner box on a side with a wall (open sides are
  free), and none inside a solid (the solids of these cases are boxes) or crossing one
  between two snapshots (straight-line paths);
- energy: kinetic energy <= initial kinetic energy + potential energy released + the
  energy an inlet brought in (kinetic plus potential energy of each particle as it
  entered) + ``ENERGY_ALLOWANCE`` of the energy scale E_ref = E_kin(0) + M g L +
  inflow kinetic energy (M the fluid mass, L the height from the lowest floor to the
  highest fluid particle at the start): the elastic energy of a weakly compressible
  start is about g H / (6 c0^2) = 0.1 % of M g H, so a 1 % gain means energy is made;
- density: every step's density error at most the solver's own tolerance
  (``max_error`` of PCISPH and IISPH; WCSPH has none, its largest compression is
  reported);
- no ``SimulationError`` (the engine's NaN and domain checks): caught and recorded with
  its message.

Degenerate starts are expected to be refused before the first step with a message
saying what is wrong (``sphnumba.start_checks``); such a case passes when it is.

Settings: ``cfl`` is the WCSPH CFL number (the constructor accepts up to 1; beyond that
the attribute is set after construction, to find where it breaks); ``dt_factor``
multiplies every limit of the adaptive time-step rule (the iterative solvers' default
is CFL 0.25 on the flow speed, so 4 is the largest the constructor's cfl <= 1 reaches).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

import sphnumba as sph

from ..scene.cases import dam_break, deep_column
from ..scene.lattice import shell_points
from ..scene.solids import data_mesh, solid_bounds, solid_layers
from ..solvers import SOLVERS

#: energy gain allowed, as a fraction of the energy scale E_ref (module docstring)
ENERGY_ALLOWANCE = 0.01
#: snapshot interval: the distance [dx] a particle at the expected top speed travels
SAMPLE_TRAVEL = 0.25
#: settings tried by the sweeps; the project claims stability up to the third entry
CFL_SWEEP = ((0.25, 0.5, 0.75, 1.0, 1.5, 2.0, 3.0, 5.0), 1.0)
DT_SWEEP = ((1.0, 2.0, 4.0, 6.0, 8.0, 12.0), 4.0)
#: sizes: "test" the smallest (tests/test_stability.py), "quick" 2D where the case
#: allows at coarse dx (minutes on 2 CPU cores), "full" 3D and finer (for a GPU)
MODES = ("test", "quick", "full")


# -- barriers -------------------------------------------------------------------------
@dataclass(frozen=True)
class Container:
    """A tank: inner box [lo, hi] [m], ``closed[a, s]`` whether side s (0 low, 1 high) of
    axis a has a wall, ``margin`` [m] beyond the face where its first wall row lies."""

    lo: np.ndarray
    hi: np.ndarray
    closed: np.ndarray
    margin: float

    def depth(self, pos: np.ndarray) -> np.ndarray:
        """How far [m] each position (dim, n) lies beyond the first wall row of a walled
        side (<= 0 inside)."""
        low = np.where(self.closed[:, 0][:, None], (self.lo - self.margin)[:, None] - pos,
                       -np.inf)
        high = np.where(self.closed[:, 1][:, None], pos - (self.hi + self.margin)[:, None],
                        -np.inf)
        return np.max(np.maximum(low, high), axis=0)

    def outside(self, pos: np.ndarray) -> np.ndarray:
        """Mask of the positions (dim, n) beyond a wall's first row."""
        return self.depth(pos) > 0

    def over_the_top(self, pos: np.ndarray) -> np.ndarray:
        """Mask of the positions above the top face of a tank open at the top (they left
        over a wall, not through it)."""
        return (pos[-1] > self.hi[-1]) & (not self.closed[-1, 1])


@dataclass(frozen=True)
class Obstacle:
    """A solid box [lo, hi] [m] that fluid may neither enter nor cross."""

    name: str
    lo: np.ndarray
    hi: np.ndarray

    def inside(self, pos: np.ndarray) -> np.ndarray:
        """Mask of the positions (dim, n) inside the box."""
        return np.all((pos > self.lo[:, None]) & (pos < self.hi[:, None]), axis=0)

    def crossed(self, before: np.ndarray, after: np.ndarray) -> np.ndarray:
        """Mask of the straight paths before -> after (dim, n) that pass from one side of
        the box to the other along some axis with the crossing point within the box's
        extent on the other axes."""
        hit = np.zeros(before.shape[1], dtype=bool)
        mid = 0.5 * (self.lo + self.hi)
        for a in range(before.shape[0]):
            side0, side1 = before[a] < self.lo[a], after[a] < self.lo[a]
            far0, far1 = before[a] > self.hi[a], after[a] > self.hi[a]
            through = (side0 & far1) | (far0 & side1)
            if not through.any():
                continue
            s = (mid[a] - before[a]) / np.where(through, after[a] - before[a], 1.0)
            at = before + s * (after - before)
            others = [b for b in range(before.shape[0]) if b != a]
            within = np.all((at[others] > self.lo[others, None])
                            & (at[others] < self.hi[others, None]), axis=0)
            hit |= through & within
        return hit


def barriers_of(scene) -> tuple[list[Container], list[Obstacle]]:
    """The tanks and (box) solids of ``scene`` as barriers."""
    tanks = []
    for t in scene.tanks:
        closed = np.ones((scene.dim, 2), dtype=bool)
        for s in t.open:
            closed["xyz".index(s[0]), 0 if s[1] == "-" else 1] = False
        tanks.append(Container(np.array(t.lo), np.array(t.hi), closed, 0.5 * scene.dx))
    solids = []
    for s in scene.solids:
        lo, hi = (np.asarray(b, dtype=float) for b in solid_bounds(s, scene.dim))
        if solid_layers(s, scene.dim, scene.default_layers()) > 1:
            # a filled solid's outer row lies dx/2 behind its surface (docs/solids.md), as
            # a tank wall's first row behind its face: the same dx/2 allowance, on the
            # axes along which it is at least 2 dx thick (thinner parts keep one layer on
            # the surface)
            inset = np.where(hi - lo >= 2 * scene.dx, 0.5 * scene.dx, 0.0)
            lo, hi = lo + inset, hi - inset
        solids.append(Obstacle(s.name or "solid", lo, hi))
    return tanks, solids


# -- the checks, on host snapshots ----------------------------------------------------
@dataclass
class Snapshot:
    """Host fields of the fluid in id order at time t [s]: pos, vel (dim, n) [m, m/s],
    rho [kg/m^d], p [Pa], m [kg]."""

    t: float
    pos: np.ndarray
    vel: np.ndarray
    rho: np.ndarray
    p: np.ndarray
    m: np.ndarray

    @classmethod
    def of(cls, sim) -> Snapshot:
        """The current state of Simulation ``sim``."""
        f = sim.fields()
        return cls(sim.t, f["pos"], f["vel"], f["rho"], f["p"], f["m"])

    def kinetic(self) -> float:
        """Kinetic energy [J (per m in 2D)]."""
        return 0.5 * float(np.sum(self.m * np.sum(self.vel**2, axis=0)))

    def potential(self, gravity) -> float:
        """Potential energy -sum m g.x [J (per m in 2D)]."""
        return -float(np.sum(self.m * (np.asarray(gravity) @ self.pos)))


def _fmt(v) -> str:
    return "(" + ", ".join(f"{float(x):.4g}" for x in v) + ")"


def check_finite(s: Snapshot) -> str | None:
    """None, or what is not finite."""
    for name in ("pos", "vel", "rho", "p"):
        a = getattr(s, name)
        bad = ~np.isfinite(a)
        if bad.any():
            k = int(np.flatnonzero(bad.reshape(-1, a.shape[-1]).any(axis=0))[0])
            return f"NaN/inf in {name} of {int(bad.sum())} values (first particle id {k})"
    return None


def check_contained(s: Snapshot, tanks: list[Container], solids: list[Obstacle],
                    before: np.ndarray | None = None) -> str | None:
    """None, or which particles are outside a tank or inside/across a solid. ``before``:
    the positions (dim, n0) at the previous snapshot (for the crossing test; n0 <= n)."""
    for i, tank in enumerate(tanks):
        depth = tank.depth(s.pos)
        out = depth > 0
        if out.any():
            over = out & tank.over_the_top(s.pos)
            through = out & ~over
            k = int(np.argmax(np.where(through, depth, -np.inf)) if through.any()
                    else np.flatnonzero(over)[0])
            how = f"{int(through.sum())} through a wall"
            if over.any():
                how += f", {int(over.sum())} over the top of one"
            return (f"{int(out.sum())} particles outside tank {i} ({how}; deepest id {k} at "
                    f"{_fmt(s.pos[:, k])}, {depth[k] / (2 * tank.margin):.2g} dx beyond the "
                    "first wall row)")
    for sol in solids:
        inside = sol.inside(s.pos)
        if before is not None:
            n0 = before.shape[1]
            inside[:n0] |= sol.crossed(before, s.pos[:, :n0])
        if inside.any():
            k = int(np.flatnonzero(inside)[0])
            return (f"{int(inside.sum())} particles inside or through solid {sol.name!r} "
                    f"(first id {k} at {_fmt(s.pos[:, k])})")
    return None


def energy_excess(kinetic: float, kinetic0: float, released: float, inflow: float,
                  scale: float) -> float:
    """(E_kin - E_kin(0) - released potential energy - inflow energy) / scale [-]."""
    return (kinetic - kinetic0 - released - inflow) / scale


def check_energy(excess: float, allowance: float = ENERGY_ALLOWANCE) -> str | None:
    """None, or the energy gain beyond the allowance."""
    if excess > allowance:
        return (f"kinetic energy exceeds the energy released by {100 * excess:.3g} % of "
                f"E_ref (allowed {100 * allowance:g} %)")
    return None


def check_density_error(errors: np.ndarray, times: np.ndarray, tolerance: float | None,
                        solver: str) -> str | None:
    """None, or the steps whose density error (per step, ``errors``) exceeds the solver's
    ``tolerance`` (None: the solver has none)."""
    if tolerance is None or errors.size == 0:
        return None
    over = errors > tolerance
    if not over.any():
        return None
    k = int(np.flatnonzero(over)[0])
    return (f"density error up to {100 * float(errors.max()):.3g} % above {solver}'s "
            f"tolerance {100 * tolerance:g} % in {int(over.sum())} steps (first at "
            f"t = {times[k]:.4g} s)")


# -- watching a run --------------------------------------------------------------------
#: failure kinds: the pass conditions, the engine's SimulationError, a refused start
FAILURES = ("nan", "through", "energy", "density", "blow-up", "refused")
#: the kinds that mean the run broke down (rather than leaked or missed a tolerance)
BREAKDOWNS = ("nan", "energy", "blow-up")


class CheckFailed(Exception):
    """A pass condition broke during the run: ``kind`` (one of FAILURES) and the
    message saying what."""

    def __init__(self, kind: str, message: str):
        super().__init__(message)
        self.kind = kind


def solver_tolerance(sim) -> float | None:
    """The density-error tolerance the solver iterates to, or None."""
    opts = getattr(sim.solver, "options", {}) or {}
    return float(opts["max_error"]) if "max_error" in opts else None


class Monitor:
    """Observer for every step of ``sim``: books the energy an inlet brings in as
    particles appear, takes snapshots every ``every`` simulated seconds and checks them.
    ``fall`` [m] is the height L of the energy scale."""

    def __init__(self, sim, every: float, fall: float):
        self.tanks, self.solids = barriers_of(sim.scene)
        self.gravity = np.asarray(sim.scene.gravity, dtype=np.float64)
        self.every = every
        s0 = Snapshot.of(sim)
        self.kinetic0 = s0.kinetic()
        self.potential0 = s0.potential(self.gravity)
        self.g = float(np.linalg.norm(self.gravity))
        self.fall = fall
        self.n_seen = s0.m.size
        self.inflow = 0.0
        self.inflow_kinetic = 0.0
        self.tolerance = solver_tolerance(sim)
        self.log_seen = sim.step_log.count
        self.errors: list[np.ndarray] = []
        self.times: list[np.ndarray] = []
        self.before = s0.pos
        self.next = sim.t + every
        self.excess = -math.inf
        self.compression = -math.inf
        self.speed = 0.0
        self.last = s0
        #: (kind, message) of the first condition broken, None while all hold
        self.failure: tuple[str, str] | None = None
        self.check(s0, sim)

    def _book_inflow(self, sim) -> None:
        f = sim.fluid
        ids = f.host("id")
        new = ids >= self.n_seen
        if not new.any():
            return
        m, vel, pos = f.host("m")[new], f.host("vel")[:, new], f.host("pos")[:, new]
        kin = 0.5 * float(np.sum(m * np.sum(vel**2, axis=0)))
        self.inflow += kin - float(np.sum(m * (self.gravity @ pos)))
        self.inflow_kinetic += kin
        self.n_seen = sim.n_fluid

    def __call__(self, sim) -> None:
        if sim.n_fluid > self.n_seen:
            self._book_inflow(sim)
        if sim.t >= self.next - 1e-12:
            self.next += self.every * max(1, math.floor((sim.t - self.next) / self.every) + 1)
            self.check(Snapshot.of(sim), sim)

    def check(self, s: Snapshot, sim) -> None:
        """Check snapshot ``s``: the first broken condition is kept in ``failure``; a
        breakdown raises CheckFailed."""
        self.last = s
        rows = sim.step_log.since(self.log_seen)
        self.log_seen = sim.step_log.count
        if rows.size:
            self.errors.append(rows[:, 4])
            self.times.append(rows[:, 1])
        scale = self.kinetic0 + float(np.sum(s.m)) * self.g * self.fall + self.inflow_kinetic
        released = self.potential0 - s.potential(self.gravity)
        if np.all(np.isfinite(s.vel)):
            self.excess = max(self.excess, energy_excess(s.kinetic(), self.kinetic0, released,
                                                         self.inflow, scale))
            self.speed = max(self.speed, float(np.sqrt(np.sum(s.vel**2, axis=0)).max()))
        if np.all(np.isfinite(s.rho)):
            self.compression = max(self.compression,
                                   float(s.rho.max()) / sim.scene.fluid.rho0 - 1.0)
        errors, times = self.error_series()
        for kind, reason in (
                ("nan", check_finite(s)),
                ("through", check_contained(s, self.tanks, self.solids, self.before)),
                ("energy", check_energy(self.excess)),
                ("density", check_density_error(errors, times, self.tolerance,
                                                sim.solver_name))):
            if reason is None:
                continue
            message = f"t = {s.t:.4g} s: {reason}"
            if self.failure is None:
                self.failure = (kind, message)
            if kind in BREAKDOWNS:
                raise CheckFailed(kind, message)
            if kind == "through":  # reported once; later snapshots would repeat it
                self.tanks, self.solids = [], []
            elif kind == "density":
                self.tolerance = None
        self.before = s.pos

    def error_series(self) -> tuple[np.ndarray, np.ndarray]:
        """(per-step density errors, their times [s]) so far."""
        if not self.errors:
            return np.zeros(0), np.zeros(0)
        return np.concatenate(self.errors), np.concatenate(self.times)


# -- settings ----------------------------------------------------------------------------
@dataclass(frozen=True)
class Setting:
    """What a run stresses: ``cfl`` (None: the default 0.25) and ``dt_factor`` on the
    adaptive time step (see the module docstring); ``options``: solver options
    ((name, value) pairs) that every run of the setting passes."""

    solver: str
    backend: str = "cpu"
    cfl: float | None = None
    dt_factor: float = 1.0
    options: tuple = ()

    @property
    def label(self) -> str:
        """'default', 'cfl=1', 'dt x4', 'dt x4 walls=adami', ..."""
        parts = []
        if self.cfl is not None:
            parts.append(f"cfl={self.cfl:g}")
        if self.dt_factor != 1.0:
            parts.append(f"dt x{self.dt_factor:g}")
        parts += [f"{k}={v}" for k, v in self.options]
        return " ".join(parts) or "default"

    @property
    def claimed(self) -> bool:
        """Whether the project claims this setting runs (the constructor accepts it:
        cfl <= 1, so the time step at most 4 x the default 0.25)."""
        cfl = 0.25 if self.cfl is None else self.cfl
        return cfl <= 1.0 and cfl * self.dt_factor <= 1.0 + 1e-12


def make_simulation(scene, setting: Setting, dtype=None):
    """The Simulation of ``scene`` under ``setting``."""
    cfl = setting.cfl
    kw = {} if cfl is None else {"cfl": min(cfl, 1.0)}
    sim = sph.Simulation(scene, solver=setting.solver, backend=setting.backend, dtype=dtype,
                         solver_options=dict(setting.options) or None, **kw)
    if cfl is not None and cfl > 1.0:  # past what the constructor accepts
        sim.cfl = float(cfl)
        _restart_time_step(sim)
    if setting.dt_factor != 1.0:
        rule = sim.solver.time_step
        k = float(setting.dt_factor)
        sim.solver.time_step = lambda vmax, amax: k * rule(vmax, amax)
        _restart_time_step(sim)
    return sim


def _restart_time_step(sim) -> None:
    vel = sim.fluid.host("vel")
    vmax = float(np.sqrt(np.sum(vel**2, axis=0)).max()) if vel.size else 0.0
    if sim.emitters is not None:
        vmax = max(vmax, sim.emitters.max_speed)
    sim.dt = sim.solver.time_step(vmax, float(np.linalg.norm(sim.scene.gravity)))


# -- the cases ---------------------------------------------------------------------------
@dataclass(frozen=True)
class Spec:
    """A built case: the scene, the simulated time [s], the reference speed [m/s] for
    the snapshot interval, and a note on the set-up."""

    scene: object
    t_end: float
    speed: float
    note: str = ""


@dataclass(frozen=True)
class HardCase:
    """A hard case: ``build(mode)`` -> Spec; ``expect`` "stable" or "refused" (the start
    must be refused up front with a clear message); ``sweep``: run each solver's sweep
    of its stressed parameter on it (``run_sweep``) rather than the default setting."""

    name: str
    title: str
    build: Callable[[str], Spec]
    expect: str = "stable"
    sweep: bool = False


def _up(dim: int, x: float, up: float, y: float) -> tuple:
    """A point or size: (x, up) in 2D, (x, y, up) in 3D."""
    return (x, up) if dim == 2 else (x, y, up)


def _closed_dam_break(mode: str) -> Spec:
    """Martin & Moyce column a x 2a in a closed tank 6a x 3a (2D)."""
    a = 0.5
    n, t_end = {"test": (8, 0.5), "quick": (10, 1.5), "full": (50, 1.5)}[mode]
    dx = a / n
    s = sph.Scene(dim=2, dx=dx, fluid=sph.Fluid(alpha=0.02), name="dam-break-2d-closed")
    s.add_tank(lo=(0, 0), hi=(6 * a, 3 * a), open=())
    s.add_block(lo=(0, 0), hi=(a, 2 * a))
    return Spec(s, t_end, math.sqrt(2 * 9.81 * 2 * a), f"dx = a/{n}")


def _dam_break_3d(mode: str) -> Spec:
    """The project's dam-break-3d case, run long."""
    a = 0.5
    n, t_end = {"test": (4, 0.5), "quick": (4, 2.0), "full": (20, 10.0)}[mode]
    s = dam_break(3, a / n)
    return Spec(s, t_end, math.sqrt(2 * 9.81 * 2 * a), f"dx = a/{n}")


def _jet(mode: str) -> Spec:
    """A 10 m/s jet 0.85 m from a wall, hitting it head on, in a closed tank."""
    dim, dx, t_end = {"test": (2, 0.04, 0.12), "quick": (2, 0.02, 0.2),
                      "full": (3, 0.01, 0.2)}[mode]
    W, L, H, U = 0.4, 1.0, 0.6, 10.0
    s = sph.Scene(dim=dim, dx=dx, fluid=sph.Fluid(alpha=0.1), name=f"jet-on-wall-{dim}d")
    s.add_tank(lo=(0,) * dim, hi=_up(dim, L, H, W), open=())
    s.add_emitter(position=_up(dim, 0.15, 0.5 * H, 0.5 * W), direction=_up(dim, 1, 0, 0),
                  speed=U, size=0.08 if dim == 2 else 0.04)
    return Spec(s, t_end, U, f"{dim}D, dx = {dx:g} m, jet {U:g} m/s")


def _thin_plate(mode: str) -> Spec:
    """A plate dx thick, 0.8 a high, standing on the floor at 3a in the dam-break flow."""
    a = 0.5
    dim, n, t_end = {"test": (2, 8, 0.8), "quick": (2, 10, 1.5), "full": (3, 20, 1.5)}[mode]
    dx, W = a / n, a
    s = sph.Scene(dim=dim, dx=dx, fluid=sph.Fluid(alpha=0.02), name=f"thin-plate-{dim}d")
    s.add_tank(lo=(0,) * dim, hi=_up(dim, 6 * a, 3 * a, W), open=())
    hp = 0.8 * a
    mesh = data_mesh("square.vtk" if dim == 2 else "cube.obj")
    s.add_solid(mesh, translate=_up(dim, 3 * a, 0.5 * hp, 0.5 * W), scale=_up(dim, dx, hp, W),
                name="plate")
    s.add_block(lo=(0,) * dim, hi=_up(dim, a, 2 * a, W))
    return Spec(s, t_end, math.sqrt(2 * 9.81 * 2 * a), f"{dim}D, dx = a/{n}")


def _drop(mode: str) -> Spec:
    """A 0.3 m block falling 1.1 m onto a 0.4 x 0.2 m solid box on the floor."""
    dim, dx, t_end = {"test": (2, 0.05, 0.7), "quick": (2, 0.025, 1.0),
                      "full": (3, 0.02, 1.0)}[mode]
    W = 0.6
    s = sph.Scene(dim=dim, dx=dx, fluid=sph.Fluid(alpha=0.02), name=f"drop-on-solid-{dim}d")
    s.add_tank(lo=(0,) * dim, hi=_up(dim, 1.0, 2.0, W), open=())
    mesh = data_mesh("square.vtk" if dim == 2 else "cube.obj")
    s.add_solid(mesh, translate=_up(dim, 0.5, 0.1, 0.5 * W), scale=_up(dim, 0.4, 0.2, 0.4),
                name="box")
    s.add_block(lo=_up(dim, 0.35, 1.3, 0.15), hi=_up(dim, 0.65, 1.6, 0.45), hydrostatic=False)
    return Spec(s, t_end, math.sqrt(2 * 9.81 * 1.6), f"{dim}D, dx = {dx:g} m")


def _one_cell_scene(mode: str) -> tuple:
    dim, dx = (3, 0.05) if mode == "full" else (2, 0.05)
    s = sph.Scene(dim=dim, dx=dx, fluid=sph.Fluid(alpha=0.02), name=f"one-cell-{dim}d")
    s.add_tank(lo=(0,) * dim, hi=(1.0,) * dim, open=())
    lo, _ = s.domain_box()
    cell = s.support
    # the centre of the grid cell (grid origin: the domain's corner) nearest 0.5 m up
    centre = lo + (np.floor((np.array([0.5] * (dim - 1) + [0.6]) - lo) / cell) + 0.5) * cell
    return s, dim, dx, centre


def _droplet(mode: str) -> Spec:
    """2^d particles at spacing dx, all in one grid cell, falling 0.5 m onto the floor."""
    s, dim, dx, c = _one_cell_scene(mode)
    s.add_block(lo=tuple(c - dx), hi=tuple(c + dx), hydrostatic=False)
    return Spec(s, 1.0, math.sqrt(2 * 9.81 * c[-1]), f"{dim}D, {2**dim} particles")


def _crowded(mode: str) -> Spec:
    """4^d particles at spacing dx/4 in one grid cell: 4^d times the rest density."""
    s, dim, dx, c = _one_cell_scene(mode)
    axes = [c[a] + dx / 4 * (np.arange(4) - 1.5) for a in range(dim)]
    pos = np.stack([g.ravel() for g in np.meshgrid(*axes, indexing="ij")])
    t = s.tanks[0]
    walls = shell_points(t.lo, t.hi, dx, s.default_layers(), np.ones((dim, 2), dtype=bool))
    lo, hi = s.domain_box()
    p = sph.ParticleScene(dim=dim, dx=dx, fluid=s.fluid, fluid_pos=pos, wall_pos=walls,
                          domain=(tuple(lo), tuple(hi)), max_speed=3.0, name=s.name)
    return Spec(p, 0.5, 3.0, f"{dim}D, {4**dim} particles")


def _pairs(mode: str) -> Spec:
    """Every particle doubled: the same block added twice."""
    s, dim, dx, c = _one_cell_scene(mode)
    for _ in range(2):
        s.add_block(lo=(0,) * dim, hi=(0.3,) * dim)
    return Spec(s, 0.5, math.sqrt(2 * 9.81 * 0.3), f"{dim}D, two identical blocks")


def _deep_column(mode: str) -> Spec:
    """Water 1 m deep at rest in a tank 12 spacings wide (2D), from p = 0."""
    rows, t_end = {"test": (80, 0.3), "quick": (80, 0.6), "full": (160, 1.0)}[mode]
    return Spec(deep_column(rows), t_end, math.sqrt(9.81 * 1.0),
                f"H/dx = {rows}, 12 particles across")


CASES: dict[str, HardCase] = {c.name: c for c in (
    HardCase("dam-break-2d-closed", "Martin & Moyce column in a closed tank: the CFL (WCSPH) "
             "and time-step (IISPH, PCISPH) sweeps", _closed_dam_break, sweep=True),
    HardCase("dam-break-3d-long", "the dam-break-3d case run long (2 s quick, 10 s full)",
             _dam_break_3d),
    HardCase("deep-column-at-rest", "a narrow column 1 m deep at rest: the time-step "
             "sweeps against the implicit solvers' pressure limit", _deep_column, sweep=True),
    HardCase("jet-on-wall", "a 10 m/s jet hitting a wall head on", _jet),
    HardCase("thin-plate", "a plate one spacing thick in the dam-break flow", _thin_plate),
    HardCase("drop-on-solid", "a fluid block dropped 1.1 m onto a solid box", _drop),
    HardCase("droplet-one-cell", "2^d particles at spacing dx, all in one grid cell, "
             "falling onto the floor", _droplet),
    HardCase("crowded-cell", "4^d particles packed into one cell (4^d x rest density)",
             _crowded, expect="refused"),
    HardCase("coincident-pairs", "every particle with a twin at the same point",
             _pairs, expect="refused"),
)}


# -- running ---------------------------------------------------------------------------
@dataclass
class Outcome:
    """One run of a case under a setting and what the checks found."""

    case: str
    solver: str
    backend: str
    setting: str
    claimed: bool
    expect: str
    passed: bool = False
    failure: str = ""
    reason: str = ""
    breakdown: str = ""
    breakdown_reason: str = ""
    t_end: float = math.nan
    t_reached: float = 0.0
    steps: int = 0
    n_fluid: int = 0
    energy_excess: float = math.nan
    density_error: float = math.nan
    tolerance: float = math.nan
    compression: float = math.nan
    speed_ratio: float = math.nan
    wall_s: float = 0.0
    note: str = ""
    last_safe: str = ""


def fall_height(sim) -> float:
    """L [m]: from the lowest tank floor (or the lowest fluid particle) to the highest
    fluid particle or inlet."""
    scene = sim.scene
    up = sim.fluid.host("pos")[-1] if sim.n_fluid else np.zeros(1)
    top = float(up.max())
    for e in getattr(scene, "emitters", []) or []:
        top = max(top, float(e.position[-1]))
    floors = [t.lo[-1] for t in scene.tanks] + [float(up.min())]
    return max(top - min(floors), scene.dx)


def run_case(case: HardCase, setting: Setting, mode: str = "quick", dtype=None,
             t_end: float | None = None) -> Outcome:
    """Build ``case`` in ``mode`` (one of MODES), run it under ``setting`` until its
    simulated time (or ``t_end`` [s]) and check it."""
    if mode not in MODES:
        raise ValueError(f"mode must be one of {MODES}, got {mode!r}")
    out = Outcome(case.name, setting.solver, setting.backend, setting.label, setting.claimed,
                  case.expect)
    t0 = time.perf_counter()
    try:
        spec = case.build(mode)
        if t_end is not None:
            spec = Spec(spec.scene, float(t_end), spec.speed, spec.note)
        out.t_end, out.note = spec.t_end, spec.note
        sim = make_simulation(spec.scene, setting, dtype)
    except (sph.SceneError, ValueError) as e:
        out.wall_s = time.perf_counter() - t0
        out.passed = case.expect == "refused"
        out.failure = "" if out.passed else "refused"
        out.reason = f"refused: {e}"
        return out
    out.tolerance = solver_tolerance(sim) or math.nan
    monitor = Monitor(sim, SAMPLE_TRAVEL * spec.scene.dx / spec.speed, fall_height(sim))
    sim.add_observer(monitor, every_steps=1)
    try:
        sim.run(spec.t_end)
        monitor.check(Snapshot.of(sim), sim)
    except CheckFailed as e:
        out.breakdown, out.breakdown_reason = e.kind, str(e)
    except sph.SimulationError as e:
        out.breakdown = "blow-up"
        out.breakdown_reason = f"t = {sim.t:.4g} s: SimulationError: {e}"
        if monitor.failure is None:
            monitor.failure = (out.breakdown, out.breakdown_reason)
    kind, failure = monitor.failure or ("", None)
    out.wall_s = time.perf_counter() - t0
    out.t_reached, out.steps, out.n_fluid = sim.t, sim.step_count, sim.n_fluid
    out.energy_excess = monitor.excess
    out.compression = monitor.compression
    out.speed_ratio = monitor.speed / spec.speed
    errors, _ = monitor.error_series()
    if out.tolerance == out.tolerance and errors.size:
        out.density_error = float(errors.max())
    if case.expect == "refused":
        out.passed, out.failure = False, "not refused"
        out.reason = "ran instead of being refused" + (f"; {failure}" if failure else "")
    else:
        out.passed, out.failure = failure is None, kind
        out.reason = failure or ""
    return out


@dataclass
class Sweep:
    """A solver's sweep of its stressed parameter on a case."""

    case: str
    solver: str
    backend: str
    parameter: str
    outcomes: list[Outcome] = field(default_factory=list)

    @property
    def last_safe(self) -> str:
        """The largest setting below the first failure ('none' if the first failed)."""
        safe = "none"
        for o in self.outcomes:
            if not o.passed:
                break
            safe = o.setting
        return safe

    @property
    def first_failure(self) -> Outcome | None:
        """The first failing outcome, or None."""
        return next((o for o in self.outcomes if not o.passed), None)

    @property
    def last_stable(self) -> str:
        """The largest setting below the first breakdown (NaN, energy growth, the
        engine's SimulationError; a leak or a missed tolerance is not one)."""
        safe = "none"
        for o in self.outcomes:
            if o.breakdown or o.failure == "refused":
                break
            safe = o.setting
        return safe

    @property
    def first_breakdown(self) -> Outcome | None:
        """The first outcome that broke down (or was refused), or None."""
        return next((o for o in self.outcomes if o.breakdown or o.failure == "refused"),
                    None)


def sweep_settings(solver: str, backend: str, options: tuple = ()) -> tuple[str, list[Setting]]:
    """The stressed parameter of ``solver`` and its settings in increasing order: the CFL
    number for weakly compressible solvers, the time-step factor for the others (each
    with the solver ``options``)."""
    if SOLVERS[solver].acoustic_cfl:
        return "cfl", [Setting(solver, backend, cfl=c, options=options) for c in CFL_SWEEP[0]]
    return "dt_factor", [Setting(solver, backend, dt_factor=k, options=options)
                         for k in DT_SWEEP[0]]


def run_sweep(case: HardCase, solver: str, backend: str, mode: str = "quick", dtype=None,
              on_outcome: Callable[[Outcome], None] | None = None,
              options: tuple = ()) -> Sweep:
    """Every setting of ``solver``'s sweep on ``case`` (all of them: a later setting may
    pass after an earlier one failed, and the report shows it), with the solver
    ``options``."""
    parameter, settings = sweep_settings(solver, backend, options)
    sw = Sweep(case.name, solver, backend, parameter)
    for st in settings:
        o = run_case(case, st, mode, dtype)
        sw.outcomes.append(o)
        if on_outcome is not None:
            on_outcome(o)
    safe = sw.last_safe
    for o in sw.outcomes:
        o.last_safe = safe
    return sw
