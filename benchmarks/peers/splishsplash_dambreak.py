"""Speed of the peer code SPlisHSPlasH (``pysplishsplash``, C++ + OpenMP) on a 3D dam break.

What it measures: a headless run (no GUI, no particle export) of one solver at a given
particle radius, simulated time and OpenMP thread count. ``SimulatorBase.run()`` is
``initSimulation()``, ``runSimulation()``, ``cleanup()``; they are called here one by one.
``wall_s`` is the wall time of ``runSimulation()``: the time stepping plus, at its start, the
set-up of the boundary data (loading the cached volume map, or the Akinci boundary volumes).
Time steps are counted with the per-step callback, which also stamps the end of each step;
the fluid particles are read from the simulation before ``cleanup()`` deletes it.
``us_per_particle_step`` is the time from the end of step 1 to the end of step N divided by
``(N - 1) * n_fluid`` (so without the boundary set-up and the first step; ``wall_s / (N *
n_fluid)`` when N < 3). Also reported: ``run_s``, the wall time of all three parts (what
``run()`` would take), ``simstep_s``, SPlisHSPlasH's own timer summed over its ``SimStep``
calls (the solver step alone), and the solver iterations per step from its counters.

``runSimulation()`` first builds the boundary data, which for volume maps takes seconds
(more than a short run's stepping). So the scene lives in a cache folder keyed by its
contents, with SPlisHSPlasH's boundary cache on; when that cache is still empty, a warm-up
run of one time step in a child process fills it first, and the timed run only loads it.

The scene (after SPlisHSPlasH's DamBreakModel): a closed box, a unit cube ``.obj`` scaled
to 4 x 3 x 1.5 m and translated to y = 1.5 (floor at y = 0, walls at x = +-2, z = +-0.75),
used as an inverted wall. Boundaries are volume maps (Bender et al. 2019, map resolution
40 x 30 x 15), except for PCISPH, whose run with volume maps blows up at the first floor
contact, so ``--boundary auto`` gives it Akinci boundary particles. The fluid is the block
(-0.5, 0, -0.5)..(0.5, 1, 0.5) on a cubic lattice of spacing 2r (``denseMode`` 0), moved by
(-1.45, 0.05, 0) as in DamBreakModel, so that it stands 5 cm off the left wall and the
floor. rho0 = 1000, standard viscosity 0.01, g = -9.81, no surface tension; SPlisHSPlasH's
default kernel (the cubic spline, tabulated, support 4r); CFL method 1, factor 1, maximal
time step 0.5 ms for WCSPH (stiffness 5e4, exponent 7; its CFL ignores the speed of sound)
and 5 ms for the others; pressure solvers stop at 0.1 % density error after 2 to 100
iterations (DFSPH also runs its divergence solver). Radius 0.015 gives 32 768 fluid
particles.

Usage::

    python benchmarks/peers/splishsplash_dambreak.py --method wcsph --radius 0.015 \\
        --stop-at 0.1 --threads 2

Install check, environment, cube and summary parsing are
``sphnumba.validation.peers.splishsplash_tools`` (shared with ``sphnumba validate
--peers``). Needs ``pip install pysplishsplash`` and, on Debian/Ubuntu,
``apt-get install -y libgl1 libglx0 libopengl0 libglu1-mesa libx11-6``. The wheel's import
crashes unless the system GL dispatcher is preloaded, so this script re-executes itself with
``LD_PRELOAD`` set (and ``OMP_NUM_THREADS``). The last line on stdout is one JSON object
with the results; what SPlisHSPlasH prints goes to stderr (with ``--quiet``: nowhere).
"""

from __future__ import annotations

import argparse
import hashlib
import importlib.metadata
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from sphnumba.validation.peers.splishsplash_tools import (
    BOUNDARIES,
    METHODS,
    child_env,
    configuration,
    cube_obj_text,
    env_ready,
    parse_summary,
    unavailable,
)

REEXEC_FLAG = "_SPLISHSPLASH_DAMBREAK_REEXEC"


