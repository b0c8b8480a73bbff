"""Speed of the peer code SPlisHSPlasH (``pysplishsplash``, C++ + OpenMP) on a 3D dam break.

What it measures: the wall time of ``SimulatorBase.run()`` (headless, no GUI, no particle
export) for a given solver, particle radius, simulated time and OpenMP thread count, the
number of time steps it took (counted with a per-step callback) and the number of fluid
particles; from these, microseconds per particle-step. Scene set-up (particle sampling,
volume-map generation) happens in ``init()`` and is not timed.

The scene (after SPlisHSPlasH's DamBreakModel): a closed box, a unit cube ``.obj`` scaled
to 4 x 3 x 1.5 m and translated to y = 1.5 (floor at y = 0, walls at x = +-2, z = +-0.75),
used as an inverted wall; boundaries are volume maps (Bender et al. 2019, map resolution
40 x 30 x 15), except for PCISPH, whose run with volume maps blows up at the first floor
contact, so ``--boundary auto`` gives it Akinci boundary particles. The fluid is the block
(-0.5, 0, -0.5)..(0.5, 1, 0.5) on a cubic lattice of spacing 2r, moved by (-1.45, 0.05, 0)
so that it stands 5 cm from the left wall and above the floor; rho0 = 1000, standard
viscosity 0.01, g = -9.81, cubic spline kernel (support 4r), CFL method 1 with factor 1
and a maximal time step of 0.5 ms for WCSPH (stiffness 5e4, exponent 7; its CFL ignores
the speed of sound) and 5 ms for the others; pressure solvers stop at 0.1 % density error
after 2 to 100 iterations. Radius 0.015 gives 32 768 fluid particles.

Usage::

    python benchmarks/peers/splishsplash_dambreak.py --method wcsph --radius 0.015 \\
        --stop-at 0.1 --threads 2

Needs ``pip install pysplishsplash`` and, on Debian/Ubuntu,
``apt-get install -y libgl1 libglx0 libopengl0 libglu1-mesa libx11-6``. The wheel's import
crashes unless the system GL dispatcher is preloaded; this script re-executes itself with
``LD_PRELOAD`` set. The last line it prints is one JSON object with the results; everything
SPlisHSPlasH itself prints goes to stderr (or, with ``--quiet``, to a log file).
"""

from __future__ import annotations

import argparse
import importlib.metadata
import importlib.util
import json
import os
import re
import sys
import tempfile
import time
from pathlib import Path

GL_DISPATCH = "/lib/x86_64-linux-gnu/libGLdispatch.so.0"
APT_PACKAGES = "libgl1 libglx0 libopengl0 libglu1-mesa libx11-6"
INSTALL_HINT = (
    "install it with:\n"
    "    pip install pysplishsplash\n"
    f"    apt-get update && apt-get install -y {APT_PACKAGES}"
)

METHODS = {"wcsph": 0, "pcisph": 1, "iisph": 3, "dfsph": 4}
BOUNDARIES = {"akinci": 0, "volume-map": 2}

# Unit cube centred at the origin: corners and triangles (1-based, counter-clockwise seen
# from outside, so that the normals point outwards).
CUBE_VERTICES = [
    (-0.5, -0.5, -0.5), (0.5, -0.5, -0.5), (0.5, 0.5, -0.5), (-0.5, 0.5, -0.5),
    (-0.5, -0.5, 0.5), (0.5, -0.5, 0.5), (0.5, 0.5, 0.5), (-0.5, 0.5, 0.5),
]
CUBE_TRIANGLES = [
    (1, 4, 3), (1, 3, 2),  # z = -0.5
    (5, 6, 7), (5, 7, 8),  # z = +0.5
    (1, 2, 6), (1, 6, 5),  # y = -0.5
    (4, 8, 7), (4, 7, 3),  # y = +0.5
    (1, 5, 8), (1, 8, 4),  # x = -0.5
    (2, 3, 7), (2, 7, 6),  # x = +0.5
]


def fail(message: str) -> None:
    print(f"splishsplash_dambreak: {message}", file=sys.stderr)
    sys.exit(2)


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    p.add_argument("--method", choices=sorted(METHODS), default="dfsph")
    p.add_argument("--radius", type=float, default=0.015, help="particle radius [m]")
    p.add_argument("--stop-at", type=float, default=0.1, help="simulated time [s]")
    p.add_argument("--threads", type=int, default=2, help="OMP_NUM_THREADS")
    p.add_argument("--boundary", choices=["auto", *sorted(BOUNDARIES)], default="auto",
                   help="auto: Akinci particles for PCISPH, volume maps otherwise")
    p.add_argument("--quiet", action="store_true",
                   help="send SPlisHSPlasH's own output to a log file instead of stderr")
    p.add_argument("--keep", action="store_true", help="keep the temporary scene folder")
    return p.parse_args(argv)


