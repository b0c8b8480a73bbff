"""ParticleSet: registered fields follow every permutation; ids stay attached."""

import numpy as np
import pytest

from sphnumba import cpu
from sphnumba.state import ParticleSet


def test_permute_reorders_every_registered_field(rng):
    n, dim = 50, 3
    ps = ParticleSet("fluid", cpu, n, dim)
    pos = rng.normal(size=(dim, n))
    rho = rng.normal(size=n)
    ps.register("pos", pos, vector=True, dtype=np.float64)
    ps.register("rho", rho, dtype=np.float64)
    ps.register("extra", rho * 2, dtype=np.float32)
    ps.register("id", np.arange(n, dtype=np.int32), dtype=np.int32)
    ps.register("scratch", np.full(n, 7.0), dtype=np.float64, permuted=False)
    order = rng.permutation(n).astype(np.int32)
    ps.permute(order)
    np.testing.assert_array_equal(ps.host("pos"), pos[:, order])
    np.testing.assert_array_equal(ps.host("rho"), rho[order])
    np.testing.assert_array_equal(ps.host("extra"), (rho * 2).astype(np.float32)[order])
    np.testing.assert_array_equal(ps.host("id"), order)
    np.testing.assert_array_equal(ps.host("scratch"), 7.0)
    # a second permutation composes, and the inverse restores the original
    inv = np.argsort(ps.host("id")).astype(np.int32)
    ps.permute(inv)
    np.testing.assert_array_equal(ps.host("pos"), pos)
    np.testing.assert_array_equal(ps.host("id"), np.arange(n))


def test_register_checks_shape_and_duplicates():
    ps = ParticleSet("fluid", cpu, 4, 2)
    ps.register("pos", np.zeros((2, 4)), vector=True, dtype=np.float64)
    with pytest.raises(ValueError, match="shape"):
        ps.register("vel", np.zeros((3, 4)), vector=True, dtype=np.float64)
    with pytest.raises(KeyError, match="already registered"):
        ps.register("pos", np.zeros((2, 4)), vector=True, dtype=np.float64)


def test_sort_is_a_bijection_and_z_ordered(rng):
    from sphnumba.neighbours.grid import Grid
    from sphnumba.neighbours.search import NeighbourSearch

    n = 400
    ps = ParticleSet("fluid", cpu, n, 2)
    ps.register("pos", rng.uniform(0, 1, (2, n)), vector=True, dtype=np.float64)
    ps.register("id", np.arange(n, dtype=np.int32), dtype=np.int32)
    grid = Grid(2, (0.0, 0.0), (1.0, 1.0), 0.1)
    ns = NeighbourSearch(cpu, grid, "zsort", ps, np.float64)
    ns.sort()
    ids = ps.host("id")
    assert sorted(ids.tolist()) == list(range(n))
    ranks = grid.rank[grid.cell_of(ps.host("pos"))]
    assert np.all(np.diff(ranks) >= 0)
    start, count = ns.start, ns.counts
    for r in np.unique(ranks):
        assert np.all(ranks[start[r]:start[r] + count[r]] == r)
