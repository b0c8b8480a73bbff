"""The stability suite (sphnumba/validation/stability.py): its pass conditions on
hand-made states, the refusal of degenerate starts, the hard cases at their smallest
size, and ``sphnumba validate --stability``.

The runs here are a few hundred particles, where a step is a handful of short parallel
loops: on a shared, oversubscribed 2-core machine each loop's two threads wait on each
other for whole scheduler slices (this file took 516 s with two threads at load 9, 70 s
with one), so the module runs numba's loops on one thread and restores the count after.
"""

import csv
import math
import re

import numpy as np
import pytest

import sphnumba as sph
from sphnumba.start_checks import COINCIDENT, coincident_groups
from sphnumba.validation.stability import (
    BREAKDOWNS,
    CASES,
    ENERGY_ALLOWANCE,
    Container,
    Obstacle,
    Outcome,
    Setting,
    Snapshot,
    Sweep,
    check_contained,
    check_density_error,
    check_energy,
    check_finite,
    energy_excess,
    run_case,
    sweep_settings,
)

DX = 0.1


@pytest.fixture(autouse=True, scope="module")
def one_thread():
    import numba

    before = numba.get_num_threads()
    numba.set_num_threads(1)
    yield
    numba.set_num_threads(before)


def snapshot(pos, vel=None, m=None):
    pos = np.asarray(pos, dtype=float)
    n = pos.shape[1]
    vel = np.zeros_like(pos) if vel is None else np.asarray(vel, dtype=float)
    m = np.ones(n) if m is None else np.asarray(m, dtype=float)
    return Snapshot(0.0, pos, vel, np.full(n, 1000.0), np.zeros(n), m)


def box_tank(open_top=False):
    closed = np.ones((2, 2), dtype=bool)
    closed[1, 1] = not open_top
    return Container(np.array([0.0, 0.0]), np.array([1.0, 1.0]), closed, 0.5 * DX)


# -- the pass conditions on hand-made states -------------------------------------------
def test_a_nan_state_fails_and_a_clean_one_passes():
    s = snapshot([[0.5, 0.6], [0.5, 0.5]])
    assert check_finite(s) is None
    s.vel[1, 1] = np.nan
    reason = check_finite(s)
    assert reason is not None and "NaN" in reason and "vel" in reason and "id 1" in reason


def test_a_particle_past_the_first_wall_row_fails():
    tank = box_tank()
    # fluid rests dx/2 inside the face; a particle pushed to the face, or to just short
    # of the first wall row (dx/2 beyond it), is still contained
    inside = [[0.05, 0.5, -0.049], [0.5, 0.0, 0.5]]
    assert check_contained(snapshot(inside), [tank], []) is None
    reason = check_contained(snapshot([[0.5, -0.06], [0.5, 0.5]]), [tank], [])
    assert reason is not None and "1 through a wall" in reason and "id 1" in reason
    # through the floor and the lid of a closed tank
    assert check_contained(snapshot([[0.5], [-0.07]]), [tank], []) is not None
    assert check_contained(snapshot([[0.5], [1.3]]), [tank], []) is not None


def test_an_open_top_lets_fluid_rise_but_not_spill():
    tank = box_tank(open_top=True)
    assert check_contained(snapshot([[0.5], [3.0]]), [tank], []) is None
    reason = check_contained(snapshot([[1.2], [1.5]]), [tank], [])
    assert reason is not None and "over the top" in reason


def test_a_particle_inside_or_across_a_solid_fails():
    box = Obstacle("plate", np.array([0.45, 0.0]), np.array([0.55, 0.4]))
    tank = box_tank()
    assert check_contained(snapshot([[0.3, 0.7], [0.2, 0.2]]), [tank], [box]) is None
    reason = check_contained(snapshot([[0.5], [0.2]]), [tank], [box])
    assert reason is not None and "'plate'" in reason
    # jumped from one side to the other between two snapshots, below the plate's top
    before = np.array([[0.40], [0.2]])
    reason = check_contained(snapshot([[0.60], [0.2]]), [tank], [box], before)
    assert reason is not None and "through solid 'plate'" in reason
    # over the top is no crossing
    before = np.array([[0.40], [0.45]])
    assert check_contained(snapshot([[0.60], [0.47]]), [tank], [box], before) is None