def ensure_environment(args: argparse.Namespace) -> None:
    """Check the install; set OMP_NUM_THREADS and LD_PRELOAD, re-executing if needed."""
    if importlib.util.find_spec("pysplishsplash") is None:
        fail("pysplishsplash is not installed; " + INSTALL_HINT)
    if not os.path.exists(GL_DISPATCH):
        fail(f"{GL_DISPATCH} is missing (system OpenGL libraries); " + INSTALL_HINT)
    os.environ["OMP_NUM_THREADS"] = str(args.threads)
    preload = os.environ.get("LD_PRELOAD", "")
    if GL_DISPATCH not in preload.split(":"):
        if os.environ.get("_SPLISHSPLASH_REEXEC") == "1":
            fail("LD_PRELOAD is still not set after re-executing; give up")
        os.environ["LD_PRELOAD"] = ":".join(x for x in (GL_DISPATCH, preload) if x)
        os.environ["_SPLISHSPLASH_REEXEC"] = "1"
        sys.stdout.flush()
        sys.stderr.flush()
        os.execv(sys.executable, [sys.executable, os.path.abspath(__file__), *sys.argv[1:]])


def write_cube_obj(path: Path) -> None:
    lines = ["# unit cube, outward normals"]
    lines += [f"v {x} {y} {z}" for x, y, z in CUBE_VERTICES]
    lines += [f"f {a} {b} {c}" for a, b, c in CUBE_TRIANGLES]
    path.write_text("\n".join(lines) + "\n")


def make_scene(method: str, radius: float, boundary: str, obj_name: str) -> dict:
    max_dt = 0.0005 if method == "wcsph" else 0.005
    return {
        "Configuration": {
            "particleRadius": radius,
            "density0": 1000,
            "simulationMethod": METHODS[method],
            "gravitation": [0, -9.81, 0],
            "timeStepSize": max_dt,
            "cflMethod": 1,
            "cflFactor": 1,
            "cflMaxTimeStepSize": max_dt,
            "minIterations": 2,
            "maxIterations": 100,
            "maxError": 0.1,  # percent
            "maxIterationsV": 100,
            "maxErrorV": 0.1,
            "enableDivergenceSolver": True,
            "stiffness": 50000,
            "exponent": 7,
            "boundaryHandlingMethod": BOUNDARIES[boundary],
            "enablePartioExport": False,
            "enableVTKExport": False,
            "enableRigidBodyExport": False,
            "enableStateExport": False,
        },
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
                "denseMode": 0,
                "start": [-0.5, 0.0, -0.5],
                "end": [0.5, 1.0, 0.5],
                "translation": [-1.45, 0.05, 0.0],
                "scale": [1, 1, 1],
            }
        ],
    }


def parse_summary(text: str) -> dict:
    """Counters from the summaries SPlisHSPlasH prints when its simulator is destroyed.

    Lines look like ``Time sum: SimStep: 32.3 ms``, ``Average time: SimStep: 6.4 ms``,
    ``Total number: Time step size: 0.025`` and ``Average number: DFSPH - iterations: 2``.
    """
    def last(pattern: str) -> float | None:
        found = re.findall(pattern, text)
        return float(found[-1]) if found else None

    num = r"([-+0-9.eE]+)"
    out: dict = {
        "simstep_sum_ms": last(rf"Time sum: SimStep: {num} ms"),
        "simstep_avg_ms": last(rf"Average time: SimStep: {num} ms"),
        "dt_sum": last(rf"Total number: Time step size: {num}"),
        "dt_avg": last(rf"Average number: Time step size: {num}"),
        "n_fluid": last(r"Number of fluid particles: (\d+)"),
        "iterations": {k: float(v) for k, v in
                       re.findall(rf"Average number: \w+ - (iterations\w*): {num}", text)},
    }
    steps = None
    if out["dt_sum"] and out["dt_avg"]:
        steps = round(out["dt_sum"] / out["dt_avg"])
    elif out["simstep_sum_ms"] and out["simstep_avg_ms"]:
        steps = round(out["simstep_sum_ms"] / out["simstep_avg_ms"])
    out["steps"] = steps
    return out


