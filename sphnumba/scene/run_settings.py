"""Run settings of a scene file: the Simulation keywords, the end time and the output."""

from __future__ import annotations

import dataclasses
import difflib
import inspect
import math
import os
from dataclasses import dataclass, field
from typing import Any

from ..backends import BACKENDS
from ..neighbours.grid import STRATEGIES
from ..simulation import DENSITY, DTYPES, Simulation
from ..solvers import SOLVERS
from .file_checks import SceneFileError, boolean, choice, integer, is_number, real, string

OUTPUT_FORMATS = ("hdf5", "vtk", "pysph")

_SIM_DEFAULTS = {k: p.default for k, p in inspect.signature(Simulation.__init__).parameters.items()
                 if p.default is not inspect.Parameter.empty}


@dataclass(frozen=True)
class RunSettings:
    """How to run a scene: the ``Simulation`` keywords, the end time and the output.

    Defaults are ``Simulation``'s. t_end: simulated time [s]; output: output file (None:
    next to the scene file, named after it); output_format: "hdf5"; output_every: seconds
    of simulated time between frames. Every field is validated on construction.
    """

    t_end: float
    solver: str = _SIM_DEFAULTS["solver"]
    backend: str = _SIM_DEFAULTS["backend"]
    neighbours: str = _SIM_DEFAULTS["neighbours"]
    dtype: str | None = _SIM_DEFAULTS["dtype"]
    dt: float | None = _SIM_DEFAULTS["dt"]
    cfl: float = _SIM_DEFAULTS["cfl"]
    force_cfl: float = _SIM_DEFAULTS["force_cfl"]
    max_dt: float = _SIM_DEFAULTS["max_dt"]
    density: str = _SIM_DEFAULTS["density"]
    skin: float = _SIM_DEFAULTS["skin"]
    rebuild_every: int = _SIM_DEFAULTS["rebuild_every"]
    reorder_every: int = _SIM_DEFAULTS["reorder_every"]
    clamp_negative_pressure: bool = _SIM_DEFAULTS["clamp_negative_pressure"]
    lattice_normalise: bool = _SIM_DEFAULTS["lattice_normalise"]
    shifting: float = _SIM_DEFAULTS["shifting"]
    compensated: bool | None = _SIM_DEFAULTS["compensated"]
    solver_options: dict = field(default_factory=dict)
    output: str | None = None
    output_format: str = "hdf5"
    output_every: float = 0.02

    def __post_init__(self) -> None:
        def put(name, value):
            object.__setattr__(self, name, value)

        put("t_end", real("run.t_end", self.t_end, 0.0, lo_open=True, unit="s"))
        put("solver", choice("run.solver", self.solver, SOLVERS))
        choice("run.backend", self.backend, BACKENDS)
        choice("run.neighbours", self.neighbours, STRATEGIES)
        if self.dtype is not None:
            choice("run.dtype", self.dtype, DTYPES)
        if self.dt is not None:
            put("dt", real("run.dt", self.dt, 0.0, lo_open=True, unit="s"))
        put("cfl", real("run.cfl", self.cfl, 0.0, 1.0, lo_open=True))
        put("force_cfl", real("run.force_cfl", self.force_cfl, 0.0, lo_open=True))
        put("max_dt", real("run.max_dt", self.max_dt, 0.0, lo_open=True, unit="s"))
        choice("run.density", self.density, DENSITY)
        put("skin", real("run.skin", self.skin, 0.0, unit="m"))
        integer("run.rebuild_every", self.rebuild_every, 1)
        integer("run.reorder_every", self.reorder_every, 0)
        if self.rebuild_every > 1 and self.skin == 0:
            raise SceneFileError("run.rebuild_every", self.rebuild_every,
                                 "values > 1 need run.skin > 0 (e.g. 0.2 dx), otherwise "
                                 "neighbours that move into range between rebuilds are missed")
        boolean("run.clamp_negative_pressure", self.clamp_negative_pressure)
        boolean("run.lattice_normalise", self.lattice_normalise)
        put("shifting", real("run.shifting", self.shifting, 0.0, 20.0))
        if self.compensated is not None:
            boolean("run.compensated", self.compensated)
        put("solver_options", _solver_options(self.solver, self.solver_options))
        if self.output is not None:
            put("output", string("run.output.path", os.fspath(self.output)
                                 if isinstance(self.output, os.PathLike) else self.output))
        choice("run.output.format", self.output_format, OUTPUT_FORMATS)
        put("output_every", real("run.output.every", self.output_every, 0.0, lo_open=True,
                                 unit="s"))

    def simulation_kwargs(self) -> dict:
        """Keyword arguments for ``Simulation(scene, **kwargs)``."""
        keys = [k for k in _SIM_DEFAULTS if k != "solver_options" and hasattr(self, k)]
        return {**{k: getattr(self, k) for k in keys},
                "solver_options": dict(self.solver_options)}

    def replace(self, **changes) -> RunSettings:
        """A copy with ``changes`` (None values are ignored), validated again."""
        return dataclasses.replace(self, **{k: v for k, v in changes.items() if v is not None})


def _solver_option_defaults(solver: str) -> dict[str, Any]:
    """The solver's options and defaults (``Solver.defaults``), plus any named keyword
    parameters of its constructors."""
    out: dict[str, Any] = dict(getattr(SOLVERS[solver], "defaults", {}) or {})
    for klass in SOLVERS[solver].__mro__:
        init = klass.__dict__.get("__init__")
        if init is None:
            continue
        for name, p in inspect.signature(init).parameters.items():
            if name in ("self", "sim") or p.kind in (p.VAR_KEYWORD, p.VAR_POSITIONAL):
                continue
            out.setdefault(name, None if p.default is p.empty else p.default)
    return out


def _solver_options(solver: str, options) -> dict:
    path = "run.solver_options"
    if not isinstance(options, dict):
        raise SceneFileError(path, options, "must be a table of the solver's keyword options")
    allowed = _solver_option_defaults(solver)
    out = {}
    for k, v in options.items():
        at = f"{path}.{k}"[:200]
        if k not in allowed:
            close = difflib.get_close_matches(str(k)[:100], list(allowed), n=1)
            hint = f"did you mean {close[0]!r}? " if close else ""
            takes = ", ".join(allowed) if allowed else "no options"
            raise SceneFileError(at, v, f"unknown option ({hint}solver {solver!r} takes: {takes})")
        d = allowed[k]
        if isinstance(d, bool):
            out[k] = boolean(at, v)
        elif isinstance(d, int):
            out[k] = integer(at, v)
        elif isinstance(d, float):
            out[k] = real(at, v)
        elif isinstance(d, str):
            out[k] = string(at, v)
        elif isinstance(v, str) or (is_number(v) and math.isfinite(float(v))) \
                or isinstance(v, bool):
            out[k] = v
        else:
            raise SceneFileError(at, v, "must be a finite number, a boolean or a string")
    return out
