"""Running the peer code PySPH (Cython + OpenMP) in a subprocess and reading what it
leaves behind: its log, its profiler's table and its particle files.

PySPH lives in a virtual environment of its own (sphnumba's Python need not have it).
Its ``pysph`` executable is found from, in order: an explicit path, the environment
variable ``SPHNUMBA_PYSPH`` (the executable, or the virtual environment's folder), and
``pysph`` on PATH. Scripts are run with the interpreter on that executable's ``#!``
line.

How its time stepping is timed, from PySPH's own records of one run (``analyse``):
``run_s`` is the ``Run took: ... secs`` line of its log (``time.time()`` around
``Solver.solve()``: the steps, the initial force evaluation and the output dumps);
``wall_s`` is ``run_s`` minus what its profiler (``profile_info.csv``) gives to
``Integrator.initial_acceleration`` and ``Solver.dump_output``: the steps alone, with
their neighbour-search updates, time-step computation and callbacks. Compilation and
set-up happen before ``Solver.solve()`` and are outside both. ``wall_log_s`` is a
cross-check: the time between the log line of the first step (``Iteration=0``, logged
with ``--loglevel debug``) and the ``Run took`` line.
"""

from __future__ import annotations

import csv
import datetime as dt
import os
import re
import resource
import shutil
import subprocess
import time
from pathlib import Path

import numpy as np

from .base import PeerError

ENV_VAR = "SPHNUMBA_PYSPH"
INSTALL_HINT = (
    "install it in a virtual environment of its own (builds from source, about 3 "
    "minutes): python3 -m venv pysph-venv && pysph-venv/bin/pip install pysph h5py scipy "
    f"matplotlib pyvisfile; then set {ENV_VAR}=/path/to/pysph-venv (or put its `pysph` on "
    "PATH)")
# PySPH's log format: LEVEL|asctime|logger|message, continuation lines as they are.
LOG_LINE = re.compile(r"^([A-Z]+)\|(\d{4}-\d\d-\d\d [0-9:]+,\d+)\|([^|]*)\|(.*)$")
STEP_LINE = re.compile(r"Iteration=(\d+), time=([-+0-9.eE]+), timestep=([-+0-9.eE]+)")


def _executable(path: str) -> str | None:
    p = Path(path)
    if p.is_dir():
        p = p / "bin" / "pysph"
    return str(p) if p.is_file() and os.access(p, os.X_OK) else None


def find_pysph(option: str | None = None) -> str | None:
    """The ``pysph`` executable: ``option`` (a path or a name on PATH), else
    ``$SPHNUMBA_PYSPH``, else ``pysph`` on PATH; None when there is none. A path that
    is given but is not an executable raises PeerError (a typo should not read as "not
    installed")."""
    for given, what in ((option, "the given path"), (os.environ.get(ENV_VAR), ENV_VAR)):
        if given:
            exe = shutil.which(given) or _executable(given)
            if exe is None:
                raise PeerError(f"PySPH executable {given!r} ({what}) not found or not "
                                f"executable; {INSTALL_HINT}")
            return exe
    return shutil.which("pysph")


def pysph_python(exe: str) -> list[str]:
    """The interpreter command on the ``#!`` line of the ``pysph`` executable (the
    Python of PySPH's virtual environment)."""
    try:
        with open(exe, "rb") as f:
            first = f.readline().decode(errors="replace").strip()
    except OSError as e:
        raise PeerError(f"cannot read {exe}: {e}") from e
    if not first.startswith("#!"):
        raise PeerError(f"{exe} has no #! line naming its Python")
    return first[2:].split()


def pysph_version(exe: str) -> str | None:
    """PySPH's version, asked of its own interpreter (None when that fails)."""
    try:
        done = subprocess.run([*pysph_python(exe), "-c",
                               "import pysph; print(pysph.__version__)"],
                              capture_output=True, text=True, timeout=60)
    except (OSError, subprocess.TimeoutExpired, PeerError):
        return None
    return (done.stdout.strip() or None) if done.returncode == 0 else None


def run_pysph(cmd: list[str], threads: int, stdout=None,
              timeout: float | None = None) -> tuple[float, float, int]:
    """Runs a PySPH command with ``OMP_NUM_THREADS=threads``; its output goes to
    ``stdout`` (a file object; None: discarded). Returns (wall seconds, CPU seconds of
    the child, exit status; negative: killed by that signal)."""
    env = dict(os.environ, OMP_NUM_THREADS=str(threads))
    sink = stdout if stdout is not None else subprocess.DEVNULL
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    try:
        done = subprocess.run(cmd, env=env, stdout=sink, stderr=sink, timeout=timeout)
        code = done.returncode
    except subprocess.TimeoutExpired:
        code = -9
    elapsed = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return elapsed, cpu, code


