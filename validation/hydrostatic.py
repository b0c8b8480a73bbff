"""Hydrostatic tank (script and compatibility wrapper).

The case lives in the installed package, ``sphnumba.validation.cases.hydrostatic``;
``sphnumba validate --case hydrostatic-2d`` runs it with its report. This module keeps
the earlier entry point ``run_hydrostatic`` and ``python -m validation.hydrostatic``.
"""

from __future__ import annotations

import argparse
import json

from sphnumba.validation.cases.hydrostatic import run_hydrostatic_case


def run_hydrostatic(dim: int = 2, dx: float | None = None, t_end: float = 2.0,
                    window: float = 0.5, **sim_kw) -> dict:
    """Run the tank and return the case's metrics plus the kinetic energy trace's end
    and maximum (ke_end, ke_max, ke_end_over_potential, as fractions of m g H / 2), the
    particle count, spacing, steps and wall time [s]; ``l2`` is the profile's relative
    L2 error (``profile_l2``)."""
    dx = dx or (1 / 40 if dim == 2 else 1 / 20)
    metrics, series, sim, wall = run_hydrostatic_case(dim, dx, t_end, window, sim_kw)
    ke = series["kinetic_energy"]["y"]
    return dict(metrics, l2=metrics["profile_l2"], ke_end=ke[-1], ke_max=max(ke),
                ke_end_over_potential=ke[-1], n_fluid=sim.n_fluid, dx=dx,
                steps=sim.step_count, wall_time=wall, left_domain=0)


def main() -> None:
    """Command line: run one tank and print its numbers as JSON."""
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--dim", type=int, default=2)
    ap.add_argument("--dx", type=float, default=None)
    ap.add_argument("--t-end", type=float, default=2.0)
    ap.add_argument("--backend", default="cpu")
    ap.add_argument("--dtype", default=None)
    a = ap.parse_args()
    r = run_hydrostatic(a.dim, a.dx, a.t_end, backend=a.backend, dtype=a.dtype)
    print(json.dumps(r, indent=1))


if __name__ == "__main__":
    main()
