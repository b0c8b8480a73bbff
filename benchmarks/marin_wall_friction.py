"""The MARIN dam break (``dam-break-obstacle-3d``) with the walls' artificial viscosity
set by hand, to measure how much of the probes' lag is wall friction.

    python benchmarks/marin_wall_friction.py --wall-alpha 0 --solver iisph \
        --backend cuda --resolutions 20 30 40

Runs the validation case's own ``run`` (probes, metrics, 6 s) with
``Fluid(alpha=ALPHA, wall_alpha=WALL_ALPHA)`` in place of the scene's default fluid and
prints one line of metrics per resolution (H/dx), then the observed order of h_rms and
p_rms between the first and last resolution.
"""

from __future__ import annotations

import argparse
import json
import math
import time

import sphnumba as s
from sphnumba.validation.cases import dam_break_obstacle_3d as case

H = 0.55  # water height [m], the case's length scale


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--alpha", type=float, default=0.02)
    ap.add_argument("--wall-alpha", type=float, default=0.0)
    ap.add_argument("--solver", default="iisph")
    ap.add_argument("--backend", default="cpu")
    ap.add_argument("--mode", default="full", choices=("quick", "full"))
    ap.add_argument("--resolutions", type=int, nargs="+", default=[20, 30, 40])
    a = ap.parse_args()
    fluid = s.Fluid(alpha=a.alpha, wall_alpha=a.wall_alpha)
    rows = []
    for res in a.resolutions:
        t0 = time.perf_counter()
        out = case.run(H / res, a.mode, dict(solver=a.solver, backend=a.backend), fluid=fluid)
        m = {k: round(v, 5) for k, v in out.metrics.items()}
        rows.append((res, out.metrics))
        print(json.dumps(dict(resolution=res, alpha=a.alpha, wall_alpha=a.wall_alpha,
                              solver=a.solver, backend=a.backend, n_fluid=out.n_fluid,
                              wall_time=round(out.wall_time, 2),
                              elapsed=round(time.perf_counter() - t0, 1), **m)), flush=True)
    if len(rows) > 1:
        (r0, m0), (r1, m1) = rows[0], rows[-1]
        for k in ("h_rms", "p_rms"):
            if k in m0 and m0[k] > 0 and m1[k] > 0:
                print(f"order {k}: {math.log(m0[k] / m1[k]) / math.log(r1 / r0):.2f}")


if __name__ == "__main__":
    main()
