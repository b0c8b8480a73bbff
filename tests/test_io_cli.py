"""HDF5 output, reading back, and the command line, end to end."""

import subprocess
import sys

import h5py
import numpy as np
import pytest

import sphnumba as s
from sphnumba.cli import main


def small_scene():
    return s.make_case("dam-break-2d", dx=0.05)


def test_hdf5_round_trip(tmp_path):
    path = tmp_path / "run.h5"
    sim = s.Simulation(small_scene())
    w = s.HDF5Writer(path)
    sim.add_observer(w, every_time=0.01)
    sim.run(0.03)
    w.close()
    r = s.load(path)
    assert len(r) == 4 and np.allclose(r.times, [0, 0.01, 0.02, 0.03], atol=2 * sim.dt)
    last = r.frame(-1)
    now = sim.fields()
    for k in ("pos", "vel", "rho", "p", "m", "id"):
        np.testing.assert_array_equal(last[k], now[k])
    assert last["step"] == sim.step_count
    assert r.scene.dx == sim.scene.dx and r.run["solver"] == "wcsph"
    assert r.walls["pos"].shape == (2, sim.n_wall)


def test_frames_are_readable_while_the_run_goes_on(tmp_path):
    path = tmp_path / "live.h5"
    sim = s.Simulation(small_scene())
    w = s.HDF5Writer(path)
    sim.add_observer(w, every_steps=5)
    sim.run(0.005)
    # the writer keeps the file open; every frame written is already flushed
    with h5py.File(path, "r", locking=False) as f:
        assert len(f["frames"]) == w.frames
    w.close()


def test_no_silent_overwrite(tmp_path):
    path = tmp_path / "exists.h5"
    path.write_bytes(b"keep me")
    with pytest.raises(FileExistsError, match="overwrite"):
        s.HDF5Writer(path)
    assert path.read_bytes() == b"keep me"
    s.HDF5Writer(path, overwrite=True)


def test_unwritable_output_folder_fails_before_work(tmp_path):
    with pytest.raises(FileNotFoundError, match="does not exist"):
        s.HDF5Writer(tmp_path / "missing" / "x.h5")


def test_reader_rejects_foreign_files(tmp_path):
    path = tmp_path / "other.h5"
    with h5py.File(path, "w") as f:
        f.attrs["format"] = "something else"
    with pytest.raises(ValueError, match="not a sphnumba file"):
        s.load(path)


def test_cli_cases_lists_the_cases(capsys):
    assert main(["cases"]) == 0
    out = capsys.readouterr().out
    for name in ("hydrostatic-tank-2d", "hydrostatic-tank-3d", "dam-break-2d", "dam-break-3d"):
        assert name in out


def test_cli_run_end_to_end(tmp_path):
    out = tmp_path / "db.h5"
    cmd = [sys.executable, "-m", "sphnumba.cli", "run", "dam-break-2d", "--dx", "0.05",
           "--t-end", "0.05", "--output", str(out), "--every", "0.01"]
    res = subprocess.run(cmd, capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    assert "steps/s" in res.stderr and "done:" in res.stderr
    code = (f"import sphnumba as s; r = s.load({str(out)!r}); "
            "print(r.times[-1], r.frame(-1)['p'].max())")
    res2 = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          check=True)
    t, pmax = map(float, res2.stdout.split())
    assert t == pytest.approx(0.05, abs=1e-3) and pmax > 0
    # a second run refuses to overwrite
    res3 = subprocess.run(cmd, capture_output=True, text=True)
    assert res3.returncode == 2 and "exists" in res3.stderr


def test_cli_rejects_bad_arguments(tmp_path, capsys):
    assert main(["run", "dam-break-2d", "--dx", "-1", "--output", str(tmp_path / "x.h5")]) == 2
    assert "dx must be finite and > 0" in capsys.readouterr().err
