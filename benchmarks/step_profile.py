"""Where the host time of a small step goes (cProfile over many steps): at 10k
particles a GPU step is bound by Python and launch overhead, not by the card.

    python benchmarks/step_profile.py [--case dam-break-3d] [--size 1e4] [--backend cuda]
"""

from __future__ import annotations

import argparse
import cProfile
import pstats
import sys
import time

import sphnumba as s
from sphnumba.bench import dx_for


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--case", default="dam-break-3d")
    ap.add_argument("--size", type=float, default=1e4)
    ap.add_argument("--backend", default="cuda")
    ap.add_argument("--steps", type=int, default=300)
    ap.add_argument("--top", type=int, default=35)
    a = ap.parse_args(argv)
    sim = s.Simulation(s.make_case(a.case, dx=dx_for(a.case, a.size)), backend=a.backend)
    for _ in range(20):
        sim.step()
    sim.be.synchronize()
    t0 = time.perf_counter()
    for _ in range(a.steps):
        sim.step()
    sim.be.synchronize()
    print(f"{1e3 * (time.perf_counter() - t0) / a.steps:.3f} ms per step without profiling")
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
