"""Two sphnumba processes on one machine: what OpenMP's waiting policy costs.

Each process builds the 2D dam break (``--dx``, 5000 fluid particles at the default),
takes one step (compiling), waits for a start time common to all, then times ``--steps``
steps. The set-ups are run alone (one process) and in pairs (two at once), with the
environment each names. Prints a table of ms per step, one column per process.

    python benchmarks/concurrent_processes.py [--dx 0.01] [--steps 300]
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time

SETUPS = {
    "default": {},
    "OMP_WAIT_POLICY=PASSIVE": {"OMP_WAIT_POLICY": "PASSIVE"},
    "NUMBA_NUM_THREADS=1": {"NUMBA_NUM_THREADS": "1"},
}
CHILD = """
import sys, time
import sphnumba as s
start, dx, steps = float(sys.argv[1]), float(sys.argv[2]), int(sys.argv[3])
sim = s.Simulation(s.make_case("dam-break-2d", dx=dx))
sim.step()
if time.time() > start:
    print("late")
    sys.exit(0)
while time.time() < start:
    time.sleep(0.005)
t0 = time.perf_counter()
for _ in range(steps):
    sim.step()
print(1e3 * (time.perf_counter() - t0) / steps)
"""


def run(env: dict, copies: int, dx: float, steps: int, lead: float) -> list[str]:
    """ms per step of each of ``copies`` processes started together (or "late" where a
    process was still compiling at the common start time)."""
    start = time.time() + lead
    procs = [subprocess.Popen([sys.executable, "-c", CHILD, str(start), str(dx), str(steps)],
                              env={**os.environ, **env}, stdout=subprocess.PIPE, text=True)
             for _ in range(copies)]
    out = [p.communicate()[0].strip() for p in procs]
    return [o if o == "late" else f"{float(o):.2f}" for o in out]


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--dx", type=float, default=0.01, help="spacing [m] (default 0.01)")
    ap.add_argument("--steps", type=int, default=300, help="timed steps (default 300)")
    ap.add_argument("--lead", type=float, default=45.0,
                    help="seconds from launch to the common start, enough to compile")
    a = ap.parse_args(argv)
    print(f"2D dam break, dx = {a.dx} m, {a.steps} steps, {os.cpu_count()} cores; "
          "ms per step")
    print("| set-up | alone | two at once (each) |\n|---|---|---|")
    for name, env in SETUPS.items():
        alone = run(env, 1, a.dx, a.steps, a.lead)
        pair = run(env, 2, a.dx, a.steps, a.lead)
        print(f"| {name} | {alone[0]} | {', '.join(pair)} |", flush=True)


if __name__ == "__main__":
    main()
