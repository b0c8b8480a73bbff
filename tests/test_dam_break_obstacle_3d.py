"""The MARIN dam break onto a box (Kleefsman et al. 2005, SPHERIC test 2): the scene's
geometry, the box obstacle, the shipped record, and one coarse WCSPH run on the CPU."""

import math

import numpy as np
import pytest

import sphnumba as s
from sphnumba.probes import kernel_pressure_at, wall_pressure_at, water_height_at
from sphnumba.scene import SceneError
from sphnumba.scene.marin import (
    BOX_HEIGHT,
    BOX_WIDTH,
    BOX_X,
    HEIGHT_PROBES,
    PRESSURE_PROBES,
    TANK,
    WATER_DEPTH,
    WATER_LENGTH,
    centre_line,
    tank_size,
)
from sphnumba.scene.obstacles import obstacle_points, obstacle_spacing
from sphnumba.validation import all_cases
from sphnumba.validation.cases import dam_break_obstacle_3d as case_module

G = 9.81
RITTER = 2.0 * math.sqrt(G * WATER_DEPTH)  # the fastest a dam-break front can run [m/s]
GATE = TANK[0] - WATER_LENGTH  # x of the water's front at rest [m]
DX_COARSE = WATER_DEPTH / 6  # the coarsest quick resolution
T_COARSE = 0.8  # s: the water has reached H3, H2 and the box, not yet H1 behind it


def test_case_is_registered_with_its_probes_and_tolerances():
    case = all_cases()["dam-break-obstacle-3d"]
    assert "dam-break-obstacle-3d" in s.CASES  # the scene, for `sphnumba cases` and scripts
    assert case.primary == "h_rms" and case.metric("h_rms").tolerance > 0
    assert {p.key for p in case.plots} == set(HEIGHT_PROBES) | set(PRESSURE_PROBES)
    # each checked tolerance is the record's own bound, and the quick runs are too coarse
    # to be held to it
    checked = [m for m in case.metrics if m.tolerance is not None]
    assert {m.key for m in checked} == {"h_rms", "p_rms", "h3_arrival_err", "p1_impact_err"}
    assert all(max(case.resolutions["quick"]) < m.min_resolution for m in checked)
    # the water's depth is a whole number of spacings at every resolution
    for res in case.resolutions["quick"] + case.resolutions["full"]:
        assert res == round(res)


@pytest.fixture(scope="module")
def coarse_scene():
    sc = s.make_case("dam-break-obstacle-3d", dx=DX_COARSE)
    return sc, sc.build()


def test_geometry_is_the_benchmark(coarse_scene):
    sc, b = coarse_scene
    dx = sc.dx
    length, width, height = tank_size(dx)
    assert np.allclose((length, width, height), TANK, atol=dx / 2)  # rounded to whole dx
    # fluid: the lattice fills the water block, dx/2 inside its faces
    lo = b.fluid_pos.min(axis=1) - dx / 2
    hi = b.fluid_pos.max(axis=1) + dx / 2
    np.testing.assert_allclose(hi, (length, width, WATER_DEPTH), atol=1e-12)
    assert abs(lo[0] - GATE) <= dx / 2 and np.allclose(lo[1:], 0.0, atol=1e-12)
    # the box: the wall particles strictly inside the tank's inner box
    inside = np.all((b.wall_pos > 0) & (b.wall_pos < np.array([[length], [width], [height]])),
                    axis=0)
    box = b.wall_pos[:, inside]
    y0 = centre_line(dx) - BOX_WIDTH / 2
    faces_lo, faces_hi = np.array((BOX_X[0], y0, 0.0)), np.array((BOX_X[1], y0 + BOX_WIDTH,
                                                                 BOX_HEIGHT))
    _, step = obstacle_spacing(faces_lo, faces_hi, dx)
    np.testing.assert_allclose(box.min(axis=1) - step / 2, faces_lo, atol=1e-12)
    np.testing.assert_allclose(box.max(axis=1) + step / 2, faces_hi, atol=1e-12)
    assert abs(box[1].mean() - width / 2) < 1e-12  # centred across the tank
    # each box particle stands for its own lattice cell
    np.testing.assert_allclose(b.wall_vol[inside], np.prod(step))
    # the pressure sensors sit on the face the water hits: the wall probe finds the box's
    # first row behind each of them
    for z in PRESSURE_PROBES.values():
        wall_pressure_at(b.wall_pos, np.ones(b.n_wall), (BOX_X[1], centre_line(dx), z),
                         (-1.0, 0.0, 0.0), dx, sc.h)


