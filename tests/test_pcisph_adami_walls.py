"""PCISPH with Adami walls (option ``walls="adami"``): the walls' density in the pressure
term p_w / rho_w^2.

WCSPH ties density to pressure (Tait), so the walls take the Tait inverse of their
extrapolated pressure (Adami et al. 2012, eq. 28). PCISPH holds its fluid near rho0 by
the solve, not by an equation of state, so its walls take the Shepard mean of the
neighbouring fluid densities instead. With eq. 28 under PCISPH the walls were lighter
than the compressed fluid next to them, pushed harder per pascal, and the floor of the
2D tank read 0.43 % (H/dx = 40) and 0.49 % (60) below the weight it carries.
"""

from __future__ import annotations

import numpy as np
import pytest

import sphnumba as s
from sphnumba.loops.density import make_wall_pressure_body
from sphnumba.physics import params as P
from sphnumba.physics.kernels import kernel_shape
from sphnumba.validation import all_cases


def _walls_density(sim) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(p_w, rho_w from the walls' p_w / rho_w^2, the Shepard mean of the fluid densities)
    of the wall particles with fluid in their support, brute force on the host."""
    sc = sim.scene
    sim.wall_fields()  # the extrapolation again, from the fluid as it is now
    w = sim.walls
    bpos, bp, bpr2 = w.host("pos"), w.host("p"), w.host("pr2")
    f = sim.fields(sort_by_id=False)
    shape = kernel_shape(sc.kernel, sc.dim, np.float64)
    kernel = np.vectorize(shape.f)
    r = np.sqrt(((bpos[:, :, None] - f["pos"][:, None, :]) ** 2).sum(axis=0))
    q = r / sc.h
    wgt = np.where(q < shape.support, kernel(np.minimum(q, shape.support)), 0.0)
    sw = wgt.sum(axis=1)
    near = (sw > 0) & (bp > 0)
    shepard = (wgt @ f["rho"])[near] / sw[near]
    rho_w = np.sqrt(bp[near] / bpr2[near])
    return bp[near], rho_w, shepard


def _tank(solver: str, **options):
    scene = s.make_case("hydrostatic-tank-2d", dx=0.1)
    sim = s.Simulation(scene, solver=solver, backend="cpu",
                       **({"solver_options": options} if options else {}))
    for _ in range(5):
        sim.step()
    return sim


def test_pcisph_walls_take_the_density_of_the_fluid_beside_them():
    sim = _tank("pcisph", walls="adami")
    p_w, rho_w, shepard = _walls_density(sim)
    assert p_w.size > 10
    # the same sums in another order: float64 rounding
    np.testing.assert_allclose(rho_w, shepard, rtol=1e-12)
    # and not the Tait inverse of the pressure the walls carry (that differs here by
    # up to the solver's 1 % compression)
    assert np.max(np.abs(shepard / sim.scene.fluid.rho0 - 1)) > 1e-4


def test_wcsph_walls_keep_the_tait_density_of_their_pressure():
    sim = _tank("wcsph")
    p_w, rho_w, _ = _walls_density(sim)
    assert p_w.size > 10
    b = sim.prm_host[P.TAIT_B]  # rho0 c0^2 / 7 [Pa]
    tait = sim.scene.fluid.rho0 * (p_w / b + 1) ** (1 / 7)
    np.testing.assert_allclose(rho_w, tait, rtol=1e-12)


def test_the_wall_density_choice_is_checked():
    with pytest.raises(ValueError, match="wall_density must be 'tait' or 'fluid'"):
        make_wall_pressure_body(2, np.float64, "cubic_spline", "ranges", True,
                                wall_density="rho0")


@pytest.mark.slow
def test_pcisph_adami_walls_carry_the_tank_s_weight():
    # the 2D tank as the validation case runs it (Wendland C2, h = 2 dx, 6 sweeps at
    # least), H/dx = 40, CPU, float64: with the fluid's density on the walls the floor
    # reads +0.13 % and the fitted bottom +0.14 % of the weight (the default walls
    # +0.11 % and +0.09 %); with the Tait density -0.43 % (floor). 0.25 %: half the
    # issue's 0.5 % target, about twice what both wall models reach here
    case = all_cases()["hydrostatic-2d"]
    kw = dict(case.settings_for("pcisph"), solver="pcisph", backend="cpu")
    kw["solver_options"] = {**(kw.get("solver_options") or {}), "walls": "adami"}
    out = case.run(case.length / 40, "quick", kw)
    assert abs(out.metrics["p_floor_err"]) < 2.5e-3, out.metrics
    assert abs(out.metrics["p_bottom_err"]) < 2.5e-3, out.metrics
