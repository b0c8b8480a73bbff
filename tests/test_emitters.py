"""Emitters: fluid entering through nozzles during a run (``sphnumba.scene.emitters``,
``sphnumba.emission``), and the particle capacity growing under them.

The main scene is 2-D and small: a 0.4 m tank holding a 6 cm pool (60 particles, dx =
2 cm) and two jets falling from 20 cm, a vertical one through a slot 4 dx wide (layers of
4 particles) and a tilted one through a slot 4.5 dx wide (layers of 4 and 5 particles in
turn: the case where the slot is not a whole number of dx). It runs to t = 0.15 s, past
the jets' impact on the pool, with WCSPH (writing HDF5, VTK and PySPH frames) and with
IISPH, both on the CPU in float64. The tests run on one Numba thread (see ``one_thread``).
``NUMBA_ENABLE_CUDASIM=1 python -m pytest -m cuda tests/test_emitters.py`` runs the
CUDA comparison.
"""

import json
import math

import meshio
import numba
import numpy as np
import pytest

import sphnumba as s
from sphnumba import checkpoint as ck
from sphnumba.cpu import copy_prefix, write_slice
from sphnumba.io.pysph import pysph_files, read_pysph
from sphnumba.io.vtk import read_pvd
from sphnumba.scene.emitters import nozzle_lattice
from sphnumba.scene.files import (
    Limits,
    RunSettings,
    SceneFileError,
    loads_scene,
    save_scene_file,
)

DX = 0.02  # [m]
RHO0 = 1000.0  # [kg/m^3]
MASS = RHO0 * DX**2  # particle mass [kg/m]
# [s]: no layer is due exactly at T_END (0.15 s was one for the 0.8 m/s jet, a tie that
# the rounding of the summed steps decided)
T_END = 0.155
EVERY = 0.03  # frame interval [s]


@pytest.fixture(scope="module", autouse=True)
def one_thread():
    """These cases have 20-200 particles: one thread runs each parallel loop in
    microseconds, where waking the thread pool of this shared machine costs milliseconds."""
    before = numba.get_num_threads()
    numba.set_num_threads(1)
    yield
    numba.set_num_threads(before)


def jet_scene() -> s.Scene:
    sc = s.Scene(dim=2, dx=DX, fluid=s.Fluid(rho0=RHO0, alpha=0.1), name="two-jets")
    sc.add_tank(lo=(0.0, 0.0), hi=(0.4, 0.4))
    sc.add_block(lo=(0.0, 0.0), hi=(0.4, 0.06))
    sc.add_emitter(position=(0.12, 0.2), direction=(0.0, -1.0), speed=1.0, size=4 * DX)
    sc.add_emitter(position=(0.3, 0.2), direction=(-0.3, -1.0), speed=0.8, rate=0.8 * 4.5 * DX)
    return sc


def min_distance(a: np.ndarray, b: np.ndarray) -> float:
    """Smallest distance [m] between points a (dim, k) and b (dim, n), zero pairs (a point
    with itself) left out."""
    d = np.sqrt(((a[:, :, None] - b[:, None, :]) ** 2).sum(axis=0))
    d[d == 0] = np.inf
    return float(d.min())


class Monitor:
    """Progress callable recording, after every step: time, count, capacity, total mass,
    the largest density, NaNs; after each entry, the new particles' distance to every
    other particle, and at the step after it their density (their first evaluation)."""

    def __init__(self, sim):
        self.n = sim.n_fluid
        self.rows = [(sim.t, sim.n_fluid, sim.fluid.capacity, float(sim.fluid.host("m").sum()))]
        self.entry_distance, self.entry_rho, self.converged = [], [], []
        self.rho_max, self.finite, self.new_ids = 0.0, True, None

    def __call__(self, sim, t_end):
        f = sim.fluid
        pos, rho, ids = f.host("pos"), f.host("rho"), f.host("id")
        self.finite &= bool(np.isfinite(pos).all() and np.isfinite(f.host("vel")).all())
        if self.new_ids is not None:
            self.entry_rho.append(float(rho[np.isin(ids, self.new_ids)].max()))
            self.new_ids = None
        self.rho_max = max(self.rho_max, float(rho.max()))
        self.converged.append(sim.diagnostics.get("converged", True))
        if f.n > self.n:
            new = ids >= self.n  # ids are handed out in order
            self.entry_distance.append(min_distance(pos[:, new], pos))
            self.new_ids, self.n = ids[new], f.n
        self.rows.append((sim.t, f.n, f.capacity, float(f.host("m").sum())))


