"""The CUDA backend against the CPU backend and brute force.

Runs under ``NUMBA_ENABLE_CUDASIM=1`` (a few hundred particles) and on a real GPU
(full size). Select with ``-m cuda``.
"""

import os

import numpy as np
import pytest

import sphnumba as s
from sphnumba.neighbours.check import neighbour_stats
from sphnumba.physics import params as P

pytestmark = pytest.mark.cuda
SIM = os.environ.get("NUMBA_ENABLE_CUDASIM") == "1"
BIG = not SIM


def _cuda():
    from sphnumba.backends import get_backend

    return get_backend("cuda")


def test_exclusive_scan_multi_level(rng, monkeypatch):
    be = _cuda()
    monkeypatch.setattr(be, "HOST_SCAN_IN_SIMULATOR", False)  # the kernels, also there
    # simulator: 16 blocks of 64, then 1 (two levels; its threads meet at every
    # syncthreads as host threads, slowly); GPU: 2930 blocks of 1024, then 3, then 1
    n = 1000 if SIM else 3_000_000
    counts = rng.integers(0, 20, n).astype(np.int32)
    start = be.empty(n, np.int32)
    be.exclusive_scan(be.asarray(counts), start)
    ref = np.concatenate([[0], np.cumsum(counts)[:-1]])
    np.testing.assert_array_equal(be.to_host(start), ref)


@pytest.mark.parametrize("strategy", ["zsort", "linked_list"])
def test_neighbour_sets_equal_cpu_brute_force(strategy, rng):
    n = 300 if SIM else 200_000
    pos = rng.uniform(0, 1, size=(3, n))
    support = 0.15 if SIM else 0.02
    ref = neighbour_stats(pos, support, "brute" if SIM else "zsort", "cpu", np.float64)
    got = neighbour_stats(pos, support, strategy, "cuda", np.float64)
    for a, b in zip(got, ref, strict=True):
        np.testing.assert_array_equal(a, b)


@pytest.mark.gpu
def test_neighbour_sets_equal_brute_force_at_one_million(rng):
    n = 1_000_000
    pos = rng.uniform(0, 1, size=(3, n))
    support = 0.012  # about 7 neighbours each
    ref = neighbour_stats(pos, support, "brute", "cuda", np.float64)
    got = neighbour_stats(pos, support, "zsort", "cuda", np.float64)
    for a, b in zip(got, ref, strict=True):
        np.testing.assert_array_equal(a, b)
    lin = neighbour_stats(pos, support, "linked_list", "cuda", np.float64)
    for a, b in zip(lin, ref, strict=True):
        np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize("dtype", ["float32", "float64"])
@pytest.mark.parametrize("case,dx", [("hydrostatic-tank-2d", 0.1 if SIM else 0.01),
                                     ("dam-break-3d", 0.25 if SIM else 0.025)])
def test_one_step_equals_cpu(case, dx, dtype):
    if SIM and dtype == "float32":
        pytest.skip("the simulator runs the float64 parity (the strict one); float32 on a GPU")
    sc = s.make_case(case, dx=dx)
    a = s.Simulation(sc, backend="cpu", dtype=dtype)
    b = s.Simulation(sc, backend="cuda", dtype=dtype)
    dt = a.dt
    a.step()
    b.step()
    fa, fb = a.fields(), b.fields()

    def rel(k):
        return np.abs(fa[k] - fb[k]).max() / np.abs(fa[k]).max()

    if dtype == "float64":
        # the same function: only the summation order differs (GPU neighbour order)
        for k in ("pos", "vel", "rho"):
            assert rel(k) < 1e-10, k
        return
    assert rel("pos") <= 1e-5
    assert rel("rho") <= 1e-5
    # float32 rounding of the density (eps rho0) goes through the Tait slope 7 B / rho0
    # into the pressure and, over the kernel support, into the acceleration; after one
    # step dt the velocities may differ by up to a few times that, 10x allowed
    eps = np.finfo(np.float32).eps
    b_tait = a.prm_host[P.TAIT_B]
    bound = 10 * 7 * b_tait * eps / (sc.fluid.rho0 * sc.h) * dt
    dv = np.abs(fa["vel"] - fb["vel"]).max()
    assert dv <= bound + 1e-5 * np.abs(fa["vel"]).max(), (dv, bound)


