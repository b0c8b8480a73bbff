"""Compile-only checks of every CUDA kernel (no GPU needed): PTX for sm_90 builds, and
float32 kernels contain no float64 arithmetic. Also: the two backends expose the same
functions with the same signatures.

The PTX needs the formulas inlined (a called device function asks the GPU for its
compute capability): in the suite's build (``SPHNUMBA_INLINE=0``, conftest.py) the PTX
tests run in a child pytest on the users' build."""

import inspect
import os
import re
import subprocess
import sys
from pathlib import Path

import numba
import numpy as np
import pytest

import sphnumba as s
from sphnumba import cpu
from sphnumba._jit import inline_option
from sphnumba.scene.lattice import lattice_points

cuda_backend = pytest.importorskip("sphnumba.cuda")
cuda = cuda_backend.cuda
pytestmark = pytest.mark.skipif(cuda_backend.SIMULATOR, reason="PTX needs the real compiler")

F64 = re.compile(r"\.f64\b")
PTX_TESTS = "raw_kernels_compile or compile_without_float64 or compiles_without_float64"
in_child = pytest.mark.skipif(inline_option() != "always",
                              reason="run by test_ptx_on_the_users_build (formulas inlined)")


@pytest.mark.skipif(inline_option() == "always", reason="the PTX tests run here")
def test_ptx_on_the_users_build():
    env = dict(os.environ, SPHNUMBA_INLINE="1")
    env.pop("PYTEST_XDIST_WORKER", None)
    proc = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider",
                           __file__, "-k", PTX_TESTS], env=env, capture_output=True,
                          text=True, cwd=Path(__file__).resolve().parents[1], timeout=900)
    assert proc.returncode == 0, proc.stdout[-6000:]
    assert "4 passed" in proc.stdout, proc.stdout[-2000:]


def _ptx(fn, sig):
    ptx, _ = cuda.compile_ptx(fn, sig, cc=(9, 0))
    return ptx


def test_backends_expose_the_same_functions():
    names = ["available", "asarray", "empty", "to_host", "synchronize", "compile_body", "fill",
             "bin_particles", "exclusive_scan", "scatter_order", "build_linked_list",
             "permute_vector", "permute_scalar", "permute_fields", "integrate"]
    for name in names:
        a, b = getattr(cpu, name), getattr(cuda_backend, name)
        pa = inspect.signature(getattr(a, "py_func", a)).parameters
        pb = inspect.signature(getattr(b, "py_func", b)).parameters
        assert list(pa) == list(pb), name


@in_child
@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_raw_kernels_compile(dtype):
    for name, (fn, sig) in cuda_backend.raw_kernels(dtype).items():
        ptx = _ptx(fn, sig)
        if dtype == np.float32:
            assert not F64.search(ptx), f"{name} has float64 arithmetic"


def _record_bodies(monkeypatch, scenes):
    """Take one CPU step per scene, recording every body launched and its argument types.
    The bodies are not compiled for the CPU nor run (a launch only records): the step
    goes through every launch a real step makes (the solvers' loops stop at their first
    error reading, which reads zero), at a fraction of the CPU compile time."""
    seen = {}

    def recording(body, name=None):
        def call(n, *args):
            seen.setdefault(body, tuple(numba.typeof(a) for a in (n, *args)))

        return call

    monkeypatch.setattr(cpu, "compile_body", recording)
    for scene, kw in scenes:
        sim = s.Simulation(scene, dtype="float32", **kw)
        sim.step()
    return seen


@in_child
def test_periodic_kernels_compile_without_float64(monkeypatch):
    """Every body a periodic float32 run launches (walls, shifting and the wrap
    included)."""
    channel = s.Scene(dim=2, dx=1.0 / 16, fluid=s.Fluid(alpha=0.05, nu=1e-3),
                      domain=((0.0, -0.3), (0.5, 0.6)), periodic=("x",))
    channel.add_tank(lo=(0.0, 0.0), hi=(0.5, 0.4), open=("x-", "x+", "top"))
    channel.add_block(lo=(0.0, 0.0), hi=(0.5, 0.25))
    dx = 1.0 / 16
    box = s.ParticleScene(dim=2, dx=dx, fluid=s.Fluid(alpha=0.1, nu=1e-3), gravity=(0.0, 0.0),
                          c0=10.0, domain=((0.0, 0.0), (1.0, 1.0)), periodic=("x", "y"),
                          fluid_pos=lattice_points((0.0, 0.0), (1.0, 1.0), dx))
    seen = _record_bodies(monkeypatch, [(channel, {}), (box, {"shifting": 2.0})])
    # one wrap body per set of periodic axes, (0,) and (0, 1)
    assert sum(1 for b in seen if b.py_func.__name__ == "wrap_positions") == 2
    _assert_no_float64(seen)


@in_child
def test_every_physics_kernel_compiles_without_float64(monkeypatch):
    visc = s.Fluid(alpha=0.05, nu=1e-3)
    scenes = []
    # not the brute-force reference search: the same bodies over another traversal,
    # 30 s more of compiling
    for dim in (2, 3):
        for strat in ("zsort", "linked_list"):
            sc = s.make_case(f"dam-break-{dim}d", dx=0.1 if dim == 2 else 0.2, fluid=visc)
            scenes.append((sc, dict(neighbours=strat)))
    scenes.append((s.make_case("dam-break-2d", dx=0.1), dict(density="shepard")))
    # the implicit solvers' bodies too (IISPH on lists and on cells)
    for kw in (dict(solver="iisph"), dict(solver="iisph", solver_options={"neighbour_list": False}),
               dict(solver="pcisph"), dict(solver="pcisph", solver_options={"walls": "adami"})):
        scenes.append((s.make_case("dam-break-3d", dx=0.2), kw))
    seen = _record_bodies(monkeypatch, scenes)
    assert len(seen) >= 14
    _assert_no_float64(seen)


def _assert_no_float64(seen: dict) -> None:
    """PTX for sm_90 of each recorded body (the launch count as int64) has no float64."""
    for body, sig in seen.items():
        sig = tuple(numba.types.int64 if i == 0 else a for i, a in enumerate(sig))
        ptx = _ptx(cuda_backend.kernel_function(body), sig)
        assert not F64.search(ptx), f"{body.py_func.__name__} has float64 arithmetic"


def test_numpy_without_row_stack_is_shimmed():
    """numba-cuda 0.30 + NumPy 2.5 (no numpy.row_stack): the import shim restores it."""
    import subprocess
    import sys

    code = (
        "import numpy as np\n"
        "if hasattr(np, 'row_stack'): del np.row_stack\n"
        "import sphnumba\n"
        "from sphnumba.cuda import cuda\n"
        "assert hasattr(np, 'row_stack')\n"
        "def k(a):\n"
        "    i = cuda.grid(1)\n"
        "    if i < a.shape[0]: a[i] = np.float32(2) * a[i]\n"
        "from numba import float32\n"
        "ptx, _ = cuda.compile_ptx(k, (float32[::1],), cc=(9, 0))\n"
        "print('ok', len(ptx) > 0)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr[-2000:]
    assert out.stdout.strip() == "ok True"
