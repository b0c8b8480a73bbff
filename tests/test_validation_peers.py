"""Peers in the validation report (``sphnumba validate --peers``): the case's metric on a
peer's particle positions, PySPH's log, profile and particle files, peers that are not
installed or fail, the report's peer rows; a real PySPH run (slow, needs PySPH)."""

import csv
import json
import math
from pathlib import Path

import numpy as np
import pytest

from sphnumba.validation import Case, CaseRun, Metric
from sphnumba.validation.command import main as validate_main
from sphnumba.validation.measure import read_reference
from sphnumba.validation.peers import (
    Peer,
    PeerCase,
    PeerError,
    parse_peers,
    pysph_cases,
    pysph_tools,
    run_peers,
)
from sphnumba.validation.peers.measure import column_frame, dam_break_from_frames
from sphnumba.validation.report import SPEED_COLUMNS, write_report
from sphnumba.validation.runner import RunRecord, run_suite

G = 9.81
SURGE = "martin_moyce_1952_table2_surge_n2_2.csv"


# -- the case's metric on a peer's positions ------------------------------------------

def _column(a: float, dx: float, x0: float, y0: float) -> np.ndarray:
    """A column a wide and 2a high on a lattice of spacing dx, back wall at x0, floor
    at y0 (particles half a spacing inside)."""
    i, j = np.meshgrid(np.arange(round(a / dx)), np.arange(round(2 * a / dx)), indexing="ij")
    return np.vstack([x0 + (i.ravel() + 0.5) * dx, y0 + (j.ravel() + 0.5) * dx])


def _layer(n: int, dx: float, x0: float, y0: float) -> np.ndarray:
    """n particles in one row on the floor from the back wall: front at n dx."""
    return np.vstack([x0 + (np.arange(n) + 0.5) * dx, np.full(n, y0 + 0.5 * dx)])


def _frames_following_the_table(scale: float, a=0.2, dx=0.001, x0=0.25, y0=-0.1):
    """Frames at the table's times T whose front is exactly scale * Z(T) (whole numbers
    of dx for the scales used), in a peer's own coordinates (wall at x0, floor at y0)."""
    T, Z = read_reference(SURGE)
    frames = [(0.0, _column(a, dx, x0, y0))]
    for Ti, Zi in zip(T[1:], Z[1:], strict=True):
        n = scale * Zi * a / dx
        assert abs(n - round(n)) < 1e-6  # the front is exactly representable
        frames.append((Ti / math.sqrt(2 * G / a), _layer(round(n), dx, x0, y0)))
    return frames, T[1:], Z[1:]


def test_column_geometry_is_read_from_the_first_frame():
    geo = column_frame(_column(0.2, 0.01, 0.25, -0.1), 0.01)
    assert geo["x0"] == pytest.approx(0.25, abs=1e-12)
    assert geo["y0"] == pytest.approx(-0.1, abs=1e-12)
    assert geo["a"] == pytest.approx(0.2, abs=1e-12)
    assert geo["n_squared"] == pytest.approx(2.0, abs=1e-12)


def test_a_peer_front_on_the_table_has_zero_deviation():
    frames, T, Z = _frames_following_the_table(1.0)
    metrics, series, geo = dam_break_from_frames(frames, 0.001, G)
    # the measured front, in the peer's column width, is the table itself
    np.testing.assert_allclose(series["front"]["x"][1:], T, rtol=1e-12)
    np.testing.assert_allclose(series["front"]["y"][1:], Z, rtol=1e-12)
    assert metrics["front_mean_rel_dev"] == pytest.approx(0.0, abs=1e-12)
    assert metrics["front_time_shift"] == pytest.approx(0.0, abs=1e-9)
    assert geo["a"] == pytest.approx(0.2, abs=1e-12) and geo["escaped"] == 0


def test_a_peer_front_half_ahead_deviates_by_half():
    frames, _T, _Z = _frames_following_the_table(1.5)
    metrics, _series, _geo = dam_break_from_frames(frames, 0.001, G)
    assert metrics["front_mean_rel_dev"] == pytest.approx(0.5, abs=1e-12)
    assert metrics["front_signed_mean_rel_dev"] == pytest.approx(0.5, abs=1e-12)


