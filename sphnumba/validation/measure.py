"""Helpers the cases share: reference tables shipped with the package, and a run that
times the steps without the first one's JIT compile."""

from __future__ import annotations

from importlib import resources

import numpy as np

from .case import CaseRun


def read_reference(name: str) -> np.ndarray:
    """(columns, rows) array of a reference table in ``sphnumba/validation/data``, rows
    sorted by the first column (``#`` comment lines and the header row skipped)."""
    text = resources.files(__package__).joinpath("data", name).read_text()
    rows = [line for line in text.splitlines() if line.strip() and not line.startswith("#")]
    a = np.array([[float(v) for v in r.split(",")] for r in rows[1:]])
    return a[np.argsort(a[:, 0], kind="stable")].T


def reference_header(name: str) -> list[str]:
    """The ``#`` lines of a reference table (its citation and scaling)."""
    text = resources.files(__package__).joinpath("data", name).read_text()
    return [line[1:].strip() for line in text.splitlines() if line.startswith("#")]


class _FirstStepClock:
    def __init__(self):
        self.after_first = None

    def __call__(self, sim) -> None:
        if sim.step_count == 1 and self.after_first is None:
            self.after_first = sim.wall_time


def timed_run(sim, t_end: float) -> float:
    """``sim.run(t_end)``; returns the wall time of the steps [s] with the first step
    (which carries the JIT compile of the integrator) counted at the mean cost of the
    others."""
    clock = _FirstStepClock()
    sim.add_observer(clock, every_steps=1)
    sim.run(t_end)
    if clock.after_first is None or sim.step_count < 2:
        return sim.wall_time
    rest = sim.wall_time - clock.after_first
    return rest * sim.step_count / (sim.step_count - 1)


def finish(sim, metrics: dict, series: dict, wall_time: float) -> CaseRun:
    """A CaseRun from a finished simulation."""
    return CaseRun(metrics=metrics, series=series, sim_time=sim.t, wall_time=wall_time,
                   n_fluid=sim.n_fluid, steps=sim.step_count, params=sim.describe())
