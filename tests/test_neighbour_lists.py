"""Per-step neighbour lists (sphnumba.neighbours.lists): exactly the brute-force
neighbour sets in both layouts, growth past the capacity, and IISPH and WCSPH walking
the lists give the cells' result bit for bit (same terms, same order)."""

import numpy as np
import pytest

import sphnumba as s
from sphnumba.neighbours.lists import NeighbourLists, lattice_neighbours
from sphnumba.physics import params as P


def _brute(a, b, support2):
    d2 = np.sum((a[:, :, None] - b[:, None, :]) ** 2, axis=0)
    return [set(np.nonzero(row < support2)[0].tolist()) for row in d2]


@pytest.fixture(scope="module")
def dam3d():
    sc = s.make_case("dam-break-3d", dx=0.1)
    sim = s.Simulation(sc, solver="iisph", dtype="float64")
    for _ in range(3):
        sim.step()
    return sim


@pytest.mark.parametrize("layout", ["list", "list_t"])
def test_lists_are_the_brute_force_neighbour_sets(dam3d, layout):
    sim = dam3d
    lists = NeighbourLists(sim, layout=layout)
    lists.update()
    fluid, walls = lists.host_sets()
    n = sim.n_fluid
    x = sim.fluid.host("pos")[:, :n]
    w = sim.walls.host("pos")[:, :sim.n_wall]
    s2 = float(sim.prm_host[P.SUPPORT2])
    ref_f, ref_w = _brute(x, x, s2), _brute(x, w, s2)
    assert [set(r) for r in fluid] == ref_f
    assert [set(r) for r in walls] == ref_w
    assert all(len(r) == len(set(r)) for r in fluid + walls)  # no pair twice
    assert sum(len(r) for r in walls) > 0  # the case touches its walls


def test_capacity_grows_past_the_largest_count(dam3d):
    sim = dam3d
    lists = NeighbourLists(sim)
    lists.k_fluid, lists.k_wall = 2, 1
    lists.resize(sim.fluid.capacity)
    lists.update()
    assert lists.grown >= 1
    assert lists.k_fluid >= lists.max_fluid and lists.k_wall >= lists.max_wall
    fluid, _ = lists.host_sets()
    n = sim.n_fluid
    x = sim.fluid.host("pos")[:, :n]
    assert [set(r) for r in fluid] == _brute(x, x, float(sim.prm_host[P.SUPPORT2]))


def test_lattice_neighbour_count():
    # sites of the unit lattice strictly inside the radius, the centre included
    pts = [(i, j) for i in range(-3, 4) for j in range(-3, 4) if i * i + j * j < 2.6**2]
    assert lattice_neighbours(2, 2.6) == len(pts)
    assert lattice_neighbours(3, 1.5) == 1 + 6 + 12  # centre, faces, edges (sqrt 2 < 1.5)


# 3D only: the list loops are dimension-generic (``load`` reads 2 or 3 components); a
# 2D IISPH case here cost 90 s of CI time, most of it compiling its own variants
@pytest.mark.parametrize("solver", ["iisph", "wcsph"])
def test_solver_on_lists_equals_solver_on_cells_bit_for_bit(solver):
    sc = s.make_case("thesis-01", dx=0.06)  # 4096 fluid particles in 3D
    runs = {}
    for nl in (False, True):
        sim = s.Simulation(sc, solver=solver, dtype="float64",
                           solver_options={"neighbour_list": nl})
        for _ in range(8):
            sim.step()
        runs[nl] = sim.fields()
        if solver == "iisph":
            assert sim.diagnostics["iterations"] >= 2
    for k in ("pos", "vel", "p", "rho"):
        np.testing.assert_array_equal(runs[True][k], runs[False][k], err_msg=k)


@pytest.mark.parametrize("solver", ["iisph", "wcsph"])
def test_neighbour_list_option_is_checked(solver):
    sc = s.make_case("dam-break-2d", dx=0.1)
    with pytest.raises(ValueError, match="neighbour_list must be True, False or None"):
        s.Simulation(sc, solver=solver, solver_options={"neighbour_list": "yes"})
