"""Diagnose CPU/GPU agreement of the implicit solvers: one step with a fixed number
of iterations, per-field relative differences and the iteration diagnostics, with the
cached-parameter launch on and off (``SPHNUMBA_FAST_LAUNCH``).

    python benchmarks/gpu_implicit_diag.py [dx]
"""

from __future__ import annotations

import json
import sys

import numpy as np

import sphnumba as s
from sphnumba.cuda import fast_launch


def main() -> None:
    dx = float(sys.argv[1]) if len(sys.argv) > 1 else 0.01
    sc = s.make_case("dam-break-2d", dx=dx)
    out = []
    for fast in (True, False):
        fast_launch.ENABLED = fast
        for solver in ("pcisph", "iisph"):
            for dtype in ("float64", "float32"):
                opts = {"min_iterations": 8, "max_iterations": 8}
                a = s.Simulation(sc, solver=solver, backend="cpu", dtype=dtype,
                                 solver_options=opts)
                b = s.Simulation(sc, solver=solver, backend="cuda", dtype=dtype,
                                 solver_options=opts)
                for k in range(3):
                    b.dt = a.dt
                    da, db = a.step(), b.step()
                    fa, fb = a.fields(), b.fields()
                    row = {"fast": fast, "solver": solver, "dtype": dtype, "step": k + 1,
                           "it_cpu": da["iterations"], "it_gpu": db["iterations"],
                           "err_cpu": da["error"], "err_gpu": db["error"]}
                    for f in ("pos", "vel", "rho", "p"):
                        d = np.abs(fa[f] - fb[f])
                        row[f"rel_{f}"] = float(d.max() / max(np.abs(fa[f]).max(), 1e-300))
                        row[f"argmax_{f}"] = int(np.unravel_index(d.argmax(), d.shape)[-1])
                    out.append(row)
                    print(json.dumps(row), flush=True)


if __name__ == "__main__":
    main()
