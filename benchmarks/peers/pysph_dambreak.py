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
executable is ``--pysph``, else ``pysph`` on PATH, else ``/work/pysph-venv/bin/pysph``. The
last line on stdout is one JSON object with the results; what PySPH prints goes to stderr
(with ``--quiet``: nowhere).
"""

from __future__ import annotations

import argparse
import csv
import datetime as dt
import json
import os
import re
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

DEFAULT_VENV_EXE = "/work/pysph-venv/bin/pysph"
INSTALL_HINT = (
    "install it in a virtual environment of its own (builds from source, about 3 minutes):\n"
    "    python3 -m venv /work/pysph-venv && . /work/pysph-venv/bin/activate\n"
    "    pip install pysph h5py scipy matplotlib pyvisfile\n"
    "then pass --pysph /work/pysph-venv/bin/pysph (or put it on PATH)"
)
# PySPH's log format: LEVEL|asctime|logger|message, continuation lines as they are.
LOG_LINE = re.compile(r"^([A-Z]+)\|(\d{4}-\d\d-\d\d [0-9:]+,\d+)\|([^|]*)\|(.*)$")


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
    if option is not None:
        exe = shutil.which(option) or (option if os.path.isfile(option) else None)
        if exe is None or not os.access(exe, os.X_OK):
            fail(f"PySPH executable {option!r} not found; " + INSTALL_HINT)
        return exe
    exe = shutil.which("pysph")
    if exe is None and os.access(DEFAULT_VENV_EXE, os.X_OK):
        exe = DEFAULT_VENV_EXE
    if exe is None:
        fail(f"PySPH not found (no `pysph` on PATH, no {DEFAULT_VENV_EXE}); " + INSTALL_HINT)
    return exe


def pysph_version(exe: str) -> str | None:
    """PySPH's version, asked of the interpreter named on the executable's ``#!`` line."""
    try:
        with open(exe, "rb") as f:
            first = f.readline().decode(errors="replace").strip()
    except OSError:
        return None
    if not first.startswith("#!"):
        return None
    interp = first[2:].split()
    try:
        done = subprocess.run([*interp, "-c", "import pysph; print(pysph.__version__)"],
                              capture_output=True, text=True, timeout=60)
    except (OSError, subprocess.TimeoutExpired):
        return None
    return (done.stdout.strip() or None) if done.returncode == 0 else None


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
    env = dict(os.environ, OMP_NUM_THREADS=str(threads))
    sink = subprocess.DEVNULL if quiet else sys.stderr
    sys.stderr.flush()
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    done = subprocess.run(cmd, env=env, stdout=sink, stderr=sink)
    elapsed = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    if done.returncode != 0:
        how = (f"signal {-done.returncode}" if done.returncode < 0
               else f"exit status {done.returncode}")
        fail(f"{what} failed ({how}): {' '.join(cmd)}", code=3)
    return elapsed, cpu


def read_log(out_dir: Path) -> list[tuple[str, dt.datetime, str]]:
    """The log's records as (level, time stamp, message; continuation lines joined)."""
    logs = sorted(out_dir.glob("*.log"))
    if not logs:
        fail(f"PySPH wrote no log in {out_dir}", code=3)
    records: list[tuple[str, dt.datetime, str]] = []
    for line in logs[0].read_text(errors="replace").splitlines():
        m = LOG_LINE.match(line)
        if m:
            stamp = dt.datetime.strptime(m.group(2), "%Y-%m-%d %H:%M:%S,%f")
            records.append((m.group(1), stamp, m.group(4)))
        elif records:
            level, stamp, msg = records[-1]
            records[-1] = (level, stamp, msg + "\n" + line)
    return records


def read_profile(out_dir: Path) -> dict[str, tuple[int, float]]:
    """PySPH's profile_info.csv, top-level entries: name -> (calls, seconds)."""
    path = out_dir / "profile_info.csv"
    prof: dict[str, tuple[int, float]] = {}
    if not path.exists():
        return prof
    with open(path, newline="") as f:
        for row in csv.DictReader(f):
            if row.get("level") == "0":
                prof[row["function"]] = (int(row["calls"]), float(row["time"]))
    return prof


def analyse(out_dir: Path, fluid_prefix: str) -> dict:
    records = read_log(out_dir)
    arrays: dict[str, int] = {}
    run_s = setup_s = None
    t_first = t_end = None
    steps = 0
    compiled = False
    integrator = None
    for _level, stamp, msg in records:
        if "No of particles:" in msg:
            for name, count in re.findall(r"^\s+(\w+): (\d+)\s*$", msg, re.M):
                if name != "Total":
                    arrays[name] = int(count)
        elif msg.startswith("Iteration="):
            steps += 1
            if t_first is None:
                t_first = stamp
        elif m := re.match(r"Run took: ([0-9.eE+-]+) secs", msg):
            run_s, t_end = float(m.group(1)), stamp
        elif m := re.match(r"Setup took: ([0-9.eE+-]+) secs", msg):
            setup_s = float(m.group(1))
        elif msg.startswith("Compiling code at"):
            compiled = True
        elif msg.startswith("Using integrator:"):
            found = re.search(r"^\s+(\w+)\(", msg, re.M)
            integrator = found.group(1) if found else None
    if run_s is None or not arrays or steps == 0:
        fail(f"could not find the particle counts, steps and run time in PySPH's log "
             f"in {out_dir} (run it with --output-dir to keep it)", code=3)
    prof = read_profile(out_dir)
    overhead = sum(prof.get(k, (0, 0.0))[1]
                   for k in ("Integrator.initial_acceleration", "Solver.dump_output"))
    evals = sum(calls for name, (calls, _t) in prof.items()
                if re.fullmatch(r"acceleration_eval_\d+", name))
    n_fluid = sum(n for name, n in arrays.items() if name.startswith(fluid_prefix))
    if n_fluid == 0:
        fail(f"no particle array starts with {fluid_prefix!r}: {arrays}; see --fluid-prefix")
    wall_log = (t_end - t_first).total_seconds() if t_first and t_end else None
    return {
        "arrays": arrays,
        "n_fluid": n_fluid,
        "n_solid": sum(arrays.values()) - n_fluid,
        "steps": steps,
        "run_s": run_s,
        "wall_s": run_s - overhead if prof else run_s,
        "wall_log_s": wall_log,
        "setup_s": setup_s,
        "forces_per_step": round(evals / steps, 3) if evals else None,
        "integrator": integrator,
        "compiled": compiled,
    }


def main(argv: list[str] | None = None) -> None:
    args, extra = parse_args(argv)
    exe = find_pysph(args.pysph)
    version = pysph_version(exe)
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
