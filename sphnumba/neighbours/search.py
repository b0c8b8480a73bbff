"""Neighbour-search orchestration over a backend (host code; kernels only compute).

``zsort``: counting sort of the particles by the Morton rank of their cell, every
field permuted, then each cell is the range ``start[r] .. start[r] + count[r]``.
``linked_list``: per-cell linked lists (head/next) over the dense grid, with the
particle data reordered into Z-order every ``reorder_every`` rebuilds (0: never, the
baseline that shows what the reordering buys).
``brute``: every particle against every particle (the reference).

With a skin, cells are ``support + skin`` wide and the structure is rebuilt only
every ``rebuild_every`` steps or as soon as particles may have moved ``skin / 2``
since the last rebuild (bounded by the sum of max |v| dt), so no neighbour is
ever missed: distances are always checked against the true support.
"""

from __future__ import annotations

import numpy as np

from ..state import ParticleSet
from .grid import STRATEGIES, Grid

TRAVERSAL = {"zsort": "ranges", "linked_list": "linked", "brute": "brute"}


def validate_strategy(strategy: str, skin: float, rebuild_every: int, reorder_every: int) -> None:
    """Raise ValueError on an invalid neighbour configuration."""
    if strategy not in STRATEGIES:
        raise ValueError(f"neighbours must be one of {', '.join(STRATEGIES)}, got {strategy!r}")
    if not (skin >= 0 and np.isfinite(skin)):
        raise ValueError(f"skin must be finite and >= 0 [m], got {skin!r}")
    if not isinstance(rebuild_every, int) or rebuild_every < 1:
        raise ValueError(f"rebuild_every must be an integer >= 1, got {rebuild_every!r}")
    if rebuild_every > 1 and skin == 0:
        raise ValueError(
            "rebuild_every > 1 needs skin > 0, otherwise neighbours that move into range "
            "between rebuilds are missed; pass e.g. skin=0.2*dx"
        )
    if not isinstance(reorder_every, int) or reorder_every < 0:
        raise ValueError(f"reorder_every must be an integer >= 0 (0: never reorder), "
                         f"got {reorder_every!r}")


