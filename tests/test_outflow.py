"""Outflow (``Scene(outflow=True)``): particles that leave the domain are removed.

A free block in free fall: with nothing but gravity (no walls; the block at rest has
rho = rho0 inside, by the lattice normalisation, and below rho0 at its surface, where the
pressure is clamped to zero) every particle falls as y0 - g t^2 / 2, so the particles
left at time t are exactly those whose y0 - g t^2 / 2 still lies in the domain. The
domain's floor lies half a spacing from the nearest row's position at the end.
"""

from __future__ import annotations

import numpy as np
import pytest

import sphnumba as s
from sphnumba import checkpoint as ck

DX = 0.02
G = 9.81
FLOOR = -0.03  # m: the domain's lower edge
FALL = 0.07  # m at the end: rows at y0 = 0.01 and 0.03 leave, the row at 0.05 stays
T_END = float(np.sqrt(2 * FALL / G))
DT = 1e-3  # s, fixed: the block's pressure is zero, so no acoustic limit applies


def falling_block(outflow: bool = True) -> s.Scene:
    sc = s.Scene(dim=2, dx=DX, max_speed=2.0, outflow=outflow,
                 domain=((-0.1, FLOOR), (0.3, 0.3)))
    sc.add_block(lo=(0.0, 0.0), hi=(0.12, 0.12), hydrostatic=False)
    return sc


def run(backend: str = "cpu", t_end: float = T_END, dt: float = DT, **kw) -> s.Simulation:
    sim = s.Simulation(falling_block(), backend=backend, dt=dt, **kw)
    return sim.run(t_end)


def test_without_outflow_a_particle_below_the_floor_stops_the_run():
    with pytest.raises(s.SimulationError, match="left the domain"):
        s.Simulation(falling_block(outflow=False), dt=DT).run(T_END)


def test_outflow_must_be_a_bool():
    with pytest.raises(s.SceneError, match="outflow"):
        s.Scene(dim=2, dx=DX, outflow="yes")


@pytest.mark.parametrize("neighbours", ["zsort", "linked_list"])
def test_the_particles_that_fell_out_are_removed_and_the_rest_fall_freely(neighbours):
    start = s.Simulation(falling_block(), dt=DT).fields()
    sim = run(neighbours=neighbours)
    f = sim.fields()
    n0 = start["id"].size
    gone = start["pos"][1] - 0.5 * G * sim.t**2 < FLOOR
    assert gone.sum() == 2 * 6  # two rows of six
    assert sim.outflow.removed == n0 - sim.n_fluid == gone.sum()
    np.testing.assert_array_equal(f["id"], start["id"][~gone])
    # mass: what is left plus what was removed is what there was (float64 sums)
    assert sim.outflow.mass_removed + f["m"].sum() == pytest.approx(start["m"].sum(),
                                                                    rel=1e-14)
    assert sim.describe()["outflow_removed"] == gone.sum()
    # free fall, semi-implicit Euler: y = y0 - g dt^2 n (n + 1) / 2, within dt g t of the
    # exact fall; any pressure force would show as a deviation from it
    n = sim.step_count
    fall = 0.5 * G * DT**2 * n * (n + 1)
    np.testing.assert_allclose(f["pos"][1], start["pos"][1][~gone] - fall, atol=1e-9)
    np.testing.assert_allclose(f["pos"][0], start["pos"][0][~gone], atol=1e-12)


def test_a_nan_is_still_an_error_with_outflow():
    sim = s.Simulation(falling_block(), dt=DT)
    sim.fluid["vel"][0, 3] = np.nan
    with pytest.raises(s.SimulationError, match="NaN"):
        sim.step()


def test_resume_after_removal_continues_bit_for_bit(tmp_path):
    a = run(t_end=T_END)
    a.checkpoint(tmp_path / "mid.h5")
    b = s.Simulation.resume(tmp_path / "mid.h5")
    assert (b.n_fluid, b.outflow.removed, b.outflow.mass_removed) == (
        a.n_fluid, a.outflow.removed, a.outflow.mass_removed)
    later = float(np.sqrt(2 * (FALL + 2 * DX) / G))  # two more rows leave
    a.run(later)
    b.run(later)
    assert b.outflow.removed == a.outflow.removed == 4 * 6
    fa, fb = a.fields(), b.fields()
    for k in ("pos", "vel", "id"):
        np.testing.assert_array_equal(fb[k], fa[k])
    saved = ck.read_checkpoint(tmp_path / "mid.h5")
    assert saved["state"]["outflow"]["removed"] == 12


@pytest.mark.cuda
def test_cuda_removes_the_same_particles_as_the_cpu():
    # 30 steps of 4 ms (the simulator is slow): the fall is 0.073 m, 3 mm past FALL,
    # still 7 mm short of the next row's leaving
    cpu, gpu = run("cpu", dt=4e-3), run("cuda", dt=4e-3)
    fc, fg = cpu.fields(), gpu.fields()
    assert gpu.outflow.removed == cpu.outflow.removed == 12
    np.testing.assert_array_equal(fg["id"], fc["id"])
    # float32: positions of order 0.1 m after 30 steps of rounding
    np.testing.assert_allclose(fg["pos"], fc["pos"], atol=1e-5)
