"""What every solver shares: compiled density and force bodies, and the time-step rule.

A solver turns the current state into accelerations (``accelerations``); the
Simulation integrates them. The solver's own module adds only its pressure part.
"""

from __future__ import annotations

import math
import os

import numpy as np

from ..loops.density import make_density_body, make_wall_pressure_body
from ..loops.forces import make_forces_body
from ..loops.wall_velocity import make_wall_velocity_body
from ..physics import params as P

#: with neighbour lists, the list build also sums the plain summation density (one
#: neighbour pass less a step); ``SPHNUMBA_FUSE_DENSITY=0`` keeps the separate density
#: pass (to measure the difference: docs/performance.md)
FUSE_DENSITY = os.environ.get("SPHNUMBA_FUSE_DENSITY", "1") != "0"


class Solver:
    """Base class: holds the simulation's arrays and the bodies it compiles.

    Subclasses set ``name``, ``acoustic_cfl``, ``warm_pressure`` and ``defaults`` (their
    options with default values: unknown options are refused, values are validated by
    ``validate_options``) and implement ``accelerations``.
    """

    name = "base"
    #: whether the time step is limited by the speed of sound (weakly compressible)
    acoustic_cfl = True
    #: whether the pressure field carries over between steps (warm start): then the
    #: Simulation lets sorts permute it
    warm_pressure = False
    #: solver options and their defaults
    defaults: dict = {}
    #: boundary pressure of the iterative solvers' pressure acceleration
    wall_model = "mirror"

    def __init__(self, sim, **options):
        unknown = sorted(set(options) - set(self.defaults))
        if unknown:
            allowed = ", ".join(self.defaults) or "none"
            raise ValueError(f"solver {self.name!r} has no option(s) {unknown}; "
                             f"its options are: {allowed}")
        self.options = {**self.defaults, **options}
        nl = self.options.get("neighbour_list", False)
        if nl is not None and not isinstance(nl, bool):
            raise ValueError(f"neighbour_list must be True, False or None (the solver's "
                             f"choice for the backend), got {nl!r}")
        self.validate_options(self.options)
        self.sim = sim
        self._scratch: dict[str, tuple[bool, object]] = {}
        #: per-step neighbour lists that the solver's own bodies walk (a solver with the
        #: option ``neighbour_list`` on), or None: they walk the grid's cells
        self.lists = None
        if nl is None:
            nl = self.options["neighbour_list"] = self.lists_by_default(sim.backend)
        if nl:
            from ..neighbours.lists import NeighbourLists

            self.lists = NeighbourLists(sim)
        self.wall_velocity = self.compile_wall_velocity()

    @classmethod
    def validate_options(cls, options: dict) -> None:
        """Raise ValueError naming a bad option value (subclasses extend)."""

    @staticmethod
    def lists_by_default(backend: str) -> bool:
        """Whether ``neighbour_list=None`` means lists on ``backend`` (a solver that
        offers the option overrides this with what was measured for it)."""
        return False

    # -- per-particle scratch arrays ---------------------------------------------------
    def add_scratch(self, name: str, vector: bool = False, dtype=None):
        """Allocate the per-particle work array ``self.<name>`` (zeros, shape (dim, cap)
        or (cap,) for the fluid's capacity cap, dtype the run's by default) and register
        it for ``resize``; returns it. Its content is not kept across a step."""
        s = self.sim
        dtype = np.dtype(s.dtype if dtype is None else dtype)
        self._scratch[name] = (vector, dtype)
        cap = s.fluid.capacity
        arr = s.be.asarray(np.zeros((s.dim, cap) if vector else (cap,), dtype=dtype))
        setattr(self, name, arr)
        return arr

    def _resize_scratch(self, capacity: int) -> None:
        """The fluid now holds up to ``capacity`` particles: reallocate the scratch arrays
        (``add_scratch``) at that size (``resize`` does this and more; a solver keeping
        other per-particle arrays extends ``resize``; fields registered on the fluid grow
        with it)."""
        s = self.sim
        for name, (vector, dtype) in self._scratch.items():
            shape = (s.dim, capacity) if vector else (capacity,)
            setattr(self, name, s.be.asarray(np.zeros(shape, dtype=dtype)))

    # -- shared arguments -------------------------------------------------------------
    @property
    def grid_args(self) -> tuple:
        """(gf, gi, rank, ca, cb): the neighbour grid as every gather body takes it."""
        n = self.sim.neigh
        ca, cb = n.cell_args
        return (n.gf, n.gi, n.rank, ca, cb)

    @property
    def boundary_args(self) -> tuple:
        """(bpos, bpsi, bca, bcb): the boundary particles with their masses [kg]."""
        return self.sim.wall_args

    @property
    def walk(self) -> str:
        """The traversal of the solver's own bodies: the neighbour lists' layout, or the
        grid's cell traversal (what ``_features`` names, and other modules' bodies use)."""
        return self.sim.neigh.kind if self.lists is None else self.lists.layout

    @property
    def walk_grid_args(self) -> tuple:
        """The grid arguments of the solver's own bodies (``grid_args``, or the lists')."""
        return self.grid_args if self.lists is None else self.lists.grid_args

    @property
    def walk_boundary_args(self) -> tuple:
        """The boundary arguments of the solver's own bodies (``boundary_args``, or the
        boundary lists')."""
        return self.boundary_args if self.lists is None else self.lists.boundary_args

    def resize(self, capacity: int) -> None:
        """Scratch arrays and neighbour lists at the new capacity."""
        self._resize_scratch(capacity)
        if self.lists is not None:
            self.lists.resize(capacity)

    # -- compiled pieces ------------------------------------------------------------
    def _features(self) -> dict:
        s = self.sim
        return dict(dim=s.dim, dtype=s.dtype, kernel=s.scene.kernel, traversal=s.neigh.kind,
                    has_boundary=s.n_wall > 0)

    @property
    def periodic_kw(self) -> dict:
        """``periodic=`` for the body factories when the grid has periodic axes, else
        nothing: a bounded scene asks the factories' caches exactly what it asked before
        periodicity existed (same keys, same compiled bodies)."""
        axes = self.sim.grid.periodic
        return {"periodic": axes} if axes else {}

    def compile_density(self, normalise: bool, eos: bool = True):
        """Density (summation or its Shepard normalisation), then (``eos``) the Tait
        pressure."""
        f = self._features()
        if not normalise:
            #: whether the summation body writes the Tait pressure (the fused list build
            #: of ``density_pass`` does the same)
            self.density_eos = eos
        body = make_density_body(f["dim"], f["dtype"], f["kernel"], self.walk,
                                 f["has_boundary"], normalise, self.sim.clamp_negative_pressure,
                                 eos, **self.periodic_kw)
        return self.sim.be.compile_body(body)

    def compile_forces(self, pressure: bool, walls: str = "adami"):
        """Gravity, viscosity and (if ``pressure``) the pressure force."""
        s, f = self.sim, self._features()
        fl = s.scene.fluid
        body = make_forces_body(f["dim"], f["dtype"], f["kernel"], self.walk,
                                f["has_boundary"], pressure, fl.alpha > 0, fl.nu > 0,
                                f["has_boundary"] and fl.wall_alpha_value > 0, walls,
                                vortex=s.scene.vortex is not None,
                                wall_laminar=f["has_boundary"] and fl.wall_nu_value > 0,
                                **self.periodic_kw)
        return s.be.compile_body(body)

    def compile_pressure_acceleration(self):
        """The symmetric pressure acceleration alone (no gravity, no viscosity), with the
        boundary pressure of ``self.wall_model`` ("mirror": p_b = p_i;
        "hydrostatic_mirror": p_b = p_i - rho_i g.(x_i - x_b)): what PCISPH and IISPH
        iterate on."""
        f = self._features()
        body = make_forces_body(f["dim"], f["dtype"], f["kernel"], self.walk,
                                f["has_boundary"], True, False, False, False,
                                self.wall_model, gravity=False, **self.periodic_kw)
        return self.sim.be.compile_body(body)

    def density_pass(self) -> None:
        """Run the compiled density bodies (``self.density``, ``self.normalise``); with
        neighbour lists, first build them for the current positions (the density is the
        first walk of every evaluation, so the lists the later bodies walk are current),
        and, for the plain summation, let that build sum the density as well, with the
        Tait pressure if ``self.density`` computes it (the compiled body decides, as on
        the cells)."""
        s = self.sim
        f = s.fluid
        if self.lists is not None:
            if self.normalise is None and FUSE_DENSITY:
                # the build sums the density on the way (the same terms in the same order)
                self.lists.update(density=self.density_eos)
                s._mark("neighbour lists")
                return
            self.lists.update()
            s._mark("neighbour lists")
        grid, walls = self.walk_grid_args, self.walk_boundary_args
        if self.normalise is None:
            self.density(f.n, s.prm, f["pos"], f["m"], f["rho"], f["rho"], f["p"], *grid,
                         *walls)
        else:
            self.density(f.n, s.prm, f["pos"], f["m"], f["rho"], f["rho_sum"], f["p"], *grid,
                         *walls)
            self.normalise(f.n, s.prm, f["pos"], f["m"], f["rho_sum"], f["rho"], f["p"], *grid,
                           *walls)

    def compile_wall_pressure(self, wall_density: str = "tait"):
        """Adami wall-pressure extrapolation (None when the scene has no walls);
        ``wall_density``: how the walls' density in p_w / rho_w^2 is set
        (``sphnumba.loops.density.make_wall_pressure_body``)."""
        f = self._features()
        if not f["has_boundary"]:
            return None
        body = make_wall_pressure_body(f["dim"], f["dtype"], f["kernel"], f["traversal"],
                                       self.sim.clamp_negative_pressure,
                                       wall_density=wall_density, **self.periodic_kw)
        return self.sim.be.compile_body(body)

    def compile_wall_velocity(self):
        """The walls' extrapolated no-slip velocity (None when the walls exert no viscous
        stress: no walls, or ``Fluid.wall_nu_value`` = 0)."""
        f = self._features()
        if not (f["has_boundary"] and self.sim.scene.fluid.wall_nu_value > 0):
            return None
        body = make_wall_velocity_body(f["dim"], f["dtype"], f["kernel"], f["traversal"],
                                       **self.periodic_kw)
        return self.sim.be.compile_body(body)

    def update_wall_velocity(self) -> None:
        """Extrapolate the fluid velocity onto the wall particles (``sim.wall_vel``) for
        the no-slip viscous term; nothing for a scene that does not need it."""
        kernel = self.wall_velocity
        if kernel is None:
            return
        s = self.sim
        ca, cb = s.neigh.cell_args
        w = s.walls
        kernel(w.n, s.prm, w["pos"], s.wall_vel, s.fluid["pos"], s.fluid["vel"], s.neigh.gf,
               s.neigh.gi, s.neigh.rank, ca, cb)

    def refresh_wall_pressure(self) -> None:
        """Bring the walls' pressure reading up to date before it is read (solvers that
        do not use it every step compute it here, on demand)."""

    def update_wall_pressure(self, kernel) -> None:
        """Run the wall-pressure body over the wall particles (no-op without walls)."""
        if kernel is None:
            return
        s = self.sim
        f = s.fluid
        ca, cb = s.neigh.cell_args
        w = s.walls
        kernel(w.n, s.prm, w["pos"], w["p"], w["pr2"], f["pos"], f["rho"], f["p"], s.neigh.gf,
               s.neigh.gi, s.neigh.rank, ca, cb)

    # -- restart ----------------------------------------------------------------------
    def state_dict(self) -> dict:
        """State that a restart must restore and that does not live in a registered
        field (fields are saved generically): e.g. iteration counters or a warm start
        kept in a plain attribute. Values: numpy arrays (host), numbers, strings, lists or
        nested dicts of those. The default solver keeps none."""
        return {}

    def load_state_dict(self, state: dict) -> None:
        """Restore what ``state_dict`` returned; called after ``prime``, so it overrides
        whatever priming recomputed."""

    # -- the step -------------------------------------------------------------------
    def prime(self) -> None:
        """One evaluation at the start, so that density, pressure and wall pressure read at
        t = 0 belong to the start state (nothing lags from one evaluation to the next)."""
        self.accelerations(self.sim.dt)

    def accelerations(self, dt: float) -> dict:
        """Fill the fluid's ``acc`` for the current state; returns diagnostics."""
        raise NotImplementedError

    def time_step(self, vmax: float, amax: float) -> float:
        """Largest stable dt [s]: CFL on (c0 +) |v|max, force limit, the explicit viscous
        limit 0.125 h^2 / nu_eff."""
        s = self.sim
        h = s.scene.h
        speed = vmax + (s.c0 if self.acoustic_cfl else 0.0)
        limits = [s.max_dt]
        if speed > 0:
            limits.append(s.cfl * h / speed)
        if amax > 0:
            limits.append(s.force_cfl * math.sqrt(h / amax))
        nu = self.effective_viscosity()
        if nu > 0:
            limits.append(0.125 * h * h / nu)
        omega = abs(s.prm_host[P.VORTEX_OMEGA])
        if omega > 0:  # the explicit vortex relaxation: |Omega| dt < 1
            limits.append(0.5 / omega)
        return min(limits)

    def effective_viscosity(self) -> float:
        """Kinematic viscosity [m^2/s] the explicit viscous terms amount to: nu plus the
        artificial viscosity's alpha c0 h / (2 (d + 2)) (Monaghan 2005, sec. 4.4.2), the
        larger of the fluid's and the walls' alpha (and of their nu)."""
        s = self.sim
        fl = s.scene.fluid
        alpha = max(fl.alpha, fl.wall_alpha_value if s.n_wall else 0.0)
        nu = max(fl.nu, fl.wall_nu_value if s.n_wall else 0.0)
        return nu + alpha * s.c0 * s.scene.h / (2 * (s.dim + 2))