def exit_text(code: int) -> str:
    """An exit status in words."""
    return f"killed by signal {-code}" if code < 0 else f"exit status {code}"


def read_log(out_dir: Path) -> list[tuple[str, dt.datetime, str]]:
    """The records of the PySPH log in ``out_dir`` as (level, time stamp, message with
    continuation lines joined)."""
    logs = sorted(Path(out_dir).glob("*.log"))
    if not logs:
        raise PeerError(f"PySPH wrote no log in {out_dir}")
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
    path = Path(out_dir) / "profile_info.csv"
    prof: dict[str, tuple[int, float]] = {}
    if not path.exists():
        return prof
    with open(path, newline="") as f:
        for row in csv.DictReader(f):
            if row.get("level") == "0":
                prof[row["function"]] = (int(row["calls"]), float(row["time"]))
    return prof


def last_logged_time(out_dir: Path) -> float | None:
    """Simulated time [s] of the last step logged (``--loglevel debug``), None if none:
    where a run that died got to."""
    t = None
    for _level, _stamp, msg in read_log(out_dir):
        m = STEP_LINE.match(msg)
        if m:
            t = float(m.group(2))
    return t


def analyse(out_dir: Path, fluid_prefix: str = "fluid") -> dict:
    """Counts and times of a finished PySPH run from its log and profile in
    ``out_dir`` (see the module docstring): arrays, n_fluid, n_solid, steps, run_s,
    wall_s, wall_log_s, setup_s, sim_time [s] (after the last step), forces_per_step,
    integrator, kernel, compiled (whether this run compiled). Raises PeerError when the
    log lacks them."""
    records = read_log(out_dir)
    arrays: dict[str, int] = {}
    run_s = setup_s = sim_time = None
    t_first = t_end = None
    steps = 0
    compiled = False
    integrator = kernel = None
    for _level, stamp, msg in records:
        if "No of particles:" in msg:
            for name, count in re.findall(r"^\s+(\w+): (\d+)\s*$", msg, re.M):
                if name != "Total":
                    arrays[name] = int(count)
        elif m := STEP_LINE.match(msg):
            steps += 1
            sim_time = float(m.group(2)) + float(m.group(3))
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
        elif msg.startswith("Using kernel:"):
            found = re.search(r"^\s+(\w+)\(", msg, re.M)
            kernel = found.group(1) if found else None
    if run_s is None or not arrays or steps == 0:
        raise PeerError(f"could not find the particle counts, steps and run time in "
                        f"PySPH's log in {out_dir} (was it run with --loglevel debug?)")
    prof = read_profile(out_dir)
    overhead = sum(prof.get(k, (0, 0.0))[1]
                   for k in ("Integrator.initial_acceleration", "Solver.dump_output"))
    evals = sum(calls for name, (calls, _t) in prof.items()
                if re.fullmatch(r"acceleration_eval_\d+", name))
    n_fluid = sum(n for name, n in arrays.items() if name.startswith(fluid_prefix))
    if n_fluid == 0:
        raise PeerError(f"no particle array starts with {fluid_prefix!r}: {arrays}")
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
        "sim_time": sim_time,
        "forces_per_step": round(evals / steps, 3) if evals else None,
        "integrator": integrator,
        "kernel": kernel,
        "compiled": compiled,
    }


def read_frames(out_dir: Path, array: str,
                props: tuple[str, ...] = ("x", "y")) -> list[tuple[float, dict]]:
    """The HDF5 particle files PySPH wrote into ``out_dir`` (PySPH writes HDF5 when its
    environment has h5py), in file order: (simulated time [s], {prop: values}) of the
    particle array ``array``."""
    import h5py

    files = sorted(Path(out_dir).glob("*_[0-9]*.hdf5"))
    if not files:
        raise PeerError(f"PySPH wrote no HDF5 particle files in {out_dir} (does its "
                        "environment have h5py?)")
    frames = []
    for f in files:
        with h5py.File(f, "r") as h:
            t = float(h["solver_data"].attrs["t"])
            grp = h[f"particles/{array}/arrays"]
            frames.append((t, {p: np.asarray(grp[p][...]) for p in props}))
    return frames