def test_energies_of_a_hand_made_state():
    s = snapshot([[0.0, 1.0], [2.0, 3.0]], vel=[[3.0, 0.0], [4.0, 1.0]], m=[2.0, 4.0])
    assert s.kinetic() == pytest.approx(0.5 * 2 * 25 + 0.5 * 4 * 1)
    assert s.potential((0.0, -9.81)) == pytest.approx(9.81 * (2 * 2 + 4 * 3))


def test_energy_growth_fails_and_dissipation_passes():
    scale = 100.0
    # released 50 J of potential energy, kinetic energy 40 J: dissipated
    assert check_energy(energy_excess(40.0, 0.0, 50.0, 0.0, scale)) is None
    # an inlet brought 20 J: 65 J of kinetic energy is still less than 70 J available
    assert check_energy(energy_excess(65.0, 0.0, 50.0, 20.0, scale)) is None
    # 2 J more than released: 2 % of E_ref, twice the allowance
    ex = energy_excess(52.0, 0.0, 50.0, 0.0, scale)
    assert ex == pytest.approx(0.02)
    reason = check_energy(ex)
    assert reason is not None and "exceeds" in reason and f"{100 * ENERGY_ALLOWANCE:g} %" in reason


def test_density_error_beyond_the_solvers_tolerance_fails():
    errors, times = np.array([5e-4, 9e-4, 1.4e-3, 8e-4]), np.array([0.1, 0.2, 0.3, 0.4])
    assert check_density_error(errors, times, 1.5e-3, "iisph") is None
    reason = check_density_error(errors, times, 1e-3, "iisph")
    assert reason is not None and "1 steps" in reason and "t = 0.3 s" in reason
    assert check_density_error(errors, times, None, "wcsph") is None  # no tolerance


def test_claimed_settings_are_what_the_constructor_accepts():
    assert Setting("wcsph").claimed and Setting("wcsph").label == "default"
    assert Setting("wcsph", cfl=1.0).claimed and not Setting("wcsph", cfl=1.5).claimed
    assert Setting("iisph", dt_factor=4.0).claimed and Setting("iisph", dt_factor=4).label \
        == "dt x4"
    assert not Setting("pcisph", dt_factor=6.0).claimed
    param, settings = sweep_settings("wcsph", "cpu")
    assert param == "cfl" and [s.cfl for s in settings] == sorted(s.cfl for s in settings)
    param, settings = sweep_settings("iisph", "cpu")
    assert param == "dt_factor" and settings[0].dt_factor == 1.0


def test_a_sweep_reports_its_last_safe_and_last_stable_setting():
    sw = Sweep("c", "wcsph", "cpu", "cfl")
    for label, passed, kind in (("cfl=0.25", True, ""), ("cfl=0.5", False, "through"),
                                ("cfl=1", True, ""), ("cfl=2", False, "energy")):
        sw.outcomes.append(Outcome("c", "wcsph", "cpu", label, True, "stable", passed, kind,
                                   breakdown=kind if kind in BREAKDOWNS else ""))
    assert sw.last_safe == "cfl=0.25" and sw.first_failure.setting == "cfl=0.5"
    assert sw.last_stable == "cfl=1" and sw.first_breakdown.setting == "cfl=2"


# -- refusing degenerate starts ----------------------------------------------------------
def test_coincident_particles_are_found_and_near_ones_are_not(rng):
    dx = 0.02
    lattice = (np.mgrid[0:20, 0:20].reshape(2, -1) + 0.5) * dx
    flagged, pair = coincident_groups(lattice, COINCIDENT * dx)
    assert pair is None and not flagged.any()
    for offset in (0.0, 0.0049):  # exact twins, and twins 0.0049 dx apart on both axes
        twins = lattice[:, :7] + offset * dx * rng.choice([-1, 1], size=(2, 7))
        flagged, pair = coincident_groups(np.concatenate([lattice, twins], axis=1),
                                          COINCIDENT * dx)
        assert flagged.sum() == 14 and pair is not None and pair[1] - pair[0] == 400
    near = lattice[:, :7] + np.array([[0.0101 * dx], [0.0]])
    flagged, _ = coincident_groups(np.concatenate([lattice, near], axis=1), COINCIDENT * dx)
    assert not flagged.any()


