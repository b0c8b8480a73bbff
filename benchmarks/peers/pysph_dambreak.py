"""Speed of the peer code PySPH (PyPI ``pysph``, Cython + OpenMP) on its own example cases.

What it measures: the wall time of PySPH's time stepping alone, for one of its bundled examples
(``dam_break_3d``, ``dam_break_2d``, ``hydrostatic_tank``, ...), run as ``pysph run CASE`` in a
subprocess with ``--disable-output`` in a temporary folder, on ``--threads`` OpenMP threads
(``--openmp`` when more than one, ``OMP_NUM_THREADS`` always). Options this script does not know
(``--tf 0.8``, ``--scheme iisph``, ...) are passed on to PySPH unchanged. PySPH's log does not
record ``--openmp`` (its "Using OpenMP" line is for a different option); ``process_cpu_s``, the
CPU time of the timed process, near ``threads`` times ``process_s`` shows that threads ran.

Compilation is left out twice over: a warm-up run of the same command with ``--max-steps 2``
first fills PySPH's extension cache (``~/.pysph``), and in any case PySPH compiles during its
set-up, which is outside what is timed here (``compiled_in_timed_run`` says whether the timed run
compiled all the same). Start-up (interpreter, imports, particle creation, neighbour-search
set-up) is outside too.

How the stepping is timed, from PySPH's own records of the timed run (no second timed run and no
subtraction of two runs, which would double the cost on a shared 2-core machine and add the
noise of two measurements):

* ``run_s``: the ``Run took: ... secs`` line in its log, ``time.time()`` around
  ``Solver.solve()``: the N time steps plus the initial force evaluation before the first step
  (and the output dumps, empty here).
* ``wall_s`` = ``run_s`` minus the time PySPH's profiler (``profile_info.csv``, written after
  every run) gives to ``Integrator.initial_acceleration`` and ``Solver.dump_output``: the N time
  steps alone, with their neighbour-search updates, time-step computation and callbacks.
* ``wall_log_s``, a cross-check at millisecond resolution: the time between the log line of the
  first step (``Iteration=0``, logged with ``--loglevel debug``) and the ``Run took`` line.

``steps`` counts the ``Iteration=`` lines; ``n_fluid`` / ``n_solid`` come from the
``No of particles`` block of the log (arrays whose name starts with ``fluid`` are fluid, the rest
are walls); ``forces_per_step`` is the number of force evaluations per step that the profiler
counted (``acceleration_eval_*`` calls / steps: 2 for the EPEC integrator of ``dam_break_3d``, 1
for the PEC integrator of ``dam_break_2d``). ``us_per_particle_step`` is
``wall_s * 1e6 / (steps * n_fluid)``, per time step, not per force evaluation;
``us_per_all_particle_step`` divides by fluid + wall particles instead (the basis of the figures
in ``/work/shared/peers/README.md``, which it reproduces).

Usage::

    python benchmarks/peers/pysph_dambreak.py --case dam_break_3d --max-steps 150 --threads 2
    python benchmarks/peers/pysph_dambreak.py --case dam_break_2d --tf 0.8 --threads 1

PySPH lives in its own virtual environment (our Python need not have it); the ``pysph``
executable is ``--pysph``, else ``$SPHNUMBA_PYSPH``, else ``pysph`` on PATH, else
``/work/pysph-venv/bin/pysph``. The last line on stdout is one JSON object with the results;
what PySPH prints goes to stderr (with ``--quiet``: nowhere). Running PySPH and reading its
log and profile is ``sphnumba.validation.peers.pysph_tools`` (shared with ``sphnumba
validate --peers``).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
from pathlib import Path

from sphnumba.validation.peers import pysph_tools as tools
from sphnumba.validation.peers.base import PeerError

DEFAULT_VENV_EXE = "/work/pysph-venv/bin/pysph"


def fail(message: str, code: int = 2) -> None:
    print(f"pysph_dambreak: {message}", file=sys.stderr)
    sys.exit(code)


def parse_args(argv: list[str] | None = None) -> tuple[argparse.Namespace, list[str]]:
    p = argparse.ArgumentParser(
        description=__doc__.split("\n", 1)[0],
        epilog="Unknown options (e.g. --tf 0.8, --scheme iisph) are passed on to PySPH.")
    p.add_argument("--case", default="dam_break_3d",
                   help="PySPH example name, as in `pysph run CASE` (default: dam_break_3d)")
    p.add_argument("--max-steps", type=int, default=None,
                   help="PySPH --max-steps of the timed run (default: PySPH's, i.e. until tf)")
    p.add_argument("--threads", type=int, default=2, help="OpenMP threads (default: 2)")
    p.add_argument("--pysph", default=None,
                   help="the pysph executable (default: `pysph` on PATH, else "
                        f"{DEFAULT_VENV_EXE})")
    p.add_argument("--warmup-steps", type=int, default=2,
                   help="steps of the warm-up run that fills the compile cache; 0: none")
    p.add_argument("--output-dir", type=Path, default=None,
                   help="keep PySPH's files (log, .info, profile) here instead of a temporary "
                        "folder that is removed")
    p.add_argument("--fluid-prefix", default="fluid",
                   help="particle arrays whose name starts with this are fluid (default: fluid)")
    p.add_argument("--quiet", action="store_true", help="hide PySPH's own output")
    args, extra = p.parse_known_args(argv)
    if args.threads < 1:
        p.error("--threads must be >= 1")
    if args.max_steps is not None and args.max_steps < 1:
        p.error("--max-steps must be >= 1")
    for flag in ("-d", "--directory", "--openmp", "--disable-output", "--loglevel",
                 "--max-steps"):
        if any(a == flag or a.startswith(flag + "=") for a in extra):
            p.error(f"{flag} is set by this script")
    return args, extra


def find_pysph(option: str | None) -> str:
    try:
        exe = tools.find_pysph(option)
    except PeerError as e:
        fail(str(e))
    if exe is None and os.access(DEFAULT_VENV_EXE, os.X_OK):
        exe = DEFAULT_VENV_EXE
    if exe is None:
        fail(f"PySPH not found (no `pysph` on PATH, no {DEFAULT_VENV_EXE}); "
             + tools.INSTALL_HINT)
    return exe


def pysph_command(exe: str, args: argparse.Namespace, extra: list[str], out_dir: Path,
                  max_steps: int | None) -> list[str]:
    cmd = [exe, "run", args.case, "-d", str(out_dir), "--disable-output", "--loglevel", "debug"]
    if args.threads > 1:
        cmd.append("--openmp")
    if max_steps is not None:
        cmd += ["--max-steps", str(max_steps)]
    return cmd + extra


def run_pysph(cmd: list[str], threads: int, quiet: bool, what: str) -> tuple[float, float]:
    """Runs PySPH; its output goes to stderr (or nowhere). Returns wall and CPU seconds."""
    sys.stderr.flush()
    elapsed, cpu, code = tools.run_pysph(cmd, threads, stdout=None if quiet else sys.stderr)
    if code != 0:
        fail(f"{what} failed ({tools.exit_text(code)}): {' '.join(cmd)}", code=3)
    return elapsed, cpu


def analyse(out_dir: Path, fluid_prefix: str) -> dict:
    try:
        return tools.analyse(out_dir, fluid_prefix)
    except PeerError as e:
        fail(f"{e} (run it with --output-dir to keep it)", code=3)


def main(argv: list[str] | None = None) -> None:
    args, extra = parse_args(argv)
    exe = find_pysph(args.pysph)
    version = tools.pysph_version(exe)
    load = os.getloadavg()[0]
    cpus = os.cpu_count() or 1
    if load + args.threads > cpus + 0.75:
        print(f"warning: load average {load:.1f} on {cpus} cores: with {args.threads} OpenMP "
              "threads the timing will suffer from other processes", file=sys.stderr)

    warmup_s = None
    with tempfile.TemporaryDirectory(prefix="pysph_dambreak_") as tmp:
        if args.warmup_steps > 0:
            cmd = pysph_command(exe, args, extra, Path(tmp) / "warmup", args.warmup_steps)
            warmup_s, _ = run_pysph(cmd, args.threads, args.quiet, "warm-up run")
        out_dir = args.output_dir if args.output_dir is not None else Path(tmp) / "timed"
        if out_dir.exists() and any(out_dir.glob("*.log")):
            fail(f"{out_dir} already holds a PySPH log; give an empty or new --output-dir")
        cmd = pysph_command(exe, args, extra, out_dir, args.max_steps)
        process_s, process_cpu_s = run_pysph(cmd, args.threads, args.quiet, "timed run")
        res = analyse(out_dir, args.fluid_prefix)

    if res["compiled"]:
        print("warning: the timed run compiled (outside the timed stepping, but the warm-up "
              "did not fill the cache)", file=sys.stderr)
    steps, n_fluid, wall = res["steps"], res["n_fluid"], res["wall_s"]
    fps = res["forces_per_step"]
    out = {
        "peer": "PySPH",
        "version": version,
        "case": args.case,
        "pysph_args": extra,
        "n_fluid": n_fluid,
        "n_solid": res["n_solid"],
        "arrays": res["arrays"],
        "steps": steps,
        "wall_s": round(wall, 4),
        "us_per_particle_step": round(wall * 1e6 / (steps * n_fluid), 4),
        "us_per_all_particle_step": round(wall * 1e6 / (steps * (n_fluid + res["n_solid"])), 4),
        "threads": args.threads,
        "forces_per_step": int(fps) if fps is not None and fps == int(fps) else fps,
        "integrator": res["integrator"],
        "run_s": round(res["run_s"], 4),
        "wall_log_s": round(res["wall_log_s"], 3) if res["wall_log_s"] is not None else None,
        "setup_s": res["setup_s"],
        "process_s": round(process_s, 2),
        "process_cpu_s": round(process_cpu_s, 2),
        "warmup_s": round(warmup_s, 2) if warmup_s is not None else None,
        "compiled_in_timed_run": res["compiled"],
        "load_1min": round(load, 2),
    }
    print(json.dumps(out), flush=True)


if __name__ == "__main__":
    main()
