import os

import numpy as np
import pytest

SIMULATOR = os.environ.get("NUMBA_ENABLE_CUDASIM") == "1"


def pytest_collection_modifyitems(config, items):
    """`-m cuda` tests need a CUDA backend: the simulator or a real GPU."""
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
