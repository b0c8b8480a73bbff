"""Hydrostatic tank: does the particle lattice stay in place, and what does it cost when
it does not?

Runs the tank of ``hydrostatic-tank-{2,3}d`` at rest and samples, every ``--every``
seconds: the interior particles' RMS displacement from where they started, in spacings
(``disp``; horizontal part ``disp_x``), the largest displacement, the largest speed, and
the interior density's scatter about its row mean (``rho_noise``, relative: the part of
the density error a lattice rearrangement adds). At the end it prints the bottom
pressure's error from the validation case's linear fit (``bottom_fit``) of the last
frames' pressures (the case's ``p_bottom_err``, from frames only). One JSON line a
sample, one a run.

The variants differ in the scene (``--kernel``, ``--h-factor``, ``--alpha``) and the
Simulation (``--solver``, ``--dtype``, ``--option KEY=VALUE`` for the solver, ``--sim
KEY=VALUE`` for any other Simulation keyword). Example:

    python validation/hydrostatic_lattice.py --res 80 160 --backend cuda --dtype float32
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

import sphnumba as s
from sphnumba.scene.cases import H_TANK
from sphnumba.validation.cases.hydrostatic import bottom_fit


def _value(text: str):
    try:
        return json.loads(text)
    except json.JSONDecodeError:
        return text


def run(res: int, dim: int, solver: str, backend: str, dtype: str, kernel: str,
        h_factor: float, alpha: float, options: dict, t_end: float, every: float,
        window: float, sim_kw: dict | None = None) -> dict:
    """One tank at H/dx = ``res``; prints the samples and returns the run's summary."""
    fluid = s.Fluid(alpha=alpha)
    scene = s.make_case(f"hydrostatic-tank-{dim}d", dx=H_TANK / res, kernel=kernel,
                        h_factor=h_factor, fluid=fluid)
    sim = s.Simulation(scene, solver=solver, backend=backend, dtype=getattr(np, dtype),
                       solver_options=options or None, **(sim_kw or {}))
    f0 = sim.fields()
    start = f0["pos"][:, np.argsort(f0["id"])].astype(np.float64)
    up = dim - 1
    inner = (start[up] > 0.1 * H_TANK) & (start[up] < 0.8 * H_TANK)
    rows = np.round(start[up] / scene.dx - 0.5).astype(int)
    g = float(np.linalg.norm(scene.gravity))
    width = 1.0
    p_ref_b = g * float(f0["m"].sum()) / width ** (dim - 1)
    tag = dict(res=res, dim=dim, solver=solver, backend=backend, dtype=dtype,
               kernel=kernel, h_factor=h_factor, alpha=alpha, options=options,
               sim=sim_kw or {})
    last: dict = {}
    fits: list[float] = []

    def sample(x):
        f = x.fields()
        o = np.argsort(f["id"])
        pos = f["pos"][:, o].astype(np.float64)
        d = (pos - start) / scene.dx
        rho = f["rho"][o].astype(np.float64)
        sel = inner
        rel = rho[sel] / np.bincount(rows[sel], rho[sel])[rows[sel]] \
            * np.bincount(rows[sel])[rows[sel]] - 1.0
        speed = np.sqrt(np.sum(f["vel"] ** 2, axis=0))
        last.update(t=round(x.t, 4), disp=float(np.sqrt(np.mean(np.sum(d[:, sel] ** 2, 0)))),
                    disp_x=float(np.sqrt(np.mean(d[0, sel] ** 2))),
                    disp_max=float(np.sqrt(np.sum(d ** 2, 0)).max()),
                    rho_noise=float(np.sqrt(np.mean(rel ** 2))),
                    u_max=float(speed.max()))
        print(json.dumps(last), flush=True)
        if x.t >= t_end - window - 1e-9 and np.ptp(pos[up]) > 5 * scene.h:
            fits.append(bottom_fit(x))  # the case's fit, over its interior

    sim.add_observer(sample, every_time=every)
    t0 = time.perf_counter()
    error = None
    try:
        sim.run(t_end)
    except s.SimulationError as e:
        error = str(e)[:240]
    ends = {f"end_{k}": v for k, v in last.items()}
    out = dict(tag, n_fluid=sim.n_fluid, steps=sim.step_count,
               elapsed=round(time.perf_counter() - t0, 2), **ends,
               p_bottom_err=(float(np.mean(fits)) / p_ref_b - 1.0) if fits else None,
               error=error)
    print(json.dumps(out), flush=True)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--res", type=int, nargs="+", default=[80], help="H/dx values")
    ap.add_argument("--dim", type=int, default=2)
    ap.add_argument("--solver", default="wcsph")
    ap.add_argument("--backend", default="cpu")
    ap.add_argument("--dtype", default="float64")
    ap.add_argument("--kernel", default="cubic_spline")
    ap.add_argument("--h-factor", type=float, default=1.3)
    ap.add_argument("--alpha", type=float, default=0.25, help="the case's default: 0.25")
    ap.add_argument("--option", action="append", default=[], metavar="KEY=VALUE",
                    help="solver option (JSON value), repeatable")
    ap.add_argument("--sim", action="append", default=[], metavar="KEY=VALUE",
                    help="Simulation keyword (JSON value, e.g. max_dt=3e-4), repeatable")
    ap.add_argument("--t-end", type=float, default=2.0)
    ap.add_argument("--every", type=float, default=0.1)
    ap.add_argument("--window", type=float, default=0.5)
    a = ap.parse_args()
    options = {k: _value(v) for k, v in (o.split("=", 1) for o in a.option)}
    sim_kw = {k: _value(v) for k, v in (o.split("=", 1) for o in a.sim)}
    for res in a.res:
        run(res, a.dim, a.solver, a.backend, a.dtype, a.kernel, a.h_factor, a.alpha,
            options, a.t_end, a.every, a.window, sim_kw)


if __name__ == "__main__":
    main()
