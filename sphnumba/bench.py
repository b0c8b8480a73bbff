"""Speed tables: ms per phase, particle-updates per second, memory per particle.

``sphnumba bench --case dam-break-3d --sizes 1e5 1e6 --backend cuda`` prints a
Markdown table and can write CSV/JSON (``--csv``, ``--json``). Medians over the
timed steps; the per-phase run synchronises the device after every phase, the
whole-step run does not (its time is the one quoted as ms per step).
"""

from __future__ import annotations

import argparse
import csv
import gc
import json
import platform
import time

import numpy as np

PHASES = ("keys", "sort", "reorder", "link", "neighbours", "density", "wall_pressure", "forces",
          "pressure", "integrate")


def dx_for(case: str, n_target: float) -> float:
    """Spacing that gives about ``n_target`` fluid particles in ``case``."""
    from .scene.cases import A_DAM, H_TANK

    if case.startswith("dam-break-3d"):
        return A_DAM / (n_target / 2.0) ** (1 / 3)
    if case == "dam-break-2d":
        return A_DAM / (n_target / 2.0) ** 0.5
    if case == "hydrostatic-tank-3d":
        return H_TANK / n_target ** (1 / 3)
    if case == "hydrostatic-tank-2d":
        return H_TANK / n_target**0.5
    if case == "splishsplash-dam-break-3d":
        return 1.0 / n_target ** (1 / 3)
    raise ValueError(f"no size rule for case {case!r}")


class PhaseTimer:
    """``mark(phase)``: synchronise the backend and charge the time since the last mark."""

    def __init__(self, backend):
        self.be = backend
        self.times: dict[str, list[float]] = {}
        self._last = None

    def start(self) -> None:
        self.be.synchronize()
        self._last = time.perf_counter()
        self._step: dict[str, float] = {}

    def __call__(self, phase: str) -> None:
        self.be.synchronize()
        now = time.perf_counter()
        self._step[phase] = self._step.get(phase, 0.0) + now - self._last
        self._last = now

    def stop(self) -> None:
        for k, v in self._step.items():
            self.times.setdefault(k, []).append(v)

    def medians_ms(self) -> dict[str, float]:
        return {k: 1e3 * float(np.median(v)) for k, v in self.times.items()}


def _device_memory(be) -> int | None:
    if be.NAME != "cuda":
        return None
    try:
        # the previous configuration's arrays: collected, and numba-cuda's deferred frees
        # done, or the difference to the next reading goes negative (session 12: -405
        # bytes per particle for the second simulation of a process)
        gc.collect()
        ctx = be.cuda.current_context()
        ctx.deallocations.clear()
        free, total = ctx.get_memory_info()
        return total - free
    except Exception:
        return None


def parse_solver_spec(spec: str) -> tuple[str, dict]:
    """``"iisph:neighbour_list=false,omega=0.3"`` -> ("iisph", {"neighbour_list": False,
    "omega": 0.3}): a solver name with options for the benchmark's command line (values
    true/false, none, integers, floats, else strings)."""
    name, _, rest = spec.partition(":")
    options = {}
    for item in filter(None, rest.split(",")):
        key, eq, value = item.partition("=")
        if not eq or not key:
            raise ValueError(f"solver option {item!r} in {spec!r} is not key=value "
                             "(e.g. iisph:neighbour_list=false)")
        low = value.lower()
        if low in ("true", "false"):
            options[key] = low == "true"
            continue
        if low == "none":
            options[key] = None
            continue
        try:
            options[key] = int(value)
        except ValueError:
            try:
                options[key] = float(value)
            except ValueError:
                options[key] = value
    return name, options