def run_jets(solver: str, tmp=None) -> dict:
    sim = s.Simulation(jet_scene(), solver=solver)
    out = {"sim": sim}
    if tmp is not None:
        out.update(h5=tmp / "jets.h5", pvd=tmp / "jets.pvd", pysph=tmp / "jets_output")
        sim.add_observer(s.HDF5Writer(out["h5"]), every_time=EVERY)
        sim.add_observer(s.VTKWriter(out["pvd"]), every_time=EVERY)
        sim.add_observer(s.PySPHWriter(out["pysph"]), every_time=EVERY)
        frames = out["frames"] = []
        sim.add_observer(lambda sm: frames.append((sm.t, sm.fields(sort_by_id=False))),
                         every_time=EVERY)
    out["monitor"] = mon = Monitor(sim)
    sim.run(T_END, progress=mon)
    return out


@pytest.fixture(scope="module")
def wcsph(tmp_path_factory):
    return run_jets("wcsph", tmp_path_factory.mktemp("jets"))


@pytest.fixture(scope="module")
def iisph():
    return run_jets("iisph")


# -- the layer ------------------------------------------------------------------------------
def on_lattice(c: np.ndarray) -> bool:
    """Whether nozzle-plane points (d-1, k) [m] lie on one dx lattice, >= dx apart."""
    frac = (c - c[:, :1]) / DX
    d = np.sqrt(((c[:, :, None] - c[:, None, :]) ** 2).sum(axis=0))
    np.fill_diagonal(d, np.inf)
    return bool(np.allclose(frac, np.round(frac), atol=1e-9)) and d.min() >= DX * (1 - 1e-9)


@pytest.mark.parametrize("dim,size", [(2, 4.0), (2, 4.5), (2, 1.0), (2, 7.3), (3, 0.6),
                                      (3, 1.0), (3, 2.0), (3, 3.3)])
def test_layers_fill_the_nozzle_on_the_dx_lattice(dim, size):
    lat = nozzle_lattice(dim, DX, size * DX)
    area = math.pi * size**2 if dim == 3 else size  # [dx^(d-1)]
    counts = np.array([lat.count(k) for k in range(200)])
    # each layer: the core plus floor/ceil of the rest, all on one dx lattice
    assert set(counts) <= {math.floor(area), math.ceil(area)}
    assert all(on_lattice(lat.coords(k)) for k in range(0, 200, 7))
    assert on_lattice(lat.points) and np.allclose(lat.core.mean(axis=1), 0, atol=1e-15)
    # the particles emitted are the nearest integer to layers x area / dx^(d-1)
    assert all(abs(counts[:k].sum() - k * area) <= 0.5 + 1e-9 for k in range(1, 200))
    # and the nozzle's centre stays the jet's centre (extras taken in turn round the ring)
    mean = np.concatenate([lat.coords(k) for k in range(200)], axis=1).mean(axis=1)
    assert np.all(np.abs(mean) < 0.02 * DX)


def test_bad_emitters_are_refused_with_the_reason():
    sc = jet_scene()
    with pytest.raises(s.SceneError, match="two of speed"):
        sc.add_emitter(position=(0.1, 0.2), direction=(0, -1), speed=1.0)
    with pytest.raises(s.SceneError, match="too small for dx.*less than one particle"):
        sc.add_emitter(position=(0.1, 0.2), direction=(0, -1), speed=1.0, size=0.9 * DX)
    with pytest.raises(s.SceneError, match="not the rate 0.2 given"):
        sc.add_emitter(position=(0.1, 0.2), direction=(0, -1), speed=1.0, size=0.1, rate=0.2)
    with pytest.raises(s.SceneError, match="zero vector"):
        sc.add_emitter(position=(0.1, 0.2), direction=(0, 0), speed=1.0, size=0.1)
    walled = jet_scene().add_emitter(position=(0.41, 0.2), direction=(-1, 0), speed=1.0,
                                     size=0.04)
    with pytest.raises(s.SceneError, match=r"emitters\[2\].*overlaps the walls"):
        walled.build()


