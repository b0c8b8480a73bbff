import os

import numpy as np
import pytest

SIMULATOR = os.environ.get("NUMBA_ENABLE_CUDASIM") == "1"

# Under pytest-xdist (one worker per core) the OpenMP threads of Numba's parallel loops
# wait passively, here and in the subprocesses the tests start: two processes whose
# threads spin-wait on two cores slow each other down twelve-fold (a 5000-particle 2D
# WCSPH step: 1.9 ms alone; 23-24 ms each, two at once; 3.0-3.1 ms each with passive
# waiting; benchmarks/concurrent_processes.py). Read by OpenMP when Numba first loads it.
if os.environ.get("PYTEST_XDIST_WORKER"):
    os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

# The suite compiles the CPU loops serially, here and in the subprocesses it starts:
# compiling is most of its time, and numba's parallel loops compile about twice as long
# (tests/test_neighbour_lists.py: 171 s parallel, 73 s serial, session 18). The parallel
# loops give the same bits (tests/test_cpu_parallel.py). SPHNUMBA_CPU_PARALLEL=1 runs the
# suite on the parallel loops.
os.environ.setdefault("SPHNUMBA_CPU_PARALLEL", "0")
# ... and, in the CPU pass, the formulas as calls, not inlined by numba
# (SPHNUMBA_INLINE=0): less compile time (session 20's machine:
# tests/test_neighbour_lists.py 82 s inlined, 68 s called; session 21's, twice as fast:
# the CPU pass 5:47 inlined, with the PTX checks in-process, 5:31 called), the same bits
# (tests/test_cpu_parallel.py). Tests that run long simulations ask for the inlined
# build in their subprocesses (tests/test_validation.py). The simulator pass keeps the
# formulas inlined: its kernels run slower on called formulas (3:31 against 4:00-4:25).
if not SIMULATOR:
    os.environ.setdefault("SPHNUMBA_INLINE", "0")


#: the test files that take longest on 2 cores (CPU pass, then simulator pass), longest
#: first. ``pytest -n auto --dist loadfile`` runs each file on one worker and hands out
#: files in collection order: starting the long ones first lets the workers end together.
LONGEST_FIRST = ("test_validation.py", "test_cuda_backend.py", "test_neighbour_lists.py",
                 "test_checkpoint.py", "test_cpu_parallel.py", "test_solvers.py",
                 "test_cuda_compile.py",
                 "test_periodic.py", "test_emitters.py", "test_bench_tables.py")


def pytest_configure(config):
    """Keep the collection order for pytest-xdist's files (it would otherwise hand out the
    files with the most tests first, whatever they cost)."""
    if hasattr(config.option, "loadscopereorder"):
        config.option.loadscopereorder = False


def pytest_collection_modifyitems(config, items):
    """Long files first (see LONGEST_FIRST); `-m cuda` tests need a CUDA backend: the
    simulator or a real GPU."""
    rank = {name: k for k, name in enumerate(LONGEST_FIRST)}
    items.sort(key=lambda item: rank.get(item.path.name, len(rank)))  # stable
    if SIMULATOR:
        skip = pytest.mark.skip(reason="full-size GPU test: needs a real GPU, not the simulator")
        for item in items:
            if "gpu" in item.keywords:
                item.add_marker(skip)
        return
    try:
        from sphnumba.backends import get_backend

        get_backend("cuda")
        have_gpu = True
    except Exception:
        have_gpu = False
    if not have_gpu:
        skip = pytest.mark.skip(reason="no CUDA GPU here; run with NUMBA_ENABLE_CUDASIM=1")
        for item in items:
            if "cuda" in item.keywords or "gpu" in item.keywords:
                item.add_marker(skip)


@pytest.fixture
def rng():
    return np.random.default_rng(20261213)
