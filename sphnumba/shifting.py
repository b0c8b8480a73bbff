"""Particle shifting as a Simulation option (``Simulation(..., shifting=A)``).

After each step's integration the fluid particles move by dr_i = -A h U dt grad C_i
and their velocities by (dr_i . grad) u_i (``sphnumba.loops.shifting``, Skillen et al.
2013; Lind et al. 2012; Xu et al. 2009), U the step's largest fluid speed. It keeps the
particle distribution uniform where the flow stretches it, which plain SPH needs for
long runs of flows such as the Taylor-Green vortex; it is meant for flows without a free
surface (there the concentration gradient points out of the fluid). The shift is an
explicit diffusion step: it stays stable while A U dt is a small fraction of h (WCSPH's
acoustic step gives A U dt ~ 0.025 A h at c0 = 10 U; the flow-speed step of PCISPH and
IISPH, A U dt ~ 0.25 A h, needs A well below 1 or a smaller cfl). A = 0 (the default)
compiles and runs nothing.
"""

from __future__ import annotations

import math

from .loops.elementwise import make_add_body
from .loops.shifting import make_shift_body


def check_shifting(value) -> float:
    """The shifting coefficient A [-] as a float, or ValueError: a number in [0, 20]."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) \
            or not (math.isfinite(value) and 0 <= value <= 20):
        raise ValueError(f"shifting is the particle-shifting coefficient A >= 0 (0: off; "
                         f"Skillen et al. 2013 use 2) up to 20, got {value!r}")
    return float(value)


class ParticleShifting:
    """The compiled shift of one Simulation; ``apply(dt)`` after the integration."""

    def __init__(self, sim, coefficient: float):
        self.sim = sim
        self.coefficient = coefficient
        solver = sim.solver
        f = solver._features()
        self.shift = sim.be.compile_body(make_shift_body(
            f["dim"], f["dtype"], f["kernel"], f["traversal"], f["has_boundary"],
            **solver.periodic_kw))
        self.add = sim.be.compile_body(make_add_body(sim.dim, sim.dtype))
        # the solver's scratch arrays grow with the fluid (emitters)
        solver.add_scratch("shift_dpos", vector=True)
        solver.add_scratch("shift_dvel", vector=True)

    def apply(self, dt: float, vmax: float) -> float:
        """Shift the fluid (positions at the end of the step, neighbours of the step's
        search); returns a bound on the shift [m] (A vmax dt)."""
        s, solver = self.sim, self.sim.solver
        f = s.fluid
        self.shift(f.n, s.prm, s.dtype(self.coefficient * vmax * dt), f["pos"], f["vel"], f["rho"],
                   f["m"], solver.shift_dpos, solver.shift_dvel, *solver.grid_args,
                   *s.wall_args)
        self.add(f.n, f["pos"], solver.shift_dpos)
        self.add(f.n, f["vel"], solver.shift_dvel)
        return self.coefficient * vmax * dt


def particle_shifting(sim, coefficient: float):
    """A ParticleShifting for ``sim``, or None when ``coefficient`` is 0."""
    return ParticleShifting(sim, coefficient) if coefficient > 0 else None
