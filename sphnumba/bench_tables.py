"""The thesis's speed tables (its chapter 5) on this machine: for each thesis scene,
method and backend, ms for the grid build, a neighbour search and a brute-force
neighbour search, ms per simulation step, and steps per second with the grid rebuilt
every 10 steps (cells widened by a skin, so that no neighbour is missed), every step,
and with brute-force neighbours.

``sphnumba bench --tables [--scenes 1 2 3 4] [--backend cpu cuda] [--out DIR]``
prints the Markdown table and writes ``DIR/thesis-tables.md`` and ``.csv``.

Definitions: "grid" is the median of the grid phases of a step (cell keys, the
counting sort, reordering every field); "neighbours" is one pass that visits every
neighbour pair within the support through that grid (``sphnumba.neighbours.check``;
the solvers do this inside each gather instead of storing lists); "brute" the same
pass over all pairs, where the scene has at most ``BRUTE_MAX`` particles; "step" the
median whole step with the grid rebuilt every step.
"""

from __future__ import annotations

import csv
import io
import time
from pathlib import Path

#: largest particle count (fluid + solid) for which brute-force neighbours are timed
BRUTE_MAX = {"cpu": 40_000, "cuda": 300_000}
THESIS = {  # the thesis's own rows (THESIS_DIGEST.md): grid, neigh., sim ms; FPS 10/1/bf
    ("thesis-01", "wcsph"): "HD 6470M: 17 / 5 / 11 ms; 46 / 29 / 18 FPS",
    ("thesis-01", "pcisph"): "HD 6470M: 15 / 5 / 68 ms; 15 / 13 / 10 FPS",
    ("thesis-01", "iisph"): "HD 6470M: 18 / 5 / 22 ms; 28 / 20 / 15 FPS",
    ("thesis-02", "wcsph"): "HD 6470M: 50 / 17 / 26 ms; 19 / 11 / 3 FPS",
    ("thesis-02", "iisph"): "HD 6470M: 51 / 18 / 65 ms; 11 / 7 / 3 FPS",
    ("thesis-03", "wcsph"): "R9 280X: 262 / 7 / 14 ms; 21 / 4 / - FPS",
    ("thesis-03", "pcisph"): "R9 280X: 263 / 7 / 107 ms; 9 / 3 / - FPS",
    ("thesis-03", "iisph"): "R9 280X: 262 / 8 / 55 ms; 11 / 3 / - FPS",
}
GRID_PHASES = ("keys", "sort", "reorder", "link")


def _steps_per_s(sim, steps: int) -> float:
    sim.step()  # compiles this configuration
    sim.be.synchronize()
    t0 = time.perf_counter()
    for _ in range(steps):
        sim.step()
    sim.be.synchronize()
    return steps / (time.perf_counter() - t0)


def measure(case: str, solver: str, backend: str, steps: int = 10) -> dict:
    """One row of the table (see the module docstring); a run that fails (NaN, particles
    leaving the domain) gives a row saying where it broke instead of numbers."""
    from .simulation import SimulationError

    try:
        return _measure(case, solver, backend, steps)
    except SimulationError as e:
        from .scene.cases import make_case

        b = make_case(case).build()
        return {"scene": case, "n_fluid": b.n_fluid, "n_solid": b.n_wall, "solver": solver,
                "backend": backend, "failed": str(e).split(" or became NaN")[0],
                "thesis": THESIS.get((case, solver.split(":")[0]), "")}


