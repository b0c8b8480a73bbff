"""``sphnumba validate --stability``: run the hard cases of ``stability.py`` and the
solvers' sweeps, and write ``stability.csv`` (a row per run, appended and flushed as
runs finish) and ``stability.md`` into the report folder.

Exit status: 0 when every setting the project claims (see ``Setting.claimed``) passed,
1 otherwise; settings past what the constructor accepts are reported, never failed.
"""

from __future__ import annotations

import csv
import datetime
import math
import os
import platform
import sys
import time
from collections.abc import Callable
from pathlib import Path

from .stability import (
    CASES,
    CFL_SWEEP,
    DT_SWEEP,
    ENERGY_ALLOWANCE,
    SAMPLE_TRAVEL,
    Outcome,
    Setting,
    Sweep,
    run_case,
    run_sweep,
)

COLUMNS = ("case", "solver", "backend", "setting", "claimed", "expect", "passed", "failure",
           "reason", "last_safe", "breakdown", "breakdown_reason", "t_end", "t_reached",
           "steps", "n_fluid", "energy_excess", "density_error", "tolerance", "compression",
           "speed_ratio", "wall_s", "note")


def _num(v) -> str:
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float):
        return "" if not math.isfinite(v) else f"{v:.6g}"
    return str(v)


def check_report_folder(out: Path, overwrite: bool) -> None:
    """Raise if ``out`` cannot take a new report (exists and is not empty, unless
    ``overwrite``; not writable; no parent folder)."""
    if out.exists():
        if not out.is_dir():
            raise FileExistsError(f"report folder {out} exists and is a file; choose "
                                  "another --report")
        names = {p.name for p in out.iterdir()}
        if names & {"stability.csv", "stability.md"} and not overwrite:
            raise FileExistsError(f"report folder {out} already holds a stability report; "
                                  "choose another --report or pass --overwrite")
        if not os.access(out, os.W_OK):
            raise PermissionError(f"report folder {out} is not writable")
    else:
        parent = out.parent if str(out.parent) else Path(".")
        if not parent.is_dir():
            raise FileNotFoundError(f"folder {parent} for the report {out.name} does not "
                                    "exist")
        if not os.access(parent, os.W_OK):
            raise PermissionError(f"folder {parent} is not writable; choose another --report")


class StabilityWriter:
    """Writes the report folder: ``add`` rows as runs finish, ``finish`` the Markdown."""

    def __init__(self, out_dir, overwrite: bool = False):
        self.out = Path(out_dir)
        check_report_folder(self.out, overwrite)
        self._file = None
        self._csv = None

    def add(self, outcomes: list[Outcome]) -> None:
        """Append rows to stability.csv and flush."""
        if self._file is None:
            self.out.mkdir(parents=True, exist_ok=True)
            self._file = open(self.out / "stability.csv", "w", newline="")  # noqa: SIM115
            self._csv = csv.writer(self._file)
            self._csv.writerow(COLUMNS)
        for o in outcomes:
            self._csv.writerow([_num(getattr(o, c)) for c in COLUMNS])
        self._file.flush()

    def finish(self, outcomes: list[Outcome], sweeps: list[Sweep], meta: dict) -> Path:
        """Write stability.md; returns its path."""
        if self._file is None:
            self.add([])
        self._file.close()
        path = self.out / "stability.md"
        path.write_text(markdown(outcomes, sweeps, meta))
        return path


def _pct(v: float) -> str:
    return "" if not math.isfinite(v) else f"{100 * v:.3g}"


def _cell(text: str, limit: int = 400) -> str:
    text = " ".join(text.split()).replace("|", "/")
    return text if len(text) <= limit else text[: limit - 3] + "..."


