"""Dam break 2D against Martin & Moyce (1952) (script and compatibility wrapper).

The case lives in the installed package, ``sphnumba.validation.cases.dam_break``;
``sphnumba validate --case dam-break-2d`` runs it with its report. This module keeps
the earlier entry point ``run_dam_break`` and ``python -m validation.dam_break``.
"""

from __future__ import annotations

import argparse
import json

import sphnumba as s
from sphnumba.validation.cases.dam_break import (  # noqa: F401 - re-exported
    column_height,
    front_position,
    run_dam_break_case,
)


def run_dam_break(dx: float | None = None, t_end: float | None = None, **sim_kw) -> dict:
    """Run the 2D Martin & Moyce column; returns the case's metrics, the series T, Z,
    tau, H, and dx, particle count, steps and wall time [s]."""
    dx = dx or s.make_case("dam-break-2d").dx
    out = run_dam_break_case(dx, sim_kw, t_end)
    f, h = out.series["front"], out.series["height"]
    return dict(out.metrics, dx=dx, n_fluid=out.n_fluid, steps=out.steps,
                wall_time=out.wall_time, T=f["x"], Z=f["y"], tau=h["x"], H=h["y"])


def main() -> None:
    """Command line: run the column and print its numbers as JSON."""
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--dx", type=float, default=None)
    ap.add_argument("--backend", default="cpu")
    a = ap.parse_args()
    r = run_dam_break(a.dx, backend=a.backend)
    print(json.dumps({k: v for k, v in r.items() if not isinstance(v, list)}, indent=1))


if __name__ == "__main__":
    main()