def test_particles_through_the_floor_are_counted():
    frames, _T, _Z = _frames_following_the_table(1.0)
    t, pos = frames[-1]
    pos = pos.copy()
    pos[1, :3] = -0.1 - 0.0015  # three particles 1.5 dx below the floor face at y0 = -0.1
    pos[1, 3] = -0.1 - 0.0005  # one half a spacing below: not counted
    _m, _s, geo = dam_break_from_frames(frames[:-1] + [(t, pos)], 0.001, G)
    assert geo["escaped"] == 3


def test_frames_without_the_initial_column_are_refused():
    frames, _T, _Z = _frames_following_the_table(1.0)
    with pytest.raises(ValueError, match="not at 0"):
        dam_break_from_frames(frames[1:], 0.001, G)


# -- PySPH's records ------------------------------------------------------------------

LOG = """\
INFO|2026-01-02 10:00:00,000|pysph.solver.application|Setup took: 0.5 secs
INFO|2026-01-02 10:00:00,100|pysph.solver.application|-----
No of particles:
  fluid: 200
  boundary: 612
  Total: 812
-----
INFO|2026-01-02 10:00:00,100|pysph.solver.application|Using kernel:
-----
  WendlandQuintic(dim=2)
-----
INFO|2026-01-02 10:00:00,100|pysph.solver.application|Using integrator:
-----
  PECIntegrator(fluid=WCSPHStep(), boundary=WCSPHStep())
-----
DEBUG|2026-01-02 10:00:01,000|pysph.solver.solver|Iteration=0, time=0.000000, timestep=0.001000
DEBUG|2026-01-02 10:00:01,500|pysph.solver.solver|Iteration=1, time=0.001000, timestep=0.002000
DEBUG|2026-01-02 10:00:02,000|pysph.solver.solver|Iteration=2, time=0.003000, timestep=0.002000
INFO|2026-01-02 10:00:03,250|pysph.solver.application|Run took: 2.5 secs
"""
PROFILE = """\
function,calls,time,level
Integrator.initial_acceleration,1,0.25,0
Solver.dump_output,4,0.5,0
acceleration_eval_0,3,1.0,0
Integrator.step,3,1.5,1
"""


def test_pysph_log_and_profile_are_read_exactly(tmp_path):
    (tmp_path / "run.log").write_text(LOG)
    (tmp_path / "profile_info.csv").write_text(PROFILE)
    info = pysph_tools.analyse(tmp_path)
    assert info["arrays"] == {"fluid": 200, "boundary": 612}
    assert (info["n_fluid"], info["n_solid"], info["steps"]) == (200, 612, 3)
    assert info["wall_s"] == pytest.approx(2.5 - 0.25 - 0.5, abs=1e-12)
    assert info["wall_log_s"] == pytest.approx(2.25, abs=1e-9)
    assert info["sim_time"] == pytest.approx(0.005, abs=1e-12)  # last time + its step
    assert (info["kernel"], info["integrator"]) == ("WendlandQuintic", "PECIntegrator")
    assert info["forces_per_step"] == 1 and info["compiled"] is False
    assert pysph_tools.last_logged_time(tmp_path) == pytest.approx(0.003)


def test_a_pysph_log_without_a_run_is_an_error(tmp_path):
    (tmp_path / "run.log").write_text(LOG.rsplit("INFO", 1)[0])  # died before "Run took"
    with pytest.raises(PeerError, match="run time"):
        pysph_tools.analyse(tmp_path)


def test_pysph_particle_files_are_read_back(tmp_path):
    h5py = pytest.importorskip("h5py")
    rng = np.random.default_rng(3)
    want = []
    for k, t in enumerate((0.0, 0.125)):
        x, y = rng.random(5), rng.random(5)
        with h5py.File(tmp_path / f"case_{k:05d}.hdf5", "w") as f:  # PySPH's layout
            f.create_group("solver_data").attrs["t"] = t
            for name, v in (("x", x), ("y", y)):
                f.create_dataset(f"particles/fluid/arrays/{name}", data=v)
        want.append((t, x, y))
    got = pysph_tools.read_frames(tmp_path, "fluid")
    assert [t for t, _ in got] == [0.0, 0.125]
    for (_t, x, y), (_t2, props) in zip(want, got, strict=True):
        np.testing.assert_array_equal(props["x"], x)
        np.testing.assert_array_equal(props["y"], y)


