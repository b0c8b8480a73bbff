"""Every neighbour strategy finds exactly the brute-force neighbour sets."""

import numpy as np
import pytest

from sphnumba.neighbours.check import neighbour_stats
from sphnumba.neighbours.grid import Grid
from sphnumba.neighbours.morton import morton_encode, morton_rank_table

STRATS = ["zsort", "linked_list"]


def _reference(pos, support):
    d2 = np.sum((pos[:, :, None] - pos[:, None, :]) ** 2, axis=0)
    near = d2 < support * support
    ids = np.arange(pos.shape[1]) + 1
    return near.sum(1), near @ ids, near @ (ids * ids)


def _assert_same(pos, support, **kw):
    ref = _reference(pos, support)
    for strat in STRATS + ["brute"]:
        got = neighbour_stats(pos, support, strat, **kw)
        for a, b in zip(got, ref, strict=True):
            np.testing.assert_array_equal(a, b, err_msg=strat)


@pytest.mark.parametrize("dim", [2, 3])
def test_random_points(dim, rng):
    pos = rng.uniform(0, 1, size=(dim, 600 if dim == 2 else 1500))
    _assert_same(pos, 0.11)


@pytest.mark.parametrize("dim", [2, 3])
def test_points_on_cell_faces_and_corners(dim):
    # a lattice whose spacing equals the cell size: every point sits on a cell face,
    # and pairs at exactly the support distance must be excluded (strict <)
    s = 0.1
    axes = [np.arange(0, 0.6 + 1e-9, s / 2)] * dim
    g = np.meshgrid(*axes, indexing="ij")
    pos = np.stack([x.ravel() for x in g])
    _assert_same(pos, s, lo=np.zeros(dim), hi=np.full(dim, 0.6 + s))


def test_all_points_in_one_cell_and_empty_cells(rng):
    pos = np.concatenate([rng.uniform(0.40, 0.45, size=(3, 200)),
                          rng.uniform(0.90, 0.95, size=(3, 5))], axis=1)
    _assert_same(pos, 0.1, lo=np.zeros(3), hi=np.ones(3))


def test_coincident_points(rng):
    base = rng.uniform(0, 1, size=(2, 100))
    pos = np.concatenate([base, base], axis=1)
    _assert_same(pos, 0.15)


def test_larger_cells_emulating_a_skin(rng):
    pos = rng.uniform(0, 1, size=(3, 1200))
    ref = _reference(pos, 0.1)
    got = neighbour_stats(pos, 0.1, "zsort", cell=0.13)
    for a, b in zip(got, ref, strict=True):
        np.testing.assert_array_equal(a, b)


def test_float32_positions(rng):
    pos = rng.uniform(0, 1, size=(3, 800)).astype(np.float32).astype(np.float64)
    ref = _reference(pos.astype(np.float32).astype(np.float64), 0.12)
    got = neighbour_stats(pos, 0.12, "zsort", dtype=np.float32)
    # float32 distances may flip a pair within rounding of the support radius; allow none here
    # since the points are random (a flip needs |r - support| < 1e-7)
    np.testing.assert_array_equal(got[0], ref[0])


def test_morton_rank_is_a_permutation_in_z_order():
    dims = (5, 3, 4)
    rank = morton_rank_table(dims)
    assert sorted(rank.tolist()) == list(range(60))
    cx, cy, cz = np.meshgrid(*[np.arange(n) for n in dims], indexing="ij")
    lin = (cx + 5 * (cy + 3 * cz)).ravel()
    codes = morton_encode(cx.ravel(), cy.ravel(), cz.ravel())
    order = np.argsort(codes)
    np.testing.assert_array_equal(rank[lin[order]], np.arange(60))


def test_morton_interleaves_bits():
    assert morton_encode(np.array([1]), np.array([0]), np.array([0]))[0] == 1
    assert morton_encode(np.array([0]), np.array([1]), np.array([0]))[0] == 2
    assert morton_encode(np.array([0]), np.array([0]), np.array([1]))[0] == 4
    assert morton_encode(np.array([3]), np.array([3]))[0] == 15
    with pytest.raises(ValueError, match="Morton range"):
        morton_encode(np.array([2**21]), np.array([0]), np.array([0]))


def test_grid_larger_than_a_morton_table_has_no_wraparound():
    # 2^11 cells along x in 2D is far beyond a 2^10 table; ranks stay a bijection
    g = Grid(2, (0.0, 0.0), (2048.0, 2.0), 1.0)
    assert g.dims == (2048, 2, 1)
    assert np.unique(g.rank).size == g.ncells


def test_grid_too_large_is_a_clear_error():
    with pytest.raises(ValueError, match="grid cells"):
        Grid(3, (0, 0, 0), (1e4, 1e4, 1e4), 1.0)
