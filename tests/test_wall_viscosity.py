"""The laminar viscosity against walls (``Fluid.wall_nu``): plane Poiseuille start-up
against its Fourier solution (``sphnumba.validation.cases.poiseuille``)."""

import numpy as np
import pytest

import sphnumba as s
from sphnumba.loops.forces import make_forces_body
from sphnumba.scene.scene import SceneError
from sphnumba.validation.cases import poiseuille as pc


def _startup(n, wall_nu=None, t=None):
    sim = s.Simulation(pc.poiseuille_scene(pc.L / n, wall_nu=wall_nu), dtype="float64")
    sim.run(t or pc.T_END["quick"])
    f = sim.fields()
    return sim, f["pos"][1], f["vel"][0], f["vel"][1]


def test_exact_solution_starts_at_rest_and_tends_to_the_parabola():
    y = np.linspace(0.0, pc.L, 41)
    assert np.abs(pc.exact_velocity(y, 0.0)).max() <= 1e-3 * pc.U_MAX  # the series' tail
    steady = pc.FORCE / (2 * pc.NU) * y * (pc.L - y)
    np.testing.assert_allclose(pc.exact_velocity(y, 3 * pc.T_DIFF), steady,
                               atol=1e-12 * pc.U_MAX)
    assert steady.max() == pytest.approx(pc.U_MAX)


def test_poiseuille_start_up_matches_the_fourier_solution():
    # no slip through the walls' extrapolated velocity (Adami et al. 2012, eq. 23): the
    # error falls with dx to the viscous term's lattice error at h = 1.3 dx (about
    # 0.8 %); 2 % at L/dx = 20 and 1.5 % at 40 are that plateau plus the wall's share.
    # Wall particles held at rest instead give 13 % and 6.7 % (the no-slip plane dx/2
    # outside the face), which these bounds exclude
    errs = []
    for n, bound in ((20, 0.02), (40, 0.015)):
        sim, y, u, v = _startup(n)
        ue = pc.exact_velocity(y, sim.t)
        errs.append(np.sqrt(np.mean((u - ue) ** 2) / np.mean(ue**2)))
        assert errs[-1] <= bound, (n, errs[-1])
        assert np.abs(v).max() <= 1e-3 * pc.U_MAX  # no cross flow
    assert errs[1] < errs[0]


def test_free_slip_walls_leave_a_plug_flow():
    # wall_nu = 0 (and no artificial viscosity): the walls exert no shear, the fluid
    # between them accelerates as one body, u = F t everywhere
    t = 0.02 * pc.T_DIFF
    sim, y, u, v = _startup(10, wall_nu=0.0, t=t)
    np.testing.assert_allclose(u, pc.FORCE * sim.t, rtol=1e-3)
    # and with no slip the wall rows brake the fluid next to them: the exact start-up
    # gives the first row erf(y / (2 sqrt(nu t))) = 0.2 of F t (0.4 with the no-slip
    # plane at the first wall row); at L/dx = 10 the kernel spans the whole boundary
    # layer, so only a clear braking is asserted
    sim, y, u, v = _startup(10, t=t)
    assert u[y < pc.L / 10].max() < 0.8 * pc.FORCE * sim.t


def test_a_scene_without_viscosity_compiles_no_wall_viscosity():
    sc = s.make_case("dam-break-2d", dx=0.1)
    assert sc.fluid.nu == 0 and sc.fluid.wall_nu_value == 0
    sim = s.Simulation(sc)
    fl = sc.fluid
    args = (2, np.float64, sc.kernel, sim.solver.walk, True, True, fl.alpha > 0, False,
            fl.wall_alpha_value > 0, "adami")
    assert sim.solver.forces is sim.be.compile_body(
        make_forces_body(*args, vortex=False, wall_laminar=False))
    assert sim.solver.forces is not sim.be.compile_body(
        make_forces_body(*args, vortex=False, wall_laminar=True))


def test_wall_viscosity_is_checked():
    assert s.Fluid(nu=1e-6).wall_nu_value == 1e-6  # no slip by default
    assert s.Fluid(nu=1e-6, wall_nu=0.0).wall_nu_value == 0.0
    with pytest.raises(SceneError, match="Fluid.wall_nu"):
        s.Fluid(nu=1e-6, wall_nu=-1.0)


@pytest.mark.cuda
def test_no_slip_walls_step_alike_on_the_gpu():
    # the walls' velocity pass and the wall term on the device: CPU = GPU in float64 (the
    # 2D dam break, whose other bodies the simulator pass has compiled already; nu large
    # enough that the wall term is a good share of the acceleration next to the walls)
    sc = s.make_case("dam-break-2d", dx=0.1, fluid=s.Fluid(alpha=0.02, nu=0.05))
    a = s.Simulation(sc, backend="cpu", dtype="float64")
    b = s.Simulation(sc, backend="cuda", dtype="float64")
    assert b.solver.wall_velocity is not None
    for _ in range(3):
        b.dt = a.dt
        a.step()
        b.step()
    va, vb = a.fields()["vel"], b.fields()["vel"]
    wa = a.be.to_host(a.wall_vel)
    assert np.abs(wa).max() > 0.1 * np.abs(va).max()  # the walls carry a velocity
    assert np.abs(va - vb).max() <= 1e-9 * np.abs(va).max()
    np.testing.assert_allclose(b.be.to_host(b.wall_vel), wa, rtol=0,
                               atol=1e-9 * np.abs(va).max())
