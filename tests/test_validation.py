"""Validation cases at coarse resolution (marked slow; they still run in CI)."""

import numpy as np
import pytest

from validation.dam_break import run_dam_break
from validation.hydrostatic import run_hydrostatic

pytestmark = pytest.mark.slow


def test_hydrostatic_tank_2d_settles_to_the_hydrostatic_profile():
    r = run_hydrostatic(2, dx=0.025, t_end=2.0)  # H/dx = 40
    assert abs(r["p_bottom_err"]) < 0.01  # issue: within 1 % of rho g H
    assert abs(r["p_floor_err"]) < 0.01
    assert r["l2"] <= 0.02  # linear profile, relative L2 error
    assert r["ke_end"] < 0.1 * r["ke_max"]  # the start-up motion has decayed
    assert r["ke_end_over_potential"] < 1e-6
    assert r["left_domain"] == 0  # a particle leaving would have raised SimulationError


def test_hydrostatic_tank_3d_bottom_pressure():
    r = run_hydrostatic(3, dx=1 / 12, t_end=1.0, window=0.3)  # coarse: H/dx = 12
    assert abs(r["p_bottom_err"]) < 0.02
    assert r["ke_end_over_potential"] < 1e-5


def test_dam_break_2d_front_against_martin_moyce():
    r = run_dam_break(dx=0.02)  # a/dx = 25
    # Martin & Moyce (1952) n^2 = 2, Table 2: mean relative deviation in Z up to the far
    # wall; the digitisations themselves differ by up to 0.2 in T (about 8 % in Z).
    assert r["front_mean_rel_dev"] <= 0.10
    assert r["height_mean_rel_dev"] <= 0.05
    assert np.all(np.diff(r["Z"]) >= -0.05)  # the front never jumps back
