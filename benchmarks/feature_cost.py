"""What a feature costs when a scene has it and when it does not (issue 5, "model
only what a scene needs").

The same 3D dam-break block is timed as it is (no vortex, no physical viscosity: the
step compiles no code for them), with a vortex declared but switched off, with the
vortex on, and with Morris laminar viscosity. The first two rows should cost the
same (a switched-off vortex is one branch per particle); the others show what each
feature costs when used. Prints a table; medians of ``--steps`` steps after warm-up.

    python benchmarks/feature_cost.py [--backend cpu|cuda] [--size 1e5] [--json FILE]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import time

import numpy as np

import sphnumba as s
from sphnumba.bench import dx_for, machine

VARIANTS = ("plain", "vortex declared, off", "vortex on", "laminar viscosity")


def build(variant: str, size: float):
    """The dam-break-3d scene of about ``size`` fluid particles with ``variant``."""
    sc = s.make_case("dam-break-3d", dx=dx_for("dam-break-3d", size))
    if variant == "laminar viscosity":
        sc.fluid = dataclasses.replace(sc.fluid, nu=1e-3)
    if variant.startswith("vortex"):
        b = sc.blocks[0]
        centre = tuple(0.5 * (x + y) for x, y in zip(b.lo, b.hi, strict=True))
        radius = 0.25 * min(y - x for x, y in zip(b.lo, b.hi, strict=True))
        sc.set_vortex(centre=centre, strength=2.0, radius=radius, axis=(0, 0, 1),
                      enabled=variant == "vortex on")
    return sc


def time_variant(variant: str, size: float, backend: str, steps: int) -> dict:
    """Median wall time of one step [ms] for one variant."""
    sim = s.Simulation(build(variant, size), backend=backend)
    for _ in range(3):
        sim.step()
    sim.be.synchronize()
    walls = []
    for _ in range(steps):
        t0 = time.perf_counter()
        sim.step()
        walls.append(time.perf_counter() - t0)
    ms = 1e3 * float(np.median(walls))
    return {"variant": variant, "backend": backend, "n_fluid": sim.n_fluid,
            "n_wall": sim.n_wall, "ms_per_step": ms,
            "updates_per_s": sim.n_fluid / (ms * 1e-3)}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--backend", default="cpu")
    ap.add_argument("--size", type=float, default=1e5)
    ap.add_argument("--steps", type=int, default=20)
    ap.add_argument("--repeats", type=int, default=2,
                    help="alternate the variants this many times (medians over repeats)")
    ap.add_argument("--json")
    a = ap.parse_args(argv)
    rows: dict[str, list[dict]] = {v: [] for v in VARIANTS}
    for _ in range(a.repeats):
        for v in VARIANTS:
            rows[v].append(time_variant(v, a.size, a.backend, a.steps))
    out = []
    base = float(np.median([r["ms_per_step"] for r in rows["plain"]]))
    print("| variant | backend | fluid | walls | ms/step | vs plain | updates/s |")
    print("|---|---|---|---|---|---|---|")
    for v in VARIANTS:
        ms = float(np.median([r["ms_per_step"] for r in rows[v]]))
        r = dict(rows[v][0], ms_per_step=ms, updates_per_s=rows[v][0]["n_fluid"] / (ms * 1e-3),
                 ratio=ms / base, all_ms=[x["ms_per_step"] for x in rows[v]])
        out.append(r)
        print(f"| {v} | {a.backend} | {r['n_fluid']} | {r['n_wall']} | {ms:.3f} | "
              f"{ms / base:.3f} | {r['updates_per_s']:.3g} |")
    if a.json:
        with open(a.json, "w") as fh:
            json.dump({"machine": machine(), "rows": out}, fh, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