def test_sort_permutes_every_field_on_the_device(rng):
    from sphnumba.neighbours.grid import Grid
    from sphnumba.neighbours.search import NeighbourSearch
    from sphnumba.state import ParticleSet

    be = _cuda()
    n = 500 if SIM else 500_000
    ps = ParticleSet("fluid", be, n, 3)
    pos = rng.uniform(0, 1, (3, n))
    ps.register("pos", pos, vector=True, dtype=np.float32)
    ps.register("tag", np.arange(n) * 2.0, dtype=np.float64)
    ps.register("id", np.arange(n, dtype=np.int32), dtype=np.int32)
    grid = Grid(3, (0.0,) * 3, (1.0,) * 3, 0.1)
    ns = NeighbourSearch(be, grid, "zsort", ps, np.float32)
    ns.sort()
    ids = ps.host("id")
    assert np.array_equal(np.sort(ids), np.arange(n))
    np.testing.assert_array_equal(ps.host("tag"), ids * 2.0)
    np.testing.assert_array_equal(ps.host("pos"), pos.astype(np.float32)[:, ids])
    ranks = grid.rank[grid.cell_of(ps.host("pos").astype(np.float64))]
    assert np.all(np.diff(ranks) >= 0)


@pytest.mark.gpu
def test_hydrostatic_tank_bottom_pressure_cpu_equals_gpu():
    from validation.hydrostatic import run_hydrostatic

    cpu = run_hydrostatic(2, dx=0.025, backend="cpu", dtype="float32")
    gpu = run_hydrostatic(2, dx=0.025, backend="cuda", dtype="float32")
    assert abs(gpu["p_bottom"] / cpu["p_bottom"] - 1) < 0.005


@pytest.mark.parametrize("dtype", ["float32", "float64"])
@pytest.mark.parametrize("solver", ["pcisph", "pcisph-adami", "iisph"])
def test_implicit_solver_step_equals_cpu(solver, dtype):
    if SIM and dtype == "float32":
        pytest.skip("the simulator runs the float64 parity (slow there); float32 on a GPU")
    sc = s.make_case("dam-break-2d", dx=0.1 if SIM else 0.01)
    # a fixed number of iterations, so both backends do the same work
    k = 3 if SIM else 8
    opts = {"min_iterations": k, "max_iterations": k}
    if solver == "pcisph-adami":  # the walls' pressure extrapolated after each correction
        solver, opts = "pcisph", {**opts, "walls": "adami"}
    a = s.Simulation(sc, solver=solver, backend="cpu", dtype=dtype, solver_options=opts)
    b = s.Simulation(sc, solver=solver, backend="cuda", dtype=dtype, solver_options=opts)
    da, db = a.step(), b.step()
    assert da["iterations"] == db["iterations"] == k
    fa, fb = a.fields(), b.fields()

    def rel(k):
        return np.abs(fa[k] - fb[k]).max() / np.abs(fa[k]).max()

    if dtype == "float64":
        for k in ("pos", "vel", "p"):
            assert rel(k) < 1e-9, k
        assert db["error"] == pytest.approx(da["error"], rel=1e-9, abs=1e-15)
        return
    assert rel("pos") <= 1e-5
    # float32 rounding, measured: the same step on the CPU in float64 (x) gives the
    # rounding error |cpu - x| of this step's float32 sums; |gpu - cpu| <= |gpu - x| +
    # |cpu - x|, and the GPU's sums (another order, fused multiply-adds) may round up to
    # twice as far as the CPU's, hence 3 |cpu - x|. (An a-priori bound from eps p_max
    # misses IISPH's main term: the rounding of rho_adv, eps rho0, enters each sweep
    # times omega / a_ii, about 60 eps p_max here; measured on an H200, session 12:
    # |gpu - cpu| = 4.7e-6 m/s against |cpu - x| = 5.3e-6 m/s.)
    x = s.Simulation(sc, solver=solver, backend="cpu", dtype="float64", solver_options=opts)
    x.step()
    rounding = np.abs(fa["vel"] - x.fields()["vel"]).max()
    dv = np.abs(fa["vel"] - fb["vel"]).max()
    assert dv <= 3 * rounding, (dv, rounding)