# -- the run ----------------------------------------------------------------------------------
@pytest.mark.parametrize("name", ["wcsph", "iisph"])
def test_emitted_mass_is_rate_times_time(name, request):
    run = request.getfixturevalue(name)
    sim, mon = run["sim"], run["monitor"]
    em = sim.emitters
    # every particle of every layer is in the fields, no more (bookkeeping is exact)
    emitted = [lat.emitted(k) for lat, k in zip(em.lattices, em.layers, strict=True)]
    pool = sim.built.fluid_mass.sum()  # WCSPH starts the pool hydrostatic: rho > rho0
    assert sim.fluid.host("m").sum() == pytest.approx(pool + sum(emitted) * MASS, rel=1e-12)
    # each emitter added rho0 * rate * t to within one layer's mass: a layer enters at
    # t = 0 and the count is rounded to whole particles (+-1/2)
    layer = [(lat.per_layer + 0.5) * MASS for lat in em.lattices]
    for e, n, top in zip(em.emitters, emitted, layer, strict=True):
        excess = n * MASS - RHO0 * e.rate * sim.t
        assert -0.5 * MASS - 1e-9 <= excess <= top + 1e-9, e
    # and so did the run, at every step
    rate = sum(e.rate for e in em.emitters)
    for t, _, _, m in mon.rows:
        assert -MASS - 1e-9 <= m - pool - RHO0 * rate * t <= sum(layer) + 1e-9, t
    assert sim.t == pytest.approx(T_END) and len(mon.entry_distance) >= 12


@pytest.mark.parametrize("name", ["wcsph", "iisph"])
def test_jets_enter_at_rest_spacing_and_stay_stable(name, request):
    run = request.getfixturevalue(name)
    sim, mon = run["sim"], run["monitor"]
    # at entry, every new particle is at least dx from every other particle: layers are
    # on the dx lattice and follow one another dx apart (gravity only stretches the jet)
    assert min(mon.entry_distance) >= DX * (1 - 1e-9)
    # a jet 4-5 particles wide with free sides is below rho0 at its first evaluation
    assert max(mon.entry_rho) <= RHO0
    assert mon.finite and np.all(sim.fields()["pos"][1] > -sim.scene.support)
    # the jets hit the pool at about 1.8 m/s: WCSPH (c0 = 10 x the largest jet speed,
    # Mach 0.1, nominal density variation 1 %) and IISPH (0.1 % mean error per solve) stay
    # within a few per cent of rho0 where compressed
    assert mon.rho_max <= RHO0 * (1.05 if name == "wcsph" else 1.03)
    assert all(mon.converged)


def test_jets_in_free_flight_keep_the_lattice_at_rest_density():
    # no gravity, walls out of reach: where a particle's kernel support lies inside the
    # jet, the density is exactly rho0 (the kernel is normalised on the dx lattice), the
    # pressure zero, and the jet flies on undisturbed, layers dx apart; for a slot a whole
    # number of dx wide and one that is not (layers of 7 and 8 particles)
    sc = s.Scene(dim=2, dx=DX, fluid=s.Fluid(rho0=RHO0, alpha=0.1), gravity=(0.0, 0.0),
                 name="free-jets")
    sc.add_tank(lo=(0.0, 0.0), hi=(0.6, 0.5))
    sc.add_emitter(position=(0.05, 0.15), direction=(1.0, 0.0), speed=1.0, size=8 * DX)
    sc.add_emitter(position=(0.05, 0.35), direction=(1.0, 0.0), speed=1.0, size=7.5 * DX)
    sim = s.Simulation(sc, solver="wcsph")
    assert sim.c0 == pytest.approx(10.0)
    sim.run(0.31)
    f = sim.fields()
    assert f["p"].max() < 1e-6  # [Pa]: rounding of a sum equal to rho0 (B = 14 kPa)
    np.testing.assert_allclose(f["vel"], np.array([[1.0], [0.0]]) + 0 * f["vel"], rtol=0,
                               atol=1e-9)
    for y0 in (0.15, 0.35):
        jet = np.abs(f["pos"][1] - y0) < 0.1
        x, y, rho = f["pos"][0][jet], f["pos"][1][jet], f["rho"][jet]
        layers = np.unique(np.round(x / DX, 6))
        assert len(layers) == 1 + math.floor(0.31 / DX)
        np.testing.assert_allclose(np.diff(layers), 1.0, rtol=0, atol=1e-9)
        core = (x > (layers[3] - 0.5) * DX) & (x < (layers[-4] + 0.5) * DX) & (
            np.abs(y - y0) < 0.6 * DX)
        assert core.sum() >= len(layers) - 6
        np.testing.assert_allclose(rho[core], RHO0, rtol=1e-9)
        assert np.all(rho <= RHO0 * (1 + 1e-12))


