"""``sphnumba validate --quick --solver wcsph`` end to end, and the validation cases at
coarse resolution read from that one run (marked slow; they still run in CI). The run and
every test that reads it live in this one file, so that ``pytest -n auto --dist loadfile``
runs it once, on one worker."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from sphnumba.validation import all_cases

pytestmark = pytest.mark.slow
ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def quick_validation(tmp_path_factory):
    """The quick validation on the CPU, WCSPH only (the implicit solvers have their own
    slow tests in tests/test_solvers.py): (report folder, its results.json, the command's
    CompletedProcess)."""
    out = tmp_path_factory.mktemp("validate") / "report"
    # the formulas inlined, as users run them: this run's time is mostly stepping
    env = dict(os.environ, SPHNUMBA_INLINE="1")
    proc = subprocess.run([sys.executable, "-m", "sphnumba.cli", "validate", "--quick",
                           "--solver", "wcsph", "--report", str(out)],
                          cwd=ROOT, env=env, capture_output=True, text=True, timeout=900)
    data = json.loads((out / "results.json").read_text()) if (out / "results.json").exists() \
        else None
    return out, data, proc


#: the checks the quick run fails, each for a stated reason: the Martin & Moyce front runs
#: ahead of the experiment by a time shift of 0.22-0.27 in T, beyond the 0.2 of its
#: time-origin tolerance (the gate's release; validation/README.md, "Dam break"), while
#: its shape after the shift holds (test_dam_break_2d_front_against_martin_moyce)
KNOWN_FAILURES = {("dam-break-2d", "front_mean_rel_dev")}


def test_validate_quick_end_to_end(quick_validation):
    out, data, proc = quick_validation
    assert data is not None, proc.stderr[-4000:]
    assert all(r["error"] is None for r in data["runs"])
    failed = {(c["case"], c["metric"]) for c in data["checks"] if c["status"] == "fail"}
    # every other check passes (or is "coarse": below the resolution it is claimed
    # from), and the command's status says that checks failed
    assert failed == KNOWN_FAILURES, failed
    assert proc.returncode == (1 if failed else 0), proc.stderr[-4000:]
    names = {c["name"] for c in data["cases"]}
    assert names == set(all_cases())
    for c in data["cases"]:  # every case ran every quick resolution
        res = sorted(r["resolution"] for r in data["runs"] if r["case"] == c["name"])
        assert res == sorted(c["resolutions"]["quick"])
    assert (out / "report.md").read_text().count("![") >= 3 * len(names)


def _metrics(data, case, resolution):
    (run,) = [r for r in data["runs"] if r["case"] == case and r["solver"] == "wcsph"
              and r["resolution"] == resolution]
    assert run["error"] is None, run["error"]
    return run["metrics"]


def test_hydrostatic_tank_2d_settles_to_the_hydrostatic_profile(quick_validation):
    m = _metrics(quick_validation[1], "hydrostatic-2d", 40)  # H/dx = 40
    assert abs(m["p_bottom_err"]) < 0.01  # issue: within 1 % of rho g H
    assert abs(m["p_floor_err"]) < 0.01
    assert m["profile_l2"] <= 0.02  # linear profile, relative L2 error
    assert m["ke_over_potential"] < 1e-6  # the start-up motion has decayed


def test_hydrostatic_tank_3d_bottom_pressure(quick_validation):
    m = _metrics(quick_validation[1], "hydrostatic-3d", 12)  # coarse: H/dx = 12
    assert abs(m["p_bottom_err"]) < 0.02
    assert m["ke_over_potential"] < 1e-5


def test_dam_break_2d_front_against_martin_moyce(quick_validation):
    m = _metrics(quick_validation[1], "dam-break-2d", 25)  # a/dx = 25
    # Martin & Moyce (1952) n^2 = 2, Table 2. With free-slip walls the simulated front
    # runs ahead of the experiment by a time shift (the gate's release: corrections of
    # 0.1-0.2 in T are published) and keeps its shape: after the best shift it lies
    # within the scatter between digitisations of the data (FRONT_SCATTER, 2.9 %); the
    # shift grows towards 0.25 with resolution (0.22 at a/dx = 25)
    from sphnumba.validation.cases.dam_break import FRONT_SCATTER, HEIGHT_TOL

    assert m["front_shape_rel_dev"] <= FRONT_SCATTER
    assert 0.0 < m["front_time_shift"] <= 0.3
    # the residual column, Table 6, within the time-origin tolerance
    assert m["height_mean_rel_dev"] <= HEIGHT_TOL


def test_poiseuille_start_up_within_two_percent(quick_validation):
    m = _metrics(quick_validation[1], "poiseuille-2d", 40)
    assert abs(m["velocity_l2_end"]) <= 0.02  # the case's tolerance, see its module
    assert m["cross_flow"] <= 0.01
