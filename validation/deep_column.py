"""A narrow 2D water column 1 m deep at rest under an implicit solver: at which time
step does it stay at rest, and does ``pressure_cfl`` keep it there?

    PYTHONPATH=. python validation/deep_column.py [--solver iisph] [--rows 80 160]
        [--dt 0.005 0.0065 0.01] [--t-end 0.6] [--cols 12] [--cfl 0.25] [--trace]

Each row of the table is one run: H/dx (``rows``), the time step (fixed, or "limit":
the solver's own adaptive step with its pressure limit), dt sqrt(g H) / h, steps run,
the fastest particle over the run and at its end [m/s], the floor-row pressure over
rho0 g (H - dx/2) (lowest, highest, and the mean over the second half of the run) and
whether the run blew up (a particle faster than 5 m/s, or the solver's own error).
The column is ``--cols`` particles wide (12), in an open tank 1.3 m high, starting at
p = 0; ``--cfl`` is the Simulation's CFL number (for WCSPH: on c0 + |v|).
"""

from __future__ import annotations

import argparse
import json
import math
import time

import numpy as np

import sphnumba as s
from sphnumba.scene.cases import H_TANK as DEPTH
from sphnumba.scene.cases import deep_column

G = 9.81


def run_column(rows: int, dt: float | None, t_end: float, solver: str = "iisph",
               options: dict | None = None, cols: int = 12, cfl: float = 0.25,
               trace: bool = False) -> dict:
    """One run; ``dt`` None: the adaptive step (with the solver's pressure limit unless
    ``options`` switch it off), else a fixed step [s]. ``trace``: print a line per step
    (``trace_line``)."""
    sc = deep_column(rows, cols)
    sim = s.Simulation(sc, solver=solver, dt=dt, cfl=cfl, solver_options=options or None)
    weight = sc.fluid.rho0 * G * (DEPTH - sc.dx / 2)
    vmax, floor, failed = [], [], ""
    t0 = time.perf_counter()
    while sim.t < t_end - 1e-12:
        try:
            d = sim.step()
        except s.SimulationError as e:
            failed = str(e).split(":")[0]
            break
        y, p = sim.fluid.host("pos")[1], sim.fluid.host("p")
        vmax.append(d["vmax"])
        floor.append(float(p[y < sc.dx].mean()) / weight)
        if trace:
            print(trace_line(sim, d, floor[-1]), flush=True)
        if not math.isfinite(d["vmax"]) or d["vmax"] > 5.0:
            failed = "vmax > 5 m/s"
            break
    step = sim.dt if dt is None else dt
    half = floor[len(floor) // 2:]
    return {"rows": rows, "dt": "limit" if dt is None else dt, "dt_used": step,
            "ratio": step * math.sqrt(G * DEPTH) / sc.h, "steps": sim.step_count,
            "vmax_max": max(vmax, default=float("nan")),
            "vmax_end": vmax[-1] if vmax else float("nan"),
            "floor_min": min(floor, default=float("nan")),
            "floor_max": max(floor, default=float("nan")),
            "floor_late": float(np.mean(half)) if half else float("nan"),
            "failed": failed, "wall": time.perf_counter() - t0}


def trace_line(sim, d: dict, floor: float) -> str:
    """One step: the step solved (halvings), iterations, the solve's max error, the
    fastest particle [m/s] and where it is [dx from the left wall's face and the floor's],
    the kinetic energy [J per m of depth] and the floor row's pressure over the weight."""
    dx = sim.scene.dx
    v, x = sim.fluid.host("vel"), sim.fluid.host("pos")
    speed = np.sqrt(np.sum(v * v, axis=0))
    k = int(np.argmax(speed))
    e_kin = 0.5 * float(np.sum(sim.fluid.host("m") * speed**2))
    return (f"step {sim.step_count} t {sim.t:.4f} s dt {d.get('dt', sim.dt):.3g} "
            f"(halved {d.get('halvings', 0)}) it {d.get('iterations', 0)} "
            f"err_max {d.get('error_max', float('nan')):.4f} vmax {speed[k]:.3f} at "
            f"({x[0, k] / dx:.2f}, {x[1, k] / dx:.2f}) dx E_kin {e_kin:.3g} J/m "
            f"floor {floor:.3f}")


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--solver", default="iisph")
    ap.add_argument("--rows", type=int, nargs="*", default=[80, 160])
    ap.add_argument("--dt", type=float, nargs="*", default=[],
                    help="fixed time steps [s] to run besides the solver's own limit")
    ap.add_argument("--t-end", type=float, default=0.6)
    ap.add_argument("--options", default="{}", help="solver options as JSON")
    ap.add_argument("--cols", type=int, default=12, help="particles across")
    ap.add_argument("--cfl", type=float, default=0.25)
    ap.add_argument("--trace", action="store_true", help="a line per step (trace_line)")
    a = ap.parse_args(argv)
    opts = json.loads(a.options)
    print(f"{a.solver}, options {opts}, {a.t_end} s simulated, {a.cols} particles across, "
          f"cfl {a.cfl:g}")
    print("| H/dx | dt [s] | dt sqrt(gH)/h | steps | vmax max / end [m/s] | "
          "floor / weight: min, max, 2nd half | blew up |")
    print("|---|---|---|---|---|---|---|")
    for rows in a.rows:
        for dt in [None, *a.dt]:
            r = run_column(rows, dt, a.t_end, a.solver, opts, a.cols, a.cfl, a.trace)
            dts = "limit" if dt is None else f"{dt:g}"
            print(f"| {rows} | {dts} ({r['dt_used']:.2e}) | {r['ratio']:.2f} | {r['steps']} | "
                  f"{r['vmax_max']:.3f} / {r['vmax_end']:.3f} | {r['floor_min']:.3f}, "
                  f"{r['floor_max']:.3f}, {r['floor_late']:.3f} | {r['failed'] or 'no'} |",
                  flush=True)


if __name__ == "__main__":
    main()