def test_pysph_command_sets_the_case(tmp_path):
    cmd, dx, tf = pysph_cases.dam_break_command(["py"], 20, 2, tmp_path)
    assert dx == 0.025 and cmd[cmd.index("--dx") + 1] == repr(0.025)
    # the case's end: 1.02 x the last tabulated T, for our column width a = 0.5 m
    assert tf == pytest.approx(1.02 * 3.33 / math.sqrt(2 * G / 0.5), rel=1e-12)
    assert "--openmp" in cmd
    with pytest.raises(PeerError, match="whole a/dx"):
        pysph_cases.dam_break_command(["py"], 12.5, 1, tmp_path)


# -- availability, failures and the report ----------------------------------------------

def test_pysph_not_installed_says_how_to_install(monkeypatch, tmp_path):
    monkeypatch.delenv(pysph_tools.ENV_VAR, raising=False)
    monkeypatch.setenv("PATH", str(tmp_path))  # no pysph here
    why = pysph_cases.PYSPH.unavailable()
    assert why is not None and pysph_tools.ENV_VAR in why and "pip install pysph" in why
    # a path that is given but wrong is named, not taken for "not installed"
    monkeypatch.setenv(pysph_tools.ENV_VAR, str(tmp_path / "nope"))
    assert str(tmp_path / "nope") in pysph_cases.PYSPH.unavailable()


def test_parse_peers():
    assert parse_peers(None) == [] and parse_peers("none") == []
    assert parse_peers("all") == ["pysph", "splishsplash"]
    assert parse_peers("splishsplash, pysph") == ["splishsplash", "pysph"]
    with pytest.raises(ValueError, match="unknown peer.*bogus.*pysph"):
        parse_peers("pysph,bogus")


def test_bad_peers_option_fails_before_any_run(tmp_path, capsys):
    code = validate_main(["--case", "dam-break-2d", "--peers", "bogus", "--report",
                          str(tmp_path / "r")])
    assert code == 2 and "unknown peer" in capsys.readouterr().err
    assert not (tmp_path / "r").exists()


def _case() -> Case:
    def run(dx, mode, sim_kw):
        return CaseRun(metrics={"err": 0.5 * dx}, series={}, sim_time=2.0,
                       wall_time=1.0 / dx, n_fluid=100, steps=10)

    return Case(name="toy", title="toy", reference="none", description="test",
                length_name="L", length=1.0, resolutions={"quick": (10, 20), "full": (10, 20)},
                run=run, metrics=(Metric("err", "error", tolerance=1.0, basis="test"),),
                primary="err")


def _peer_run(res: float, threads: int, work: Path) -> RunRecord:
    assert work.is_dir()
    if res == 20:
        raise PeerError("peer blew up at t = 0.94 s")
    rec = RunRecord("toy", "wcsph", "cpu", res, 1.0 / res, code="fakepeer", threads=threads)
    rec.metrics = {"err": 0.25}
    rec.sim_time, rec.wall_time, rec.n_fluid, rec.steps = 2.0, 3.0, 50, 7
    return rec


FAKE = {
    "fakepeer": Peer("fakepeer", "FakePeer", "pip install fake", lambda: None, lambda: "1.0",
                     {"toy": (PeerCase("toy", "wcsph", "its set-up", _peer_run),)}),
    "absent": Peer("absent", "Absent", "pip install absent",
                   lambda: "absent is not installed; pip install absent", lambda: None, {}),
}


@pytest.fixture(scope="module")
def peer_report(tmp_path_factory):
    result = run_suite([_case()], "quick", ["wcsph"], ["cpu"])
    result.peer_runs, result.peer_notes = run_peers([_case()], "quick", ["fakepeer", "absent"],
                                                    threads=2, peers=FAKE)
    out = tmp_path_factory.mktemp("peers") / "r"
    write_report(result, out)
    return result, out


def test_peer_runs_and_notes(peer_report):
    result, _out = peer_report
    ok, failed = result.peer_runs
    assert (ok.code, ok.threads, ok.params["version"], ok.error) == ("fakepeer", 2, "1.0", None)
    assert "blew up at t = 0.94 s" in failed.error  # a failed run is kept, with its cause
    ran, note = result.peer_notes
    assert (ran["peer"], ran["status"], ran["message"]) == ("fakepeer", "ran", "its set-up")
    assert note["peer"] == "absent" and note["status"] == "not available"
    assert "pip install absent" in note["message"]
    assert all(c.passed for c in result.checks())  # peers are compared, never checked


