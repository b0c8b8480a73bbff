"""Checkpoint/restart and nothing lost: kills, Ctrl-C, failed steps, full disks.

The command-line runs are a small 2D dam break (200 fluid particles) on one thread:
the stopped ones are subprocesses, started together so that their Numba compiles
overlap; the uninterrupted reference runs in this process meanwhile, and then resumes
each stopped run (another process than the one that wrote its checkpoint). Bitwise
equality holds on the CPU backend in float64: every gather sums in a fixed order and
the only reductions are maxima, so a restored state steps exactly as the original did.
"""

import contextlib
import io
import os
import resource
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import h5py
import numba
import numpy as np
import pytest

import sphnumba as s
from sphnumba import checkpoint as ck
from sphnumba.cli import main
from sphnumba.physics import params as P
from sphnumba.solvers import SOLVERS
from sphnumba.solvers.wcsph import WCSPH

ROOT = Path(__file__).resolve().parents[1]
CASE = ["dam-break-2d", "--dx", "0.05", "--neighbours", "linked_list"]
T_END = 0.3  # [s], about 830 steps
EVERY = 0.01  # frame interval [s]
CKPT_EVERY = 0.02  # checkpoint interval [s]
T_STOP = 0.1  # kill / interrupt once a checkpoint at least this late exists [s]
# file-size limit imposed on the "disk full" run at T_STOP: a new checkpoint fits
# (estimated 121 kB + 64 kB margin), another frame (21 kB + 64 kB) in the output,
# by then about 200 kB, does not
FSIZE_LIMIT = 224 * 1024


# -- helpers --------------------------------------------------------------------------------
def cli(args, **kw) -> subprocess.Popen:
    env = dict(os.environ, PYTHONPATH=str(ROOT), NUMBA_NUM_THREADS="1")
    # the run is the foreground job of a terminal: SIGINT at its default disposition (a
    # suite started in the background of a non-interactive shell inherits it ignored, and
    # the CLI then rightly leaves Ctrl-C to the shell)
    return subprocess.Popen([sys.executable, "-m", "sphnumba.cli", *map(str, args)], env=env,
                            cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, preexec_fn=_default_sigint, **kw)


def _default_sigint() -> None:
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def run_args(out: Path) -> list:
    args = ["run", *CASE, "--t-end", T_END, "--every", EVERY, "--checkpoint-every",
            CKPT_EVERY, "--output", out, "--quiet"]
    return [str(a) for a in args]


def checkpoint_time(path: Path) -> float | None:
    try:
        with h5py.File(path, "r", locking=False) as f:
            return float(f.attrs["t"])
    except (OSError, KeyError):
        return None


def finish(proc: subprocess.Popen, timeout: float = 300) -> dict:
    out, err = proc.communicate(timeout=timeout)
    return {"rc": proc.returncode, "stderr": err, "stdout": out}


def same_bits(a, b) -> bool:
    a, b = np.asarray(a), np.asarray(b)
    return a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes()


def assert_same_state(a: dict, b: dict) -> None:
    """Two ``read_checkpoint`` results hold the same state, bit for bit."""
    assert (a["t"], a["dt"], a["step"]) == (b["t"], b["dt"], b["step"])
    for part in ("fluid", "walls"):
        assert list(a[part]) == list(b[part])
        for name in a[part]:
            assert same_bits(a[part][name], b[part][name]), f"{part}.{name} differs"
    assert a["neighbours"].keys() == b["neighbours"].keys()
    for name, v in a["neighbours"].items():
        assert same_bits(v, b["neighbours"][name]), f"neighbours.{name} differs"
    assert a["state"].keys() == b["state"].keys()
    for part, state in a["state"].items():
        assert state.keys() == b["state"][part].keys()
        for name, v in state.items():
            assert same_bits(v, b["state"][part][name]), f"{part}.{name} differs"


def frames(path: Path) -> list[dict]:
    """Every frame of an output file, as stored (particles in the solver's order)."""
    r = s.load(path)
    return [r.frame(k, sort_by_id=False) for k in range(len(r))]


