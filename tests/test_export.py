"""ParaView (.pvd + .vtu) and PySPH-layout output, and starting a run from a PySPH file.

One small 2-D dam break (200 fluid, 378 wall particles, float64 on the CPU) writes all three
formats at once; the tests compare them with each other and with the HDF5 frames. Reading
through PySPH itself runs in a subprocess with a Python that has PySPH: this interpreter if
it imports ``pysph``, else ``$SPHNUMBA_PYSPH_PYTHON`` (default /work/pysph-venv/bin/python);
those tests skip when neither works.
"""

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import h5py
import meshio
import numpy as np
import pytest

import sphnumba as s
from sphnumba.cli import main
from sphnumba.io.pysph import (
    export_pysph,
    pysph_files,
    read_pysph,
    scene_from_pysph,
    write_pysph_file,
)
from sphnumba.io.vtk import export_vtk, read_pvd

T_END, EVERY = 0.03, 0.01
FIELDS = ("pos", "vel", "rho", "p", "m", "id")


def small_scene():
    return s.make_case("dam-break-2d", dx=0.05)


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    """One run writing HDF5, VTK and PySPH layout at the same frames."""
    d = tmp_path_factory.mktemp("run")
    sim = s.Simulation(small_scene())
    h5, vtk, ps = s.HDF5Writer(d / "db.h5"), s.VTKWriter(d / "db.pvd"), s.PySPHWriter(
        d / "db_output")
    for w in (h5, vtk, ps):
        sim.add_observer(w, every_time=EVERY)
    sim.run(T_END)
    for w in (h5, vtk, ps):
        w.close()
    return {"dir": d, "sim": sim, "h5": d / "db.h5", "pvd": d / "db.pvd",
            "pysph": d / "db_output", "res": s.load(d / "db.h5")}


def frames_of(pvd):
    """{time: {block: meshio.Mesh}} of a .pvd series."""
    out = {}
    for e in read_pvd(pvd):
        out.setdefault(e["t"], {})[e["name"]] = meshio.read(e["file"])
    return out


def padded(vec):
    """(dim, n) -> (n, 3) with zeros for the missing axes."""
    out = np.zeros((vec.shape[1], 3))
    out[:, : vec.shape[0]] = vec.T
    return out


# -- VTK -------------------------------------------------------------------------------
def test_vtk_series_has_the_hdf5_frames_and_fields(run):
    res = run["res"]
    frames = frames_of(run["pvd"])
    assert len(res) == 4
    # times are written with repr, so they round-trip exactly
    assert sorted(frames) == list(res.times)
    for k, t in enumerate(res.times):
        ref = res.frame(k)
        fl = frames[t]["fluid"]
        np.testing.assert_array_equal(fl.points, padded(ref["pos"]))
        np.testing.assert_array_equal(fl.point_data["vel"], padded(ref["vel"]))
        for key in ("rho", "p", "m", "id"):
            np.testing.assert_array_equal(fl.point_data[key], ref[key])
        assert fl.cells[0].type == "vertex" and len(fl.cells[0].data) == fl.points.shape[0]


def test_walls_are_a_separate_named_block(run):
    pv = pytest.importorskip("pyvista")
    sim = run["sim"]
    reader = pv.get_reader(str(run["pvd"]))
    np.testing.assert_array_equal(reader.time_values, run["res"].times)
    reader.set_active_time_value(reader.time_values[-1])
    blocks = reader.read()
    assert blocks.n_blocks == 2
    assert blocks[0].n_points == sim.n_fluid and blocks[1].n_points == sim.n_wall
    names = {e["name"]: e["part"] for e in read_pvd(run["pvd"])}
    assert names == {"fluid": 0, "walls": 1}  # ParaView names the blocks from "name"
    last_walls = frames_of(run["pvd"])[run["res"].times[-1]]["walls"]
    wf = sim.wall_fields()
    np.testing.assert_array_equal(last_walls.points, padded(wf["pos"]))
    np.testing.assert_array_equal(last_walls.point_data["p"], wf["p"])
    assert last_walls.point_data["p"].max() > 0  # the wall pressure of that frame


def test_export_vtk_equals_the_series_written_during_the_run(run, tmp_path):
    out = export_vtk(run["h5"], tmp_path / "x.pvd")
    ran, exported = frames_of(run["pvd"]), frames_of(out)
    assert sorted(ran) == sorted(exported)
    for t in ran:
        a, b = ran[t]["fluid"], exported[t]["fluid"]
        np.testing.assert_array_equal(a.points, b.points)
        for key in ("vel", "rho", "p", "m", "id"):
            np.testing.assert_array_equal(a.point_data[key], b.point_data[key])
        np.testing.assert_array_equal(ran[t]["walls"].points, exported[t]["walls"].points)
    # the HDF5 file holds the walls once, so the export writes one wall file for all frames
    wall_files = {e["file"] for e in read_pvd(out) if e["name"] == "walls"}
    assert len(wall_files) == 1


