"""What numba's inlining of the formulas costs and saves on the CPU (``SPHNUMBA_INLINE``).

Each configuration runs in its own process (the switch is read when the formulas are
first imported): it builds the scene, times its first step (compiling every loop) and
then the median of ``--steps`` timed steps after ``--warm`` untimed ones. Prints a table
of compile seconds and ms per step, inlined (the default) and called
(``SPHNUMBA_INLINE=0``, the test suite's build), with their ratio.

    python benchmarks/inline_cost.py [--case dam-break-3d] [--dx 0.02] [--steps 20]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys

CHILD = """
import json, sys, time
import numpy as np
import sphnumba as s
case, dx, solver = sys.argv[1], float(sys.argv[2]), sys.argv[3]
warm, steps = int(sys.argv[4]), int(sys.argv[5])
sim = s.Simulation(s.make_case(case, dx=dx), solver=solver)
t0 = time.perf_counter()
sim.step()
first = time.perf_counter() - t0
for _ in range(warm):
    sim.step()
times = []
for _ in range(steps):
    t0 = time.perf_counter()
    sim.step()
    times.append(time.perf_counter() - t0)
step_ms = 1e3 * float(np.median(times))
print(json.dumps({"n": int(sim.n_fluid), "first_s": first, "step_ms": step_ms}))
"""


def measure(case: str, dx: float, solver: str, inline: str, warm: int, steps: int) -> dict:
    """First-step seconds and median ms per step of one configuration, in a fresh process."""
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
    a = ap.parse_args(argv)
    print(f"{a.case}, dx = {a.dx} m, {os.cpu_count()} cores, median of {a.steps} steps; "
          f"first step = compile + one step")
    print("| solver | particles | first step, inlined [s] | first step, called [s] | ratio "
          "| ms/step inlined | ms/step called | ratio |")
    print("|---|---|---|---|---|---|---|---|")
    for solver in a.solvers:
        on = measure(a.case, a.dx, solver, "1", a.warm, a.steps)
        off = measure(a.case, a.dx, solver, "0", a.warm, a.steps)
        print(f"| {solver} | {on['n']} | {on['first_s']:.1f} | {off['first_s']:.1f} | "
              f"{off['first_s'] / on['first_s']:.2f} | {on['step_ms']:.1f} | "
              f"{off['step_ms']:.1f} | {off['step_ms'] / on['step_ms']:.2f} |")


if __name__ == "__main__":
    main()