def assert_same_frames(got: list[dict], ref: list[dict]) -> None:
    for k, (a, b) in enumerate(zip(got, ref, strict=False)):
        assert a.keys() == b.keys(), f"frame {k}"
        for key in a:
            assert same_bits(a[key], b[key]), f"frame {k}: {key} differs"


# -- the command-line runs ------------------------------------------------------------------
@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """A reference run; a run killed (SIGKILL), one interrupted (SIGINT) and one whose
    disk fills up (its file-size limit lowered from outside), all mid-way, then each of
    those three resumed."""
    d = tmp_path_factory.mktemp("runs")
    procs = {name: cli(run_args(d / f"{name}.h5")) for name in ("kill", "int", "full")}

    def fill_disk(p):
        resource.prlimit(p.pid, resource.RLIMIT_FSIZE, (FSIZE_LIMIT, FSIZE_LIMIT))

    stop = {"kill": lambda p: p.send_signal(signal.SIGKILL),
            "int": lambda p: p.send_signal(signal.SIGINT), "full": fill_disk}
    deadline = time.monotonic() + 300
    while stop and time.monotonic() < deadline:
        for name in list(stop):
            t = checkpoint_time(d / f"{name}.ckpt.h5")
            if t is not None and t >= T_STOP:
                stop.pop(name)(procs[name])
            elif procs[name].poll() is not None:
                pytest.fail(f"{name} run ended before it was stopped: "
                            f"{procs[name].communicate()[1]}")
        time.sleep(0.005)
    out = {name: finish(p) for name, p in procs.items()}
    for name in ("kill", "int", "full"):  # what each stopped run left behind
        for suffix in (".h5", ".ckpt.h5"):
            shutil.copy(d / f"{name}{suffix}", d / f"{name}-stopped{suffix}")
    threads = numba.get_num_threads()
    numba.set_num_threads(1)  # as in the subprocesses
    try:
        out["ref"] = {"rc": main(run_args(d / "ref.h5"))}
        # each stopped run resumed here, in another process than the one that wrote its
        # checkpoint (as a user resumes), on the loops the reference run compiled
        for name in ("kill", "int", "full"):
            err = io.StringIO()
            with contextlib.redirect_stderr(err):
                rc = main(["resume", str(d / f"{name}.ckpt.h5"), "--quiet"])
            out[f"{name}-resumed"] = {"rc": rc, "stderr": err.getvalue()}
    finally:
        numba.set_num_threads(threads)
    out["dir"] = d
    return out


def test_reference_run_completes_with_a_final_checkpoint(runs):
    assert runs["ref"]["rc"] == 0
    data = ck.read_checkpoint(runs["dir"] / "ref.ckpt.h5")
    assert data["t"] == pytest.approx(T_END, abs=1e-12)
    assert len(s.load(runs["dir"] / "ref.h5")) == round(T_END / EVERY) + 1


def test_killed_run_leaves_every_frame_readable(runs):
    assert runs["kill"]["rc"] == -signal.SIGKILL
    d = runs["dir"]
    stopped = ck.read_checkpoint(d / "kill-stopped.ckpt.h5")  # the last complete checkpoint
    got = frames(d / "kill-stopped.h5")
    # every frame flushed before the kill is there: at least those the checkpoint counted
    assert len(got) >= stopped["observers"][0]["state"]["frames"] >= round(T_STOP / EVERY)
    assert_same_frames(got, frames(d / "ref.h5"))


def test_resume_after_kill_is_bitwise_identical(runs):
    d = runs["dir"]
    assert runs["kill-resumed"]["rc"] == 0, runs["kill-resumed"]["stderr"]
    assert ck.read_checkpoint(d / "kill-stopped.ckpt.h5")["t"] < T_END - 0.05
    assert_same_state(ck.read_checkpoint(d / "kill.ckpt.h5"),
                      ck.read_checkpoint(d / "ref.ckpt.h5"))
    ref = frames(d / "ref.h5")
    got = frames(d / "kill.h5")
    assert len(got) == len(ref)
    assert_same_frames(got, ref)