def fail(message: str) -> None:
    print(f"splishsplash_dambreak: {message}", file=sys.stderr)
    sys.exit(2)


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    p.add_argument("--method", choices=sorted(METHODS), default="dfsph")
    p.add_argument("--radius", type=float, default=0.015, help="particle radius [m]")
    p.add_argument("--stop-at", type=float, default=0.1, help="simulated time [s], > 0")
    p.add_argument("--threads", type=int, default=2, help="OMP_NUM_THREADS")
    p.add_argument("--boundary", choices=["auto", *sorted(BOUNDARIES)], default="auto",
                   help="auto: Akinci particles for PCISPH, volume maps otherwise")
    p.add_argument("--cache-dir", type=Path, default=None,
                   help="where scenes and their boundary caches are kept "
                        "(default: $XDG_CACHE_HOME or ~/.cache, /sphnumba/splishsplash)")
    p.add_argument("--quiet", action="store_true", help="hide SPlisHSPlasH's own output")
    p.add_argument("--no-warmup", action="store_true", help=argparse.SUPPRESS)
    args = p.parse_args(argv)
    if not args.stop_at > 0:
        p.error("--stop-at must be > 0 (SPlisHSPlasH never stops otherwise)")
    if args.threads < 1:
        p.error("--threads must be >= 1")
    if args.boundary == "auto":
        args.boundary = "akinci" if args.method == "pcisph" else "volume-map"
    if args.cache_dir is None:
        base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
        args.cache_dir = Path(base) / "sphnumba" / "splishsplash"
    return args


def ensure_environment(args: argparse.Namespace) -> None:
    """Check the install; set OMP_NUM_THREADS and LD_PRELOAD, re-executing if needed."""
    why = unavailable()
    if why is not None:
        fail(why)
    if env_ready(args.threads):
        return
    if os.environ.get(REEXEC_FLAG) == "1":
        fail("LD_PRELOAD / OMP_NUM_THREADS are still not set after re-executing")
    env = dict(child_env(args.threads), **{REEXEC_FLAG: "1"})
    sys.stdout.flush()
    sys.stderr.flush()
    # sys.orig_argv keeps interpreter options such as -X faulthandler.
    os.execve(sys.executable, [sys.executable, *sys.orig_argv[1:]], env)


def make_scene(method: str, radius: float, boundary: str, obj_name: str) -> dict:
    max_dt = 0.0005 if method == "wcsph" else 0.005
    return {
        "Configuration": configuration(method, radius, max_dt, 50000, boundary),
        "Materials": [
            {
                "id": "Fluid",
                "viscosityMethod": 1,  # standard
                "viscosity": 0.01,
                "surfaceTensionMethod": 0,  # none
            }
        ],
        "RigidBodies": [
            {
                "geometryFile": obj_name,
                "translation": [0, 1.5, 0],
                "rotationAxis": [1, 0, 0],
                "rotationAngle": 0,
                "scale": [4, 3, 1.5],
                "isDynamic": False,
                "isWall": True,
                "mapInvert": True,
                "mapThickness": 0.0,
                "mapResolution": [40, 30, 15],
            }
        ],
        "FluidBlocks": [
            {
                "id": "Fluid",
                "denseMode": 0,
                "start": [-0.5, 0.0, -0.5],
                "end": [0.5, 1.0, 0.5],
                "translation": [-1.45, 0.05, 0.0],
                "scale": [1, 1, 1],
            }
        ],
    }


def prepare_scene(args: argparse.Namespace) -> Path:
    """Scene file in a folder named after its contents (SPlisHSPlasH caches next to it)."""
    obj = cube_obj_text()
    text = json.dumps(make_scene(args.method, args.radius, args.boundary, "UnitBox.obj"),
                      indent=2)
    key = hashlib.sha256((text + obj).encode()).hexdigest()[:16]
    folder = args.cache_dir / f"dambreak_{args.method}_r{args.radius:g}_{key}"
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "UnitBox.obj").write_text(obj)
    (folder / "DamBreak.json").write_text(text)
    return folder / "DamBreak.json"


def boundary_cache_ready(scene_file: Path) -> bool:
    cache = scene_file.parent / "Cache"
    return cache.is_dir() and any(cache.iterdir())


def simulate(scene_file: Path, stop_at: float, output_dir: Path) -> dict:
    """One headless run; returns the counts and wall times measured from Python."""
    import pysplishsplash as sph

    base = sph.Exec.SimulatorBase()
    base.init(sceneFile=str(scene_file), useCache=True, useGui=False, stopAt=stop_at,
              outputDir=str(output_dir), initialPause=False)
    steps = [0, 0.0, 0.0]  # count, time at the end of the first and of the latest step

    def on_step() -> None:  # called by SPlisHSPlasH after every time step
        now = time.perf_counter()
        if steps[0] == 0:
            steps[1] = now
        steps[0] += 1
        steps[2] = now

    base.setTimeStepCB(on_step)
    t0 = time.perf_counter()
    base.initSimulation()
    t1 = time.perf_counter()
    base.runSimulation()
    t2 = time.perf_counter()
    # Read while the simulation still exists: cleanup() deletes it.
    sim = sph.Simulation.getCurrent()
    n_fluid = sum(sim.getFluidModel(i).numActiveParticles()
                  for i in range(sim.numberOfFluidModels()))
    sim_time = sph.TimeManager.getCurrent().getTime()
    del sim
    base.cleanup()
    t3 = time.perf_counter()
    del base  # its destructor prints the timing and counter summaries
    return {"steps": steps[0], "n_fluid": n_fluid, "sim_time": sim_time,
            "init_s": t1 - t0, "wall_s": t2 - t1, "run_s": t3 - t0,
            "steady_s": steps[2] - steps[1]}


