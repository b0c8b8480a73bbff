"""What a validation case declares: its metrics with tolerances, resolutions, run function.

A case module in ``sphnumba.validation.cases`` defines ``CASES = (Case(...), ...)``;
the registry (``sphnumba.validation.registry``) finds it, so adding a case is adding
one module. A case's ``run(dx, mode, sim_kw)`` builds and runs one simulation with
``sphnumba.Simulation(scene, **sim_kw)`` (sim_kw holds solver, backend and the case's
per-solver settings) and returns a ``CaseRun``.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

MODES = ("quick", "full")


@dataclass(frozen=True)
class Metric:
    """One measured number of a case.

    key: name in ``CaseRun.metrics``; label: human name; unit: its unit ("-" for a
    ratio); tolerance: the case passes when |value| <= tolerance at the finest
    resolution of a series (None: reported, not checked); basis: where the tolerance
    comes from (the reference's own uncertainty or scatter); error: whether the value
    is an error (it then enters the convergence fit and the speed-against-error plot);
    per_solver: solver name -> tolerance for that solver (with its own basis in
    ``basis``), where a solver's own accuracy control sets a different bound;
    min_resolution: the coarsest resolution (length / dx) the tolerance is claimed
    for: a series whose finest run is coarser reports the value unchecked.
    """

    key: str
    label: str
    unit: str = "-"
    tolerance: float | None = None
    basis: str = ""
    error: bool = True
    per_solver: Mapping[str, float | None] = field(default_factory=dict)
    min_resolution: float | None = None

    def tolerance_for(self, solver: str) -> float | None:
        """The tolerance that applies to ``solver``."""
        return self.per_solver.get(solver, self.tolerance)

    def __post_init__(self) -> None:
        if self.tolerance is not None and not self.tolerance >= 0:
            raise ValueError(f"metric {self.key!r}: tolerance must be >= 0 or None, "
                             f"got {self.tolerance!r}")
        checked = [self.tolerance, *self.per_solver.values()]
        if any(t is not None for t in checked) and not self.basis:
            raise ValueError(f"metric {self.key!r}: a checked tolerance needs its basis "
                             "(where the number comes from)")


@dataclass(frozen=True)
class Series:
    """Reference curve for a figure: label, x values, y values; line: draw as a line
    (an analytic curve) rather than as markers (data points)."""

    label: str
    x: tuple[float, ...]
    y: tuple[float, ...]
    line: bool = False


@dataclass(frozen=True)
class Plot:
    """A figure of one measured series (``CaseRun.series[key]``) of every run against
    reference curves (``references()`` returns Series); ylim: fixed y range (None:
    automatic)."""

    key: str
    title: str
    xlabel: str
    ylabel: str
    references: Callable[[], list[Series]] = lambda: []
    markers_only: bool = False
    ylim: tuple[float, float] | None = None


@dataclass
class CaseRun:
    """What a case's run returns: metric values, series for figures (name -> {"x": [...],
    "y": [...]}), simulated time [s], wall time of the steps [s] (``sim.wall_time``),
    particle counts and the simulation's parameters (``sim.describe()``)."""

    metrics: dict[str, float]
    series: dict[str, dict[str, list[float]]]
    sim_time: float
    wall_time: float
    n_fluid: int
    steps: int
    params: dict = field(default_factory=dict)


@dataclass(frozen=True)
class Case:
    """A validation case.

    name: registry key; title: one line; reference: citation of the reference data or
    formula; description: set-up and measurement (Markdown); length_name / length [m]:
    the length that resolutions are given in (resolution = length / dx);
    resolutions: mode ("quick" | "full") -> resolutions, three or more for a
    convergence fit; run(dx, mode, sim_kw) -> CaseRun; metrics: what is measured;
    primary: the metric key for the speed-against-error plot; solver_settings: solver
    name -> extra Simulation keyword arguments for that solver (or a string: the
    reason the case skips that solver); plots: figures of the measured series.
    """

    name: str
    title: str
    reference: str
    description: str
    length_name: str
    length: float
    resolutions: Mapping[str, tuple[float, ...]]
    run: Callable[[float, str, dict], CaseRun]
    metrics: tuple[Metric, ...]
    primary: str
    solver_settings: Mapping[str, Mapping | str] = field(default_factory=dict)
    plots: tuple[Plot, ...] = ()

    def __post_init__(self) -> None:
        keys = [m.key for m in self.metrics]
        if self.primary not in keys:
            raise ValueError(f"case {self.name!r}: primary metric {self.primary!r} is not one "
                             f"of its metrics {keys}")
        for mode in MODES:
            if mode not in self.resolutions:
                raise ValueError(f"case {self.name!r} has no {mode!r} resolutions")

    def metric(self, key: str) -> Metric:
        """The metric called ``key``."""
        for m in self.metrics:
            if m.key == key:
                return m
        raise KeyError(f"case {self.name!r} has no metric {key!r}")

    def dx(self, resolution: float) -> float:
        """Particle spacing [m] of a resolution (length / dx)."""
        return self.length / resolution

    def settings_for(self, solver: str) -> dict | str:
        """Extra Simulation keywords for ``solver``, or the reason the case skips it."""
        s = self.solver_settings.get(solver, {})
        return s if isinstance(s, str) else dict(s)