def bench_one(case: str, n_target: float, backend: str = "cpu", neighbours: str = "zsort",
              dtype=None, steps: int = 20, solver: str = "wcsph", h_factor: float | None = None,
              shuffle: bool = False, warmup: float = 0.0, **sim_kw) -> dict:
    """Time one configuration; returns a row of the speed table.

    warmup: simulated seconds run before timing (so that iterative solvers are timed in
    motion, not at rest)."""
    from .backends import get_backend
    from .scene.cases import make_case
    from .simulation import Simulation

    be = get_backend(backend)
    scene = make_case(case, dx=dx_for(case, n_target),
                      **({} if h_factor is None else {"h_factor": h_factor}))
    mem0 = _device_memory(be)
    t0 = time.perf_counter()
    name, options = parse_solver_spec(solver)
    if options:
        sim_kw = {**sim_kw, "solver_options": {**sim_kw.get("solver_options", {}), **options}}
    sim = Simulation(scene, solver=name, backend=backend, neighbours=neighbours, dtype=dtype,
                     **sim_kw)
    be.synchronize()
    setup = time.perf_counter() - t0
    mem1 = _device_memory(be)
    if shuffle:  # a well-mixed particle order, as after a long run without reordering
        order = np.random.default_rng(0).permutation(sim.n_fluid).astype(np.int32)
        sim.fluid.permute(be.asarray(order))
        sim.neigh.rebuilds = 0  # the next rebuild reorders (unless reorder_every = 0)
        sim.neigh.update(force=True)
    t0 = time.perf_counter()
    sim.step()
    be.synchronize()
    first = time.perf_counter() - t0
    if warmup > 0:
        sim.run(sim.t + warmup)
    # whole steps, no extra synchronisation beyond the step's own statistics read
    walls, dts, its = [], [], []
    for _ in range(steps):
        t0 = time.perf_counter()
        d = sim.step()
        walls.append(time.perf_counter() - t0)
        dts.append(d["dt"])
        its.append(d.get("iterations", 0))
    be.synchronize()
    timer = PhaseTimer(be)
    sim.phase_timer = timer
    phase_its = []
    for _ in range(max(3, steps // 2)):
        timer.start()
        phase_its.append(sim.step().get("iterations", 0))
        timer.stop()
    sim.phase_timer = None
    ms = 1e3 * float(np.median(walls))
    phases = timer.medians_ms()
    sort_ms = sum(phases.get(k, 0.0) for k in ("keys", "sort"))
    n = sim.n_fluid
    row = {
        "case": case, "solver": solver, "h_over_dx": scene.h_factor,
        "reorder_every": sim.neigh.reorder_every, "shuffled": shuffle, "backend": backend,
        "neighbours": neighbours,
        "dtype": np.dtype(sim.dtype).name, "n_fluid": n, "n_wall": sim.n_wall,
        "ms_per_step": ms, "updates_per_s": n / (ms * 1e-3), "steps_per_s": 1e3 / ms,
        "t_start": sim.t - sum(dts), "iterations": float(np.median(its)),
        "dt": float(np.median(dts)),
        "ms_per_sim_s": 1e3 * float(np.sum(walls)) / float(np.sum(dts)),
        # the phase-timed steps come after the timed ones: their own iteration count
        "ms_per_iteration": (phases.get("pressure", 0.0) / float(np.median(phase_its))
                             if np.median(phase_its) > 0 else None),
        "sort_share": sort_ms / max(sum(phases.values()), 1e-12),
        "first_step_s": first, "setup_s": setup,
        "bytes_per_particle": (None if mem0 is None or mem1 is None
                               else (mem1 - mem0) / (n + sim.n_wall)),
        "bytes_per_fluid_particle": (None if mem0 is None or mem1 is None
                                     else (mem1 - mem0) / n),
    }
    row.update({f"ms_{k}": phases.get(k, 0.0) for k in PHASES})
    return row


def machine() -> dict:
    """Where the numbers come from."""
    import numba

    info = {"python": platform.python_version(), "numba": numba.__version__,
            "numpy": np.__version__, "cpu": platform.processor() or platform.machine(),
            "threads": numba.config.NUMBA_NUM_THREADS}
    try:
        from .backends import get_backend

        be = get_backend("cuda")
        dev = be.cuda.get_current_device()
        info["gpu"] = dev.name.decode() if isinstance(dev.name, bytes) else str(dev.name)
        import numba_cuda

        info["numba_cuda"] = getattr(numba_cuda, "__version__", "?")
    except Exception:
        pass
    return info


def table(rows: list[dict]) -> str:
    """Markdown table of benchmark rows."""
    cols = ["case", "solver", "backend", "neighbours", "dtype", "h_over_dx", "reorder_every",
            "shuffled", "n_fluid", "n_wall", "ms_per_step", "updates_per_s", "iterations", "dt",
            "ms_per_sim_s", "ms_per_iteration",
            "ms_keys", "ms_sort", "ms_reorder", "ms_link", "ms_density", "ms_wall_pressure",
            "ms_forces", "ms_pressure", "ms_integrate", "sort_share", "first_step_s", "setup_s",
            "bytes_per_particle",
            "bytes_per_fluid_particle"]
    head = "| " + " | ".join(cols) + " |\n|" + "---|" * len(cols) + "\n"

    def fmt(v):
        if isinstance(v, float):
            return f"{v:.3g}"
        return "-" if v is None else str(v)

    return head + "\n".join("| " + " | ".join(fmt(r.get(c)) for c in cols) + " |" for r in rows)


def main(argv: list[str] | None = None) -> int:
    """``sphnumba bench`` entry point."""
    p = argparse.ArgumentParser(prog="sphnumba bench", description=__doc__)
    p.add_argument("--case", default="dam-break-3d")
    p.add_argument("--sizes", type=float, nargs="+", default=[3.2e4])
    p.add_argument("--backend", nargs="+", default=["cpu"])
    p.add_argument("--solver", nargs="+", default=["wcsph"],
                   help="solvers, each NAME or NAME:KEY=VALUE,... (its options)")
    p.add_argument("--warmup", type=float, default=0.0,
                   help="simulated seconds to run before timing (default 0)")
    p.add_argument("--neighbours", nargs="+", default=["zsort"])
    p.add_argument("--dtype", default=None)
    p.add_argument("--steps", type=int, default=20)
    p.add_argument("--h-factor", type=float, default=None, help="h/dx (default: the case's)")
    p.add_argument("--reorder-every", type=int, default=10, help="0: never reorder")
    p.add_argument("--shuffle", action="store_true", help="start from a random order")
    p.add_argument("--tables", action="store_true",
                   help="the thesis's tables for its scenes (see sphnumba.bench_tables)")
    p.add_argument("--scenes", type=int, nargs="+", default=[1, 2, 3, 4],
                   help="thesis scenes for --tables")
    p.add_argument("--out", default=None, help="folder for --tables' Markdown and CSV")
    p.add_argument("--csv", default=None)
    p.add_argument("--json", default=None)
    a = p.parse_args(argv)
    if a.tables:
        from .bench_tables import markdown, run_tables

        solvers = a.solver if a.solver != ["wcsph"] else ["wcsph", "pcisph", "iisph"]
        rows = run_tables(a.scenes, solvers, a.backend, a.steps, a.out)
        print(json.dumps(machine()))
        print(markdown(rows))
        return 0
    rows = []
    for n in a.sizes:
        for be in a.backend:
            for nb in a.neighbours:
                for solver in a.solver:
                    rows.append(bench_one(a.case, n, be, nb, a.dtype, a.steps, solver=solver,
                                          h_factor=a.h_factor, shuffle=a.shuffle,
                                          warmup=a.warmup, reorder_every=a.reorder_every))
                    print(table(rows[-1:]).splitlines()[-1], flush=True)
    print(json.dumps(machine()))
    print(table(rows))
    if a.csv:
        with open(a.csv, "w", newline="") as fh:
            w = csv.DictWriter(fh, fieldnames=list(rows[0]))
            w.writeheader()
            w.writerows(rows)
    if a.json:
        with open(a.json, "w") as fh:
            json.dump({"machine": machine(), "rows": rows}, fh, indent=1)
    return 0
