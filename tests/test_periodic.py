"""Periodic boundaries: neighbours across the faces, uniform density on a periodic lattice,
momentum and positions across the faces, periodicity with walls, and the errors for grids
and scenes that cannot be periodic."""

import numpy as np
import pytest

import sphnumba as s
from sphnumba.neighbours.check import neighbour_stats
from sphnumba.neighbours.grid import Grid
from sphnumba.scene.lattice import lattice_points

STRATEGIES = ("zsort", "linked_list", "brute")


def _min_image_reference(pos, support, period, axes):
    """Neighbour counts and id checksums by brute force with the minimum image (numpy)."""
    d = pos[:, :, None] - pos[:, None, :]
    for a in axes:
        d[a] -= period[a] * np.round(d[a] / period[a])
    near = np.sum(d * d, axis=0) < support * support
    ids = np.arange(pos.shape[1]) + 1
    return near.sum(1), near @ ids, near @ (ids * ids)


def _points_near_faces(rng, lo, hi, n, support):
    """Random points in the box, half of them within one support of a face."""
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    pos = rng.uniform(lo[:, None], hi[:, None], size=(lo.size, n))
    near = rng.uniform(0, support, size=(lo.size, n // 2))
    side = rng.integers(0, 2, size=near.shape).astype(bool)
    pos[:, : n // 2] = np.where(side, lo[:, None] + near, hi[:, None] - near)
    return pos


PERIODIC_CASES = [  # dim, box hi (lo = 0), periodic axes, support
    (2, (1.0, 0.75), (0, 1), 0.09),
    (3, (1.0, 0.75, 0.5), (0, 2), 0.12),  # z periodic, y bounded
]


@pytest.mark.parametrize("dim,hi,axes,support", PERIODIC_CASES)
def test_neighbours_across_periodic_faces_equal_min_image_brute_force(dim, hi, axes, support,
                                                                      rng):
    lo = np.zeros(dim)
    pos = _points_near_faces(rng, lo, hi, 500, support)
    ref = _min_image_reference(pos, support, np.asarray(hi), axes)
    bounded = _min_image_reference(pos, support, np.asarray(hi), ())
    # the faces matter: many points have neighbours only through them
    assert np.sum(ref[0] > bounded[0]) > 50
    for strategy in STRATEGIES:
        got = neighbour_stats(pos, support, strategy, lo=lo, hi=hi, periodic=axes)
        for a, b in zip(got, ref, strict=True):
            np.testing.assert_array_equal(a, b, err_msg=strategy)


@pytest.mark.cuda
@pytest.mark.parametrize("strategy", STRATEGIES)
def test_cuda_neighbours_across_periodic_faces_equal_min_image_brute_force(strategy, rng):
    dim, hi, axes, support = PERIODIC_CASES[0]
    lo = np.zeros(dim)
    pos = _points_near_faces(rng, lo, hi, 160, support)
    ref = _min_image_reference(pos, support, np.asarray(hi), axes)
    got = neighbour_stats(pos, support, strategy, backend="cuda", lo=lo, hi=hi, periodic=axes)
    for a, b in zip(got, ref, strict=True):
        np.testing.assert_array_equal(a, b)


STIRRED_FLUID = dict(alpha=0.1, nu=1e-3)


def _periodic_box(n_side=16, vel=None, **fluid):
    dx = 1.0 / n_side
    pos = lattice_points((0.0, 0.0), (1.0, 1.0), dx)
    return s.ParticleScene(dim=2, dx=dx, fluid=s.Fluid(**fluid), gravity=(0.0, 0.0), c0=10.0,
                           domain=((0.0, 0.0), (1.0, 1.0)), periodic=("x", "y"),
                           fluid_pos=pos, fluid_vel=vel)


@pytest.mark.parametrize("strategy", STRATEGIES)
def test_uniform_periodic_lattice_has_the_same_density_everywhere(strategy):
    sim = s.Simulation(_periodic_box(**STIRRED_FLUID), neighbours=strategy)
    rho = sim.fields()["rho"]
    # every particle, at a face or not, sees the same full lattice: the lattice-normalised
    # summation gives rho0 to rounding, and no particle at rest feels a net force
    np.testing.assert_allclose(rho, 1000.0, rtol=1e-12)
    assert np.abs(sim.fluid.host("acc")).max() < 1e-9


@pytest.fixture(scope="module")
def stirred_box():
    """A periodic box of particles with random velocities on a uniform drift of (2, 1) m/s,
    run 0.05 s (pressure, Monaghan and Morris viscosity): (simulation, initial momentum,
    momentum scale, ids that crossed a face)."""
    rng = np.random.default_rng(7)
    sc = _periodic_box(**STIRRED_FLUID)
    vel = rng.normal(scale=0.3, size=(2, sc.fluid_pos.shape[1])) + np.array([[2.0], [1.0]])
    sc.fluid_vel = vel
    sim = s.Simulation(sc)
    m = sim.fields()["m"]
    p0 = (m * vel).sum(axis=1)
    start = sim.fields()["pos"]
    sim.run(0.05)
    moved = sim.fields()["pos"] - start
    crossed = np.flatnonzero(np.any(np.abs(moved) > 0.5, axis=0))
    return sim, p0, float(np.sum(m * np.abs(vel).sum(axis=0))), crossed


def test_momentum_is_conserved_across_periodic_faces(stirred_box):
    sim, p0, scale, crossed = stirred_box
    assert crossed.size > 10, "no particle crossed a face: the test would prove nothing"
    f = sim.fields()
    p1 = (f["m"] * f["vel"]).sum(axis=1)
    # pair forces are antisymmetric through the faces too: only rounding changes the sum
    assert np.max(np.abs(p1 - p0)) < 1e-12 * scale * sim.step_count


def test_positions_stay_in_the_period(stirred_box):
    sim, _, _, crossed = stirred_box
    assert crossed.size > 10
    pos = sim.fields()["pos"]
    assert pos.min() >= 0.0 and pos.max() < 1.0


@pytest.mark.cuda
def test_cuda_periodic_steps_equal_the_cpu_steps():
    # a drifting lattice placed so that its last column crosses x = 1 in the first step
    n_side = 12
    sc = _periodic_box(n_side=n_side, **STIRRED_FLUID)
    pos = sc.fluid_pos + (0.5 / n_side - 0.002)
    sc.fluid_pos = np.mod(pos, 1.0)
    rng = np.random.default_rng(3)
    sc.fluid_vel = rng.normal(scale=0.2, size=pos.shape) + np.array([[2.0], [1.0]])
    a = s.Simulation(sc, backend="cpu", dtype="float64")
    b = s.Simulation(sc, backend="cuda", dtype="float64")
    for _ in range(3):
        b.dt = a.dt
        a.step()
        b.step()
    fa, fb = a.fields(), b.fields()
    assert np.any(fa["pos"][0] < 0.01)  # particles did wrap
    for k in ("pos", "vel", "rho"):
        np.testing.assert_allclose(fb[k], fa[k], rtol=1e-10, atol=1e-12, err_msg=k)


def test_periodic_channel_with_a_floor_stays_uniform_along_the_period():
    # water 0.25 m deep on a floor, periodic in x: at rest, every particle of a row sees
    # the same neighbourhood, so density and pressure depend on the height only
    dx = 1.0 / 32
    sc = s.Scene(dim=2, dx=dx, fluid=s.Fluid(alpha=0.05), domain=((0.0, -0.2), (0.5, 0.6)),
                 periodic=("x",))
    sc.add_tank(lo=(0.0, 0.0), hi=(0.5, 0.4), open=("x-", "x+", "top"))
    sc.add_block(lo=(0.0, 0.0), hi=(0.5, 0.25))
    sim = s.Simulation(sc)
    sim.run(0.02)
    f = sim.fields()
    rows = np.round(f["pos"][1] / dx - 0.5)
    assert f["pos"][0].min() >= 0.0 and f["pos"][0].max() < 0.5
    assert np.unique(rows).size == 8  # every particle still in its row
    vscale = np.abs(f["vel"][1]).max()
    assert vscale > 0  # the column settles a little: the test compares moving rows
    for r in np.unique(rows):
        sel = rows == r
        assert np.ptp(f["rho"][sel]) < 1e-9 * 1000.0, r
        assert np.ptp(f["vel"][1][sel]) < 1e-9 * vscale, r
    # mirror symmetry along x: no sideways motion beyond rounding
    assert np.abs(f["vel"][0]).max() < 1e-9 * vscale


def test_shifting_moves_a_displaced_particle_back_and_carries_the_velocity_field():
    # a periodic lattice in the shear flow u = (sin(2 pi y), 0), one particle displaced
    # 0.2 dx in y: the shift points back at its lattice site, is bounded by A U dt, and
    # the velocity correction is the first-order change of u along it
    n_side = 16
    dx = 1.0 / n_side
    sc = _periodic_box(n_side=n_side, **STIRRED_FLUID)
    pos = sc.fluid_pos.copy()
    k = 5 * n_side + 7  # an interior particle
    pos[1, k] += 0.2 * dx
    vel = np.stack([np.sin(2 * np.pi * pos[1]), np.zeros(pos.shape[1])])
    sc.fluid_pos, sc.fluid_vel = pos, vel
    sim = s.Simulation(sc, shifting=2.0)
    assert s.Simulation(sc)._shift is None  # A = 0: nothing compiled, nothing run
    sim.solver.accelerations(sim.dt)
    dt, umax = 1e-3, 1.0
    before = sim.fields()
    bound = sim._shift.apply(dt, umax)
    after = sim.fields()
    dr = after["pos"] - before["pos"]
    du = after["vel"] - before["vel"]
    assert bound == pytest.approx(2.0 * umax * dt)
    assert dr[1, k] < 0 and abs(dr[0, k]) < 1e-3 * abs(dr[1, k])
    assert np.abs(dr).max() <= bound
    others = np.delete(np.arange(pos.shape[1]), k)
    assert np.abs(dr[:, others]).max() < 0.6 * abs(dr[1, k])
    expect = 2 * np.pi * np.cos(2 * np.pi * before["pos"][1, k]) * dr[1, k]
    assert du[0, k] == pytest.approx(expect, rel=0.1)


def test_bounded_grids_and_traversals_are_what_they_were():
    from sphnumba.loops.traversal import make_traversal

    # a bounded grid hands the bodies the four numbers they always read, and its
    # traversal takes pair separations as they are
    g = Grid(2, (0.0, 0.0), (1.0, 1.0), 0.1)
    assert g.float_params(np.float64).tolist() == [0.0, 0.0, 0.0, 10.0]
    t = make_traversal("ranges", 2, np.float64)
    assert t.delta(0.9, -0.8, 0.0, np.zeros(4)) == (0.9, -0.8, 0.0)
    # a periodic one appends the periods, and its separations are minimum images
    gp = Grid(2, (0.0, 0.0), (1.0, 1.0), 0.1, periodic=(0,))
    tp = make_traversal("ranges", 2, np.float64, (0,))
    dx, dy, _ = tp.delta(0.9, -0.8, 0.0, gp.float_params(np.float64))
    assert dx == pytest.approx(-0.1) and dy == -0.8


# -- errors ---------------------------------------------------------------------------
def test_a_period_shorter_than_three_cells_is_refused():
    with pytest.raises(ValueError, match=r"periodic axis x: its period 0\.1 m .* needs 3"):
        Grid(2, (0.0, 0.0), (0.1, 1.0), 0.05, periodic=(0,))
    sc = _periodic_box(n_side=4)  # h = 1.3 dx: support 0.65 m, period 1 m
    with pytest.raises(ValueError, match=r"period 1 m .*make the period at least 1\.95 m"):
        s.Simulation(sc)


def test_periods_without_a_common_cell_are_refused():
    with pytest.raises(ValueError, match=r"no common cell side >= 0\.11 m"):
        Grid(3, (0, 0, 0), (1.0, 1.0, 0.9), 0.11, periodic=(0, 2))
    g = Grid(3, (0, 0, 0), (1.0, 1.0, 0.9), 0.06, periodic=(0, 2))
    assert g.cell == pytest.approx(0.1) and (g.dims[0], g.dims[2]) == (10, 9)


def test_periodic_grid_tiles_the_period_exactly():
    g = Grid(2, (0.0, -1.0), (1.0, 2.0), 0.052, periodic=(0,))
    assert g.dims[0] == 19 and g.dims[0] * g.cell == pytest.approx(1.0, rel=1e-15)
    assert g.cell >= 0.052


def test_scenes_that_cannot_be_periodic_say_what_to_change():
    sc = s.Scene(dim=2, dx=0.05, periodic=("x",))
    sc.add_block(lo=(0, 0), hi=(1, 1))
    with pytest.raises(s.SceneError, match="needs Scene.domain"):
        sc.build()
    sc = s.Scene(dim=2, dx=0.05, domain=((0, -0.5), (1, 2)), periodic=("x",))
    sc.add_tank(lo=(0, 0), hi=(1, 1))
    sc.add_block(lo=(0, 0), hi=(1, 0.5))
    with pytest.raises(s.SceneError, match=r"tanks\[0\] has a wall on side\(s\) x-, x\+"):
        sc.build()
    sc = s.Scene(dim=2, dx=0.03, domain=((0, 0), (1, 1)), periodic=("x", "y"), c0=10.0)
    sc.add_block(lo=(0, 0), hi=(1, 1))
    with pytest.raises(s.SceneError, match=r"dx = 0\.03 m does not divide it"):
        sc.build()
    with pytest.raises(s.SceneError, match="unknown axis 'z' for a 2D scene"):
        s.Scene(dim=2, dx=0.05, periodic=("z",))
    with pytest.raises(s.SceneError, match="names an axis twice"):
        s.Scene(dim=2, dx=0.05).set_periodic("x", "x")


def test_scene_file_round_trip_keeps_the_periodic_axes(tmp_path):
    sc = s.Scene(dim=2, dx=0.05, gravity=(0.0, 0.0), c0=10.0, domain=((0, 0), (1, 1)),
                 fluid=s.Fluid(nu=0.01, alpha=0.0)).set_periodic("x", "y")
    sc.add_block(lo=(0, 0), hi=(1, 1))
    path = s.save_scene_file(tmp_path / "tgv.toml", sc, s.RunSettings(t_end=0.1))
    back = s.load_scene_file(path)
    assert back.scene.periodic == ("x", "y")
    assert back.scene.to_dict() == sc.to_dict()
    text = path.read_text().replace('periodic = ["x", "y"]', 'periodic = ["x", "w"]')
    with pytest.raises(s.SceneFileError, match=r"periodic\[1\] = \"w\": must be one of"):
        s.scene.files.loads_scene(text)
