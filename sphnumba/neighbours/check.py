"""Neighbour sets of a point cloud under any strategy and backend (for tests and checks)."""

from __future__ import annotations

import numpy as np

from ..backends import get_backend
from ..loops.diagnostics import make_neighbour_stats_body
from ..state import ParticleSet
from .grid import Grid
from .search import NeighbourSearch


def neighbour_stats(pos: np.ndarray, support: float, strategy: str = "zsort",
                    backend: str = "cpu", dtype=np.float64, lo=None, hi=None,
                    cell: float | None = None, periodic: tuple[int, ...] = ()
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per point (in input order): neighbour count and id checksums (see diagnostics).

    pos: (dim, n) [m]; support: interaction radius [m]; cell: grid cell size
    (default ``support``; larger emulates a skin); periodic: axes (0 = x) along which
    [lo, hi) is a period (give lo and hi; distances by minimum image).
    """
    be = get_backend(backend)
    dim, n = pos.shape
    if periodic and (lo is None or hi is None):
        raise ValueError("periodic neighbour stats need lo and hi: the box is the period")
    lo = np.min(pos, axis=1) - support if lo is None else np.asarray(lo, float)
    hi = np.max(pos, axis=1) + support if hi is None else np.asarray(hi, float)
    grid = Grid(dim, tuple(lo), tuple(hi), cell or support, periodic=tuple(periodic))
    ps = ParticleSet("points", be, n, dim)
    ps.register("pos", pos, vector=True, dtype=dtype)
    ps.register("id", np.arange(n, dtype=np.int32), dtype=np.int32)
    for name in ("count",):
        ps.register(name, dtype=np.int32, permuted=False)
    ps.register("s1", dtype=np.int64, permuted=False)
    ps.register("s2", dtype=np.int64, permuted=False)
    ns = NeighbourSearch(be, grid, strategy, ps, dtype)
    ns.update(force=True)
    kw = {"periodic": grid.periodic} if grid.periodic else {}
    body = be.compile_body(make_neighbour_stats_body(dim, np.dtype(dtype).type, ns.kind, **kw))
    ca, cb = ns.cell_args
    body(n, np.dtype(dtype).type(support * support), ps["pos"], ps["id"], ps["count"], ps["s1"],
         ps["s2"], ns.gf, ns.gi, ns.rank, ca, cb)
    ids = ps.host("id")
    out = [np.empty(n, np.int64) for _ in range(3)]
    for o, name in zip(out, ("count", "s1", "s2"), strict=True):
        o[ids] = ps.host(name)
    return out[0], out[1], out[2]
