"""Import numba-cuda safely.

numba-cuda 0.30 references ``numpy.row_stack``, which NumPy 2.5 removed (it was an
alias of ``numpy.vstack``); with that pair every kernel fails to compile with
``module 'numpy' has no attribute 'row_stack'``. Restoring the alias before the
import is enough (tested in tests/test_cuda_compat.py).
"""

from __future__ import annotations

import numpy as np


def import_numba_cuda():
    """Return ``numba.cuda`` with the NumPy 2.5 shim applied."""
    if not hasattr(np, "row_stack"):
        np.row_stack = np.vstack
    from numba import cuda

    return cuda
