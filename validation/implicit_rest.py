"""The 2D hydrostatic tank at rest under the implicit solvers, over time steps and
precisions: does the tank come to rest and carry its weight?

    PYTHONPATH=. python validation/implicit_rest.py [--solver iisph] [--markdown]

For each setting: floor pressure and fitted bottom pressure against the column's weight
over the width, time-averaged over the last 0.5 s of 2 s (``validation.hydrostatic``),
kinetic energy, fastest particle and mean compression (averaged over the same
frames), wall time.
"""

from __future__ import annotations

import argparse
import itertools
import time

import numpy as np

from validation.hydrostatic import run_hydrostatic

SETTINGS = [
    ("default dt, float64", {}),
    ("dt 2.8 ms, float64", {"dt": 2.8e-3}),
    ("dt 1.4 ms, float64", {"dt": 1.4e-3}),
    ("default dt, float32", {"dtype": np.float32}),
]


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--solver", default="iisph")
    ap.add_argument("--backend", default="cpu")
    ap.add_argument("--relaxation", type=float, nargs="*", default=[None],
                    help="IISPH relaxation values to compare (default: the solver's)")
    ap.add_argument("--warm-start", type=float, nargs="*", default=[None],
                    help="IISPH warm-start factors to compare (default: the solver's)")
    ap.add_argument("--dx", type=float, default=0.025)
    a = ap.parse_args(argv)
    print("| solver | relaxation | warm start | setting | floor - 1 | fitted bottom - 1 | "
          "kinetic energy [J] | max speed [m/s] | mean compression | wall [s] |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for relax, warm, (label, kw) in itertools.product(a.relaxation, a.warm_start, SETTINGS):
        opts = {} if relax is None else {"relaxation": relax}
        if warm is not None:
            opts["warm_start"] = warm
        t0 = time.perf_counter()
        r = run_hydrostatic(2, dx=a.dx, t_end=2.0, window=0.5, solver=a.solver,
                            backend=a.backend, solver_options=opts or None, **kw)
        wall = time.perf_counter() - t0
        ref = r["p_bottom_ref"]
        print(f"| {a.solver} | {relax if relax is not None else 'default'} | "
              f"{warm if warm is not None else 'default'} | {label} | "
              f"{r['p_floor'] / ref - 1:+.2%} | {r['p_bottom'] / ref - 1:+.2%} | "
              f"{r['ke']:.2g} | {r['vmax']:.3f} | {r['density_err_mean']:.3%} | "
              f"{wall:.0f} |", flush=True)


if __name__ == "__main__":
    main()