def test_speed_csv_has_the_peer_rows(peer_report):
    result, out = peer_report
    with open(out / "speed_error.csv", newline="") as fh:
        reader = csv.DictReader(fh)
        rows = list(reader)
    assert tuple(reader.fieldnames) == SPEED_COLUMNS
    for col in ("code", "solver", "backend", "resolution", "n_fluid", "threads",
                "wall_per_sim_second", "error"):
        assert col in SPEED_COLUMNS
    peers = [r for r in rows if r["code"] == "fakepeer"]
    ours = [r for r in rows if r["code"] == "sphnumba"]
    assert len(ours) == 2 and len(peers) == 1  # the failed peer run has no speed row
    assert float(peers[0]["wall_per_sim_second"]) == 1.5 and float(peers[0]["error"]) == 0.25
    assert peers[0]["threads"] == "2"


def test_report_shows_peers_failures_and_absences(peer_report):
    result, out = peer_report
    text = (out / "report.md").read_text()
    assert "FakePeer 1.0" in text and "its set-up" in text
    assert "FAILED: PeerError: peer blew up" in text
    assert "not available" in text and "pip install absent" in text
    with open(out / "peers.csv", newline="") as fh:
        assert [(r["peer"], r["status"]) for r in csv.DictReader(fh)] == [
            ("fakepeer", "ran"), ("absent", "not available")]
    data = json.loads((out / "results.json").read_text())
    ok, failed = (RunRecord.from_dict(d) for d in data["peer_runs"])
    assert ok == result.peer_runs[0]  # (the failed run's NaN times are written as null)
    assert failed.error == result.peer_runs[1].error
    assert (out / "figures" / "toy_speed_error.png").stat().st_size > 0


# -- a real PySPH run ------------------------------------------------------------------

def _pysph_or_skip() -> str:
    try:
        exe = pysph_tools.find_pysph()
    except PeerError as e:
        pytest.skip(str(e))
    if exe is None:
        pytest.skip(f"PySPH not found: set {pysph_tools.ENV_VAR} to its virtual environment")
    return exe


@pytest.mark.slow
def test_real_pysph_dam_break(tmp_path):
    _pysph_or_skip()
    rec = pysph_cases.run_dam_break(10, 1, tmp_path)
    # the configured column: a/dx = 10 by 2a/dx = 20 particles, n^2 = 2 exactly
    assert rec.n_fluid == 200
    assert rec.params["n_squared"] == pytest.approx(2.0, abs=1e-9)
    assert rec.params["column_width"] == pytest.approx(0.5, abs=1e-9)
    assert rec.sim_time == pytest.approx(pysph_cases.end_time(0.5, G), rel=0.01)
    assert 0 < rec.wall_time <= rec.params["process_s"]
    # the front of any SPH column collapse is within 25 % of the experiment (PySPH's own
    # comparison: 9-13 % ahead); one normalised by twice the width would be 100 % ahead,
    # one that never left the wall 55 % behind
    assert rec.metrics["front_mean_rel_dev"] < 0.25


@pytest.mark.slow
def test_real_splishsplash_dam_break(tmp_path):
    from sphnumba.validation.peers import splishsplash_cases

    why = splishsplash_cases.SPLISHSPLASH.unavailable()
    if why is not None:
        pytest.skip(why)
    rec = splishsplash_cases.run_dam_break("dfsph", 10, 1, tmp_path)
    # our column: a = 0.5 m, a/dx = 10 by 2a/dx = 20 particles, n^2 = 2 exactly
    assert rec.n_fluid == 200 and rec.params["escaped"] == 0
    assert rec.params["column_width"] == pytest.approx(0.5, abs=1e-6)
    assert rec.params["n_squared"] == pytest.approx(2.0, abs=1e-6)
    assert rec.sim_time == pytest.approx(pysph_cases.end_time(0.5, G), rel=0.02)
    assert 0 < rec.wall_time <= rec.params["run_s"]
    # a front that never left the wall would be 55 % behind the table on average, one
    # normalised by twice the width 100 % ahead
    assert rec.metrics["front_mean_rel_dev"] < 0.5
