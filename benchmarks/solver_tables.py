"""Pressure solvers on the CPU: WCSPH, PCISPH and IISPH on SPlisHSPlasH's dam break, and
SPlisHSPlasH's own PCISPH and IISPH measured in the same run.

    python benchmarks/solver_tables.py [--stop-at 0.3] [--out docs/bench-solvers-cpu.json]

Each of our rows is a whole run to ``--stop-at`` simulated seconds after a first step
that compiles the kernels: steps, mean dt, mean iterations per step, microseconds per
fluid particle-step and wall seconds per simulated second. The peer's rows come from
``benchmarks/peers/splishsplash_dambreak.py`` (same scene, same tolerance 0.1 %, 2
threads; its boundaries are volume maps or Akinci particles, ours three rows of
lattice wall particles).
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np
from cpu_tables import peer_splishsplash  # noqa: E402  (benchmarks/ is the script's folder)

import sphnumba as s
from sphnumba.bench import dx_for, machine, parse_solver_spec


def ours(solver: str, n: float, stop_at: float, h_factor: float | None = None,
         **options) -> dict:
    """One whole run of our ``solver`` (NAME or NAME:KEY=VALUE,...) on the SPlisHSPlasH
    dam break, at the case's h/dx or ``h_factor``."""
    solver, spec_options = parse_solver_spec(solver)
    options = {**spec_options, **options}
    kw = {} if h_factor is None else {"h_factor": h_factor}
    sc = s.make_case("splishsplash-dam-break-3d", dx=dx_for("splishsplash-dam-break-3d", n),
                     **kw)
    sim = s.Simulation(sc, solver=solver, max_dt=5e-3 if solver != "wcsph" else 1e-2,
                       solver_options=options or None)
    sim.step()  # compiles
    t0, steps0, t_sim0 = time.perf_counter(), sim.step_count, sim.t
    its = []
    sim.add_observer(lambda x: its.append(x.diagnostics.get("iterations", 0)), every_steps=1)
    sim.run(stop_at)
    wall = time.perf_counter() - t0
    steps = sim.step_count - steps0
    return {"code": "sphnumba", "solver": solver, "options": options,
            "h_over_dx": sc.h_factor, "n_fluid": sim.n_fluid, "n_wall": sim.n_wall,
            "steps": steps, "mean_dt": (sim.t - t_sim0) / steps,
            "iterations": float(np.mean(its[1:])) if len(its) > 1 else 0.0,
            "us_per_particle_step": wall * 1e6 / (steps * sim.n_fluid),
            "s_per_sim_s": wall / (sim.t - t_sim0), "unconverged_steps":
            getattr(sim.solver, "unconverged_steps", 0)}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--stop-at", type=float, default=0.3)
    ap.add_argument("--sizes", type=float, nargs="+", default=[32768])
    ap.add_argument("--solvers", nargs="+", default=["wcsph", "pcisph", "iisph"],
                    help="our solvers to run, each NAME or NAME:KEY=VALUE,...")
    ap.add_argument("--h-factor", type=float, nargs="+", default=[None],
                    help="our h/dx values (default: the case's 1.3; SPlisHSPlasH's support "
                         "4 r = 2 dx is h = 1.0 dx with our support 2h)")
    ap.add_argument("--peer-methods", nargs="+", default=["pcisph", "iisph"],
                    help="SPlisHSPlasH's methods to run")
    ap.add_argument("--no-peer", action="store_true")
    ap.add_argument("--repeat", type=int, default=1,
                    help="run everything this many times, interleaved; report medians")
    ap.add_argument("--out", default=None)
    a = ap.parse_args()
    runs: dict[tuple, list[dict]] = {}
    # the whole set ``--repeat`` times, ours and the peer's interleaved, so that a slow
    # spell of a shared machine falls on all of them; rows are the median run of each
    for _ in range(a.repeat):
        for n in a.sizes:
            for hf in a.h_factor:
                for solver in a.solvers:
                    # defaults: PCISPH 1 % max, IISPH 0.1 % mean compression
                    r = ours(solver, n, a.stop_at, h_factor=hf)
                    runs.setdefault(("sphnumba", solver, hf, n), []).append(r)
                    print(json.dumps(r), flush=True)
            for method in [] if a.no_peer else a.peer_methods:
                p = peer_splishsplash(method, 2, a.stop_at, int(n))
                if p:
                    its = p.get("iterations_per_step") or {}
                    r = dict(p, code="SPlisHSPlasH", solver=method,
                             iterations=float(next(iter(its.values()), 0.0)),
                             mean_dt=p["sim_time"] / max(p["steps"], 1),
                             s_per_sim_s=p.get("wall_s", 0.0) / max(p["sim_time"], 1e-12))
                    runs.setdefault(("SPlisHSPlasH", method, None, n), []).append(r)
                    print(json.dumps(r), flush=True)
    rows = []
    for group in runs.values():
        group = sorted(group, key=lambda r: r["us_per_particle_step"])
        med = dict(group[(len(group) - 1) // 2])
        med["us_per_particle_step_all"] = [r["us_per_particle_step"] for r in group]
        rows.append(med)
    print("| code | solver | options | h/dx | fluid particles | steps | mean dt [s] | "
          "iterations | us per particle-step | s per simulated s |\n"
          "|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['code']} | {r['solver']} | {r.get('options') or ''} | "
              f"{r.get('h_over_dx', '')} | {r['n_fluid']} | {r['steps']} | "
              f"{r['mean_dt']:.2e} | "
              f"{r.get('iterations') or 0:.2f} | {r['us_per_particle_step']:.2f} | "
              f"{r.get('s_per_sim_s', 0) or 0:.1f} |  "
              f"(runs: {', '.join(f'{v:.2f}' for v in r['us_per_particle_step_all'])})")
    if a.out:
        with open(a.out, "w") as fh:
            json.dump({"machine": machine(), "rows": rows}, fh, indent=1)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
