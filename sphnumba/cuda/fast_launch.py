"""A cheaper kernel launch for every per-step kernel (numba-cuda internals).

numba-cuda's launch path types every argument, selects the compiled overload and
converts every device array to its kernel parameters (pointer, shape, strides) on
each call: about 20 us per launch with the 15-20 array arguments of a neighbour
gather, which dominates a step at 10k particles. The arrays of a run are the same
objects step after step (or one of two ping-pong buffers), so ``FastLaunch`` computes
their parameters once per compiled overload and keeps them with a weak reference to
the array (an entry is used only while that very array is alive); scalars are
converted on every call. The launch itself goes through cuda.core's ``launch``, as
numba-cuda's own.

``RawLauncher(kernel)`` launches ``kernel`` as ``launcher(blocks, threads, *args)``.
It keeps one ``FastLaunch`` per overload it has seen, most recently used first; a
``FastLaunch`` takes a call only if every argument has exactly the numba type of its
overload (a device array of the same dtype, dimension and layout, a scalar of the
same type), which is the overload numba-cuda itself would pick: with compilation on it
requires an exact match. When none takes the call, numba-cuda's dispatch launches it
(compiling a new overload if needed) and a ``FastLaunch`` is added for the overload
it used, found in ``dispatcher.overloads`` under the arguments' numba types.

Never used for debug kernels, argument extensions, launch-configuration-sensitive
kernels, argument types other than device arrays, integers and floats, or under the
simulator (``NUMBA_ENABLE_CUDASIM=1``). Any unexpected error of the fast path turns it
off for that kernel, for good, and the call goes through numba-cuda.
``SPHNUMBA_FAST_LAUNCH=0`` (or ``fast_launch.ENABLED = False``) turns it off everywhere.
"""

from __future__ import annotations

import ctypes
import os
import weakref

import numpy as np
from numba import config

ENABLED = os.environ.get("SPHNUMBA_FAST_LAUNCH", "1") != "0"
SIMULATOR = bool(config.ENABLE_CUDASIM)
_MAX_CACHED = 64  # arrays remembered per overload and argument
_MAX_OVERLOADS = 8  # fast launches kept per kernel
_INT64 = (-(2**63), 2**63)
_UINT64 = (2**63, 2**64)  # a Python int below 2**63 is typed int64


class FastPathUnavailable(Exception):
    """This launch cannot take the fast path (the caller falls back)."""


class FastLaunch:
    """Launch one compiled overload of ``dispatcher`` with cached array parameters.

    ``overload`` is a value of ``dispatcher.overloads`` (a numba-cuda ``_Kernel``).
    Calling it with arguments of other types raises ``FastPathUnavailable``.
    """

    def __init__(self, dispatcher, overload):
        import cuda.core as core
        from numba.cuda import types
        from numba.cuda.cudadrv import driver
        from numba.cuda.cudadrv.devicearray import DeviceNDArray
        from numba.cuda.np.numpy_support import as_dtype

        if dispatcher.targetoptions.get("extensions") or overload.extensions:
            raise FastPathUnavailable("argument extensions")
        if overload.debug:
            raise FastPathUnavailable("debug kernel")
        if getattr(dispatcher, "_launch_config_sensitive", False) or getattr(
                overload, "launch_config_sensitive", False):
            raise FastPathUnavailable("a launch-configuration-sensitive kernel")
        self.kernel = overload
        self._typeof = dispatcher.typeof_pyval
        self._types = tuple(overload.argument_types)
        self._cu = overload._codelibrary.get_cufunc().kernel
        self._core = core  # its ``launch`` looked up per call (launch counters patch it)
        self._stream = driver._to_core_stream(0)
        self._device_array = DeviceNDArray
        self._configs: dict[tuple, object] = {}
        # per argument position (an array may be of the compiled type at one and not another)
        self._arrays: tuple[dict[int, tuple], ...] = tuple({} for _ in self._types)
        conv, accept, int_range = [], [], []
        for ty in self._types:
            rng = None
            if isinstance(ty, types.Array):
                c, ok = None, ()
            elif ty == types.float32:
                c, ok = ctypes.c_float, (np.float32,)
            elif ty == types.float64:
                c, ok = ctypes.c_double, (np.float64, float)
            elif isinstance(ty, types.Integer):
                c, ok = getattr(ctypes, f"c_{ty}"), (as_dtype(ty).type,)
                if ty == types.int64 or ty == types.uint64:
                    ok += (int,)
                    rng = _INT64 if ty == types.int64 else _UINT64
            else:
                raise FastPathUnavailable(f"argument type {ty}")
            conv.append(c)
            accept.append(ok)
            int_range.append(rng)
        self._conv = tuple(conv)
        self._accept = tuple(accept)
        self._int_range = tuple(int_range)

    def _config(self, grid, block):
        cfg = self._configs.get((grid, block))
        if cfg is None:
            from cuda.core import LaunchConfig
            from numba.cuda._compat import CUDA_CORE_GE_1_0
            from numba.cuda.errors import normalize_kernel_dimensions

            g, b = normalize_kernel_dimensions(grid, block)
            coop = {"is_cooperative" if CUDA_CORE_GE_1_0 else "cooperative_launch":
                    self.kernel.cooperative}
            cfg = self._configs[(grid, block)] = LaunchConfig(grid=g, block=b, shmem_size=0,
                                                              **coop)
        return cfg

    def _remember(self, k: int, a) -> tuple:
        """Check a new array once against the compiled type (dtype, dimension, layout)
        and keep its kernel parameters (None for an array of another type)."""
        if not isinstance(a, self._device_array):
            raise FastPathUnavailable(f"argument {k}: not a device array (numba-cuda copies "
                                      "host arrays)")
        ty, params = self._typeof(a), None
        if ty == self._types[k]:
            params = []
            self.kernel._prepare_args(ty, a, self._stream, [], params)
        seen = self._arrays[k]
        if len(seen) >= _MAX_CACHED:
            seen.clear()
        hit = seen[id(a)] = (weakref.ref(a), params,
                                     f"argument {k}: {ty}, compiled for {self._types[k]}")
        return hit

    def __call__(self, grid, block, args: tuple) -> None:
        """Launch on ``grid`` blocks of ``block`` threads (ints or tuples) with ``args``."""
        types = self._types
        if len(args) != len(types):
            raise FastPathUnavailable(f"{len(args)} arguments, compiled for {len(types)}")
        convs, accept, arrays = self._conv, self._accept, self._arrays
        params: list = []
        for k, a in enumerate(args):
            conv = convs[k]
            if conv is None:
                hit = arrays[k].get(id(a))
                if hit is None or hit[0]() is not a:
                    hit = self._remember(k, a)
                if hit[1] is None:
                    raise FastPathUnavailable(hit[2])
                params += hit[1]
                continue
            t = type(a)
            if t not in accept[k] or (t is int and not (
                    self._int_range[k][0] <= a < self._int_range[k][1])):
                raise FastPathUnavailable(f"argument {k}: {t.__name__}, compiled for "
                                          f"{types[k]}")
            params.append(conv(a))
        self._core.launch(self._stream, self._config(grid, block), self._cu, *params)