def test_ctrl_c_stops_after_the_step_with_a_frame_and_a_checkpoint(runs):
    d = runs["dir"]
    r = runs["int"]
    assert r["rc"] == 130, r["stderr"]
    assert "interrupted (Ctrl-C)" in r["stderr"] and "sphnumba resume" in r["stderr"]
    data = ck.read_checkpoint(d / "int-stopped.ckpt.h5")
    last = s.load(d / "int-stopped.h5")
    # the checkpoint holds the state of the last frame, taken at the interrupted step
    assert last.steps[-1] == data["step"] and last.times[-1] == data["t"] < T_END
    final = last.frame(-1, sort_by_id=False)
    assert same_bits(final["pos"], data["fluid"]["pos"])
    assert same_bits(final["vel"], data["fluid"]["vel"])
    # resuming drops that extra frame and continues as if never interrupted
    assert runs["int-resumed"]["rc"] == 0, runs["int-resumed"]["stderr"]
    assert_same_state(ck.read_checkpoint(d / "int.ckpt.h5"),
                      ck.read_checkpoint(d / "ref.ckpt.h5"))
    ref = frames(d / "ref.h5")
    got = frames(d / "int.h5")
    assert len(got) == len(ref)
    assert_same_frames(got, ref)


def test_full_disk_stops_cleanly_and_keeps_what_was_written(runs):
    d = runs["dir"]
    r = runs["full"]
    assert r["rc"] == 2, r["stderr"]
    assert "file-size limit" in r["stderr"] and "sphnumba resume" in r["stderr"]
    got = frames(d / "full-stopped.h5")  # readable, every frame whole
    ref = frames(d / "ref.h5")
    assert 3 <= len(got) < len(ref)
    assert_same_frames(got, ref)
    data = ck.read_checkpoint(d / "full-stopped.ckpt.h5")
    assert data["t"] <= s.load(d / "full-stopped.h5").times[-1]
    assert runs["full-resumed"]["rc"] == 0, runs["full-resumed"]["stderr"]
    assert_same_state(ck.read_checkpoint(d / "full.ckpt.h5"),
                      ck.read_checkpoint(d / "ref.ckpt.h5"))
    assert_same_frames(frames(d / "full.h5"), ref)


# -- the Python API -------------------------------------------------------------------------
class HistorySolver(WCSPH):
    """WCSPH plus state that only history determines: a registered field (last step's
    pressure, permuted by sorts) and a plain counter behind the state_dict hook."""

    name = "history-test"

    def __init__(self, sim, **options):
        super().__init__(sim, **options)
        sim.fluid.register("p_prev", dtype=sim.dtype, unit="Pa")
        self.evaluations = 0

    def accelerations(self, dt):
        f = self.sim.fluid
        f["p_prev"][:] = f["p"]
        self.evaluations += 1
        return super().accelerations(dt)

    def state_dict(self):
        return {"evaluations": self.evaluations}

    def load_state_dict(self, state):
        self.evaluations = state["evaluations"]


@pytest.fixture
def history_solver(monkeypatch):
    monkeypatch.setitem(SOLVERS, HistorySolver.name, HistorySolver)


def small(**kw) -> s.Simulation:
    kw.setdefault("neighbours", "linked_list")
    return s.Simulation(s.make_case("dam-break-2d", dx=0.05), **kw)


def test_api_resume_restores_history_bit_for_bit(tmp_path, history_solver):
    kw = dict(solver=HistorySolver.name, skin=0.01, rebuild_every=4, reorder_every=3)
    a = small(**kw)
    rng = np.random.default_rng(7)
    # stir, so that particles change cells and the reorders change the particle order
    a.fluid["vel"][:] = rng.normal(scale=1.0, size=a.fluid["vel"].shape)
    # then step on until the state depends on history: a stale cell structure (built
    # from older positions) and a reorder not yet due
    while a.step_count < 60 or a.neigh.since_rebuild == 0 or a.neigh.rebuilds % 3 == 0:
        a.step()
    steps, a_rebuilds = a.step_count, a.neigh.rebuilds
    a.checkpoint(tmp_path / "mid.h5")
    for _ in range(40):
        a.step()
    a.checkpoint(tmp_path / "end.h5")
    b = s.Simulation.resume(tmp_path / "mid.h5")
    mid = ck.read_checkpoint(tmp_path / "mid.h5")
    # construction primed the solver (one evaluation) and rebuilt the search: the restore
    # overrode both
    assert b.solver.evaluations == 1 + steps and b.neigh.rebuilds == a_rebuilds
    assert b.neigh.since_rebuild == mid["neighbours"]["since_rebuild"] > 0
    assert "p_prev" in mid["fluid"]
    for _ in range(40):
        b.step()
    b.checkpoint(tmp_path / "end-resumed.h5")
    assert_same_state(ck.read_checkpoint(tmp_path / "end-resumed.h5"),
                      ck.read_checkpoint(tmp_path / "end.h5"))


