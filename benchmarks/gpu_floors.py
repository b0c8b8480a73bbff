"""Measured floors of the CUDA WCSPH step (issue 3: "show the measured floor").

For one case and size it measures, on the card it runs on:

- device memory bandwidth (a copy kernel over 2 x 256 MB) and the step's compulsory
  traffic (every field of the step read or written once per pass that uses it);
- kernel launches per step and the cost of one launch (an empty kernel, numba-cuda's
  launch and sphnumba's cached-parameter launch) and of the step's one small copy;
- the neighbour traversal alone: a kernel that walks the same 27 cells as the density
  pass and only counts candidates and neighbours (positions loaded, distance compared);
  its time is the floor of any gather written on this cell layout;
- the step's phases, from the same simulation.

    python benchmarks/gpu_floors.py [--case dam-break-3d] [--size 1e6] [--json FILE]
"""

from __future__ import annotations

import argparse
import json
import sys
import time

import numpy as np

import sphnumba as s
from sphnumba import cuda as be
from sphnumba._jit import physics
from sphnumba.bench import PhaseTimer, dx_for, machine
from sphnumba.loops.traversal import make_traversal
from sphnumba.physics import params as P

cuda = be.cuda


def _median_ms(fn, reps: int = 20) -> float:
    fn()
    cuda.synchronize()
    t = []
    for _ in range(reps):
        t0 = time.perf_counter()
        fn()
        cuda.synchronize()
        t.append(time.perf_counter() - t0)
    return 1e3 * float(np.median(t))


def count_body(dim: int, dtype, with_boundary: bool):
    """Candidates and neighbours of fluid particle i over the 3^d cells (fluid, walls)."""
    t = make_traversal("ranges", dim, dtype)
    load, cell_of, ncells, cell_rank_at, span, more, advance = t.unpack()

    @physics
    def count(i, prm, pos, gf, gi, rank, ca, cb, bpos, bca, bcb, cand, nbr):
        xi, yi, zi = load(pos, i)
        cx, cy, cz = cell_of(xi, yi, zi, gf, gi)
        s2 = prm[P.SUPPORT2]
        c = 0
        m = 0
        for k in range(ncells):
            r = cell_rank_at(k, cx, cy, cz, gi, rank)
            j, stop = span(ca, cb, r)
            while more(j, stop):
                xj, yj, zj = load(pos, j)
                dx = xi - xj
                dy = yi - yj
                dz = zi - zj
                c += 1
                if dx * dx + dy * dy + dz * dz < s2:
                    m += 1
                j = advance(cb, j)
        if with_boundary:
            for k in range(ncells):
                r = cell_rank_at(k, cx, cy, cz, gi, rank)
                j, stop = span(bca, bcb, r)
                while more(j, stop):
                    xj, yj, zj = load(bpos, j)
                    dx = xi - xj
                    dy = yi - yj
                    dz = zi - zj
                    c += 1
                    if dx * dx + dy * dy + dz * dz < s2:
                        m += 1
                    j = advance(bcb, j)
        cand[i] = c
        nbr[i] = m

    return count


@cuda.jit
def _copy(a, b):
    i = cuda.grid(1)
    if i < a.shape[0]:
        b[i] = a[i]


@cuda.jit
def _empty(n, a):
    i = cuda.grid(1)
    if i < 0:
        a[0] = n