_LAUNCHERS: weakref.WeakSet = weakref.WeakSet()


def launchers() -> list[RawLauncher]:
    """Every live ``RawLauncher`` (diagnostics: which kernels went through numba-cuda)."""
    return list(_LAUNCHERS)


class RawLauncher:
    """Launch a numba-cuda kernel as ``launcher(blocks, threads, *args)``: through a
    ``FastLaunch`` of one of its overloads where one takes the arguments, else through
    numba-cuda's dispatch (which compiles a new overload if needed). On the default
    stream, without dynamic shared memory (static ``cuda.shared.array`` is fine).

    ``fast`` lists the fast launches (most recently used first); ``fast_calls`` and
    ``dispatched_calls`` count the launches each way; ``fast_off`` is True once the
    fast path is off for this kernel (an internal error, or the simulator).
    """

    def __init__(self, kernel, name: str | None = None):
        self.kernel = kernel
        self.__name__ = name or getattr(kernel, "__name__", "kernel")
        self.fast: list[FastLaunch] = []
        self.fast_calls = 0
        self.dispatched_calls = 0
        self.fast_off = SIMULATOR
        self._considered: set = set()  # overload signatures given a chance
        _LAUNCHERS.add(self)

    def __call__(self, blocks, threads, *args) -> None:
        self.launch(blocks, threads, args)

    def launch(self, blocks, threads, args: tuple) -> None:
        """Launch on ``blocks`` blocks of ``threads`` threads with the tuple ``args``."""
        fast = self.fast
        if fast and ENABLED:
            for i, f in enumerate(fast):
                try:
                    f(blocks, threads, args)
                except FastPathUnavailable:
                    continue
                except Exception:  # internals differ from the ones read: numba-cuda's path
                    self._turn_off()
                    break
                if i:
                    fast.insert(0, fast.pop(i))
                self.fast_calls += 1
                return
        self.kernel[blocks, threads](*args)
        self.dispatched_calls += 1
        if not self.fast_off and ENABLED and len(self._considered) < min(
                len(self.kernel.overloads), _MAX_OVERLOADS):
            self._add_fast(args)

    def _add_fast(self, args: tuple) -> None:
        """A fast launch for the overload numba-cuda has just launched ``args`` with."""
        try:
            sig = tuple(self.kernel.typeof_pyval(a) for a in args)
            overload = self.kernel.overloads.get(sig)
            if overload is None or sig in self._considered:
                return  # not an exact match (compilation disabled), or tried already
            self._considered.add(sig)
            self.fast.insert(0, FastLaunch(self.kernel, overload))
        except FastPathUnavailable:
            pass
        except Exception:
            self._turn_off()

    def _turn_off(self) -> None:
        self.fast_off = True
        self.fast = []
