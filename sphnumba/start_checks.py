"""Refusals of degenerate starts, before the first step.

Two starts cannot be simulated, whatever the solver or the time step, and are refused
with a message saying what is wrong:

- coincident fluid particles (``check_coincident``): two particles at one point feel no
  force from each other (grad W vanishes at r = 0), gather over the same neighbours in the
  same order and so move as one forever; they come from overlapping fluid blocks or a
  repeated particle array. Pairs within ``COINCIDENT * dx`` / 2 of each other on every
  axis are always found, pairs ``COINCIDENT * dx`` or more apart on some axis never.
- an over-dense start (``check_start_density``): somewhere the SPH density summation
  exceeds ``START_DENSITY_LIMIT`` rho0, as when many particles are packed into one cell.
  The speed of sound is chosen for density variations of about 1 %; 25 % is two and a
  half times the water-hammer compression u/c0 = 10 % of the hardest impact the scene is
  built for, and its Tait pressure (3.8 B) throws the particles apart in the first
  steps. Every built-in case and example starts below 1.04 rho0 (the dam breaks and
  tanks below 1.005, the thesis scenes 1.002-1.036).
"""

from __future__ import annotations

import itertools

import numpy as np

#: cell side, in units of dx, of the coincidence test
COINCIDENT = 0.01
#: largest start density summation accepted, in units of rho0
START_DENSITY_LIMIT = 1.25


def _fmt(v) -> str:
    return "(" + ", ".join(f"{float(x):.6g}" for x in v) + ")"


def coincident_groups(pos: np.ndarray, eps: float) -> tuple[np.ndarray, tuple[int, int] | None]:
    """Particles sharing a cell of side ``eps`` [m] on any of the 2^d grids shifted by
    eps/2 along each axis combination, for positions ``pos`` (dim, n) [m].

    Returns (mask of the particles in such a cell, (i, j) one pair of them or None).
    Two particles closer than eps/2 on every axis share a cell of one of the grids; two
    eps or more apart on some axis share none.
    """
    dim, n = pos.shape
    flagged = np.zeros(n, dtype=bool)
    if n < 2:
        return flagged, None
    q = pos / eps
    q -= np.floor(q.min(axis=1))[:, None] - 1.0
    first = None
    for shift in itertools.product((0.0, 0.5), repeat=dim):
        cells = np.floor(q + np.asarray(shift)[:, None]).astype(np.int64)
        span = cells.max(axis=1) + 1
        if float(np.prod(span.astype(np.float64))) < 2.0**62:
            key = cells[0].copy()
            stride = np.int64(1)
            for a in range(1, dim):
                stride *= span[a - 1]
                key += cells[a] * stride
            order = np.argsort(key, kind="stable")
            sk = key[order]
            same = np.flatnonzero(sk[1:] == sk[:-1])
        else:  # a sparse scene too wide for one integer key: sort on the columns
            order = np.lexsort(cells[::-1])
            sc = cells[:, order]
            same = np.flatnonzero(np.all(sc[:, 1:] == sc[:, :-1], axis=0))
        if same.size:
            flagged[order[same]] = True
            flagged[order[same + 1]] = True
            if first is None:
                i, j = sorted((int(order[same[0]]), int(order[same[0] + 1])))
                first = (i, j)
    return flagged, first


def check_coincident(pos: np.ndarray, dx: float) -> None:
    """Raise ValueError if fluid particles (positions ``pos`` (dim, n) [m], index = id)
    coincide: within COINCIDENT * dx / 2 of each other on every axis (see the module
    docstring)."""
    flagged, pair = coincident_groups(np.asarray(pos, dtype=np.float64), COINCIDENT * dx)
    if pair is None:
        return
    i, j = pair
    raise ValueError(
        f"{int(flagged.sum())} fluid particles start on top of another one (closer than "
        f"{COINCIDENT / 2:g} dx = {COINCIDENT / 2 * dx:.3g} m; first: ids {i} and {j} at "
        f"{_fmt(pos[:, i])}). Coincident SPH particles exert no force on each other and "
        "never separate: remove the duplicates (overlapping fluid blocks, or a particle "
        "array given twice?)")


def check_start_density(sim, limit: float = START_DENSITY_LIMIT) -> None:
    """Raise ValueError if the SPH density summation of ``sim``'s start exceeds ``limit``
    rho0 anywhere (one density pass of its solver; call after the neighbour search is
    built and before the first step)."""
    f = sim.fluid
    if f.n == 0 or getattr(sim.solver, "density", None) is None:
        return  # nothing to check, or a solver without the shared density pass
    sim.solver.density_pass()
    rho = f.host("rho_sum" if sim.shepard else "rho")
    rho0 = sim.scene.fluid.rho0
    over = rho > limit * rho0
    if not over.any():
        return
    k = int(np.argmax(rho))
    ids = f.host("id")
    pos = f.host("pos")
    raise ValueError(
        f"the start is over-dense: {int(over.sum())} fluid particles have an SPH density "
        f"above {limit:g} rho0 (largest {rho[k] / rho0:.3g} rho0, particle id {int(ids[k])} "
        f"at {_fmt(pos[:, k])}), where the solvers expect about rho0. Fluid particles must "
        f"start about dx = {sim.scene.dx:g} m apart, each of mass about rho0 dx^d: look for "
        "particles packed closer than dx (many in one cell), overlapping fluid blocks, "
        "masses above rho0 dx^d, fluid inside walls, or a Scene.dx other than the spacing "
        "the particles were laid out with")