def test_pvd_index_is_complete_after_every_frame(run, tmp_path):
    sim = run["sim"]
    w = s.VTKWriter(tmp_path / "live.pvd")
    for k in (1, 2):
        w(sim)
        entries = read_pvd(tmp_path / "live.pvd")
        assert len(entries) == 2 * k and all(e["file"].exists() for e in entries)
        assert not list(tmp_path.rglob("*.tmp"))  # no half-written file left behind


def test_vtk_output_refuses_to_overwrite_and_wrong_suffix(run, tmp_path):
    pvd = tmp_path / "a.pvd"
    pvd.write_text("keep me")
    with pytest.raises(FileExistsError, match="overwrite"):
        s.VTKWriter(pvd)
    assert pvd.read_text() == "keep me"
    (tmp_path / "b").mkdir()
    (tmp_path / "b" / "fluid_000007.vtu").write_text("old")
    with pytest.raises(FileExistsError, match="holds files"):
        s.VTKWriter(tmp_path / "b.pvd")
    with pytest.raises(ValueError, match=r"\.pvd"):
        s.VTKWriter(tmp_path / "c.vtu")
    # with overwrite the stale frame goes, so the series holds only the new frames
    w = s.VTKWriter(tmp_path / "b.pvd", overwrite=True)
    w(run["sim"])
    assert sorted(p.name for p in (tmp_path / "b").iterdir()) == ["fluid_000000.vtu",
                                                                  "walls_000000.vtu"]


# -- PySPH layout ----------------------------------------------------------------------
def test_pysph_layout_holds_the_hdf5_frames(run):
    res, sim = run["res"], run["sim"]
    files = pysph_files(run["pysph"])
    assert [p.name for p in files] == [f"db_{int(c):05d}.hdf5" for c in res.steps]
    for k, path in enumerate(files):
        ref, data = res.frame(k), read_pysph(path)
        fl, bd = data.arrays["fluid"], data.arrays["boundary"]
        np.testing.assert_array_equal(np.stack([fl["x"], fl["y"]]), ref["pos"])
        np.testing.assert_array_equal(np.stack([fl["u"], fl["v"]]), ref["vel"])
        assert not fl["z"].any() and not fl["w"].any()
        for ours, theirs in (("rho", "rho"), ("p", "p"), ("m", "m"), ("id", "gid")):
            np.testing.assert_array_equal(fl[theirs], ref[ours])
        assert np.all(fl["h"] == sim.scene.h) and not fl["tag"].any()
        np.testing.assert_array_equal(np.stack([bd["x"], bd["y"]]), res.walls["pos"])
        assert data.solver_data["t"] == res.times[k] and data.solver_data["count"] == res.steps[k]
    # what PySPH's HDF5 reader requires of every file (PYSPH_FORMAT.md)
    with h5py.File(files[0]) as f:
        assert set(f["solver_data"].attrs) >= {"t", "dt", "count"}
        for arr in f["particles"].values():
            assert "constants" in arr
            for ds in arr["arrays"].values():
                assert ds.ndim == 1
                assert set(ds.attrs) >= {"name", "type", "default", "stored", "stride"}
    info = json.loads((run["pysph"] / "db.info").read_text())
    assert info["fname"] == "db" and info["completed"] is True


def test_export_pysph_equals_the_files_written_during_the_run(run, tmp_path):
    out = export_pysph(run["h5"], tmp_path / "x_output")
    a, b = pysph_files(run["pysph"]), pysph_files(out)
    assert [p.name.replace("db_", "") for p in a] == [p.name.replace("x_", "") for p in b]
    for pa, pb in zip(a, b, strict=True):
        da, db = read_pysph(pa), read_pysph(pb)
        for key in ("x", "y", "z", "u", "v", "w", "rho", "p", "m", "h", "gid"):
            np.testing.assert_array_equal(da.arrays["fluid"][key], db.arrays["fluid"][key])
        np.testing.assert_array_equal(da.arrays["boundary"]["x"], db.arrays["boundary"]["x"])