def test_ids_are_unique_and_contiguous(wcsph, iisph):
    for run in (wcsph, iisph):
        ids = np.sort(run["sim"].fluid.host("id"))
        assert np.array_equal(ids, np.arange(run["sim"].n_fluid))


def test_no_emitter_code_without_emitters():
    sim = s.Simulation(s.make_case("hydrostatic-tank-2d", dx=0.1))
    assert sim.emitters is None and sim.fluid.capacity == sim.n_fluid
    assert "emitters" not in ck.stateful_parts(sim)


# -- capacity -------------------------------------------------------------------------------
def test_capacity_doubles_only_when_needed():
    # no pool: the fluid starts as the first layer (4 particles) and grows 25-fold
    sc = s.Scene(dim=2, dx=DX, fluid=s.Fluid(rho0=RHO0, alpha=0.1), name="jet-only")
    sc.add_tank(lo=(0.0, 0.0), hi=(0.4, 0.6))
    sc.add_emitter(position=(0.2, 0.5), direction=(0.0, -1.0), speed=1.0, size=4 * DX)
    sim = s.Simulation(sc, solver="iisph")
    assert (sim.n_fluid, sim.fluid.capacity) == (4, 4)
    history = [(sim.n_fluid, sim.fluid.capacity)]

    def record(sm, t_end):
        history.append((sm.n_fluid, sm.fluid.capacity))

    sim.run(0.5, progress=record)
    n, cap = np.array(history).T
    assert np.all(cap >= n)
    grew = np.flatnonzero(np.diff(cap))
    # each growth doubles and happens only when the new layer did not fit
    assert np.all(cap[grew + 1] == 2 * cap[grew]) and np.all(n[grew + 1] > cap[grew])
    assert sim.fluid.reallocations == len(grew) == math.ceil(math.log2(n[-1] / 4))
    assert n[-1] > 64  # so that the count is 5 doublings
    # the search and the solver's scratch arrays grew with the fields
    assert sim.neigh.cell.shape == sim.solver.err.shape == (cap[-1],)
    assert sim.solver.acc_p.shape == sim.fluid["pos"].shape == (2, cap[-1])
    # mass: the single jet's rate times time, to within one layer (4 particles)
    excess = sim.fluid.host("m").sum() - RHO0 * 4 * DX * 1.0 * sim.t
    assert -1e-9 <= excess <= 4 * MASS * (1 + 1e-9)


def test_every_neighbour_strategy_finds_the_emitted_particles():
    # 300 steps at a fixed dt (same entries for all): 6 entries and a reallocation, which
    # the linked lists (head/next) and the brute-force count must follow like the sort
    out = {}
    for strategy in ("zsort", "linked_list", "brute"):
        sim = s.Simulation(jet_scene(), solver="wcsph", neighbours=strategy, dt=2e-4)
        for _ in range(300):
            sim.step()
        assert sim.fluid.reallocations == 1 and sim.n_fluid == 86
        out[strategy] = sim.fields()
    for strategy in ("linked_list", "brute"):
        # the same sums in another order: float64 rounding only
        np.testing.assert_allclose(out[strategy]["pos"], out["zsort"]["pos"], rtol=0,
                                   atol=1e-12)
        np.testing.assert_allclose(out[strategy]["rho"], out["zsort"]["rho"], rtol=1e-12)


def test_both_backends_have_the_growth_helpers():
    import inspect

    from sphnumba import cpu

    cuda_backend = pytest.importorskip("sphnumba.cuda")
    for name in ("write_slice", "copy_prefix", "copy_into", "empty", "to_host"):
        a, b = getattr(cpu, name), getattr(cuda_backend, name)
        assert list(inspect.signature(a).parameters) == list(inspect.signature(b).parameters)