def test_obstacle_keeps_layers_and_refuses_bad_boxes():
    # a big box keeps `layers` rows behind each face: 10^3 rows less the 6^3 inner ones
    pos, vol = obstacle_points((0, 0, 0), (1, 1, 1), 0.1, 2)
    assert pos.shape == (3, 10**3 - 6**3) and np.allclose(vol, 1e-3)
    sc = s.Scene(dim=3, dx=0.1)
    with pytest.raises(SceneError, match="thinner than dx"):
        sc.add_obstacle(lo=(0, 0, 0), hi=(0.05, 1, 1))
    with pytest.raises(SceneError, match="layers must be an integer"):
        sc.add_obstacle(lo=(0, 0, 0), hi=(1, 1, 1), layers=0)
    sc.add_tank(lo=(0, 0, 0), hi=(2, 1, 1))
    sc.add_obstacle(lo=(0.5, 0.2, 0.0), hi=(0.8, 0.6, 0.3))
    sc.add_block(lo=(0.0, 0.0, 0.0), hi=(1.0, 1.0, 0.5))
    with pytest.raises(SceneError, match="overlaps obstacle obstacles\\[0\\]"):
        sc.build()
    # touching the box's face is allowed, and the Scene's dict keeps the box
    sc.blocks.clear()
    sc.add_block(lo=(0.8, 0.0, 0.0), hi=(2.0, 1.0, 0.5))
    assert sc.build().n_fluid == 12 * 10 * 5
    assert s.Scene.from_dict(sc.to_dict()) == sc
    explicit = s.ParticleScene(dim=3, dx=0.1, fluid_pos=np.full((3, 1), 0.5), c0=10.0)
    with pytest.raises(SceneError, match="obstacles cannot be added"):
        explicit.add_obstacle(lo=(0, 0, 0), hi=(1, 1, 1))


def test_record_columns_are_in_probe_order():
    m = case_module.measured()
    t = m["t"]
    wet = {n: t[np.argmax(m[n] > 0.02)] for n in ("H1", "H2", "H3")}
    # the water reaches the dry probes in the order of their distance from it (the source
    # file's height columns were reordered, see the data file's header), and no sooner
    # than a front at 2 sqrt(g H) could
    assert wet["H3"] < wet["H2"] < wet["H1"]
    for n in wet:
        assert wet[n] > (GATE - HEIGHT_PROBES[n]) / RITTER
    assert abs(m["H4"][0] - WATER_DEPTH) < 0.01  # H4 stands in the reservoir
    assert t[-1] >= 6.0 - 1e-3 and np.all(np.diff(t) > 0)


@pytest.fixture(scope="module")
def coarse_run(coarse_scene):
    """WCSPH on the CPU at H/dx = 6 to T_COARSE, probed as the case probes it; every
    0.05 s the deepest any fluid particle lies behind a tank wall's inner face (below the
    walls' top) and inside the box [m]."""
    sc, _ = coarse_scene
    sim = s.Simulation(sc, solver="wcsph", backend="cpu")
    mass0, n0 = float(np.sum(sim.fluid.host("m"))), sim.n_fluid
    probes = case_module.MarinProbes(sc.dx)
    sim.add_observer(probes, every_time=case_module.SAMPLE)
    length, width, height = tank_size(sc.dx)
    y0 = centre_line(sc.dx) - BOX_WIDTH / 2
    depths = []

    def check(x):
        p = x.fluid.host("pos")
        below_top = p[2] < height
        tank = np.max(np.where(below_top, np.maximum.reduce(
            [-p[0], p[0] - length, -p[1], p[1] - width]), -np.inf))
        tank = max(tank, float(np.max(-p[2])))
        box = np.max(np.minimum.reduce([p[0] - BOX_X[0], BOX_X[1] - p[0], p[1] - y0,
                                        y0 + BOX_WIDTH - p[1], BOX_HEIGHT - p[2]]))
        depths.append((x.t, float(tank), float(box)))

    sim.add_observer(check, every_time=0.05)
    sim.run(T_COARSE)  # the scene's outflow would remove a particle that left: n_fluid
    return sim, probes, mass0, n0, depths


