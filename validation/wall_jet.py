"""The jet up the back wall of a collapsing column with no-slip walls under WCSPH.

The Martin & Moyce column (a = 0.5 m, water 2a high) at a/dx = 100 with no-slip walls
(``wall_nu = 1.04e-4`` m^2/s, ``nu = 0``) and the walls' artificial viscosity
``wall_alpha``: prints the fastest particle's speed over the first 0.17 s and when it
occurred, against Ritter's front speed 2 sqrt(g 2a), which no particle of a dam break
released from rest exceeds in shallow-water theory. With ``wall_alpha = 0.02`` (the
default) the top speed stays about 2.9 m/s; with 0 a jet shoots up the back wall from
t = 0.13 s (13 m/s at 0.16 s; validation/README.md, "Dam break"). At a/dx = 50 and 70
neither run jets (3.0 / 3.1 m/s, session 18). This was a test of
tests/test_wall_viscosity.py until session 18 (each run costs 2-4 minutes on one core:
20000 particles, 4700 steps).

    python validation/wall_jet.py [--wall-alpha 0.02 0] [--resolution 100]
"""

from __future__ import annotations

import argparse
import math

import sphnumba as s
from sphnumba.validation.cases.dam_break import A_DAM

T_END = 0.17  # [s]
RITTER = 2.0 * math.sqrt(9.81 * 2.0 * A_DAM)  # [m/s]


def top_speed(wall_alpha: float, resolution: int = 100) -> tuple[float, float]:
    """(largest particle speed [m/s], its time [s]) over the first T_END seconds, sampled
    every 10 steps."""
    water = s.Fluid(alpha=0.02, wall_alpha=wall_alpha, nu=0.0, wall_nu=1.04e-4)
    sim = s.Simulation(s.make_case("dam-break-2d", dx=A_DAM / resolution, fluid=water))
    seen = []
    sim.add_observer(lambda x: seen.append((x.diagnostics.get("vmax", 0.0), x.t)),
                     every_steps=10)
    sim.run(T_END)
    return max(seen)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--wall-alpha", type=float, nargs="+", default=[0.02, 0.0])
    ap.add_argument("--resolution", type=int, default=100, help="a / dx")
    a = ap.parse_args()
    print(f"Ritter's front speed 2 sqrt(2 g a) = {RITTER:.2f} m/s")
    for wa in a.wall_alpha:
        v, t = top_speed(wa, a.resolution)
        verdict = "bounded" if v < RITTER else "JET"
        print(f"a/dx = {a.resolution}, wall_alpha = {wa:g}: top speed {v:.2f} m/s at "
              f"t = {t:.3f} s ({verdict})", flush=True)


if __name__ == "__main__":
    main()