def test_pysph_output_refuses_to_overwrite(tmp_path):
    folder = tmp_path / "r_output"
    folder.mkdir()
    (folder / "r_00000.hdf5").write_text("keep me")
    with pytest.raises(FileExistsError, match="overwrite"):
        s.PySPHWriter(folder)
    with pytest.raises(ValueError, match="folder"):
        s.PySPHWriter(tmp_path / "r.hdf5")
    assert (folder / "r_00000.hdf5").read_text() == "keep me"


# -- command line ----------------------------------------------------------------------
def test_cli_export_both_formats_and_no_silent_overwrite(run, tmp_path, capsys):
    pvd, folder = tmp_path / "e.pvd", tmp_path / "e_output"
    assert main(["export", str(run["h5"]), "--to", "vtk", "--out", str(pvd)]) == 0
    assert main(["export", str(run["h5"]), "--to", "pysph", "--out", str(folder)]) == 0
    n = len(run["res"])
    assert len({e["t"] for e in read_pvd(pvd)}) == n and len(pysph_files(folder)) == n
    capsys.readouterr()
    assert main(["export", str(run["h5"]), "--to", "vtk", "--out", str(pvd)]) == 2
    assert "exists" in capsys.readouterr().err
    assert main(["export", str(run["h5"]), "--to", "vtk", "--out", str(pvd),
                 "--overwrite"]) == 0


def test_cli_run_writes_vtk_and_pysph(tmp_path):
    common = ["run", "dam-break-2d", "--dx", "0.05", "--t-end", "0.01", "--every", "0.005",
              "--quiet"]
    pvd, folder = tmp_path / "r.pvd", tmp_path / "r_output"
    assert main(common + ["--format", "vtk", "--output", str(pvd)]) == 0
    assert main(common + ["--format", "pysph", "--output", str(folder)]) == 0
    times = sorted({e["t"] for e in read_pvd(pvd)})
    assert len(times) == 3 and times[-1] == pytest.approx(0.01, abs=1e-12)
    assert len(pysph_files(folder)) == 3
    assert read_pysph(folder).solver_data["t"] == pytest.approx(0.01, abs=1e-12)


# -- starting from a PySPH file ----------------------------------------------------------
def test_restart_from_our_pysph_file_gives_the_same_particles_and_run(run):
    orig = s.Simulation(small_scene())
    files = pysph_files(run["pysph"])
    scene = scene_from_pysph(files[0])
    assert (scene.dim, scene.dx, scene.h_factor) == (2, 0.05, orig.scene.h_factor)
    built, ref = scene.build(), orig.built
    np.testing.assert_array_equal(built.fluid_pos, ref.fluid_pos)
    np.testing.assert_array_equal(built.fluid_mass, ref.fluid_mass)
    assert built.c0 == ref.c0
    np.testing.assert_array_equal(built.lo, ref.lo)
    np.testing.assert_array_equal(built.hi, ref.hi)

    def rows(p):
        return p[:, np.lexsort(p)]

    np.testing.assert_array_equal(rows(built.wall_pos), rows(ref.wall_pos))
    np.testing.assert_array_equal(built.wall_vol, np.full(ref.n_wall, 0.05**2))
    # same particles, material and domain: the two runs agree to round-off (only the wall
    # summation order may differ); 1e-10 m is 2e-9 dx
    restarted = s.Simulation(scene)
    for sim in (orig, restarted):
        sim.run(0.01)
    assert restarted.step_count == orig.step_count
    a, b = orig.fields(), restarted.fields()
    np.testing.assert_allclose(b["pos"], a["pos"], rtol=0, atol=1e-10)
    np.testing.assert_allclose(b["vel"], a["vel"], rtol=0, atol=1e-8)


def test_restart_mid_run_keeps_the_velocities(run):
    last = pysph_files(run["pysph"])[-1]
    ref = run["res"].frame(-1)
    sim = s.Simulation(scene_from_pysph(last))
    f = sim.fields()
    np.testing.assert_array_equal(f["pos"], ref["pos"])
    np.testing.assert_array_equal(f["vel"], ref["vel"])
    assert np.abs(ref["vel"]).max() > 0.05  # the column is falling: velocities matter here


def lattice(lo, hi, dx):
    axes = [np.arange(a + dx / 2, b - 1e-9, dx) for a, b in zip(lo, hi, strict=True)]
    return np.stack([g.ravel() for g in np.meshgrid(*axes, indexing="ij")])