def test_coarse_run_conserves_mass_and_stays_in_the_tank(coarse_run):
    sim, _, mass0, n0, depths = coarse_run
    assert sim.n_fluid == n0 and sim.outflow.removed == 0
    assert float(np.sum(sim.fluid.host("m"))) == pytest.approx(mass0, rel=1e-12)
    # the walls push back through the density, not as a hard constraint: a particle may
    # pass a face by a fraction of a spacing (here up to about 0.6 dx), but one a whole
    # spacing behind a face (dx/2 past the first wall row) is leaking through
    assert len(depths) > T_COARSE / 0.05
    assert max(d[1] for d in depths) < DX_COARSE, depths
    assert max(d[2] for d in depths) < DX_COARSE, depths


def test_coarse_run_wave_arrives_when_physics_allows(coarse_run):
    sim, probes, _, _, _ = coarse_run
    support = sim.scene.support  # a probe feels fluid up to 2h away
    t = np.array(probes.t)
    h = {n: probes.series(n) for n in HEIGHT_PROBES}
    level = case_module.ARRIVAL_LEVEL
    arrival = {n: case_module.first_crossing(t, h[n], level) for n in ("H2", "H3")}
    # H3, nearest the water, gets wet first, then H2, while H1 behind the box is still
    # dry (in the experiment until 0.9 s); neither before a front at Ritter's speed
    # 2 sqrt(g H) could come within a kernel support of it
    assert arrival["H3"] < arrival["H2"] < T_COARSE, arrival
    assert np.all(h["H1"][t <= arrival["H2"]] < level)
    for n, ta in arrival.items():
        assert ta >= (GATE - HEIGHT_PROBES[n] - support) / RITTER, (n, ta)
    # H4 in the reservoir starts at the water's depth (on the lattice at rest the colour
    # crosses 1/2 at the block's top face, as the 2D probe test finds within 0.05 dx) and
    # follows the measured draining within one spacing, the resolution of the surface
    assert abs(h["H4"][0] - WATER_DEPTH) < 0.05 * DX_COARSE
    m = case_module.measured()
    assert np.max(np.abs(h["H4"] - np.interp(t, m["t"], m["H4"]))) < DX_COARSE
    # P1 reads nothing until a front at Ritter's speed can be within a kernel support of
    # the box, then the impact
    p1 = probes.series("P1")
    reach = (GATE - BOX_X[1] - support) / RITTER
    assert np.all(np.abs(p1[t < reach]) < 1e-9)
    assert case_module.first_crossing(t, case_module.moving_average(
        t, p1, case_module.SMOOTH), case_module.IMPACT_LEVEL) < T_COARSE


def test_probes_read_what_the_probe_functions_read_over_every_particle(coarse_run):
    # MarinProbes hands each probe only the particles near it (walls chosen once): the
    # readings must equal the probe functions' over all particles, to summation rounding
    sim, probes, _, _, _ = coarse_run
    probes(sim)
    sc, f, w = sim.scene, sim.fluid, sim.wall_fields()
    pos, mass = f.host("pos"), f.host("m")
    vol = mass / f.host("rho")
    floor = w["pos"][2] < 0.0
    y = centre_line(sc.dx)
    for name, x in HEIGHT_PROBES.items():
        full = water_height_at(pos, mass / sc.fluid.rho0, (x, y), sc.h, 0.0, sc.kernel,
                               wall_pos=w["pos"][:, floor], wall_vol=w["vol"][floor])
        assert probes.values[name][-1] == pytest.approx(full, rel=1e-12, abs=1e-15), name
    for name, z in case_module.PRESSURE_PROBES.items():
        point = (BOX_X[1], y, z)
        wall = wall_pressure_at(w["pos"], w["p"], point, (-1.0, 0.0, 0.0), sc.dx, sc.h)
        kern = kernel_pressure_at(pos, f.host("p"), vol, point, sc.h, sc.kernel)
        assert probes.values[name][-1] == pytest.approx(wall, rel=1e-12), name
        assert probes.values[f"{name}_kernel"][-1] == pytest.approx(kern, rel=1e-9,
                                                                    abs=1e-9), name
    assert abs(probes.values["P1"][-1]) > 100.0  # the water presses on the box by then