class _LaunchCounter:
    """Counts cuda.core launches (numba-cuda's and the cached-parameter path's)."""

    def __init__(self):
        import cuda.core as core

        self.count = 0
        self._orig = core.launch
        self._patched = []
        for mod in list(sys.modules.values()):
            if getattr(mod, "launch", None) is self._orig:
                self._patched.append(mod)

        def counted(*a, **k):
            self.count += 1
            return self._orig(*a, **k)

        self._counted = counted
        for mod in self._patched:
            mod.launch = counted

    def close(self):
        for mod in self._patched:
            mod.launch = self._orig


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--case", default="dam-break-3d")
    ap.add_argument("--size", type=float, default=1e6)
    ap.add_argument("--steps", type=int, default=20)
    ap.add_argument("--json")
    a = ap.parse_args(argv)
    out: dict = {"machine": machine(), "case": a.case, "tpb": be.TPB, "fastmath": be.FASTMATH}

    # bandwidth
    nbw = 64 * 2**20 if not be.SIMULATOR else 4096
    x = cuda.device_array(nbw, np.float32)
    y = cuda.device_array(nbw, np.float32)
    ms = _median_ms(lambda: _copy[(nbw + 255) // 256, 256](x, y))
    out["bandwidth_GBps"] = 2 * 4 * nbw / (ms * 1e-3) / 1e9
    x = y = None  # free the 512 MB

    # launch cost
    dummy = cuda.device_array(1, np.int32)
    launcher = be._Launcher(_empty, "empty")
    launcher(1, dummy)
    launcher(1, dummy)  # second call sets up the cached-parameter path
    reps = 2000
    for name, call in (("numba", lambda: _empty[1, be.TPB](1, dummy)),
                       ("cached", lambda: launcher(1, dummy))):
        call()
        cuda.synchronize()
        t0 = time.perf_counter()
        for _ in range(reps):
            call()
        cuda.synchronize()
        out[f"launch_us_{name}"] = 1e6 * (time.perf_counter() - t0) / reps
    stats = cuda.device_array(3, np.float32)
    t0 = time.perf_counter()
    for _ in range(200):
        stats.copy_to_host()
    out["small_copy_us"] = 1e6 * (time.perf_counter() - t0) / 200

    # the simulation
    scene = s.make_case(a.case, dx=dx_for(a.case, a.size))
    sim = s.Simulation(scene, backend="cuda")
    for _ in range(5):
        sim.step()
    cuda.synchronize()
    counter = _LaunchCounter()
    n0 = counter.count
    for _ in range(10):
        sim.step()
    cuda.synchronize()
    out["launches_per_step"] = (counter.count - n0) / 10
    counter.close()
    walls = []
    for _ in range(a.steps):
        t0 = time.perf_counter()
        sim.step()
        walls.append(time.perf_counter() - t0)
    cuda.synchronize()
    out["ms_per_step"] = 1e3 * float(np.median(walls))
    timer = PhaseTimer(sim.be)
    sim.phase_timer = timer
    for _ in range(10):
        timer.start()
        sim.step()
        timer.stop()
    sim.phase_timer = None
    out["phases_ms"] = timer.medians_ms()
    f, n = sim.fluid, sim.n_fluid
    out["n_fluid"], out["n_wall"] = n, sim.n_wall

    # compulsory traffic: bytes of every field, fluid and walls, once per pass using it
    isz = np.dtype(sim.dtype).itemsize
    dim = sim.dim
    fluid_b = n * isz * ((dim + 1 + 2)          # density: pos, m read; rho, p written
                         + (3 * dim + 3)        # forces: pos, vel, rho, p, m read; acc written
                         + (5 * dim))           # integrate: pos, vel, acc read; pos, vel written
    wall_b = sim.n_wall * isz * (2 * (dim + 1) + 2)  # wall pos, psi read twice; p written
    out["compulsory_MB"] = (fluid_b + wall_b) / 1e6
    out["bandwidth_floor_ms"] = (fluid_b + wall_b) / (out["bandwidth_GBps"] * 1e9) * 1e3

    # traversal alone
    body = count_body(dim, sim.dtype, sim.n_wall > 0)
    kern = be.compile_body(body, "count_kernel")
    cand = cuda.device_array(n, np.int32)
    nbr = cuda.device_array(n, np.int32)
    gf, gi, rank, ca, cb = sim.solver.grid_args
    bpos, _bpsi, bca, bcb = sim.solver.boundary_args

    def trav():
        kern(n, sim.prm, f["pos"], gf, gi, rank, ca, cb, bpos, bca, bcb, cand, nbr)

    out["ms_traversal"] = _median_ms(trav)
    c, m = cand.copy_to_host(), nbr.copy_to_host()
    out["candidates_per_particle"] = float(c.mean())
    out["neighbours_per_particle"] = float(m.mean())
    out["candidates_per_s"] = float(c.sum()) / (out["ms_traversal"] * 1e-3)
    out["launch_floor_ms"] = out["launches_per_step"] * out["launch_us_cached"] * 1e-3 \
        + out["small_copy_us"] * 1e-3
    print(json.dumps(out, indent=1))
    if a.json:
        with open(a.json, "w") as fh:
            json.dump(out, fh, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
