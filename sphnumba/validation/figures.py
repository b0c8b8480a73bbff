"""Report figures (matplotlib, object-oriented API: no pyplot state, no display)."""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np

from .case import Case
from .convergence import fit_order
from .runner import SuiteResult

_REF_MARKERS = ("o", "s", "^", "v", "D", "x")
_SOLVER_MARKERS = ("o", "s", "^", "D", "v", "P", "X")
_PEER_COLOURS = ("tab:red", "tab:orange", "tab:brown", "tab:pink", "tab:gray", "tab:olive",
                 "tab:cyan", "tab:blue")
_PEER_MARKERS = ("*", "X", "P", "h")


def _peer_style(code: str, solver: str, keys: list[tuple[str, str]]) -> tuple[str, str]:
    """Colour of a peer's (code, solver) series, one each, and its code's marker."""
    codes = list(dict.fromkeys(c for c, _s in keys))
    k = keys.index((code, solver))
    return (_PEER_COLOURS[k % len(_PEER_COLOURS)],
            _PEER_MARKERS[codes.index(code) % len(_PEER_MARKERS)])


def _figure(width: float = 6.4, height: float = 4.2):
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, height), layout="constrained")
    return fig, fig.add_subplot()


def _name(case: Case, what: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "-", f"{case.name}_{what}") + ".png"


def draw_case_figures(result: SuiteResult, case: Case, out: Path) -> list[tuple[str, str]]:
    """Draw the case's series plots, its convergence and its speed-against-error plot
    into ``out``; returns (file name, caption) pairs."""
    runs = sorted((r for r in result.runs if r.case == case.name and r.error is None),
                  key=lambda r: (r.solver, r.backend, r.resolution))
    made = []
    for plot in case.plots:
        fig, ax = _figure()
        cmap = _colours(len(runs))
        xs = []
        for k, r in enumerate(runs):
            s = r.series.get(plot.key)
            if not s:
                continue
            xs.extend(s["x"])
            style = dict(ls="none", marker=".", ms=4) if plot.markers_only else dict(lw=1.0)
            ax.plot(s["x"], s["y"], color=cmap[k],
                    label=f"{r.solver}/{r.backend} {case.length_name}/dx={r.resolution:g}",
                    **style)
        peers = sorted((r for r in result.peer_runs if r.case == case.name and r.error is None),
                       key=lambda r: (r.code, r.solver, r.resolution))
        pkeys = list(dict.fromkeys((r.code, r.solver) for r in peers))
        for r in peers:
            s = r.series.get(plot.key)
            if not s:
                continue
            colour, _m = _peer_style(r.code, r.solver, pkeys)
            style = dict(ls="none", marker="x", ms=4) if plot.markers_only else dict(
                lw=1.0, ls="--")
            ax.plot(s["x"], s["y"], color=colour, alpha=0.4 + 0.6 * r.resolution
                    / max(p.resolution for p in peers),
                    label=f"{r.code} {r.solver} {case.length_name}/dx={r.resolution:g}",
                    **style)
        for k, ref in enumerate(plot.references()):
            ax.plot(ref.x, ref.y, color="black", ls="-" if ref.line else "none",
                    marker=None if ref.line else _REF_MARKERS[k % len(_REF_MARKERS)],
                    ms=4, mfc="none", lw=1.0, label=ref.label)
        if xs:  # the references may reach further than the runs
            lo, hi = float(np.min(xs)), float(np.max(xs))
            ax.set_xlim(lo - 0.03 * (hi - lo), hi + 0.03 * (hi - lo))
        if plot.ylim is not None:
            ax.set_ylim(*plot.ylim)
        ax.set(title=plot.title, xlabel=plot.xlabel, ylabel=plot.ylabel)
        ax.legend(fontsize=7)
        name = _name(case, plot.key)
        fig.savefig(out / name, dpi=110)
        made.append((name, f"{case.name}: {plot.title}"))
    if runs:
        made.append(_convergence(result, case, out))
        made.append(_speed(result, case, out))
    return made


def _colours(n: int) -> list:
    from matplotlib import colormaps

    cm = colormaps["viridis"]
    return [cm(x) for x in np.linspace(0.0, 0.85, max(n, 1))]


