"""The Buchner wall-pressure dam break (``dam-break-wall-pressure-2d``) with the walls'
artificial viscosity set by hand: does the wall friction make the impact late?

    python benchmarks/buchner_wall_friction.py --wall-alpha 0 --solver iisph \
        --backend cuda --resolutions 40 80 160 320

Runs the validation case's own ``run`` (probes, metrics, t* = 7.5) with
``Fluid(alpha=ALPHA, wall_alpha=WALL_ALPHA)`` in place of the case's water and prints one
line of metrics per resolution (H/dx). The case's checks: impact_time_err within 0.21,
plateau_rel_err within 0.075.
"""

from __future__ import annotations

import argparse
import json
import time

import sphnumba as s
from sphnumba.validation.cases import wall_pressure as case


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--alpha", type=float, default=0.02)
    ap.add_argument("--wall-alpha", type=float, default=0.0)
    ap.add_argument("--solver", default="iisph")
    ap.add_argument("--backend", default="cpu")
    ap.add_argument("--resolutions", type=int, nargs="+", default=[40, 80])
    a = ap.parse_args()
    fluid = s.Fluid(alpha=a.alpha, wall_alpha=a.wall_alpha)
    for res in a.resolutions:
        t0 = time.perf_counter()
        try:
            out = case.run(case.H_COLUMN / res, "full",
                           dict(solver=a.solver, backend=a.backend), fluid=fluid)
        except s.SimulationError as e:
            print(json.dumps(dict(resolution=res, solver=a.solver, error=str(e)[:200])))
            continue
        m = {k: round(v, 5) for k, v in out.metrics.items()}
        print(json.dumps(dict(resolution=res, alpha=a.alpha, wall_alpha=a.wall_alpha,
                              solver=a.solver, backend=a.backend, n_fluid=out.n_fluid,
                              wall_time=round(out.wall_time, 2),
                              elapsed=round(time.perf_counter() - t0, 1), **m)), flush=True)


if __name__ == "__main__":
    main()
