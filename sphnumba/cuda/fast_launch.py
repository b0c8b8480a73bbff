"""A cheaper kernel launch for the per-particle kernels (numba-cuda internals).

numba-cuda's launch path types every argument and converts every device array to
its kernel parameters (pointer, shape, strides) on each call: with the 15-20 array
arguments of a neighbour gather that costs tens of microseconds per launch, which
dominates a step at 10k particles. The arrays of a run are the same objects step
after step (or one of two ping-pong buffers), so their parameters are computed once
and kept with a strong reference to the array (its id cannot be reused while
cached); scalars are converted on every call. The launch itself goes through
cuda.core's ``launch``, as numba-cuda's own.

Used only for a kernel with exactly one compiled overload, no debug mode and no
argument extensions, after a first launch through numba-cuda; an argument of another
type than that overload's (a second signature) or any other failure turns the fast
path off for that kernel and falls back to numba-cuda's dispatch. ``SPHNUMBA_FAST_LAUNCH=0`` turns
it off everywhere.
"""

from __future__ import annotations

import ctypes
import os

import numpy as np

ENABLED = os.environ.get("SPHNUMBA_FAST_LAUNCH", "1") != "0"
_MAX_CACHED = 64


class FastPathUnavailable(Exception):
    """This launch cannot take the fast path (the caller falls back)."""


class FastLaunch:
    """Launch ``dispatcher``'s single compiled kernel with cached array parameters."""

    def __init__(self, dispatcher, tpb: int):
        from numba.cuda import types
        from numba.cuda.cudadrv import driver
        from numba.cuda.cudadrv.devicearray import DeviceNDArray

        if len(dispatcher.overloads) != 1 or dispatcher.targetoptions.get("extensions"):
            raise FastPathUnavailable("several overloads or argument extensions")
        kern = next(iter(dispatcher.overloads.values()))
        if kern.debug:
            raise FastPathUnavailable("debug kernel")
        self._kern = kern
        self._cu = kern._codelibrary.get_cufunc().kernel
        self._stream = driver._to_core_stream(0)
        self._device_array = DeviceNDArray
        self._tpb = tpb
        self._configs: dict[int, object] = {}
        self._arrays: dict[int, tuple] = {}
        from numba.cuda.np.numpy_support import as_dtype

        conv, scalar_types, array_types = [], [], []
        for ty in kern.argument_types:
            if isinstance(ty, types.Array):
                conv.append(None)
                scalar_types.append(None)
                array_types.append((as_dtype(ty.dtype), ty.ndim))
                continue
            array_types.append(None)
            if ty == types.float32:
                conv.append(ctypes.c_float)
                scalar_types.append((np.float32,))
            elif ty == types.float64:
                conv.append(ctypes.c_double)
                scalar_types.append((np.float64, float))
            elif isinstance(ty, types.Integer):
                conv.append(getattr(ctypes, f"c_{ty}"))
                scalar_types.append((int, np.integer))
            else:
                raise FastPathUnavailable(f"argument type {ty}")
        self._conv = conv
        self._scalar_types = scalar_types
        self._array_types = array_types

    def _config(self, nb: int):
        cfg = self._configs.get(nb)
        if cfg is None:
            from cuda.core import LaunchConfig
            from numba.cuda._compat import CUDA_CORE_GE_1_0

            coop = {"is_cooperative" if CUDA_CORE_GE_1_0 else "cooperative_launch":
                    self._kern.cooperative}
            cfg = self._configs[nb] = LaunchConfig(grid=(nb, 1, 1), block=(self._tpb, 1, 1),
                                                   shmem_size=0, **coop)
        return cfg

    def _array_params(self, k: int, ty, a) -> list:
        hit = self._arrays.get(id(a))
        if hit is not None and hit[0] is a:
            return hit[1]
        if not isinstance(a, self._device_array):
            raise FastPathUnavailable("a host array (numba-cuda would copy it)")
        if (a.dtype, a.ndim) != self._array_types[k]:
            # another signature than the one compiled: numba-cuda must dispatch it
            raise FastPathUnavailable(f"argument {k}: {a.dtype} {a.ndim}-D, compiled for "
                                      f"{self._array_types[k]}")
        params: list = []
        self._kern._prepare_args(ty, a, self._stream, [], params)
        if len(self._arrays) >= _MAX_CACHED:
            self._arrays.clear()
        self._arrays[id(a)] = (a, params)
        return params

    def __call__(self, nb: int, args: tuple) -> None:
        from cuda.core import launch

        params: list = []
        for k, (ty, conv, a) in enumerate(zip(self._kern.argument_types, self._conv, args,
                                              strict=True)):
            if conv is None:
                params.extend(self._array_params(k, ty, a))
            else:
                if not isinstance(a, self._scalar_types[k]) or isinstance(a, bool):
                    raise FastPathUnavailable(f"argument {k}: {type(a).__name__}, compiled "
                                              f"for {ty}")
                params.append(conv(a))
        launch(self._stream, self._config(nb), self._cu, *params)
