"""The decorators every formula and loop body goes through.

A physics function is scalar in and scalar (or tuple) out, uses ``math.*`` only,
allocates nothing and carries no signature. ``physics`` compiles it with
``numba.njit(inline="always")``: numba inlines it into ``prange`` loops on the CPU
and numba-cuda compiles the same object as device code inside ``@cuda.jit``
kernels, so each formula exists once for both backends.

Literals are typed by the factories that build the formulas (``typed``), never
written bare: a bare ``1.5`` is float64 in numba and would silently promote a
float32 GPU kernel to float64.
"""

from __future__ import annotations

import os
from collections.abc import Callable

import numpy as np
from numba import njit

__all__ = ["physics", "typed", "cpu_kernel_options", "inline_option"]


def physics(fn: Callable) -> Callable:
    """Compile ``fn`` as an always-inlined, signature-free numba function
    (``SPHNUMBA_INLINE=0``: not inlined by numba, see ``inline_option``)."""
    return njit(inline=inline_option())(fn)


def inline_option() -> str:
    """Numba's ``inline`` option for the physics functions: ``"always"`` (the default:
    numba inlines each formula into its loop) or, with ``SPHNUMBA_INLINE=0``, ``"never"``
    (each formula compiled once and called; LLVM may still inline it). The same results
    bit for bit (no fast-math, so no contraction across the call; tested in
    tests/test_cpu_parallel.py); ``"never"`` compiles PCISPH's loops about a quarter
    faster (the others' about as fast) and steps up to a sixth slower on the CPU (medians;
    docs/performance.md, sessions 20-21), for the test suite, whose time is mostly
    compiling. Read when a formula module is first imported."""
    flag = os.environ.get("SPHNUMBA_INLINE", "1")
    if flag not in ("0", "1"):
        raise ValueError(f"SPHNUMBA_INLINE={flag!r}: use 1 (numba inlines the formulas, the "
                         "default) or 0 (it calls them)")
    return "always" if flag == "1" else "never"


def typed(dtype: type, *values: float) -> tuple:
    """Return ``values`` as scalars of ``dtype`` (constants for a formula factory)."""
    dt = np.dtype(dtype).type
    return tuple(dt(v) for v in values)


def cpu_kernel_options(fastmath: bool | None = None) -> dict:
    """Options for CPU loop skeletons: parallel, optionally fastmath (opt-in through
    ``SPHNUMBA_FASTMATH=1``, measured in docs/performance.md). ``SPHNUMBA_CPU_PARALLEL=0``
    compiles the loops serially: the same loops (each body writes only its own particle,
    so the results are bit for bit those of the parallel loops, tested in
    tests/test_cpu_parallel.py) in about half the compile time, for processes that share
    the cores anyway (the test suite's workers)."""
    if fastmath is None:
        fastmath = os.environ.get("SPHNUMBA_FASTMATH", "0") == "1"
    flag = os.environ.get("SPHNUMBA_CPU_PARALLEL", "1")
    if flag not in ("0", "1"):
        raise ValueError(f"SPHNUMBA_CPU_PARALLEL={flag!r}: use 1 (parallel loops, the "
                         "default) or 0 (serial loops)")
    return {"parallel": flag == "1", "fastmath": fastmath, "nogil": True}
