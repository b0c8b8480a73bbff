"""WCSPH steps: strategy independence, conservation, precision."""

import numpy as np
import pytest

import sphnumba as s


def dam(dim=2, dx=None):
    return s.make_case(f"dam-break-{dim}d", dx=dx or (0.05 if dim == 2 else 0.1))


@pytest.mark.parametrize("dim", [2, 3])
def test_strategies_give_the_same_step(dim):
    out = {}
    for strat in ("zsort", "linked_list", "brute"):
        sim = s.Simulation(dam(dim), neighbours=strat)
        for _ in range(5):
            sim.step()
        out[strat] = sim.fields()
    for strat in ("linked_list", "brute"):
        for k in ("pos", "vel", "rho", "p"):
            # only the summation order differs: float64 rounding
            np.testing.assert_allclose(out[strat][k], out["zsort"][k], rtol=1e-10, atol=1e-9,
                                       err_msg=f"{strat} {k}")


def test_momentum_is_conserved_without_gravity_or_walls(rng):
    sc = s.Scene(dim=2, dx=0.02, gravity=(0, 0), c0=20.0, fluid=s.Fluid(alpha=0.1, nu=1e-3),
                 domain=((-1, -1), (2, 2)))
    sc.add_block(lo=(0, 0), hi=(0.4, 0.4))
    sim = s.Simulation(sc, neighbours="zsort")
    vel = rng.normal(scale=0.5, size=(2, sim.n_fluid))
    sim.fluid["vel"][:] = vel
    m = sim.fluid.host("m")
    p0 = (m * sim.fluid.host("vel")).sum(axis=1)
    sim.run(0.02)
    assert sim.step_count > 10
    p1 = (sim.fluid.host("m") * sim.fluid.host("vel")).sum(axis=1)
    scale = np.sum(m * np.abs(vel).sum(axis=0))
    # pairwise antisymmetric forces: total momentum changes only by rounding
    assert np.max(np.abs(p1 - p0)) < 1e-12 * scale * sim.step_count


def test_mass_and_particles_are_conserved_through_sorting():
    sim = s.Simulation(dam(2), neighbours="linked_list", reorder_every=2)
    m0 = sim.fluid.host("m").sum()
    sim.run(0.05)
    f = sim.fields()
    assert sorted(f["id"].tolist()) == list(range(sim.n_fluid))
    assert f["m"].sum() == pytest.approx(m0, rel=1e-14)


def test_float32_tracks_float64():
    a = s.Simulation(dam(2), dtype="float64")
    b = s.Simulation(dam(2), dtype="float32")
    for _ in range(20):
        b.dt = a.dt  # same steps
        a.step()
        b.step()
    fa, fb = a.fields(), b.fields()
    scale = np.abs(fa["vel"]).max()
    assert np.abs(fa["vel"] - fb["vel"]).max() < 1e-3 * scale
    assert np.abs(fa["rho"] - fb["rho"]).max() < 1e-3 * 1000


def test_skin_with_delayed_rebuild_matches_every_step_rebuild():
    sc = dam(2)
    a = s.Simulation(sc)
    b = s.Simulation(sc, skin=0.3 * sc.dx, rebuild_every=10)
    for _ in range(30):
        b.dt = a.dt
        a.step()
        b.step()
    assert b.neigh.rebuilds < a.neigh.rebuilds
    fa, fb = a.fields(), b.fields()
    # no neighbour missed: the same result up to summation-order rounding
    np.testing.assert_allclose(fb["pos"], fa["pos"], rtol=0, atol=1e-12)
    np.testing.assert_allclose(fb["rho"], fa["rho"], rtol=1e-10)


def test_adaptive_dt_respects_the_acoustic_cfl():
    sim = s.Simulation(dam(2), cfl=0.2)
    sim.run(0.02)
    assert sim.dt <= 0.2 * sim.scene.h / sim.c0 * (1 + 1e-12)


def test_observers_fire_on_schedule():
    sim = s.Simulation(dam(2))
    times, steps = [], []
    sim.add_observer(lambda x: times.append(x.t), every_time=0.01)
    sim.add_observer(lambda x: steps.append(x.step_count), every_steps=7)
    sim.run(0.05)
    assert len(times) == 6  # t = 0, 0.01, ..., 0.05
    assert np.allclose(np.diff(times), 0.01, atol=2 * sim.dt)
    assert steps[0] == 0 and all(k % 7 == 0 for k in steps)


def test_narrow_column_stays_at_rest_at_the_largest_cfl():
    """A column 6 spacings wide and 80 deep between two walls, started hydrostatic, at
    cfl = 1 (the largest the constructor accepts). The start lattice settles at about
    0.07 m/s in columns 6 to 48 spacings wide; the bound allows twice that, 0.05
    sqrt(g H). With wall masses that followed the previous step's wall pressure the same
    column reached 4.8 m/s by t = 0.4 s at cfl 0.5 and 1.6 m/s at cfl 0.3."""
    from sphnumba.scene.cases import deep_column

    sim = s.Simulation(deep_column(80, cols=6), solver="wcsph", cfl=1.0)
    fastest = 0.0
    while sim.t < 0.4:
        fastest = max(fastest, sim.step()["vmax"])
    assert fastest < 0.05 * np.sqrt(9.81 * 1.0), fastest
