"""Reproducer for the stability report: lone fluid particles gain energy when they hit a
wall under WCSPH.

Four particles (a 2 x 2 block at dx = 0.05 m) fall 0.5 m onto the floor of a closed
1 x 1 m tank and scatter; each later impact on a wall sends them back faster than they
came. Prints the mechanical energy E = E_kin + E_pot (floor at y = 0) relative to its
start every 0.05 s, and the fastest particle, for each solver. Without energy made by
the scheme E/E0 can only fall.

    python validation/lone_particle_wall_energy.py [wcsph iisph pcisph]
"""

import sys

import numpy as np

import sphnumba as sph


def energy(sim) -> tuple[float, float]:
    f = sim.fields()
    kin = 0.5 * np.sum(f["m"] * np.sum(f["vel"] ** 2, axis=0))
    pot = np.sum(f["m"] * 9.81 * f["pos"][1])
    return float(kin + pot), float(np.sqrt(np.sum(f["vel"] ** 2, axis=0)).max())


def main(solvers: list[str]) -> None:
    for solver in solvers:
        s = sph.Scene(dim=2, dx=0.05, fluid=sph.Fluid(alpha=0.02))
        s.add_tank(lo=(0, 0), hi=(1, 1), open=())
        s.add_block(lo=(0.45, 0.5), hi=(0.55, 0.6), hydrostatic=False)
        sim = sph.Simulation(s, solver=solver)
        e0, _ = energy(sim)
        print(f"{solver}: c0 = {sim.c0:.3g} m/s")
        try:
            for t in np.arange(0.05, 1.5 + 1e-9, 0.05):
                sim.run(t)
                e, v = energy(sim)
                print(f"  t = {t:4.2f} s  E/E0 = {e / e0:8.3f}  |v|max = {v:6.2f} m/s")
        except sph.SimulationError as err:
            print(f"  stopped: {err}")


if __name__ == "__main__":
    main(sys.argv[1:] or ["wcsph", "iisph", "pcisph"])