def foreign_file(path, dim, dx, hdx=1.3, rho=1000.0, ghosts=0):
    """A file in PySPH's layout as PySPH's examples build them (no sphnumba attributes):
    a fluid block on a dx lattice, m = rho dx^d, h = hdx dx, a floor of wall particles."""
    up = (0.0,) * (dim - 1)
    fpos = lattice(up + (0.0,), (0.5,) * (dim - 1) + (0.5,), dx)
    wpos = lattice((-3 * dx,) * (dim - 1) + (-3 * dx,), (0.5 + 3 * dx,) * (dim - 1) + (0.0,),
                   dx)

    def props(pos, n_ghost):
        n = pos.shape[1]
        pos = np.concatenate([pos, np.full((dim, n_ghost), 9.0)], axis=1)
        n += n_ghost
        p = {c: (pos[a] if a < dim else np.zeros(n)) for a, c in enumerate("xyz")}
        p.update(u=np.zeros(n), v=np.zeros(n), w=np.zeros(n), rho=np.full(n, rho),
                 m=np.full(n, rho * dx**dim), h=np.full(n, hdx * dx), p=np.zeros(n))
        p["tag"] = np.r_[np.zeros(n - n_ghost), np.full(n_ghost, 2)].astype(np.int32)
        return p

    write_pysph_file(path, {"fluid": props(fpos, ghosts), "solid": props(wpos, 0)},
                     {"t": 0.0, "dt": 1e-4, "count": 0})
    return fpos, wpos


@pytest.mark.parametrize("dim", [2, 3])
def test_scene_from_a_foreign_file_derives_dim_dx_h(tmp_path, dim):
    path = tmp_path / f"case{dim}_00000.hdf5"
    fpos, wpos = foreign_file(path, dim, dx=0.1, ghosts=3)
    scene = scene_from_pysph(path)
    assert scene.dim == dim
    assert scene.dx == pytest.approx(0.1, rel=1e-12) and scene.h_factor == pytest.approx(1.3)
    built = scene.build()
    np.testing.assert_array_equal(built.fluid_pos, fpos)  # ghosts (tag 2) dropped
    np.testing.assert_array_equal(built.wall_pos, wpos)  # the "solid" array became walls
    np.testing.assert_allclose(built.wall_vol, 0.1**dim, rtol=1e-12)


def test_scene_from_pysph_explains_what_it_cannot_use(tmp_path):
    path = tmp_path / "c_00000.hdf5"
    foreign_file(path, 2, dx=0.1, hdx=3.0)
    with pytest.raises(s.SceneError, match="h_factor"):
        scene_from_pysph(path)
    assert scene_from_pysph(path, h_factor=1.5).h_factor == 1.5
    foreign_file(path, 2, dx=0.1, rho=500.0)
    with pytest.raises(s.SceneError, match="rho0"):
        scene_from_pysph(path)
    with pytest.raises(ValueError, match="fluid_array"):
        scene_from_pysph(path, fluid_array="water")
    with pytest.raises(FileNotFoundError):
        scene_from_pysph(tmp_path / "missing.hdf5")


def test_particle_scene_checks_its_arrays():
    with pytest.raises(s.SceneError, match="fluid_pos must have shape"):
        s.ParticleScene(dim=2, dx=0.1, fluid_pos=np.zeros((3, 4)))
    with pytest.raises(s.SceneError, match="fluid_mass must be > 0"):
        s.ParticleScene(dim=2, dx=0.1, fluid_pos=np.zeros((2, 2)), fluid_mass=[1.0, 0.0])
    sc = s.ParticleScene(dim=2, dx=0.1, fluid_pos=np.zeros((2, 2)))
    with pytest.raises(s.SceneError, match="explicit particles"):
        sc.add_block(lo=(0, 0), hi=(1, 1))


# -- PySPH itself ------------------------------------------------------------------------
def pysph_python():
    for exe in (sys.executable, os.environ.get("SPHNUMBA_PYSPH_PYTHON",
                                               "/work/pysph-venv/bin/python")):
        if exe and Path(exe).exists():
            ok = subprocess.run([exe, "-c", "import pysph.solver.utils, h5py"],
                                capture_output=True).returncode == 0
            if ok:
                return exe
    return None


@pytest.fixture(scope="module")
def pysph_exe():
    exe = pysph_python()
    if exe is None:
        pytest.skip("PySPH is not importable (pip install '.[pysph]' or set "
                    "SPHNUMBA_PYSPH_PYTHON)")
    return exe


def in_pysph(exe, code, cwd):
    res = subprocess.run([exe, "-c", textwrap.dedent(code)], capture_output=True, text=True,
                         cwd=cwd, env={k: v for k, v in os.environ.items()
                                       if k not in ("PYTHONPATH", "VIRTUAL_ENV")})
    assert res.returncode == 0, res.stderr
    return res