def test_failed_step_saves_its_state_and_says_where(tmp_path):
    sim = small(dt=0.01)  # CFL ~ 7: particles fly out of the domain within 3 steps
    cp = sim.enable_checkpoints(tmp_path / "run.h5", every_time=0.01)
    with pytest.raises(s.SimulationError) as e:
        sim.run(1.0)
    msg = str(e.value)
    assert "left the domain" in msg and "id " in msg and f"step {sim.step_count + 1}" in msg
    assert str(cp.failure_path) in msg and f"last good checkpoint is {cp.path}" in msg
    failed = ck.read_checkpoint(cp.failure_path)
    assert failed["header"]["failed"] and failed["step"] == sim.step_count
    assert same_bits(failed["fluid"]["pos"], sim.fluid.host("pos"))
    good = ck.read_checkpoint(cp.path)
    assert good["step"] == sim.step_count and not good["header"]["failed"]
    assert np.all(np.isfinite(good["fluid"]["pos"]))
    with pytest.raises(ck.CheckpointError, match="failed step"):
        s.Simulation.resume(cp.failure_path)
    assert s.Simulation.resume(cp.failure_path, allow_failed=True).step_count == sim.step_count


def test_interrupted_checkpoint_write_keeps_the_previous_one(tmp_path, monkeypatch):
    sim = small()
    path = tmp_path / "c.h5"
    sim.checkpoint(path)
    before = path.read_bytes()
    sim.step()

    def broken(group, tree):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(ck, "write_tree", broken)
    with pytest.raises(OSError, match="No space"):
        ck.save_checkpoint(sim, path)
    assert path.read_bytes() == before and not (tmp_path / "c.h5.tmp").exists()


def test_not_enough_disk_space_fails_before_the_run(tmp_path, capsys):
    out = tmp_path / "big.h5"
    # 1e9 frames of 200 particles: terabytes, more than any disk here
    rc = main(["run", *CASE, "--t-end", "1e6", "--every", "1e-3", "--output", str(out),
               "--quiet"])
    err = capsys.readouterr().err
    assert rc == 2 and "not enough disk space" in err and "are free" in err
    assert "frames x 200 particles x 6 fields" in err
    assert not out.exists() and not (tmp_path / "big.ckpt.h5").exists()


def test_bad_checkpoint_paths_fail_before_any_work(tmp_path, capsys):
    out = tmp_path / "a.h5"
    rc = main(["run", *CASE, "--output", str(out), "--checkpoint",
               str(tmp_path / "missing" / "c.h5")])
    assert rc == 2 and "does not exist" in capsys.readouterr().err
    (tmp_path / "a.ckpt.h5").write_bytes(b"an older checkpoint")
    rc = main(["run", *CASE, "--output", str(out), "--checkpoint-every", "0.01"])
    assert rc == 2 and "exists" in capsys.readouterr().err
    assert (tmp_path / "a.ckpt.h5").read_bytes() == b"an older checkpoint"
    assert main(["resume", str(tmp_path / "a.ckpt.h5")]) == 2
    assert "not a readable HDF5 file" in capsys.readouterr().err


def test_resume_refuses_an_output_file(tmp_path):
    sim = small()
    w = s.HDF5Writer(tmp_path / "o.h5")
    w(sim)
    w.close()
    with pytest.raises(ck.CheckpointError, match="not a sphnumba checkpoint"):
        s.Simulation.resume(tmp_path / "o.h5")


