"""SPlisHSPlasH (``pysplishsplash``) as a peer of the validation suite: its 2D mode on the
Martin & Moyce column, one process per run (``splishsplash_dam_break_2d``)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np

from ...scene.cases import A_DAM, make_case
from ..cases.dam_break import end_time
from ..runner import RunRecord
from . import splishsplash_tools as tools
from .base import Peer, PeerCase, PeerError
from .measure import dam_break_from_frames

G = 9.81
FRAME = 0.005  # s between position samples, as for sphnumba's runs
TIMEOUT = 1800  # s, one run


def _package_root() -> str:
    return str(Path(__file__).resolve().parents[3])


def run_dam_break(method: str, resolution: float, threads: int, work: Path) -> RunRecord:
    """SPlisHSPlasH's ``method`` on the column at a / dx = ``resolution`` (a as ours),
    measured as the case measures sphnumba's runs."""
    n = round(resolution)
    if abs(resolution - n) > 1e-9 or n < 4:
        raise PeerError(f"the SPlisHSPlasH dam break needs a whole a/dx >= 4, got "
                        f"{resolution:g}")
    tf = end_time(A_DAM, G)
    dx = A_DAM / n
    extra = []
    if method == "wcsph":  # ours' equation of state and acoustic time-step bound
        c0 = make_case("dam-break-2d", dx=dx).speed_of_sound()
        extra = ["--stiffness", repr(1000.0 * c0**2 / 7), "--max-dt",
                 repr(0.25 * 1.3 * dx / c0)]
    cmd = [sys.executable, "-m", "sphnumba.validation.peers.splishsplash_dam_break_2d",
           "--method", method, "--a", repr(A_DAM), "--resolution", str(n), "--t-end",
           repr(tf), "--frame", repr(FRAME), "--work", str(work / "run"), *extra]
    env = tools.child_env(threads)
    env["PYTHONPATH"] = os.pathsep.join(x for x in (_package_root(),
                                                     env.get("PYTHONPATH", "")) if x)
    log = work / "splishsplash.log"
    with open(log, "w") as sink:
        try:
            done = subprocess.run(cmd, env=env, stdout=sink, stderr=subprocess.STDOUT,
                                  timeout=TIMEOUT)
            code = done.returncode
        except subprocess.TimeoutExpired:
            code = None
    text = log.read_text(errors="replace")
    if code != 0:
        how = (f"timed out after {TIMEOUT} s" if code is None else
               f"killed by signal {-code}" if code < 0 else f"exit status {code}")
        tail = " | ".join(text.strip().splitlines()[-3:])
        raise PeerError(f"SPlisHSPlasH {method} {how}: {tail}")
    timing = json.loads((work / "run" / "timing.json").read_text())
    summary = tools.parse_summary(text)
    with np.load(work / "run" / "frames.npz") as z:
        frames = [(float(t), np.vstack([x, y])) for t, x, y in zip(z["t"], z["x"], z["y"],
                                                                   strict=True)]
    metrics, series, geo = dam_break_from_frames(frames, dx, G)
    rec = RunRecord("dam-break-2d", method, "cpu", float(n), dx, code="splishsplash",
                    threads=threads)
    rec.metrics, rec.series = metrics, series
    rec.sim_time, rec.wall_time = float(timing["sim_time"]), float(timing["wall_s"])
    rec.n_fluid, rec.steps = int(timing["n_fluid"]), int(timing["steps"])
    rec.params = dict(
        command=" ".join(["-m", *cmd[2:]]), kernel="cubic spline 2D, support 4r = 2 dx",
        boundary="Akinci 2012 particles",
        n_boundary=int(summary["n_boundary"] or 0), iterations=summary["iterations"],
        frames=timing["frames"], run_s=timing["run_s"], column_width=geo["a"],
        column_height=geo["height"], n_squared=geo["n_squared"], escaped=geo["escaped"],
        simstep_s=(summary["simstep_sum_ms"] or 0.0) / 1e3)
    return rec


SETUP = """\
SPlisHSPlasH in its 2D mode (`sim2D`), with its WCSPH, PCISPH, IISPH and DFSPH (the
`solver` column): the column a = 0.5 m wide and 2a high as ours, at the same a/dx
(particle radius r = dx/2), in a closed box 6a x 3a (ours: open top, 3a high walls; the
water does not reach the top before the last tabulated point); its 2D cubic spline with
support 4r = 2 dx (ours: cubic spline, h = 1.3 dx, support 2.6 dx); walls: Akinci et al.
2012 boundary particles sampled on the box's edges (ours: Adami walls); rho0 = 1000, its
standard viscosity 0.01 (ours: artificial viscosity alpha = 0.02); its CFL with factor 1.
Its pressure solvers stop at 0.1 % density error after 2 to 100 iterations (DFSPH also
runs its divergence solver, 0.1 %), with steps up to 5 ms. Its WCSPH gets our equation of
state (stiffness rho0 c0^2 / 7, our c0 = 10 sqrt(2 g 2a), exponent 7) and our acoustic
bound dt <= 0.25 (1.3 dx) / c0, since its CFL ignores the speed of sound; in 2D it lets
particles through the floor all the same (as with its benchmark's stiffness 5e4: counted
below). Its fluid starts 2r = dx from its boundary particles (its rest distance to them;
closer, its pressure solvers blow the column apart in the first step); the case's geometry
is taken from the initial fluid particles (walls half a spacing outside them, as in our
scenes), so its effective back wall and floor sit r inside its box. Positions are read
from its position buffer about every 0.005 s of simulated time, in the run's own process;
the front and the column height are measured on them with the case's own functions.
Timing: the steps only, the first counted at the mean cost of the others (as ours),
without the time spent copying positions; the same thread count as ours (OpenMP)."""


def _case(method: str) -> PeerCase:
    def run(res: float, threads: int, work: Path) -> RunRecord:
        return run_dam_break(method, res, threads, work)

    return PeerCase("dam-break-2d", method, SETUP, run, length=A_DAM)


SPLISHSPLASH = Peer(
    name="splishsplash", title="SPlisHSPlasH", install=tools.INSTALL_HINT,
    unavailable=tools.unavailable, version=tools.version,
    cases={"dam-break-2d": tuple(_case(m) for m in ("wcsph", "pcisph", "iisph", "dfsph"))},
)