def test_pysph_load_reads_our_files(pysph_exe, run, tmp_path):
    code = f"""
        import numpy as np
        from pysph.solver.utils import get_files, load
        out = {{}}
        for k, f in enumerate(get_files({str(run['pysph'])!r})):
            d = load(f)
            out[f"t_{{k}}"] = d["solver_data"]["t"]
            for name, pa in d["arrays"].items():
                for prop in ("x", "y", "z", "u", "v", "w", "rho", "p", "m", "h", "gid"):
                    # a copy: pa.get gives a view that dies with the particle array
                    out[f"{{k}}_{{name}}_{{prop}}"] = pa.get(prop).copy()
        np.savez("loaded.npz", **out)
    """
    in_pysph(pysph_exe, code, tmp_path)
    got = np.load(tmp_path / "loaded.npz")
    for k, path in enumerate(pysph_files(run["pysph"])):
        ours = read_pysph(path)
        assert float(got[f"t_{k}"]) == ours.solver_data["t"]
        for name, props in ours.arrays.items():
            for prop in ("x", "y", "z", "u", "v", "w", "rho", "p", "m", "h", "gid"):
                np.testing.assert_array_equal(got[f"{k}_{name}_{prop}"], props[prop])


def test_pysph_dump_vtk_and_dump_xdmf_read_our_files(pysph_exe, run, tmp_path):
    folder = tmp_path / "db_output"
    export_pysph(run["h5"], folder)
    code = f"""
        from pysph.solver.vtk_output import main as dump_vtk
        from pysph.tools.dump_xdmf import main as dump_xdmf
        dump_vtk(["-d", "vtk", {str(folder)!r}])
        dump_xdmf([{str(folder)!r}])
    """
    in_pysph(pysph_exe, code, tmp_path)
    last = pysph_files(folder)[-1]
    m = meshio.read(tmp_path / "vtk" / last.name.replace("db_", "db_fluid_").replace(
        ".hdf5", ".vtu"))
    ref = run["res"].frame(-1)
    np.testing.assert_array_equal(m.points, padded(ref["pos"]))
    np.testing.assert_array_equal(m.point_data["rho"].ravel(), ref["rho"])  # pyvisfile: (n, 1)
    pv = pytest.importorskip("pyvista")
    reader = pv.get_reader(str(folder / "pa_fluid.xdmf"))
    np.testing.assert_allclose(reader.time_values, run["res"].times, rtol=1e-12)
    reader.set_active_time_value(reader.time_values[-1])
    grid = reader.read()[0]
    np.testing.assert_allclose(grid.points, padded(ref["pos"]), rtol=0, atol=1e-6)


def test_scene_from_a_file_pysph_wrote(pysph_exe, tmp_path):
    code = """
        import numpy as np
        from pysph.base.utils import get_particle_array_wcsph
        from pysph.solver.utils import dump
        dx, hdx, rho0 = 0.05, 1.3, 1000.0
        xf, yf = np.mgrid[dx / 2:0.5:dx, dx / 2:1.0:dx]
        xs, ys = np.mgrid[-2.5 * dx:1.5:dx, -2.5 * dx:0:dx]
        def pa(name, x, y):
            x, y = x.ravel(), y.ravel()
            return get_particle_array_wcsph(name=name, x=x, y=y, m=np.full(x.size, rho0 * dx**2),
                                            rho=np.full(x.size, rho0),
                                            h=np.full(x.size, hdx * dx))
        fluid, solid = pa("fluid", xf, yf), pa("boundary", xs, ys)
        dump("db_00000.hdf5", [fluid, solid], dict(t=0.0, dt=1e-4, count=0))
        np.savez("made.npz", f=np.stack([fluid.x, fluid.y]), w=np.stack([solid.x, solid.y]))
    """
    in_pysph(pysph_exe, code, tmp_path)
    made = np.load(tmp_path / "made.npz")
    scene = scene_from_pysph(tmp_path / "db_00000.hdf5")
    assert scene.dim == 2 and scene.dx == pytest.approx(0.05, rel=1e-12)
    sim = s.Simulation(scene)
    assert (sim.n_fluid, sim.n_wall) == (made["f"].shape[1], made["w"].shape[1])
    np.testing.assert_array_equal(sim.fields()["pos"], made["f"])
    sim.run(0.005)
    f = sim.fields()
    # a column released from rest moves far less than a particle spacing in 5 ms
    # (free fall: g t^2 / 2 = 0.12 mm)
    assert np.isfinite(f["pos"]).all()
    assert np.abs(f["pos"] - made["f"]).max() < 0.05 * scene.dx
