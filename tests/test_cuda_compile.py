"""Compile-only checks of every CUDA kernel (no GPU needed): PTX for sm_90 builds, and
float32 kernels contain no float64 arithmetic. Also: the two backends expose the same
functions with the same signatures."""

import inspect
import re

import numba
import numpy as np
import pytest

import sphnumba as s
from sphnumba import cpu

cuda_backend = pytest.importorskip("sphnumba.cuda")
cuda = cuda_backend.cuda
pytestmark = pytest.mark.skipif(cuda_backend.SIMULATOR, reason="PTX needs the real compiler")

F64 = re.compile(r"\.f64\b")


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