def _convergence(result: SuiteResult, case: Case, out: Path) -> tuple[str, str]:
    fig, ax = _figure()
    groups = result.series_groups()
    errors = [m for m in case.metrics if m.error]
    cm = _colours(len(errors))
    styles = ("-", "--", ":", "-.")
    for g, ((cname, solver, backend), runs) in enumerate(sorted(groups.items())):
        if cname != case.name:
            continue
        ok = [r for r in runs if r.error is None]
        dx = np.array([r.dx for r in ok])
        for k, m in enumerate(errors):
            e = np.abs([r.metrics.get(m.key, math.nan) for r in ok])
            good = np.isfinite(e) & (e > 0)
            if not good.any():
                continue
            fit = fit_order(dx, e)
            order = "" if math.isnan(fit.order) else f", p = {fit.order:.2f}"
            ax.loglog(dx[good], e[good], marker="o", ms=4, color=cm[k],
                      ls=styles[g % len(styles)], label=f"{m.key} {solver}/{backend}{order}")
    ax.set(title=f"{case.name}: error against spacing", xlabel="dx [m]", ylabel="|error|")
    ax.legend(fontsize=6)
    name = _name(case, "convergence")
    fig.savefig(out / name, dpi=110)
    return name, f"{case.name}: error against dx, observed orders p"


def _speed(result: SuiteResult, case: Case, out: Path) -> tuple[str, str]:
    fig, ax = _figure()
    rows = [r for r in result.speed_table() if r["case"] == case.name]
    ours = [r for r in rows if r["code"] == "sphnumba"]
    keys = sorted({(r["solver"], r["backend"]) for r in ours})
    cm = _colours(len(keys))
    for k, (solver, backend) in enumerate(keys):
        sel = sorted((r for r in ours if (r["solver"], r["backend"]) == (solver, backend)),
                     key=lambda r: r["resolution"])
        x = np.array([r["wall_per_sim_second"] for r in sel])
        y = np.array([r["error"] for r in sel])
        good = np.isfinite(x) & np.isfinite(y) & (x > 0) & (y > 0)
        if not good.any():
            continue
        threads = sel[0]["threads"]
        ax.loglog(x[good], y[good], marker=_SOLVER_MARKERS[k % len(_SOLVER_MARKERS)],
                  color=cm[k], label=f"sphnumba {solver}/{backend}"
                  + (f", {threads} thread(s)" if threads else ""))
        for r, xi, yi, g in zip(sel, x, y, good, strict=True):
            if g:
                ax.annotate(f"{r['resolution']:g}", (xi, yi), fontsize=6,
                            textcoords="offset points", xytext=(3, 3))
    peers = [r for r in rows if r["code"] != "sphnumba"]
    pkeys = sorted({(r["code"], r["solver"]) for r in peers})
    for pkey in sorted({(r["code"], r["solver"], r["threads"]) for r in peers}):
        sel = sorted((r for r in peers if (r["code"], r["solver"], r["threads"]) == pkey),
                     key=lambda r: r["resolution"])
        x = np.array([r["wall_per_sim_second"] for r in sel])
        y = np.array([r["error"] for r in sel])
        good = np.isfinite(x) & np.isfinite(y) & (x > 0) & (y > 0)
        if not good.any():
            continue
        colour, marker = _peer_style(pkey[0], pkey[1], pkeys)
        ax.loglog(x[good], y[good], marker=marker, ms=8, color=colour, ls="--",
                  label=f"{pkey[0]} {pkey[1]}/cpu, {pkey[2]} thread(s)")
        for r, xi, yi, g in zip(sel, x, y, good, strict=True):
            if g:
                ax.annotate(f"{r['resolution']:g}", (xi, yi), fontsize=6, color=colour,
                            textcoords="offset points", xytext=(3, -8))
    ax.set(title=f"{case.name}: speed against error (labels: {case.length_name}/dx)",
           xlabel="wall-clock seconds per simulated second", ylabel=f"|{case.primary}|")
    ax.legend(fontsize=7)
    name = _name(case, "speed_error")
    fig.savefig(out / name, dpi=110)
    return name, f"{case.name}: wall time per simulated second against |{case.primary}|"