def test_overlapping_blocks_are_refused_before_anything_is_compiled():
    s = sph.Scene(dim=2, dx=0.05)
    s.add_tank(lo=(0, 0), hi=(1, 1))
    s.add_block(lo=(0, 0), hi=(0.5, 0.5))
    s.add_block(lo=(0.25, 0), hi=(0.5, 0.5))  # the right half again
    with pytest.raises(ValueError, match=r"100 fluid particles start on top of another one"):
        sph.Simulation(s)


@pytest.mark.parametrize("name", ["coincident-pairs", "crowded-cell"])
def test_degenerate_starts_are_refused_with_what_is_wrong(name):
    o = run_case(CASES[name], Setting("wcsph"), "test")
    assert o.passed and o.steps == 0 and o.reason.startswith("refused")
    if name == "crowded-cell":
        assert "over-dense: 16 fluid particles" in o.reason
        # each of the 16 lies within 0.75 sqrt(2) dx of the others, where the 2D cubic
        # spline (h = 1.3 dx) still gives 0.11 rho0 per neighbour: at least 1.76 rho0
        largest = float(re.search(r"largest ([0-9.]+) rho0", o.reason).group(1))
        assert largest > 1.76
    else:
        assert "on top of another one" in o.reason and "overlapping fluid blocks" in o.reason


# -- hard cases that run ------------------------------------------------------------------
def test_cfl_above_one_is_refused_by_the_constructor():
    s = sph.make_case("dam-break-2d", dx=0.05)
    with pytest.raises(ValueError, match=r"cfl must be <= 1 for stability, got 5"):
        sph.Simulation(s, cfl=5.0)


def test_an_absurd_cfl_is_detected_as_a_breakdown():
    """WCSPH at CFL 5 (set past the constructor's limit) on the closed dam break: the
    acoustic waves are not resolved and the energy grows within a few steps."""
    o = run_case(CASES["dam-break-2d-closed"], Setting("wcsph", cfl=5.0), "test")
    assert not o.passed and not o.claimed
    assert o.breakdown in BREAKDOWNS, o.reason
    assert o.t_reached < o.t_end and o.breakdown_reason.startswith("t = ")


KNOWN = {  # engine issues these cases expose (see the stability report): reason, failure
    # until session 11 WCSPH's wall masses followed the previous step's wall pressure, and
    # that delay made isolated particles gain energy at each wall impact; these two cases
    # failed on energy. Without it, a lone particle ends a little past the first wall row
    # (0.0096 dx in the droplet, 0.1 dx for a run-up jet particle at the lid).
    ("thin-plate", "wcsph"): ("a lone particle of the run-up jet passes the lid's first "
                              "wall row", "through"),
    # until session 17 the solid was one layer of samples, which held the fluid off at
    # 1.29 dx and returned more energy at the impact than it took (+2 % of E_ref); filled
    # like a tank wall it gains none, and a splash particle ends past a tank wall's first
    # row, as with the same box built by add_obstacle (0.045 dx against 0.039 dx)
    ("drop-on-solid", "wcsph"): ("a splash particle passes a tank wall's first row",
                                 "through"),
    ("droplet-one-cell", "wcsph"): ("a lone particle settles past the wall's first row",
                                    "through"),
}
PASSING = [(c, s, 1.0) for c in ("dam-break-2d-closed", "jet-on-wall", "thin-plate",
                                  "drop-on-solid", "droplet-one-cell")
           for s in ("wcsph", "iisph", "pcisph") if (c, s) not in KNOWN]
PASSING += [("dam-break-2d-closed", "iisph", 4.0), ("dam-break-2d-closed", "pcisph", 2.0)]


@pytest.mark.parametrize("name,solver,factor", PASSING)
def test_hard_case_passes(name, solver, factor):
    o = run_case(CASES[name], Setting(solver, dt_factor=factor), "test")
    assert o.passed, o.reason
    assert o.t_reached == pytest.approx(o.t_end) and o.steps > 10
    assert o.energy_excess <= ENERGY_ALLOWANCE
    if solver != "wcsph":
        assert o.density_error <= o.tolerance
    if name == "jet-on-wall":
        assert o.n_fluid > 50  # the jet did enter