def _measure(case: str, solver: str, backend: str, steps: int) -> dict:
    from .bench import PhaseTimer, parse_solver_spec
    from .neighbours.check import neighbour_stats
    from .scene.cases import make_case
    from .simulation import Simulation

    scene = make_case(case)
    name, options = parse_solver_spec(solver)  # NAME or NAME:KEY=VALUE,...
    kw = {"solver": name, "solver_options": options or None}
    sim = Simulation(scene, backend=backend, **kw)
    n, nw = sim.n_fluid, sim.n_wall
    row = {"scene": case, "n_fluid": n, "n_solid": nw, "solver": solver, "backend": backend}
    row["fps_every_step"] = _steps_per_s(sim, steps)
    timer = PhaseTimer(sim.be)
    sim.phase_timer = timer
    for _ in range(max(3, steps // 2)):
        timer.start()
        sim.step()
        timer.stop()
    sim.phase_timer = None
    ph = timer.medians_ms()
    row["ms_grid"] = sum(ph.get(k, 0.0) for k in GRID_PHASES)
    row["ms_step"] = sum(ph.values())
    pos = sim.fluid.host("pos")
    dtype = sim.dtype
    neighbour_stats(pos, scene.support, "zsort", backend, dtype)  # compile
    t0 = time.perf_counter()
    neighbour_stats(pos, scene.support, "zsort", backend, dtype)
    row["ms_neighbours"] = 1e3 * (time.perf_counter() - t0)
    skinned = Simulation(scene, backend=backend, skin=0.3 * scene.dx, rebuild_every=10, **kw)
    row["fps_every_10"] = _steps_per_s(skinned, steps)
    if n + nw <= BRUTE_MAX[backend]:
        t0 = time.perf_counter()
        neighbour_stats(pos, scene.support, "brute", backend, dtype)
        row["ms_brute_neighbours"] = 1e3 * (time.perf_counter() - t0)
        brute = Simulation(scene, backend=backend, neighbours="brute", **kw)
        row["fps_brute"] = _steps_per_s(brute, max(2, steps // 3))
    else:
        row["ms_brute_neighbours"] = row["fps_brute"] = None
    row["thesis"] = THESIS.get((case, solver.split(":")[0]), "")
    return row


COLUMNS = [("scene", "scene"), ("n_fluid", "fluid"), ("n_solid", "solid"), ("solver", "method"),
           ("backend", "backend"), ("ms_grid", "grid [ms]"), ("ms_neighbours", "neigh. [ms]"),
           ("ms_brute_neighbours", "brute neigh. [ms]"), ("ms_step", "step [ms]"),
           ("fps_every_10", "steps/s, grid every 10"), ("fps_every_step", "steps/s, every step"),
           ("fps_brute", "steps/s, brute"), ("thesis", "thesis (grid / neigh. / sim; FPS)"),
           ("failed", "failed")]


def markdown(rows: list[dict]) -> str:
    """The rows as a Markdown table."""
    def f(v):
        if v is None:
            return "-"
        return f"{v:.3g}" if isinstance(v, float) else str(v)

    out = ["| " + " | ".join(c[1] for c in COLUMNS) + " |", "|" + "---|" * len(COLUMNS)]
    out += ["| " + " | ".join(f(r.get(c[0])) for c in COLUMNS) + " |" for r in rows]
    return "\n".join(out) + "\n"


def write(rows: list[dict], out_dir: str | Path) -> tuple[Path, Path]:
    """Write ``thesis-tables.md`` and ``thesis-tables.csv`` into ``out_dir``."""
    d = Path(out_dir)
    d.mkdir(parents=True, exist_ok=True)
    md, cs = d / "thesis-tables.md", d / "thesis-tables.csv"
    md.write_text(markdown(rows))
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=[c[0] for c in COLUMNS])
    w.writeheader()
    w.writerows([{c[0]: r.get(c[0]) for c in COLUMNS} for r in rows])
    cs.write_text(buf.getvalue())
    return md, cs


def run_tables(scenes=(1, 2, 3, 4), solvers=("wcsph", "pcisph", "iisph"),
               backends=("cpu",), steps: int = 10, out_dir: str | Path | None = None,
               echo=print) -> list[dict]:
    """Measure every (scene, solver, backend); print each row as it comes."""
    rows = []
    for k in scenes:
        for backend in backends:
            for solver in solvers:
                rows.append(measure(f"thesis-0{k}", solver, backend, steps))
                echo(markdown(rows[-1:]).splitlines()[-1])
    if out_dir is not None:
        write(rows, out_dir)
    return rows