@pytest.mark.gpu
@pytest.mark.parametrize("solver", ["pcisph", "iisph"])
def test_implicit_hydrostatic_tank_on_the_gpu(solver):
    from validation.hydrostatic import run_hydrostatic

    r = run_hydrostatic(2, dx=0.025, t_end=2.0, window=0.5, solver=solver, backend="cuda")
    assert abs(r["p_floor"] / r["p_bottom_ref"] - 1) < 0.01, r
    assert abs(r["p_bottom"] / r["p_bottom_ref"] - 1) < 0.02, r
    if solver == "iisph":
        assert r["density_err_mean"] <= 1e-3, r
    else:
        assert r["density_err_max"] <= 1e-2, r


@pytest.mark.gpu
@pytest.mark.parametrize("solver", ["wcsph", "iisph"])
def test_fifty_steps_equal_cpu_in_float64(solver):
    # after the first launch every kernel goes through the cached-parameter fast path
    # (sphnumba/cuda/fast_launch.py): fifty steps must still be the CPU's steps
    sc = s.make_case("dam-break-2d", dx=0.02)
    a = s.Simulation(sc, solver=solver, backend="cpu", dtype="float64")
    b = s.Simulation(sc, solver=solver, backend="cuda", dtype="float64")
    for _ in range(50):
        b.dt = a.dt
        a.step()
        b.step()
    fa, fb = a.fields(), b.fields()
    for k in ("pos", "vel"):
        assert np.abs(fa[k] - fb[k]).max() <= 1e-8 * np.abs(fa[k]).max(), k


@pytest.mark.gpu
@pytest.mark.parametrize("solver", ["wcsph", "pcisph", "iisph"])
def test_mesh_solid_and_vortex_scene_equals_cpu(solver):
    # the thesis's scene 02 (a sphere sampled from its mesh in the tank, 13200 + 18997
    # particles) with a vortex switched on: every solver, CPU = GPU in float64 after
    # five steps with the same dt (only the summation order differs)
    sc = s.make_case("thesis-02")
    c = sc.dx * 24
    sc.set_vortex(centre=(c, c, c), strength=4.0, radius=10 * sc.dx, axis=(0, 0, 1))
    opts = {} if solver == "wcsph" else {"min_iterations": 5, "max_iterations": 5}
    a = s.Simulation(sc, solver=solver, backend="cpu", dtype="float64", solver_options=opts)
    b = s.Simulation(sc, solver=solver, backend="cuda", dtype="float64", solver_options=opts)
    for _ in range(5):
        b.dt = a.dt
        a.step()
        b.step()
    fa, fb = a.fields(), b.fields()
    for k in ("pos", "vel"):
        assert np.abs(fa[k] - fb[k]).max() <= 1e-9 * np.abs(fa[k]).max(), k


@pytest.mark.parametrize("solver", ["wcsph", "iisph"])
def test_neighbour_lists_on_the_gpu_equal_the_cpu_lists_in_float64(solver):
    if SIM and solver == "wcsph":
        pytest.skip("the simulator runs the IISPH case (same build, more walks); both on a GPU")
    # the list build (which also sums the density) and the list walks on the device: after
    # a few steps, re-sorted and rebuilt, the state is the CPU's to float64 rounding
    sc = s.make_case("dam-break-2d", dx=0.1) if SIM else s.make_case("thesis-01", dx=0.04)
    opts = {"neighbour_list": True}
    a = s.Simulation(sc, solver=solver, backend="cpu", dtype="float64", solver_options=opts)
    b = s.Simulation(sc, solver=solver, backend="cuda", dtype="float64", solver_options=opts)
    assert b.solver.lists is not None
    for _ in range(2 if SIM else 20):
        b.dt = a.dt
        a.step()
        b.step()
    fa, fb = a.fields(), b.fields()
    for k in ("pos", "vel", "rho"):
        assert np.abs(fa[k] - fb[k]).max() <= 1e-9 * np.abs(fa[k]).max(), k