@pytest.mark.parametrize("name", sorted(f"{c}:{s}" for c, s in KNOWN))
def test_known_failures_still_fail(name):
    """The cases of KNOWN fail today, for the reason given there: when the engine is
    fixed this test fails, and the entry is to be removed."""
    case, solver = name.split(":")
    o = run_case(CASES[case], Setting(solver), "test")
    assert not o.passed
    assert o.failure == KNOWN[case, solver][1], o.reason


# -- the command --------------------------------------------------------------------------
def test_cli_writes_the_report_and_exits_by_the_claims(tmp_path, capsys):
    from sphnumba.cli import main

    out = tmp_path / "rep"
    argv = ["validate", "--stability", "--case", "coincident-pairs", "droplet-one-cell",
            "--solver", "wcsph", "pcisph", "--report", str(out)]
    assert main(argv) == 1  # droplet-one-cell fails under WCSPH (KNOWN)
    rows = list(csv.DictReader(open(out / "stability.csv")))
    assert [(r["case"], r["solver"], r["passed"]) for r in rows] == [
        ("coincident-pairs", "wcsph", "yes"), ("coincident-pairs", "pcisph", "yes"),
        ("droplet-one-cell", "wcsph", "no"), ("droplet-one-cell", "pcisph", "yes")]
    assert rows[2]["failure"] == KNOWN["droplet-one-cell", "wcsph"][1]
    assert rows[2]["last_safe"] == "none"
    assert rows[3]["last_safe"] == "default" and math.isfinite(float(rows[3]["t_reached"]))
    md = (out / "stability.md").read_text()
    assert "droplet-one-cell wcsph/cpu default" in md and "claimed run(s) failed" in md
    # no report is silently replaced
    assert main(argv[:4] + ["--report", str(out)]) == 2
    assert "already holds a stability report" in capsys.readouterr().err
    assert main(["validate", "--stability", "--case", "coincident-pairs", "--report",
                 str(out), "--overwrite"]) == 0
    assert main(["validate", "--stability", "--list"]) == 0
    assert "crowded-cell" in capsys.readouterr().out


@pytest.mark.cuda
def test_the_suite_runs_on_the_cuda_backend():
    o = run_case(CASES["droplet-one-cell"], Setting("iisph", "cuda"), "test", t_end=0.01)
    assert o.passed, o.reason
    assert o.steps > 0


def test_pcisph_adami_walls_keep_the_deep_column_at_rest():
    # PCISPH's default walls (the pair's hydrostatic difference) let this column ring next
    # to the side walls until a step's solve is halved twice and throws a particle at
    # 6 m/s (t = 0.154 s; validation/README.md, session 19); with the walls' pressure
    # extrapolated after every correction it passes every condition of the suite
    st = Setting("pcisph", options=(("walls", "adami"),))
    assert st.label == "walls=adami"
    # to 0.2 s of the test size's 0.3 s: past the default's blow-up, 22 s less of CI
    o = run_case(CASES["deep-column-at-rest"], st, "test", t_end=0.2)
    assert o.passed, o.reason
    assert o.t_reached == pytest.approx(0.2) and o.steps > 70
    assert o.energy_excess <= ENERGY_ALLOWANCE
    assert o.density_error <= o.tolerance


def test_solver_options_of_the_command_are_checked():
    from sphnumba.validation.stability_report import solver_options

    assert solver_options(["walls=adami", "max_iterations=80"], ["pcisph"]) == (
        ("walls", "adami"), ("max_iterations", 80))
    with pytest.raises(ValueError, match="KEY=VALUE"):
        solver_options(["walls"], ["pcisph"])
    with pytest.raises(ValueError, match="wcsph have no option 'walls'"):
        solver_options(["walls=adami"], ["wcsph", "pcisph"])
    with pytest.raises(ValueError, match="walls .* must be one of"):
        solver_options(["walls=mirror"], ["pcisph"])