def run(args: argparse.Namespace, workdir: Path) -> dict:
    import pysplishsplash as sph

    boundary = args.boundary
    if boundary == "auto":
        boundary = "akinci" if args.method == "pcisph" else "volume-map"
    write_cube_obj(workdir / "UnitBox.obj")
    scene_file = workdir / "DamBreak.json"
    scene = make_scene(args.method, args.radius, boundary, "UnitBox.obj")
    scene_file.write_text(json.dumps(scene, indent=2))

    base = sph.Exec.SimulatorBase()
    base.init(sceneFile=str(scene_file), useCache=False, useGui=False,
              stopAt=args.stop_at, outputDir=str(workdir / "output"), initialPause=False)

    steps = [0]

    def on_step() -> None:  # called by SPlisHSPlasH after every time step
        steps[0] += 1

    base.setTimeStepCB(on_step)
    # run() is initSimulation(); runSimulation() (= initBoundaryData(), then timeStepNoGUI()
    # until stopAt is passed); cleanup(). Done here step by step, so that the boundary set-up
    # (volume maps: seconds) is timed apart from the time stepping.
    t0 = time.perf_counter()
    base.initSimulation()
    boundary_sim = base.getBoundarySimulator()
    boundary_sim.initBoundaryData()
    t1 = time.perf_counter()
    while base.timeStepNoGUI():
        pass
    t2 = time.perf_counter()
    # Read while the simulation still exists (cleanup() deletes it).
    sim = sph.Simulation.getCurrent()
    n_fluid = sum(sim.getFluidModel(i).numActiveParticles()
                  for i in range(sim.numberOfFluidModels()))
    sim_time = sph.TimeManager.getCurrent().getTime()
    del sim, boundary_sim
    base.cleanup()
    t3 = time.perf_counter()
    del base  # its destructor prints the timing and counter summaries
    state = {"steps": steps[0], "n_fluid": n_fluid, "t": sim_time, "wall": t2 - t1,
             "setup": t1 - t0, "run_total": t3 - t0}
    return {"boundary": boundary, **state}


def main(argv: list[str] | None = None) -> None:
    args = parse_args(argv)
    ensure_environment(args)
    version = importlib.metadata.version("pysplishsplash")

    tmp = tempfile.mkdtemp(prefix="splishsplash_dambreak_")
    workdir = Path(tmp)
    log_path = workdir / "splishsplash.log"
    # SPlisHSPlasH writes to the C-level stdout: point fd 1 at stderr (or a log file) for the
    # run, so that our stdout carries only the JSON line, and keep a copy to read the counters.
    sys.stdout.flush()
    saved_stdout = os.dup(1)
    log_fd = os.open(log_path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
    tee = None
    try:
        if args.quiet:
            os.dup2(log_fd, 1)
        else:
            import subprocess

            tee = subprocess.Popen(["tee", str(log_path)], stdin=subprocess.PIPE,
                                   stdout=sys.stderr.fileno())
            os.dup2(tee.stdin.fileno(), 1)
        res = run(args, workdir)
    finally:
        sys.stdout.flush()
        os.dup2(saved_stdout, 1)
        os.close(saved_stdout)
        os.close(log_fd)
        if tee is not None:
            tee.stdin.close()
            tee.wait()

    summary = parse_summary(log_path.read_text(errors="replace"))
    steps = res["steps"] or summary["steps"]
    if summary["steps"] is not None and res["steps"] and summary["steps"] != res["steps"]:
        print(f"warning: {res['steps']} steps counted, {summary['steps']} in the summary",
              file=sys.stderr)
    n_fluid = res["n_fluid"] or summary["n_fluid"]
    n_fluid = int(n_fluid) if n_fluid else None
    sim_time = res["t"] if res["t"] is not None else (summary["dt_sum"] or args.stop_at)
    us = (res["wall"] * 1e6 / (n_fluid * steps)) if (n_fluid and steps) else None
    simstep = summary["simstep_sum_ms"]
    out = {
        "peer": "SPlisHSPlasH",
        "version": version,
        "method": args.method,
        "boundary": res["boundary"],
        "radius": args.radius,
        "n_fluid": n_fluid,
        "steps": steps,
        "sim_time": round(sim_time, 6),
        "wall_s": round(res["wall"], 4),
        "us_per_particle_step": round(us, 4) if us is not None else None,
        "threads": args.threads,
        "setup_s": round(res["setup"], 4),
        "run_total_s": round(res["run_total"], 4),
        "simstep_s": round(simstep / 1e3, 4) if simstep is not None else None,
        "iterations_per_step": summary["iterations"],
    }
    if args.keep:
        out["workdir"] = tmp
    else:
        import shutil

        shutil.rmtree(tmp, ignore_errors=True)
    print(json.dumps(out), flush=True)


if __name__ == "__main__":
    main()
