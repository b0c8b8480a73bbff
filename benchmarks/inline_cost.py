"""What numba's inlining of the formulas costs and saves on the CPU (``SPHNUMBA_INLINE``).

Each configuration runs in its own process (the switch is read when the formulas are
first imported): it times the simulation's construction and its first step, which
together compile every loop (the construction already compiles the loops its start
checks and initial state use: for WCSPH most of them), then the median of ``--steps``
timed steps after ``--warm`` untimed ones. ``--repeat`` fresh processes per configuration,
alternating inlined and called; each number is the median over them (compile times on a
shared 2-core machine scatter by tens of per cent between processes). Prints a table of
those seconds and ms per step, inlined (the default) and called (``SPHNUMBA_INLINE=0``,
the test suite's build), with their ratio and the range over the processes.

    python benchmarks/inline_cost.py [--case dam-break-3d] [--dx 0.02] [--steps 20]
        [--repeat 3]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys

import numpy as np

CHILD = """
import json, sys, time
import numpy as np
import sphnumba as s
case, dx, solver = sys.argv[1], float(sys.argv[2]), sys.argv[3]
warm, steps = int(sys.argv[4]), int(sys.argv[5])
scene = s.make_case(case, dx=dx)
t0 = time.perf_counter()
sim = s.Simulation(scene, solver=solver)
t1 = time.perf_counter()
sim.step()
t2 = time.perf_counter()
build, first = t1 - t0, t2 - t1
for _ in range(warm):
    sim.step()
times = []
for _ in range(steps):
    t0 = time.perf_counter()
    sim.step()
    times.append(time.perf_counter() - t0)
step_ms = 1e3 * float(np.median(times))
print(json.dumps({"n": int(sim.n_fluid), "build_s": build, "first_s": first,
                  "step_ms": step_ms}))
"""


def measure(case: str, dx: float, solver: str, inline: str, warm: int, steps: int) -> dict:
    """Construction and first-step seconds and median ms per step of one configuration,
    in a fresh process."""
    env = dict(os.environ, SPHNUMBA_INLINE=inline)
    out = subprocess.run([sys.executable, "-c", CHILD, case, str(dx), solver, str(warm),
                          str(steps)], env=env, capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--case", default="dam-break-3d")
    ap.add_argument("--dx", type=float, default=0.02, help="spacing [m] (default 0.02)")
    ap.add_argument("--solvers", nargs="+", default=["wcsph", "pcisph", "iisph"])
    ap.add_argument("--warm", type=int, default=3, help="untimed steps after the first")
    ap.add_argument("--steps", type=int, default=20, help="timed steps (median)")
    ap.add_argument("--repeat", type=int, default=3,
                    help="fresh processes per configuration (median over them)")
    a = ap.parse_args(argv)
    print(f"{a.case}, dx = {a.dx} m, {os.cpu_count()} cores, median of {a.steps} steps, "
          f"then the median over {a.repeat} processes (their range in brackets); to first "
          f"step = construction + first step (compiling + one step)")
    print("| solver | particles | to first step, inlined [s] | to first step, called [s] "
          "| ratio | ms/step inlined | ms/step called | ratio |")
    print("|---|---|---|---|---|---|---|---|")
    for solver in a.solvers:
        runs = {"1": [], "0": []}
        for _ in range(a.repeat):
            for inline in ("1", "0"):
                runs[inline].append(measure(a.case, a.dx, solver, inline, a.warm, a.steps))
        cols = {}
        for inline, rs in runs.items():
            first = [r["build_s"] + r["first_s"] for r in rs]
            step = [r["step_ms"] for r in rs]
            cols[inline] = (float(np.median(first)), min(first), max(first),
                            float(np.median(step)), min(step), max(step))
        on, off = cols["1"], cols["0"]
        print(f"| {solver} | {runs['1'][0]['n']} | {on[0]:.1f} ({on[1]:.1f}-{on[2]:.1f}) | "
              f"{off[0]:.1f} ({off[1]:.1f}-{off[2]:.1f}) | {off[0] / on[0]:.2f} | "
              f"{on[3]:.1f} ({on[4]:.1f}-{on[5]:.1f}) | {off[3]:.1f} ({off[4]:.1f}-"
              f"{off[5]:.1f}) | {off[3] / on[3]:.2f} |")


if __name__ == "__main__":
    main()
