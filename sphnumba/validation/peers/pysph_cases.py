"""PySPH as a peer of the validation suite: which cases it runs and how."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ...scene.cases import A_DAM
from ..cases.dam_break import end_time
from ..runner import RunRecord
from . import pysph_tools as pysph
from .base import Peer, PeerCase, PeerError
from .measure import dam_break_from_frames

SCRIPT = Path(__file__).with_name("pysph_dam_break_2d.py")
G = 9.81
A_PEER = A_DAM  # the column width [m] set by pysph_dam_break_2d.py, as ours
# the example's hdx and c0 = 10 sqrt(2 g 2a), for its time step estimate
HDX, C0 = 1.3, 10.0 * math.sqrt(2 * 9.81 * 2 * A_PEER)
FRAME = 0.005  # s between particle files, about (ours are sampled every 0.005 s)


def _unavailable() -> str | None:
    try:
        exe = pysph.find_pysph()
    except PeerError as e:
        return str(e)
    if exe is None:
        return f"no `pysph` on PATH and {pysph.ENV_VAR} not set; {pysph.INSTALL_HINT}"
    return None


def _version() -> str | None:
    exe = pysph.find_pysph()
    return pysph.pysph_version(exe) if exe else None


def dam_break_command(python: list[str], resolution: float, threads: int,
                      out_dir: Path) -> tuple[list[str], float, float]:
    """The command that runs PySPH's dam break at a / dx = ``resolution`` into
    ``out_dir``; returns (command, dx [m], end time [s])."""
    n = round(resolution)
    if abs(resolution - n) > 1e-9 or n < 4:
        raise PeerError(f"PySPH's dam break needs a whole a/dx >= 4, got {resolution:g}")
    dx = A_PEER / n
    tf = end_time(A_PEER, G)
    dt0 = 0.125 * HDX * dx / C0  # the example's initial time step
    pfreq = max(1, int(FRAME / dt0))
    cmd = [*python, str(SCRIPT), "--dx", repr(dx), "--tf", repr(tf), "-d", str(out_dir),
           "--loglevel", "debug", "--pfreq", str(pfreq)]
    if threads > 1:
        cmd.append("--openmp")
    return cmd, dx, tf


def run_dam_break(resolution: float, threads: int, work: Path) -> RunRecord:
    """PySPH's dam break at a / dx = ``resolution``, measured as the case measures
    sphnumba's runs."""
    exe = pysph.find_pysph()
    if exe is None:
        raise PeerError(_unavailable() or "PySPH not found")
    out_dir = work / "out"
    python = pysph.pysph_python(exe)
    cmd, dx, tf = dam_break_command(python, resolution, threads, out_dir)
    with open(work / "stdout.txt", "w") as sink:
        process_s, cpu_s, code = pysph.run_pysph(cmd, threads, stdout=sink)
    if code != 0:
        reached = None
        try:
            reached = pysph.last_logged_time(out_dir)
        except PeerError:
            pass
        where = f" at t = {reached:.4g} s of {tf:.4g} s" if reached is not None else ""
        tail = (work / "stdout.txt").read_text(errors="replace").strip().splitlines()[-3:]
        raise PeerError(f"PySPH {pysph.exit_text(code)}{where}: {' | '.join(tail)}")
    info = pysph.analyse(out_dir)
    frames = [(t, np.vstack([f["x"], f["y"]]))
              for t, f in pysph.read_frames(out_dir, "fluid", ("x", "y"))]
    metrics, series, geo = dam_break_from_frames(frames, dx, G)
    rec = RunRecord("dam-break-2d", "wcsph", "cpu", float(resolution), dx, code="pysph",
                    threads=threads)
    rec.metrics, rec.series = metrics, series
    rec.sim_time, rec.wall_time = float(info["sim_time"]), float(info["wall_s"])
    rec.n_fluid, rec.steps = int(info["n_fluid"]), int(info["steps"])
    rec.params = dict(
        kernel=info["kernel"], integrator=info["integrator"], hdx=HDX, c0=C0,
        n_solid=info["n_solid"], frames=len(frames), column_width=geo["a"],
        column_height=geo["height"], n_squared=geo["n_squared"], escaped=geo["escaped"],
        run_s=info["run_s"],
        wall_log_s=info["wall_log_s"], setup_s=info["setup_s"], process_s=process_s,
        process_cpu_s=cpu_s, compiled=info["compiled"],
        command=" ".join([SCRIPT.name, *cmd[len(python) + 1:]]))
    return rec


DAM_BREAK_SETUP = """\
PySPH's `dam_break_2d` example with its default scheme: WCSPH, Wendland quintic kernel, h
= 1.3 dx (support 2.6 dx; ours: cubic spline, h = 1.3 dx, support 2.6 dx), density by
continuity, Tait equation gamma = 7 with c0 = 10 sqrt(2 g 2a) (ours: the same), Monaghan
artificial viscosity alpha = 0.1 (ours: 0.02), XSPH, smoothing length updated from the
density (Ferrari), PEC integrator with an adaptive time step; walls: 4 layers of dynamic
boundary particles (density by continuity from the fluid, Tait pressure with the
Hughes-Graham correction), with the artificial viscosity acting against them as against
fluid (ours: Adami walls). Run through `sphnumba/validation/peers/pysph_dam_break_2d.py`,
which sets the example to our case and changes nothing else: (1) the particle mass and
smoothing length follow `--dx` (the example keeps those of its default dx = 0.03 whatever
`--dx` says), (2) the column is ours, a = 0.5 m wide, a/dx by 2a/dx particles, so n^2 = 2
exactly (the example's 1 m x 2 m block has one more row and column: n^2 = 1.97 at dx =
0.03), with the example's c0 formula for it, (3) the tank is ours, 6a long and 3a high
(the example's 4 m tank ends before the last two tabulated front points); its walls are
closed at the top (ours: open). Same a/dx, same end time (T = 3.4). PySPH writes particle
files about every 0.005 s (`--pfreq`); the front and the column height are measured on
them with the case's own functions, walls and floor half a spacing outside the first
particles as in our scenes. Timing: the steps only (PySPH's `Run took` minus its
profiler's initial force evaluation and output dumps), on the same number of OpenMP
threads as sphnumba's Numba threads."""

PYSPH = Peer(
    name="pysph",
    title="PySPH",
    install=pysph.INSTALL_HINT,
    unavailable=_unavailable,
    version=_version,
    cases={"dam-break-2d": (PeerCase("dam-break-2d", "wcsph", DAM_BREAK_SETUP, run_dam_break,
                                     length=A_PEER),)},
    not_run={"hydrostatic-2d": (
        "its hydrostatic_tank example is another set-up (a 2 m x 0.9 m tank, g = 1 m/s^2 "
        "ramped in over 1 s, fixed 100 x 45 particles, no option to change them), and the "
        "case's primary metric reads our wall probe, which has no counterpart in its "
        "output")},
)