def run_captured(args: argparse.Namespace, scene_file: Path, work: Path) -> tuple[dict, str]:
    """simulate() with the process's stdout (where SPlisHSPlasH logs) sent to a file."""
    log_path = work / "splishsplash.log"
    sys.stdout.flush()
    saved = os.dup(1)
    log_fd = os.open(log_path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
    try:
        os.dup2(log_fd, 1)
        res = simulate(scene_file, args.stop_at, work / "output")
        sys.stdout.flush()
    finally:
        os.dup2(saved, 1)
        os.close(saved)
        os.close(log_fd)
    text = log_path.read_text(errors="replace")
    if not args.quiet:
        sys.stderr.write(text)
        sys.stderr.flush()
    return res, text


def warm_up(args: argparse.Namespace) -> float:
    """Fill the boundary cache with a one-step run in a child process; returns seconds."""
    cmd = [sys.executable, os.path.abspath(__file__), "--method", args.method,
           "--radius", repr(args.radius), "--stop-at", "1e-6", "--threads", str(args.threads),
           "--boundary", args.boundary, "--cache-dir", str(args.cache_dir),
           "--quiet", "--no-warmup"]
    t0 = time.perf_counter()
    done = subprocess.run(cmd, capture_output=True, text=True)
    if done.returncode != 0:
        sys.stderr.write(done.stdout + done.stderr)
        fail(f"warm-up run failed (exit status {done.returncode})")
    return time.perf_counter() - t0


def main(argv: list[str] | None = None) -> None:
    args = parse_args(argv)
    ensure_environment(args)
    version = importlib.metadata.version("pysplishsplash")
    load = os.getloadavg()[0]
    cpus = os.cpu_count() or 1
    if load + args.threads > cpus + 0.75:
        print(f"warning: load average {load:.1f} on {cpus} cores: with {args.threads} OpenMP "
              "threads the timing will suffer from other processes (OpenMP threads that "
              "share a core with another process can be many times slower)", file=sys.stderr)
    scene_file = prepare_scene(args)

    warmup_s = None
    if not args.no_warmup and not boundary_cache_ready(scene_file):
        warmup_s = warm_up(args)
    with tempfile.TemporaryDirectory(prefix="splishsplash_dambreak_") as tmp:
        res, log_text = run_captured(args, scene_file, Path(tmp))
    summary = parse_summary(log_text)

    steps, n_fluid = res["steps"], res["n_fluid"]
    if summary["steps"] is not None and summary["steps"] != steps:
        print(f"warning: {steps} steps counted, {summary['steps']} in SPlisHSPlasH's summary",
              file=sys.stderr)
    # Rate over steps 2..N (end of step 1 to end of step N): leaves out the boundary set-up
    # at the start of runSimulation() and the first step; wall_s / steps when N < 3.
    if steps >= 3:
        us = res["steady_s"] * 1e6 / (n_fluid * (steps - 1))
    else:
        us = res["wall_s"] * 1e6 / (n_fluid * steps) if n_fluid and steps else None
    simstep = summary["simstep_sum_ms"]
    out = {
        "peer": "SPlisHSPlasH",
        "version": version,
        "method": args.method,
        "boundary": args.boundary,
        "radius": args.radius,
        "n_fluid": n_fluid,
        "n_boundary": int(summary["n_boundary"]) if summary["n_boundary"] else 0,
        "steps": steps,
        "sim_time": round(res["sim_time"], 6),
        "wall_s": round(res["wall_s"], 4),
        "us_per_particle_step": round(us, 4) if us is not None else None,
        "threads": args.threads,
        "run_s": round(res["run_s"], 4),
        "simstep_s": round(simstep / 1e3, 4) if simstep is not None else None,
        "iterations_per_step": summary["iterations"],
        "warmup_s": round(warmup_s, 2) if warmup_s is not None else None,
        "load_1min": round(load, 2),
    }
    print(json.dumps(out), flush=True)


if __name__ == "__main__":
    main()
