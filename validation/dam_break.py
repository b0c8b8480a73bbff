"""Dam break 2D against Martin & Moyce (1952), n^2 = 2.

Reference: the surge-front table (Table 2) and the residual column height table
(Table 6) of J. C. Martin and W. J. Moyce, "An experimental study of the collapse
of liquid columns on a rigid horizontal plane", Phil. Trans. R. Soc. A 244 (1952)
312-324; values as digitised in ``validation/data/`` (see the files' headers).

Front: the leading edge of the connected fluid along the floor, not the farthest
stray particle. Particles within 2 dx of the floor are binned along x in bins of
width dx; the front is the far edge of the last occupied bin reached from the
column without crossing more than one empty bin (a gap of 2 dx or more ends the
connected fluid). Column height: the highest fluid particle within dx of the back
wall, plus dx/2.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

import sphnumba as s
from sphnumba.scene.cases import A_DAM

DATA = Path(__file__).parent / "data"


def read_reference(name: str) -> np.ndarray:
    """(2, n) array of a reference table in validation/data (comment lines skipped)."""
    rows = [line for line in (DATA / name).read_text().splitlines()
            if line and not line.startswith("#")]
    return np.array([[float(v) for v in r.split(",")] for r in rows[1:]]).T


def front_position(pos: np.ndarray, dx: float) -> float:
    """Leading edge [m] of the fluid connected to the column along the floor."""
    x, y = pos[0], pos[-1]
    near = x[y < 2 * dx]
    if near.size == 0:
        return 0.0
    bins = np.floor(near / dx).astype(int)
    occupied = np.zeros(bins.max() + 2, dtype=bool)
    occupied[bins[bins >= 0]] = True
    last, gap = 0, 0
    for k in range(occupied.size):
        if occupied[k]:
            last, gap = k, 0
        else:
            gap += 1
            if gap >= 2 and k > 0:
                break
    return (last + 1) * dx


def column_height(pos: np.ndarray, dx: float) -> float:
    """Height [m] of the fluid at the back wall (x < dx)."""
    sel = pos[0] < dx
    return float(pos[-1][sel].max() + 0.5 * dx) if sel.any() else 0.0


def run_dam_break(dx: float | None = None, t_end: float | None = None, **sim_kw) -> dict:
    """Run the 2D Martin & Moyce column; returns Z(T), H(tau) and deviations."""
    scene = s.make_case("dam-break-2d", dx=dx)
    g = float(np.linalg.norm(scene.gravity))
    a = A_DAM
    surge = read_reference("martin_moyce_1952_table2_surge_n2_2.csv")
    height = read_reference("martin_moyce_1952_table6_height_n2_2.csv")
    t_surge = surge[0] / np.sqrt(2 * g / a)
    t_end = t_end or float(t_surge.max()) * 1.02
    sim = s.Simulation(scene, **sim_kw)
    ts, xs, hs = [], [], []

    def probe(x):
        f = x.fluid.host("pos")
        ts.append(x.t)
        xs.append(front_position(f, scene.dx))
        hs.append(column_height(f, scene.dx))

    sim.add_observer(probe, every_time=0.005)
    sim.run(t_end)
    ts, xs, hs = map(np.array, (ts, xs, hs))
    T = ts * np.sqrt(2 * g / a)
    Z = xs / a
    tau = ts * np.sqrt(g / a)
    H = hs / (2 * a)
    z_sim = np.interp(surge[0], T, Z)
    use = surge[0] > 0  # T = 0 is the initial condition, not a measurement
    dev = (z_sim[use] - surge[1][use]) / surge[1][use]
    hsel = height[0] <= tau.max()
    h_sim = np.interp(height[0][hsel], tau, H)
    hdev = (h_sim - height[1][hsel]) / height[1][hsel]
    return {
        "dx": scene.dx, "n_fluid": sim.n_fluid, "steps": sim.step_count,
        "wall_time": sim.wall_time,
        "front_mean_rel_dev": float(np.mean(np.abs(dev))),
        "front_signed_mean_rel_dev": float(np.mean(dev)),
        "height_mean_rel_dev": float(np.mean(np.abs(hdev))),
        "T": T.tolist(), "Z": Z.tolist(), "tau": tau.tolist(), "H": H.tolist(),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--dx", type=float, default=None)
    ap.add_argument("--backend", default="cpu")
    a = ap.parse_args()
    r = run_dam_break(a.dx, backend=a.backend)
    print(json.dumps({k: v for k, v in r.items() if not isinstance(v, list)}, indent=1))


if __name__ == "__main__":
    main()