class NeighbourSearch:
    """Keeps the fluid's cell structure current and the fluid in Z-order."""

    def __init__(self, backend, grid: Grid, strategy: str, fluid: ParticleSet, dtype,
                 skin: float = 0.0, rebuild_every: int = 1, reorder_every: int = 10):
        validate_strategy(strategy, skin, rebuild_every, reorder_every)
        be = self.be = backend
        self.grid = grid
        self.strategy = strategy
        self.kind = TRAVERSAL[strategy]
        self.fluid = fluid
        self.skin = skin
        self.rebuild_every = rebuild_every
        self.reorder_every = reorder_every
        nc = grid.ncells
        self.gf = be.asarray(grid.float_params(dtype))
        self.gi = be.asarray(grid.int_params())
        self.rank = be.asarray(grid.rank)
        self.counts = be.asarray(np.zeros(nc, np.int32))
        self.start = be.asarray(np.zeros(nc, np.int32))
        if self.kind == "linked":
            self.head = be.asarray(np.full(nc, -1, np.int32))
        self.resize(fluid.capacity)
        if self.kind == "brute":
            self._all = (be.asarray(np.zeros(1, np.int32)),
                         be.asarray(np.array([fluid.n], np.int32)))
        self.displacement = np.inf  # bound on motion since the last rebuild [m]
        self.since_rebuild = 0
        self.rebuilds = 0
        self.phase_timer = None

    def _mark(self, phase: str) -> None:
        if self.phase_timer is not None:
            self.phase_timer(phase)

    @property
    def cell_args(self) -> tuple:
        """(ca, cb) for the traversal of the fluid (see ``sphnumba.loops.traversal``)."""
        if self.kind == "ranges":
            return self.start, self.counts
        if self.kind == "linked":
            return self.head, self.nxt
        return self._all

    #: per-particle arrays (allocated at the fluid's capacity)
    PARTICLE_ARRAYS = ("cell", "local", "order", "nxt")

    def resize(self, capacity: int) -> None:
        """(Re)allocate the per-particle arrays for ``capacity`` particles (zeros; their
        content is rebuilt at the next rebuild, which a change of count forces)."""
        for name in ("cell", "local", "order"):
            setattr(self, name, self.be.asarray(np.zeros(capacity, np.int32)))
        if self.kind == "linked":
            self.nxt = self.be.asarray(np.full(capacity, -1, np.int32))

    def count_changed(self) -> None:
        """The fluid gained particles: the next ``update`` rebuilds (and the brute-force
        traversal counts them; one small host-to-device copy, between steps)."""
        self.displacement = np.inf
        if self.kind == "brute":
            self.be.copy_into(self._all[1], np.array([self.fluid.n], np.int32))

    def moved(self, distance: float) -> None:
        """Record that no particle moved more than ``distance`` [m] in the last step."""
        self.displacement += distance
        self.since_rebuild += 1

    def due(self) -> bool:
        """Whether the structure must be rebuilt before the next evaluation."""
        return self.since_rebuild >= self.rebuild_every or self.displacement > 0.5 * self.skin

    def update(self, force: bool = False) -> bool:
        """Rebuild if due (or forced); returns whether it rebuilt."""
        if not (force or self.due()):
            return False
        self.rebuild()
        return True

    def _bin(self) -> None:
        be, f = self.be, self.fluid
        be.fill(self.counts, 0)
        be.bin_particles(f.n, f["pos"], self.gf, self.gi, self.rank, self.cell, self.local,
                         self.counts)
        self._mark("keys")

    def sort(self) -> None:
        """Counting sort of the fluid into Morton order of cells; every field permuted.
        Leaves ``start``/``counts`` describing the sorted order."""
        be, f = self.be, self.fluid
        self._bin()
        be.exclusive_scan(self.counts, self.start)
        be.scatter_order(f.n, self.cell, self.local, self.start, self.order)
        self._mark("sort")
        f.permute(self.order)
        self._mark("reorder")

    def _reorder_due(self) -> bool:
        return self.reorder_every > 0 and self.rebuilds % self.reorder_every == 0

    def rebuild(self) -> None:
        """Rebuild now (sort, or relink; reorder into Z-order when due)."""
        be, f = self.be, self.fluid
        if self.kind == "ranges":
            self.sort()
        elif self.kind == "linked":
            if self._reorder_due():
                self.sort()
            self._bin()  # cells of the particles in their current order
            be.fill(self.head, -1)
            be.build_linked_list(f.n, self.cell, self.head, self.nxt)
            self._mark("link")
        elif self._reorder_due():
            self.sort()
        self.displacement = 0.0
        self.since_rebuild = 0
        self.rebuilds += 1

    #: arrays that hold the structure of the last rebuild (restored by a restart, because
    #: with a skin the structure was built from older positions than the current ones)
    STATE_ARRAYS = ("counts", "start", "cell", "local", "order", "head", "nxt")

    def state_dict(self) -> dict:
        """Everything that depends on the run's history: the rebuild counters, the motion
        bound since the last rebuild [m] and the cell structure of that rebuild (host)."""
        d = {"strategy": self.strategy, "displacement": float(self.displacement),
             "since_rebuild": self.since_rebuild, "rebuilds": self.rebuilds}
        for name in self.STATE_ARRAYS:
            if hasattr(self, name):
                a = self.be.to_host(getattr(self, name))
                d[name] = a[: self.fluid.n].copy() if name in self.PARTICLE_ARRAYS else a
        return d

    def load_state_dict(self, d: dict) -> None:
        """Restore what ``state_dict`` returned (in place: the arrays keep their identity)."""
        if d["strategy"] != self.strategy:
            raise ValueError(f"neighbour state of strategy {d['strategy']!r} cannot be loaded "
                             f"into a {self.strategy!r} search")
        for name in self.STATE_ARRAYS:
            if hasattr(self, name):
                a, v = getattr(self, name), np.asarray(d[name])
                if name in self.PARTICLE_ARRAYS and v.shape != tuple(a.shape):
                    self.be.write_slice(a, 0, v)
                else:
                    self.be.copy_into(a, v)
        if self.kind == "brute":
            self.be.copy_into(self._all[1], np.array([self.fluid.n], np.int32))
        self.displacement = float(d["displacement"])
        self.since_rebuild = int(d["since_rebuild"])
        self.rebuilds = int(d["rebuilds"])

    def nbytes(self) -> int:
        """Bytes of neighbour-search arrays on the backend."""
        arrs = [self.gf, self.gi, self.rank, self.counts, self.start, self.cell, self.local,
                self.order]  # per-particle ones at the fluid's capacity
        if self.kind == "linked":
            arrs += [self.head, self.nxt]
        return sum(int(np.prod(a.shape)) * np.dtype(a.dtype).itemsize for a in arrs)


def static_cell_ranges(grid: Grid, pos: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Sort static particles (host, shape (dim, n)) by cell rank once.

    Returns (order, start, count): ``pos[:, order]`` is sorted and cell rank r holds
    ``start[r] .. start[r] + count[r]``.
    """
    rank = grid.rank[grid.cell_of(pos)] if pos.shape[1] else np.zeros(0, np.int64)
    order = np.argsort(rank, kind="stable").astype(np.int32)
    count = np.bincount(rank, minlength=grid.ncells).astype(np.int32)
    start = np.zeros(grid.ncells, np.int32)
    np.cumsum(count[:-1], out=start[1:])
    return order, start, count
