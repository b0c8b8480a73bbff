"""One SPlisHSPlasH run of the Martin & Moyce (1952) n^2 = 2 column in its 2D mode, in a
process of its own (``splishsplash_cases.run_dam_break`` starts it with the environment
``splishsplash_tools.child_env`` gives)::

    python -m sphnumba.validation.peers.splishsplash_dam_break_2d --method dfsph \\
        --resolution 20 --work DIR

The scene: ``sim2D``, a closed box 6a x 3a (a unit cube ``.obj`` scaled and used as an
inverted wall, Akinci boundary particles sampled on its edges), the fluid block a x 2a
against its left wall and floor, particle radius r = a / (2 resolution) (lattice spacing
2r = dx: a/dx columns by 2a/dx rows), rho0 = 1000, standard viscosity 0.01 (as the
SPlisHSPlasH dam break of ``benchmarks/peers/splishsplash_dambreak.py``), g = 9.81, its
2D cubic spline with support 4r = 2 dx, CFL method 1 with factor 1 and a largest step of
``--max-dt`` (default 0.5 ms for WCSPH, exponent 7 and ``--stiffness``, and 5 ms for the
pressure solvers, stopping at 0.1 % density error after 2 to 100 iterations; DFSPH also
with its divergence solver).

Writes into ``--work``: ``frames.npz`` (t [s], x, y [m] of the fluid at t = 0 and about
every ``--frame`` seconds, read from the position buffer after a step) and
``timing.json``: steps, n_fluid, sim_time [s], wall_s (the steps with the first one
counted at the mean cost of the others, as sphnumba's runs are timed, and without the
time spent copying positions), run_s (the whole ``runSimulation()``, boundary set-up
included). SPlisHSPlasH's own log goes to stdout.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

from .splishsplash_tools import METHODS, configuration, cube_obj_text


def scene(method: str, a: float, resolution: float, stiffness: float = 5e4,
          max_dt: float | None = None) -> dict:
    """The scene file's content (see the module docstring); ``stiffness`` [Pa] of its
    WCSPH, ``max_dt`` [s] its largest time step (None: 0.5 ms for WCSPH, 5 ms else)."""
    r = a / (2 * resolution)
    if max_dt is None:
        max_dt = 0.0005 if method == "wcsph" else 0.005
    return {
        # Akinci 2012 boundary particles
        "Configuration": configuration(method, r, max_dt, stiffness, "akinci", sim2d=True),
        "Materials": [{"id": "Fluid", "viscosityMethod": 1, "viscosity": 0.01,
                       "surfaceTensionMethod": 0}],
        "RigidBodies": [{
            "geometryFile": "UnitBox.obj", "translation": [3 * a, 1.5 * a, 0],
            "rotationAxis": [1, 0, 0], "rotationAngle": 0, "scale": [6 * a, 3 * a, 1],
            "isDynamic": False, "isWall": True, "mapInvert": True,
        }],
        # its block sampling puts particles at start + 2r k, k = 1 .. n - 1, n = (end -
        # start) / 2r: this block gives a/dx x 2a/dx particles, the first 2r = dx from
        # the boundary particles on the walls (its rest distance to them; closer, its
        # pressure solvers blow the column apart in the first step)
        "FluidBlocks": [{"id": "Fluid", "denseMode": 0, "start": [0.0, 0.0, -0.5],
                         "end": [a + 2 * r, 2 * a + 2 * r, 0.5]}],
    }


def run(method: str, a: float, resolution: float, t_end: float, frame: float,
        work: Path, stiffness: float = 5e4, max_dt: float | None = None) -> dict:
    """Run the scene; writes frames.npz and returns the timing record."""
    import pysplishsplash as sph

    work.mkdir(parents=True, exist_ok=True)
    (work / "UnitBox.obj").write_text(cube_obj_text())
    (work / "scene.json").write_text(json.dumps(scene(method, a, resolution, stiffness, max_dt),
                                                 indent=1))
    base = sph.Exec.SimulatorBase()
    base.init(sceneFile=str(work / "scene.json"), useCache=False, useGui=False,
              stopAt=t_end, outputDir=str(work / "output"), initialPause=False)
    base.initSimulation()
    fluid = sph.Simulation.getCurrent().getFluidModel(0)
    clock = sph.TimeManager.getCurrent()
    n = fluid.numActiveParticles()
    ts, xs, ys = [], [], []

    def sample() -> None:
        pos = np.array(fluid.getFieldBuffer("position"), copy=False)[:n]
        ts.append(float(clock.getTime()))
        xs.append(pos[:, 0].copy())
        ys.append(pos[:, 1].copy())

    sample()
    state = {"steps": 0, "exit": 0.0, "stepping": 0.0}

    def on_step() -> None:  # called by SPlisHSPlasH after every time step
        entry = time.perf_counter()
        if state["steps"] >= 1:  # steps 2..N: from the end of the previous callback
            state["stepping"] += entry - state["exit"]
        state["steps"] += 1
        if clock.getTime() >= ts[-1] + frame - 1e-9:
            sample()
        state["exit"] = time.perf_counter()

    base.setTimeStepCB(on_step)
    t0 = time.perf_counter()
    base.runSimulation()
    run_s = time.perf_counter() - t0
    sim_time = float(clock.getTime())
    steps = state["steps"]
    base.cleanup()
    np.savez(work / "frames.npz", t=np.array(ts), x=np.array(xs), y=np.array(ys))
    wall = state["stepping"] * steps / (steps - 1) if steps >= 2 else run_s
    return dict(steps=steps, n_fluid=int(n), sim_time=sim_time, wall_s=wall, run_s=run_s,
                frames=len(ts))


def main(argv: list[str] | None = None) -> int:
    """Command line: see the module docstring."""
    p = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    p.add_argument("--method", choices=sorted(METHODS), required=True)
    p.add_argument("--a", type=float, default=0.5, help="column width [m]")
    p.add_argument("--resolution", type=float, required=True, help="a / dx")
    p.add_argument("--t-end", type=float, required=True, help="simulated time [s]")
    p.add_argument("--frame", type=float, default=0.005, help="s between frames")
    p.add_argument("--work", type=Path, required=True)
    p.add_argument("--stiffness", type=float, default=5e4, help="WCSPH stiffness [Pa]")
    p.add_argument("--max-dt", type=float, default=None, help="largest time step [s]")
    args = p.parse_args(argv)
    rec = run(args.method, args.a, args.resolution, args.t_end, args.frame, args.work,
              args.stiffness, args.max_dt)
    (args.work / "timing.json").write_text(json.dumps(rec))
    sys.stdout.flush()
    return 0


if __name__ == "__main__":
    sys.exit(main())