@pytest.mark.cuda
def test_cuda_restore_is_exact_and_steps_on_alike(tmp_path):
    # device sorts bin particles with atomics, so the order inside a cell (and with it
    # the summation order) may differ between runs: after the exact restore, compare
    # within float32 rounding over a few steps
    a = s.Simulation(s.make_case("dam-break-2d", dx=0.1), backend="cuda")
    for _ in range(3):
        a.step()
    a.checkpoint(tmp_path / "c.h5")
    b = s.Simulation.resume(tmp_path / "c.h5")
    saved = ck.read_checkpoint(tmp_path / "c.h5")
    for name, v in saved["fluid"].items():
        assert same_bits(b.fluid.host(name), v), name
    assert (b.t, b.dt, b.step_count) == (a.t, a.dt, a.step_count)
    steps, dt = 3, a.dt
    for _ in range(steps):
        a.step()
        b.step()
    fa, fb = a.fields(), b.fields()
    for k in ("pos", "rho"):
        np.testing.assert_allclose(fb[k], fa[k], rtol=1e-5, atol=1e-6 * np.abs(fa[k]).max())
    # velocities: the float32 rounding of the density (eps rho0) goes through the Tait
    # slope c0^2 into the pressure gradient, ~ c0^2 eps dt / h a step (10x allowed, as in
    # test_cuda_backend.py::test_one_step_equals_cpu), over the steps compared; an H100
    # (session 12) differed by 6.8e-7 m/s, above 1e-6 of the largest speed
    c0_sq = 7 * a.prm_host[P.TAIT_B] / a.scene.fluid.rho0
    bound = steps * 10 * c0_sq * np.finfo(np.float32).eps * dt / a.scene.h
    assert np.abs(fb["vel"] - fa["vel"]).max() <= bound


def test_resume_names_the_observers_it_cannot_rebuild(tmp_path, capsys):
    sim = small()
    seen = []
    sim.add_observer(lambda s_: seen.append(s_.t), every_steps=1)
    sim.add_observer(s.HDF5Writer(tmp_path / "o.h5"), every_steps=2)
    sim.run(0.002)
    sim.checkpoint(tmp_path / "c.h5")
    assert main(["resume", str(tmp_path / "c.h5")]) == 2  # cannot continue all outputs
    assert "<lambda> cannot be rebuilt" in capsys.readouterr().err
    with pytest.warns(UserWarning, match="<lambda>.* not restored"):
        b = s.Simulation.resume(tmp_path / "c.h5")
    assert [n.rsplit(".", 1)[-1] for n in b.unrestored_observers] == ["<lambda>"]
    assert [type(ob.fn).__name__ for ob in b._observers] == ["HDF5Writer"]
    assert b._observers[0].fn.frames == sim._observers[1].fn.frames


def test_writer_resumed_drops_what_came_after_the_checkpoint(tmp_path):
    sim = small()
    w = s.HDF5Writer(tmp_path / "o.h5")
    w(sim)
    # an appendable series beside the frames (per-step logs are kept this way)
    w._file.create_group("log").create_dataset("x", data=[1.0, 2.0], maxshape=(None,))
    state = w.state_dict()
    sim.step()
    w(sim)
    w._file["log/x"].resize(5, axis=0)
    w.close()
    w2 = s.HDF5Writer.from_state_dict(state)
    sim.step()
    w2(sim)
    w2.close()
    r = s.load(tmp_path / "o.h5")
    assert list(r.steps) == [0, 2]
    with h5py.File(tmp_path / "o.h5", "r") as f:
        assert list(f["log/x"][()]) == [1.0, 2.0]


def test_iisph_resume_reads_its_errors_from_the_same_sweeps(tmp_path):
    # IISPH reads the error only from half the last step's sweep count on, so the count
    # is state: a restart that lost it would read (and stop) from sweep 2
    a = small(solver="iisph")
    for _ in range(12):
        a.step()
    last = a.solver._last_iterations
    assert last >= 4  # the first readings of the next step are skipped
    a.checkpoint(tmp_path / "mid.h5")
    for _ in range(10):
        a.step()
    a.checkpoint(tmp_path / "end.h5")
    b = s.Simulation.resume(tmp_path / "mid.h5")
    assert b.solver._last_iterations == last
    for _ in range(10):
        b.step()
    b.checkpoint(tmp_path / "end-resumed.h5")
    assert_same_state(ck.read_checkpoint(tmp_path / "end-resumed.h5"),
                      ck.read_checkpoint(tmp_path / "end.h5"))
