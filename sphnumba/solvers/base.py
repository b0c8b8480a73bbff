"""What every solver shares: compiled density and force bodies, and the time-step rule.

A solver turns the current state into accelerations (``accelerations``); the
Simulation integrates them. The solver's own module adds only its pressure part.
"""

from __future__ import annotations

import math

from ..loops.density import make_density_body, make_wall_pressure_body
from ..loops.forces import make_forces_body


class Solver:
    """Base class: holds the simulation's arrays and the bodies it compiles."""

    name = "base"
    #: whether the time step is limited by the speed of sound (weakly compressible)
    acoustic_cfl = True

    def __init__(self, sim, **options):
        if options:
            raise ValueError(f"solver {self.name!r} takes no options {sorted(options)}")
        self.sim = sim

    # -- compiled pieces ------------------------------------------------------------
    def _features(self) -> dict:
        s = self.sim
        return dict(dim=s.dim, dtype=s.dtype, kernel=s.scene.kernel, traversal=s.neigh.kind,
                    has_boundary=s.n_wall > 0)

    def compile_density(self, normalise: bool):
        """Density (summation or its Shepard normalisation) followed by the Tait pressure."""
        f = self._features()
        body = make_density_body(f["dim"], f["dtype"], f["kernel"], f["traversal"],
                                 f["has_boundary"], normalise, self.sim.clamp_negative_pressure)
        return self.sim.be.compile_body(body)

    def compile_forces(self, pressure: bool, walls: str = "adami"):
        """Gravity, viscosity and (if ``pressure``) the pressure force."""
        s, f = self.sim, self._features()
        fl = s.scene.fluid
        body = make_forces_body(f["dim"], f["dtype"], f["kernel"], f["traversal"],
                                f["has_boundary"], pressure, fl.alpha > 0, fl.nu > 0,
                                f["has_boundary"] and fl.wall_alpha_value > 0, walls)
        return s.be.compile_body(body)

    def compile_wall_pressure(self):
        """Adami wall-pressure extrapolation (None when the scene has no walls)."""
        f = self._features()
        if not f["has_boundary"]:
            return None
        body = make_wall_pressure_body(f["dim"], f["dtype"], f["kernel"], f["traversal"],
                                       self.sim.clamp_negative_pressure)
        return self.sim.be.compile_body(body)

    def update_wall_pressure(self, kernel) -> None:
        """Run the wall-pressure body over the wall particles (no-op without walls)."""
        if kernel is None:
            return
        s = self.sim
        f = s.fluid
        ca, cb = s.neigh.cell_args
        w = s.walls
        kernel(w.n, s.prm, w["pos"], w["vol"], w["mass"], w["p"], w["pr2"], f["pos"], f["rho"],
               f["p"], s.neigh.gf, s.neigh.gi, s.neigh.rank, ca, cb)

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
        """Bring state that lags one evaluation (wall masses) in line with the start."""
        for _ in range(3):
            self.accelerations(self.sim.dt)

    def accelerations(self, dt: float) -> dict:
        """Fill the fluid's ``acc`` for the current state; returns diagnostics."""
        raise NotImplementedError

    def time_step(self, vmax: float, amax: float) -> float:
        """Largest stable dt [s]: CFL on (c0 +) |v|max, force limit, viscous limit."""
        s = self.sim
        h = s.scene.h
        speed = vmax + (s.c0 if self.acoustic_cfl else 0.0)
        limits = [s.max_dt]
        if speed > 0:
            limits.append(s.cfl * h / speed)
        if amax > 0:
            limits.append(s.force_cfl * math.sqrt(h / amax))
        if s.scene.fluid.nu > 0:
            limits.append(0.125 * h * h / s.scene.fluid.nu)
        return min(limits)