def test_backend_slice_helpers():
    dst = np.zeros((2, 6))
    write_slice(dst, 2, np.arange(6.0).reshape(2, 3))
    assert dst.tolist() == [[0, 0, 0, 1, 2, 0], [0, 0, 3, 4, 5, 0]]
    with pytest.raises(ValueError, match="write_slice"):
        write_slice(dst, 4, np.ones((2, 3)))
    grown = np.full((2, 9), -1.0)
    copy_prefix(5, dst, grown)
    assert np.array_equal(grown[:, :5], dst[:, :5]) and np.all(grown[:, 5:] == -1)


# -- output files ----------------------------------------------------------------------------
def test_frames_of_a_growing_fluid_are_written_and_read_back(wcsph):
    frames = wcsph["frames"]
    counts = [f["id"].size for _, f in frames]
    assert len(frames) == 6 and counts == sorted(counts) and counts[-1] > counts[0]
    res = s.load(wcsph["h5"])
    assert np.allclose(res.times, [t for t, _ in frames], rtol=0, atol=1e-15)
    for k, (_, ref) in enumerate(frames):
        got = res.frame(k, sort_by_id=False)
        for name in ("pos", "vel", "rho", "p", "m", "id"):
            np.testing.assert_array_equal(got[name], ref[name])
    vtk = [e for e in read_pvd(wcsph["pvd"]) if e["name"] == "fluid"]
    pysph = pysph_files(wcsph["pysph"])
    assert len(vtk) == len(pysph) == len(frames)
    for (_, ref), entry, path in zip(frames, vtk, pysph, strict=True):
        o = np.argsort(ref["id"])
        mesh = meshio.read(entry["file"])
        assert mesh.points.shape == (ref["id"].size, 3)
        np.testing.assert_array_equal(mesh.points[:, :2], ref["pos"][:, o].T)
        fl = read_pysph(path).arrays["fluid"]
        np.testing.assert_array_equal(np.stack([fl["x"], fl["y"]]), ref["pos"][:, o])
        np.testing.assert_array_equal(fl["gid"], ref["id"][o])


# -- scene files and checkpoints -------------------------------------------------------------
def test_scene_file_round_trip_with_emitters(tmp_path):
    scene = jet_scene()
    for suffix in (".toml", ".json"):
        path = save_scene_file(tmp_path / f"jets{suffix}", scene, RunSettings(t_end=T_END))
        sf = s.load_scene_file(path)
        assert sf.scene.to_dict() == scene.to_dict()
        assert sf.scene.emitters == scene.emitters
    # the checkpoint / HDF5 header form (JSON) too
    again = s.Scene.from_dict(json.loads(json.dumps(scene.to_dict())))
    assert again.to_dict() == scene.to_dict()
    # a nozzle too small for dx is refused, naming the table
    text = path.with_suffix(".toml").read_text().replace("width = 0.08", "width = 0.005")
    with pytest.raises(SceneFileError) as e:
        loads_scene(text)
    assert e.value.field == "emitters[0]" and "too small for dx" in str(e.value)


def test_emitter_only_scene_file_runs(tmp_path):
    text = f"""
        dim = 2
        dx = {DX}
        [[tanks]]
        lo = [0.0, 0.0]
        hi = [0.3, 0.3]
        [[emitters]]
        position = [0.15, 0.25]
        direction = [0.0, -1.0]
        rate = 0.06
        width = 0.06
        [run]
        t_end = 0.05
    """
    sf = loads_scene(text)
    (em,) = sf.scene.emitters
    assert (em.speed, em.rate, em.size) == (pytest.approx(1.0, rel=1e-15), 0.06, 0.06)
    sim = s.Simulation(sf.scene, **sf.run.simulation_kwargs())
    assert sim.n_fluid == 3 and sim.c0 == pytest.approx(10 * math.sqrt(1 + 2 * 9.81 * 0.25))
    sim.run(sf.run.t_end)
    assert sim.n_fluid == 3 * (1 + math.floor(0.05 / DX))  # a layer per dx of travel
    # what the emitters add by t_end counts toward the particle limit (100 s: 15 006)
    with pytest.raises(SceneFileError, match=r"1.5\d+e\+04 particles \(1.5e\+04 fluid.*emit less"):
        loads_scene(text, limits=Limits(max_particles=10_000), overrides={"run.t_end": 100.0})


