"""Where the host time of a small step goes (cProfile over many steps): at 10k
particles a GPU step is bound by Python and launch overhead, not by the card.

    python benchmarks/step_profile.py [--case dam-break-3d] [--size 1e4] [--backend cuda]
        [--solver wcsph] [--steps 300] [--no-profile]

``--size 0`` runs the case at its own spacing (the thesis scenes); ``--no-profile`` only
runs and times the steps (for an outside profiler such as Nsight Compute).
"""

from __future__ import annotations

import argparse
import cProfile
import pstats
import sys
import time

import sphnumba as s
from sphnumba.bench import dx_for, parse_solver_spec


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--case", default="dam-break-3d")
    ap.add_argument("--size", type=float, default=1e4)
    ap.add_argument("--backend", default="cuda")
    ap.add_argument("--steps", type=int, default=300)
    ap.add_argument("--top", type=int, default=35)
    ap.add_argument("--solver", default="wcsph")
    ap.add_argument("--warm", type=int, default=20, help="untimed steps first")
    ap.add_argument("--no-profile", action="store_true")
    a = ap.parse_args(argv)
    scene = s.make_case(a.case) if a.size == 0 else s.make_case(a.case, dx=dx_for(a.case, a.size))
    name, options = parse_solver_spec(a.solver)  # e.g. "wcsph:neighbour_list=true"
    sim = s.Simulation(scene, backend=a.backend, solver=name, solver_options=options)
    print(f"{a.case} {a.solver} {a.backend}: {sim.n_fluid} fluid + {sim.n_wall} wall particles")
    for _ in range(a.warm):
        sim.step()
    sim.be.synchronize()
    its = []
    t0 = time.perf_counter()
    for _ in range(a.steps):
        its.append(sim.step().get("iterations", 0))
    sim.be.synchronize()
    print(f"{1e3 * (time.perf_counter() - t0) / a.steps:.3f} ms per step without profiling"
          f" ({a.steps} steps, mean iterations {sum(its) / len(its):.1f})")
    if a.no_profile:
        return 0
    pr = cProfile.Profile()
    pr.enable()
    for _ in range(a.steps):
        sim.step()
    sim.be.synchronize()
    pr.disable()
    st = pstats.Stats(pr).sort_stats("tottime")
    st.print_stats(a.top)
    st.sort_stats("cumulative").print_stats(25)
    return 0


if __name__ == "__main__":
    sys.exit(main())
