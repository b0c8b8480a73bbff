"""``Simulation.run(t_end)`` lands on t_end without a sliver of a last step.

PCISPH and IISPH correct the density error of one step by a pressure that scales as
1/dt^2 (it must remove the error within that step), so a last step cut to a few per cent
of the CFL step to land on t_end left a pressure tens of times hydrostatic at t_end and
kicked the particles (3D tank at rest, H/dx = 16: a 0.3 ms step after 9.2 ms ones, a
PCISPH floor at 200 x rho0 g H). ``run`` spreads the remaining time over equal steps no
longer than the CFL step instead.
"""

from __future__ import annotations

import numpy as np
import pytest

import sphnumba as s

DX = 1.0 / 12  # the 2D tank at rest, 12 rows: ~170 particles, a few seconds to compile


@pytest.fixture(scope="module")
def tank():
    # plain relaxed Jacobi: its wall force is steady from step to step (0.99 .. 1.004 of
    # the weight), while the Chebyshev-accelerated default stops after fewer sweeps and
    # swings by up to +-6 % for a few steps after the step size changes (measured:
    # 1.057, 0.988, 0.964, 1.025, 0.976, 1.015 at 0.84 dt), too much for this check
    sim = s.Simulation(s.make_case("hydrostatic-tank-2d", dx=DX), solver="iisph",
                       solver_options={"chebyshev": None})
    sim.run(0.3)  # settle
    return sim


def _steps(sim, seen):
    return sim.step_log.since(seen)


def test_run_spreads_the_remainder_over_equal_steps(tank):
    """An interval of 10.03 CFL steps takes 11 equal steps, not 10 and a 3 % sliver."""
    sim = tank
    dt_cfl = sim.dt
    seen = sim.step_log.count
    t0 = sim.t
    sim.run(t0 + 10.03 * dt_cfl)
    rows = _steps(sim, seen)
    dts = rows[:, 2]
    assert sim.t == pytest.approx(t0 + 10.03 * dt_cfl, rel=1e-12)
    # no step exceeds the CFL step the solver asked for (the tank is at rest, so that
    # step hardly changes: 1 % margin), and the shortest is not a sliver: with equal
    # steps it is 10.03/11 = 0.91 of the CFL step
    assert dts.max() <= dt_cfl * 1.01
    assert dts.min() >= 0.85 * dt_cfl, dts


def test_floor_carries_the_weight_at_t_end(tank):
    """The pressure force of the walls on the fluid in the run's last step is the
    column's weight, within 2 %: IISPH's step-to-step scatter on this tank at rest is
    0.99 .. 1.004 of the weight (t = 0.3 .. 0.8 s), and a step of 0.9 dt reads 1.0015; a
    last step of 3 % of dt read 9.4 times the weight, 0.3 dt 0.79."""
    sim = tank
    dt_cfl = sim.dt
    sim.run(sim.t + 5.03 * dt_cfl)
    m = sim.fluid.host("m")
    acc_p = np.asarray(sim.solver.acc_p)[1, : sim.n_fluid]
    weight = 9.81 * float(m.sum())
    assert float(np.sum(m * acc_p)) / weight == pytest.approx(1.0, abs=0.02)
