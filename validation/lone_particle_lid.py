"""How far a lone particle thrown at a closed tank's lid gets into the wall.

One fluid particle (dx = 0.05 m) in a closed 1 x 1 m 2D tank starts at y = 0.525 m with
an upward speed v0 and no neighbours. The wall can push it back only through its pressure,
and a lone particle has none until the wall's own particles make its density exceed
rho0, i.e. until it is nearly at the wall's first row (y = 1.025 m, dx/2 above the lid's
face). Prints, per v0, the free-flight apex and the highest point reached, in metres and
in spacings past the first wall row (the stability suite's `through` check fails above 0).

    python validation/lone_particle_lid.py [wcsph iisph pcisph] [--speeds 2 3 4 6]
"""

from __future__ import annotations

import argparse

import numpy as np

import sphnumba as sph

DX = 0.05
ROW = 1.0 + 0.5 * DX  # the lid's first wall row [m]


def highest(solver: str, v0: float, t_end: float = 1.2, every: float = 0.005) -> float:
    """Highest y [m] the particle reaches by ``t_end`` (sampled every ``every`` s)."""
    s = sph.Scene(dim=2, dx=DX, fluid=sph.Fluid(alpha=0.02))
    s.add_tank(lo=(0, 0), hi=(1, 1), open=())
    s.add_block(lo=(0.5 - 0.5 * DX, 0.5), hi=(0.5 + 0.5 * DX, 0.5 + DX), hydrostatic=False)
    sim = sph.Simulation(s, solver=solver)
    vel = sim.fluid["vel"]
    vel[1, :] = v0  # CPU backend: the host array itself
    top = 0.0
    for t in np.arange(every, t_end + 1e-9, every):
        sim.run(float(t))
        top = max(top, float(sim.fields()["pos"][1].max()))
    return top


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("solvers", nargs="*", default=["wcsph"])
    ap.add_argument("--speeds", type=float, nargs="+", default=[2.0, 3.0, 4.0, 6.0])
    a = ap.parse_args()
    for solver in a.solvers:
        for v0 in a.speeds:
            apex = 0.5 + 0.5 * DX + v0 ** 2 / (2 * 9.81)
            try:
                top = highest(solver, v0)
            except sph.SimulationError as e:
                print(f"{solver} v0 = {v0:g} m/s: {str(e).splitlines()[0][:160]}")
                continue
            print(f"{solver} v0 = {v0:g} m/s: free-flight apex {apex:.3f} m, reached "
                  f"{top:.4f} m, {(top - ROW) / DX:+.3f} dx past the first wall row")


if __name__ == "__main__":
    main()