def same_bits(a, b) -> bool:
    a, b = np.asarray(a), np.asarray(b)
    return a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes()


def assert_same_tree(a, b, where: str) -> None:
    if isinstance(a, dict):
        assert isinstance(b, dict) and a.keys() == b.keys(), where
        for k in a:
            assert_same_tree(a[k], b[k], f"{where}.{k}")
    elif isinstance(a, np.ndarray):
        assert same_bits(a, b), f"{where} differs"
    else:
        assert a == b, f"{where}: {a!r} != {b!r}"


def assert_same_checkpoints(a: dict, b: dict) -> None:
    """Two ``read_checkpoint`` results hold the same state, bit for bit."""
    assert (a["t"], a["dt"], a["step"]) == (b["t"], b["dt"], b["step"])
    for part in ("fluid", "walls", "neighbours", "state"):
        assert_same_tree(a[part], b[part], part)


def test_resume_with_an_emitter_is_bitwise_identical(tmp_path):
    # a skin with rebuilds every 3 steps: entries must force the rebuild themselves
    a = s.Simulation(jet_scene(), solver="wcsph", skin=0.2 * DX, rebuild_every=3)
    # stop right after an entry that reallocated (the stalest state to restore)
    while not (a.fluid.reallocations >= 1 and a.neigh.displacement == np.inf):
        a.step()
    a.checkpoint(tmp_path / "mid.h5")
    mid = ck.read_checkpoint(tmp_path / "mid.h5")
    for _ in range(800):  # more entries and another reallocation
        a.step()
    a.checkpoint(tmp_path / "end.h5")
    b = s.Simulation.resume(tmp_path / "mid.h5")
    assert b.n_fluid == mid["fluid"]["id"].size > b.scene.build().n_fluid
    assert b.fluid.capacity == mid["state"]["emitters"]["capacity"]
    for _ in range(800):
        b.step()
    assert b.fluid.reallocations == a.fluid.reallocations >= 2
    b.checkpoint(tmp_path / "end-resumed.h5")
    assert_same_checkpoints(ck.read_checkpoint(tmp_path / "end-resumed.h5"),
                            ck.read_checkpoint(tmp_path / "end.h5"))


# -- CUDA --------------------------------------------------------------------------------------
def cuda_scene() -> s.Scene:
    sc = s.Scene(dim=2, dx=DX, fluid=s.Fluid(rho0=RHO0, alpha=0.1), name="cuda-jet")
    sc.add_tank(lo=(0.0, 0.0), hi=(0.2, 0.2))
    sc.add_block(lo=(0.0, 0.0), hi=(0.2, 0.04))
    sc.add_emitter(position=(0.1, 0.15), direction=(0.2, -1.0), speed=2.0, size=3 * DX)
    return sc


@pytest.mark.cuda
def test_cuda_emits_the_same_particles_as_the_cpu():
    # IISPH at a fixed dt = 3 ms (CFL 0.27 at 2.3 m/s): entries at steps 0, 4 and 7, the
    # one at step 4 outgrowing the first capacity (20 + 3)
    runs = {}
    for backend in ("cpu", "cuda"):
        sim = s.Simulation(cuda_scene(), solver="iisph", backend=backend, dtype="float32",
                           dt=3e-3)
        counts = []
        for _ in range(8):
            sim.step()
            counts.append(sim.n_fluid)
        runs[backend] = (sim, counts)
    (cpu, n_cpu), (gpu, n_gpu) = runs["cpu"], runs["cuda"]
    assert n_cpu == n_gpu and n_cpu[-1] == 29
    assert gpu.fluid.capacity == cpu.fluid.capacity == 46 and gpu.fluid.reallocations == 1
    a, b = cpu.fields(), gpu.fields()
    assert np.array_equal(a["id"], b["id"]) and np.array_equal(a["m"], b["m"])
    # float32 on both: summation order on the GPU may differ by a few ulps per step
    np.testing.assert_allclose(b["pos"], a["pos"], rtol=0, atol=1e-6)
    np.testing.assert_allclose(b["vel"], a["vel"], rtol=0, atol=1e-4)