def markdown(outcomes: list[Outcome], sweeps: list[Sweep], meta: dict) -> str:
    """The report as Markdown."""
    lines = [f"# Stability report ({meta.get('mode', '')})", ""]
    lines += [", ".join(f"{k}: {v}" for k, v in meta.items() if k != "mode"), ""]
    lines += [
        "Pass conditions, checked on snapshots every "
        f"{SAMPLE_TRAVEL:g} dx of travel at the case's reference speed and at the end "
        "(sphnumba/validation/stability.py): finite fields; no particle more than dx/2 "
        "outside a tank's inner box on a walled side (beyond the first wall row), inside "
        "a solid or across one; kinetic energy <= initial kinetic energy + potential energy "
        "released + inlet energy + "
        f"{100 * ENERGY_ALLOWANCE:g} % of E_ref = E_kin(0) + M g L + inflow kinetic energy; "
        "every step's density error within the solver's max_error (PCISPH, IISPH); no "
        "SimulationError. Degenerate starts must be refused before the first step.",
        "",
        "Claimed settings (a failure there makes the command exit 1): WCSPH cfl <= 1 (the "
        "largest the constructor accepts); PCISPH and IISPH up to 4x their default time "
        "step (cfl 0.25 -> 1). Settings beyond are tried to find where each solver breaks.",
        "",
    ]
    if sweeps:
        lines += ["## Where each solver breaks", "",
                  f"CFL numbers tried: {', '.join(f'{c:g}' for c in CFL_SWEEP[0])}; time-step "
                  f"factors: {', '.join(f'{k:g}' for k in DT_SWEEP[0])}.", "",
                  "Last safe: every pass condition held up to it. Last stable: no breakdown "
                  "(NaN, energy growth, the engine's SimulationError) up to it; a particle "
                  "past a wall row or a missed density tolerance is a failure, not a "
                  "breakdown.", "",
                  "| case | solver | backend | settings (ok / FAIL kind) | last safe | first "
                  "failing: why | last stable | first breakdown: why |",
                  "|---|---|---|---|---|---|---|---|"]
        for sw in sweeps:
            tried = ", ".join(o.setting + ("" if o.passed else f" FAIL {o.failure}")
                              for o in sw.outcomes)
            bad, broke = sw.first_failure, sw.first_breakdown
            first = f"{bad.setting}: {_cell(bad.reason, 250)}" if bad else "none"
            down = (f"{broke.setting}: {_cell(broke.breakdown_reason or broke.reason, 250)}"
                    if broke else "none")
            lines.append(f"| {sw.case} | {sw.solver} | {sw.backend} | {tried} | {sw.last_safe} "
                         f"| {first} | {sw.last_stable} | {down} |")
        lines.append("")
    lines += ["## Runs", "",
              "| case | solver | backend | setting | claimed | result | t reached / t_end [s] "
              "| steps | energy gain [% E_ref] | density error / tolerance [%] | max "
              "compression [%] | max speed / u_ref | wall [s] | reason |",
              "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for o in outcomes:
        result = "pass" if o.passed else f"FAIL {o.failure}"
        if o.reason.startswith("refused"):
            result += " (refused)"
        if o.breakdown and o.breakdown != o.failure:
            result += f", then {o.breakdown}"
        dens = ("" if not math.isfinite(o.density_error) else
                f"{_pct(o.density_error)} / {_pct(o.tolerance)}")
        speed = "" if not math.isfinite(o.speed_ratio) else f"{o.speed_ratio:.2f}"
        lines.append(
            f"| {o.case} | {o.solver} | {o.backend} | {o.setting} | "
            f"{'yes' if o.claimed else 'no'} | {result} | {o.t_reached:.3g} / {o.t_end:.3g} | "
            f"{o.steps} | {_pct(o.energy_excess)} | {dens} | {_pct(o.compression)} | {speed} "
            f"| {o.wall_s:.1f} | {_cell(o.reason)} |")
    failed = [o for o in outcomes if o.claimed and not o.passed]
    lines += ["", "## Verdict", ""]
    if failed:
        lines.append(f"{len(failed)} claimed run(s) failed:")
        lines += [f"- {o.case} {o.solver}/{o.backend} {o.setting}: {_cell(o.reason, 300)}"
                  for o in failed]
    else:
        lines.append("Every claimed setting passed.")
    lines += ["", "Cases:", ""]
    lines += [f"- `{c.name}`: {c.title} (expected: {c.expect})" for c in CASES.values()]
    return "\n".join(lines) + "\n"


def run_stability(mode: str, solvers: list[str], backends: list[str],
                  cases: list[str] | None = None, on_rows: Callable | None = None,
                  log: Callable[[str], None] = print,
                  options: tuple = ()) -> tuple[list[Outcome], list[Sweep]]:
    """Every chosen case for every solver and backend (sweeps on the sweep cases), every
    run with the solver ``options`` ((name, value) pairs)."""
    outcomes: list[Outcome] = []
    sweeps: list[Sweep] = []
    for name in cases or list(CASES):
        case = CASES[name]
        for backend in backends:
            for solver in solvers:
                if case.sweep:
                    sw = run_sweep(case, solver, backend, mode, options=options)
                    sweeps.append(sw)
                    rows = sw.outcomes
                else:
                    o = run_case(case, Setting(solver, backend, options=options), mode)
                    o.last_safe = o.setting if o.passed else "none"
                    rows = [o]
                for o in rows:
                    then = (f"; then {o.breakdown_reason}" if o.breakdown
                            and o.breakdown_reason != o.reason else "")
                    log(f"{'ok  ' if o.passed else 'FAIL'} {o.case} {o.solver}/{o.backend} "
                        f"{o.setting} ({o.wall_s:.1f} s){': ' + o.reason if o.reason else ''}"
                        f"{then}")
                outcomes += rows
                if on_rows is not None:
                    on_rows(rows)
    return outcomes, sweeps


def solver_options(items: list[str], solvers: list[str]) -> tuple:
    """``--solver-option KEY=VALUE`` items as (name, value) pairs, the value read as JSON
    (a bare word as a string); every chosen solver must have the option and accept the
    value (ValueError otherwise)."""
    import json

    from ..solvers import SOLVERS

    pairs = []
    for item in items:
        key, sep, text = item.partition("=")
        if not sep or not key:
            raise ValueError(f"--solver-option takes KEY=VALUE (e.g. walls=adami), got "
                             f"{item!r}")
        try:
            value = json.loads(text)
        except json.JSONDecodeError:
            value = text
        lacking = [s for s in solvers if key not in SOLVERS[s].defaults]
        if lacking:
            raise ValueError(f"solver(s) {', '.join(lacking)} have no option {key!r}: choose "
                             f"the solvers that have it with --solver")
        pairs.append((key, value))
    # a bad value is refused here, before any run, not as a refused start in every row
    for name in solvers:
        SOLVERS[name].validate_options({**SOLVERS[name].defaults, **dict(pairs)})
    return tuple(pairs)


def run_stability_command(args) -> int:
    """``sphnumba validate --stability`` for parsed ``args`` (see ``command.py``)."""
    import numba
    import numpy

    from .. import __version__
    from ..backends import get_backend
    from ..solvers import SOLVERS

    if args.list:
        width = max(len(k) for k in CASES)
        for name, c in CASES.items():
            print(f"{name:<{width}}  {c.title} (expected: {c.expect})")
        return 0
    if not args.report:
        raise ValueError("give the report folder: sphnumba validate --stability --report DIR")
    unknown = [n for n in (args.case or []) if n not in CASES]
    if unknown:
        raise ValueError(f"unknown stability case(s) {', '.join(unknown)}; available: "
                         f"{', '.join(CASES)}")
    solvers = args.solver or list(SOLVERS)
    bad = [s for s in solvers if s not in SOLVERS]
    if bad:
        raise ValueError(f"unknown solver(s) {', '.join(bad)}; registered: {', '.join(SOLVERS)}")
    for b in args.backend:
        get_backend(b)
    options = solver_options(getattr(args, "solver_option", None) or [], solvers)
    writer = StabilityWriter(args.report, overwrite=args.overwrite)

    def log(msg: str) -> None:
        print(msg, file=sys.stderr, flush=True)

    t0 = time.perf_counter()
    log(f"validate --stability --{args.mode}: {len(args.case or CASES)} case(s) x "
        f"{len(solvers)} solver(s) x {len(args.backend)} backend(s) -> {args.report}")
    outcomes, sweeps = run_stability(args.mode, solvers, args.backend, args.case,
                                     on_rows=writer.add, log=log, options=options)
    meta = dict(mode=args.mode,
                date=datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
                host=platform.node(), cpus=os.cpu_count(), python=platform.python_version(),
                numpy=numpy.__version__, numba=numba.__version__, sphnumba=__version__,
                elapsed=f"{time.perf_counter() - t0:.0f} s")
    if options:
        meta["solver options"] = " ".join(f"{k}={v}" for k, v in options)
    path = writer.finish(outcomes, sweeps, meta)
    failed = [o for o in outcomes if o.claimed and not o.passed]
    for sw in sweeps:
        bad = sw.first_failure
        log(f"{sw.solver}/{sw.backend} on {sw.case}: last safe {sw.last_safe}, first failing "
            f"{bad.setting if bad else 'none'}; last stable {sw.last_stable}")
    log(f"stability {'PASSED' if not failed else 'FAILED'}: {len(outcomes)} runs, "
        f"{len(failed)} claimed run(s) failed; report {path}")
    return 0 if not failed else 1
