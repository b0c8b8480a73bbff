"""CUDA backend: numba-cuda kernels with the same names and signatures as ``sphnumba.cpu``.

One thread per particle; particles stay in Z-order on the device; the only copy
inside a step is the three-number statistics vector read by the host for the
time step and the domain check. Under ``NUMBA_ENABLE_CUDASIM=1`` the same code
runs in numba's CUDA simulator (loop bodies then run as CPU-compiled functions
on the simulator's arrays).

Every kernel is wrapped in a ``fast_launch.RawLauncher``: the hand-written ones below
are launched as ``_kernel(blocks, threads, *args)``, the per-particle bodies of
``compile_body`` as ``launch(n, *args)``; both take the cached-parameter launch of
``fast_launch`` after a kernel's first launch with each argument signature.
"""

from __future__ import annotations

import os
from functools import cache, lru_cache

import numpy as np
from numba import config, from_dtype

from .._skeleton import body_arguments, skeleton_source
from ..loops.traversal import particle_cell
from ..physics.integrate import kick_drift, kick_drift_compensated
from ._compat import import_numba_cuda
from .fast_launch import RawLauncher

cuda = import_numba_cuda()

NAME = "cuda"
SIMULATOR = bool(config.ENABLE_CUDASIM)

def _threads_per_block() -> int:
    """Threads per block of the per-particle kernels: 128 (32 in the simulator, which runs
    every thread of a block as a host thread, the idle ones past n too), or
    ``SPHNUMBA_CUDA_TPB`` (a power of two from 32 to 1024; the block reductions need a
    power of two)."""
    v = os.environ.get("SPHNUMBA_CUDA_TPB", "32" if SIMULATOR else "128")
    try:
        tpb = int(v)
    except ValueError:
        tpb = 0
    if tpb < 32 or tpb > 1024 or tpb & (tpb - 1):
        raise ValueError(f"SPHNUMBA_CUDA_TPB={v!r}: use a power of two from 32 to 1024 "
                         "(or unset it for 128)")
    return tpb


TPB = _threads_per_block()


def _max_registers() -> dict:
    """``cuda.jit`` options of the per-particle kernels: ``SPHNUMBA_CUDA_MAXREG`` (an
    integer from 16 to 255) caps the registers per thread, trading spills for occupancy
    (measured in docs/performance.md); unset, the compiler chooses."""
    v = os.environ.get("SPHNUMBA_CUDA_MAXREG", "")
    if not v:
        return {}
    try:
        r = int(v)
    except ValueError:
        r = 0
    if not 16 <= r <= 255:
        raise ValueError(f"SPHNUMBA_CUDA_MAXREG={v!r}: use an integer from 16 to 255 (or "
                         "unset it to let the compiler choose)")
    return {} if SIMULATOR else {"max_registers": r}


# Approximate division and square root in the neighbour gathers (``SPHNUMBA_CUDA_FASTMATH=1``;
# off by default: measured in docs/performance.md, it changes results at float32 rounding).
FASTMATH = os.environ.get("SPHNUMBA_CUDA_FASTMATH", "0") == "1"
# Under the simulator, helpers that take arrays run as plain Python on its arrays.
_particle_cell = particle_cell.py_func if SIMULATOR else particle_cell
SCAN_TPB = 64 if SIMULATOR else 1024  # threads per block of the scan (see _threads_per_block)
JIT_OPTIONS = _max_registers()


def available() -> tuple[bool, str]:
    """Whether a CUDA device can be used here, and why not."""
    try:
        ok = cuda.is_available()
    except Exception as e:  # driver or library missing
        return False, f"the CUDA driver could not be loaded ({e})"
    if not ok:
        return False, "no CUDA GPU or driver was found (numba.cuda.is_available() is False)"
    return True, ""


def asarray(host: np.ndarray):
    """Copy a host array to the device."""
    return cuda.to_device(np.ascontiguousarray(host))


def empty(shape, dtype):
    """Uninitialised device array."""
    return cuda.device_array(shape, dtype=dtype)


@lru_cache(maxsize=16)
def _pinned(shape: tuple, dtype: str) -> np.ndarray:
    return cuda.pinned_array(shape, dtype=np.dtype(dtype))


def to_host(a) -> np.ndarray:
    """Copy a device array to the host (a small one, such as the step statistics read
    every step, through a reused page-locked buffer)."""
    if a.size <= 16:
        h = _pinned(tuple(a.shape), np.dtype(a.dtype).str)
        a.copy_to_host(h)
        return h.copy()
    return a.copy_to_host()


def copy_into(dst, host: np.ndarray) -> None:
    """Overwrite the device array ``dst`` in place with ``host`` (same shape and dtype)."""
    host = np.ascontiguousarray(host)
    if host.shape != dst.shape or host.dtype != dst.dtype:
        raise ValueError(f"copy_into: {host.shape} {host.dtype} into {dst.shape} {dst.dtype}")
    dst.copy_to_device(host)


def write_slice(dst, start: int, host: np.ndarray) -> None:
    """dst[..., start:start + k] = host (k = host's last axis; same dtype): one
    host-to-device copy per row into the contiguous slices of ``dst``."""
    host = np.ascontiguousarray(host)
    k = host.shape[-1]
    shape = tuple(dst.shape)
    if host.dtype != dst.dtype or host.shape[:-1] != shape[:-1] or start + k > shape[-1]:
        raise ValueError(f"write_slice: {host.shape} {host.dtype} at {start} into "
                         f"{dst.shape} {dst.dtype}")
    if k == 0:
        return
    if host.ndim == 1:
        dst[start:start + k].copy_to_device(host)
    else:
        for a in range(host.shape[0]):
            dst[a, start:start + k].copy_to_device(host[a])


@RawLauncher
@cuda.jit
def _copy_prefix_vector(n, src, dst):
    k = cuda.grid(1)
    if k < n:
        for a in range(src.shape[0]):
            dst[a, k] = src[a, k]


@RawLauncher
@cuda.jit
def _copy_prefix_scalar(n, src, dst):
    k = cuda.grid(1)
    if k < n:
        dst[k] = src[k]


def copy_prefix(n, src, dst) -> None:
    """dst[..., :n] = src[..., :n] on the device (used when a particle set grows)."""
    if n <= 0:
        return
    kernel = _copy_prefix_vector if len(src.shape) == 2 else _copy_prefix_scalar
    kernel(_blocks(n), TPB, n, src, dst)


def synchronize() -> None:
    """Wait for all queued kernels."""
    cuda.synchronize()


def _blocks(n: int, tpb: int = TPB) -> int:
    return max(1, (n + tpb - 1) // tpb)


def _unwrap(a):
    return getattr(a, "_ary", a)


class _Launcher:
    """Calls a one-thread-per-particle kernel as ``launch(n, *args)``, through a
    ``RawLauncher`` (``raw``: the cached-parameter launch of each overload)."""

    def __init__(self, kernel, name: str):
        self.kernel = kernel
        self.__name__ = name
        self.raw = RawLauncher(kernel, name)

    def __call__(self, n, *args):
        if n <= 0:
            return
        self.raw.launch(_blocks(n), TPB, (n, *args))


def kernel_function(body, name: str | None = None):
    """The plain Python kernel function wrapping ``body`` (what ``compile_body`` jits;
    the compile-only tests hand it to ``cuda.compile_ptx``)."""
    args = body_arguments(body)
    kname = name or f"{body.py_func.__name__}_kernel"
    passed = [f"_u({a})" for a in args] if SIMULATOR else args
    src = skeleton_source(kname, args, ["i = cuda.grid(1)", "if i < n:"],
                          f"body(i, {', '.join(passed)})")
    scope = {"cuda": cuda, "body": body, "_u": _unwrap}
    exec(compile(src, f"<sphnumba.cuda:{kname}>", "exec"), scope)
    return scope[kname]


@cache
def compile_body(body, name: str | None = None):
    """Wrap a per-particle body in a one-thread-per-particle kernel; ``launch(n, *args)``."""
    fn = kernel_function(body, name)
    return _Launcher(cuda.jit(fastmath=FASTMATH, **JIT_OPTIONS)(fn), fn.__name__)


@RawLauncher
@cuda.jit
def _fill(a, value):
    k = cuda.grid(1)
    if k < a.shape[0]:
        a[k] = value


def fill(a, value):
    """a[:] = value (1-D)."""
    _fill(_blocks(a.shape[0]), TPB, a, value)


@RawLauncher
@cuda.jit
def _bin(n, pos, gf, gi, rank, cell, local, counts):
    i = cuda.grid(1)
    if i < n:
        r = rank[_particle_cell(pos, i, gf, gi)]
        cell[i] = r
        local[i] = cuda.atomic.add(counts, r, 1)


def bin_particles(n, pos, gf, gi, rank, cell, local, counts):
    """Cell rank of each particle, its slot within the cell, count per cell (``counts``
    zero on entry). Slots within a cell come from atomics, so their order varies."""
    _bin(_blocks(n), TPB, n, pos, gf, gi, rank, cell, local, counts)


@RawLauncher
@cuda.jit
def _scan_block(src, dst, sums, n):
    sh = cuda.shared.array(SCAN_TPB, dtype=np.int32)
    t = cuda.threadIdx.x
    i = cuda.blockIdx.x * SCAN_TPB + t
    v = src[i] if i < n else 0
    sh[t] = v
    cuda.syncthreads()
    off = 1
    while off < SCAN_TPB:
        x = sh[t - off] if t >= off else 0
        cuda.syncthreads()
        sh[t] += x
        cuda.syncthreads()
        off *= 2
    if i < n:
        dst[i] = sh[t] - v
    if t == SCAN_TPB - 1:
        sums[cuda.blockIdx.x] = sh[t]


@RawLauncher
@cuda.jit
def _add_block_offsets(dst, offsets, n):
    i = cuda.grid(1)
    if i < n:
        dst[i] += offsets[i // SCAN_TPB]


@lru_cache(maxsize=8)
def _scan_levels(n: int) -> tuple:
    levels = []
    while True:
        nb = _blocks(n, SCAN_TPB)
        levels.append((cuda.device_array(nb, np.int32), cuda.device_array(nb, np.int32)))
        if nb == 1:
            return tuple(levels)
        n = nb


def _scan(src, dst, n, levels, k):
    nb = _blocks(n, SCAN_TPB)
    sums, offsets = levels[k]
    _scan_block(nb, SCAN_TPB, src, dst, sums, n)
    if nb > 1:
        _scan(sums, offsets, nb, levels, k + 1)
        _add_block_offsets(_blocks(n), TPB, dst, offsets, n)


#: the simulator runs a block's threads as host threads that meet at every
#: syncthreads, which makes the block scan its slowest kernel (1.7 s a step for a grid of
#: a few thousand cells): there the simulations scan on the host; the scan kernels'
#: own tests switch this off (tests/test_cuda_backend.py, tests/test_cuda_fast_launch.py)
HOST_SCAN_IN_SIMULATOR = True


def exclusive_scan(counts, start):
    """start[r] = sum of counts[:r] (block scan, recursive over block sums)."""
    n = counts.shape[0]
    if SIMULATOR and HOST_SCAN_IN_SIMULATOR:
        c = np.asarray(counts.copy_to_host(), dtype=np.int64)
        out = np.zeros(n, dtype=np.int32)
        out[1:] = np.cumsum(c[:-1])
        start[:n] = out
        return
    _scan(counts, start, n, _scan_levels(n), 0)


@RawLauncher
@cuda.jit
def _scatter(n, cell, local, start, order):
    i = cuda.grid(1)
    if i < n:
        order[start[cell[i]] + local[i]] = i


def scatter_order(n, cell, local, start, order):
    """order[k] = old index of the particle that goes to sorted slot k."""
    _scatter(_blocks(n), TPB, n, cell, local, start, order)


@RawLauncher
@cuda.jit
def _link(n, cell, head, nxt):
    i = cuda.grid(1)
    if i < n:
        nxt[i] = cuda.atomic.exch(head, cell[i], i)


def build_linked_list(n, cell, head, nxt):
    """Per-cell linked lists built with atomic exchange (``head`` -1 on entry); list
    order varies from run to run."""
    _link(_blocks(n), TPB, n, cell, head, nxt)


@RawLauncher
@cuda.jit
def _permute_vector(n, order, src, dst):
    k = cuda.grid(1)
    if k < n:
        o = order[k]
        for a in range(src.shape[0]):
            dst[a, k] = src[a, o]


def permute_vector(n, order, src, dst):
    """dst[:, k] = src[:, order[k]] for k < n (fields shaped (dim, n))."""
    _permute_vector(_blocks(n), TPB, n, order, src, dst)


@RawLauncher
@cuda.jit
def _permute_scalar(n, order, src, dst):
    k = cuda.grid(1)
    if k < n:
        dst[k] = src[order[k]]


def permute_scalar(n, order, src, dst):
    """dst[k] = src[order[k]] for k < n."""
    _permute_scalar(_blocks(n), TPB, n, order, src, dst)


@cache
def _integrate_kernel(dtype):
    nbt = from_dtype(np.dtype(dtype))
    zero = np.dtype(dtype).type(0)
    one = np.dtype(dtype).type(1)

    @cuda.jit
    def kernel(n, pos, vel, acc, dt, lo, hi, stats, perr):
        sv = cuda.shared.array(TPB, dtype=nbt)
        sa = cuda.shared.array(TPB, dtype=nbt)
        sb = cuda.shared.array(TPB, dtype=nbt)
        t = cuda.threadIdx.x
        i = cuda.grid(1)
        v2 = zero
        a2 = zero
        out = zero
        if i < n:
            comp = perr.shape[1] > 0
            for a in range(pos.shape[0]):
                ai = acc[a, i]
                if comp:
                    xi, ei, vi = kick_drift_compensated(pos[a, i], perr[a, i], vel[a, i],
                                                        ai, dt)
                    perr[a, i] = ei
                else:
                    xi, vi = kick_drift(pos[a, i], vel[a, i], ai, dt)
                vel[a, i] = vi
                pos[a, i] = xi
                v2 += vi * vi
                a2 += ai * ai
                if not (xi >= lo[a] and xi < hi[a]):
                    out = one
        sv[t] = v2
        sa[t] = a2
        sb[t] = out
        cuda.syncthreads()
        s = TPB // 2
        while s > 0:
            if t < s:
                sv[t] = max(sv[t], sv[t + s])
                sa[t] = max(sa[t], sa[t + s])
                sb[t] += sb[t + s]
            cuda.syncthreads()
            s //= 2
        if t == 0:
            cuda.atomic.max(stats, 0, sv[0])
            cuda.atomic.max(stats, 1, sa[0])
            if sb[0] > zero:
                cuda.atomic.add(stats, 2, sb[0])

    return RawLauncher(kernel, "integrate")


def integrate(n, pos, vel, acc, dt, lo, hi, stats, perr):
    """Symplectic Euler and the step statistics [max |v|^2, max |a|^2, particles outside
    [lo, hi) or NaN], compensated where ``perr`` has columns, as ``sphnumba.cpu.integrate``."""
    _fill(1, TPB, stats, 0)
    _integrate_kernel(np.dtype(pos.dtype).type)(_blocks(n), TPB, n, pos, vel, acc, dt, lo, hi,
                                                stats, perr)


@cache
def _sum_max_kernel(dtype):
    nbt = from_dtype(np.dtype(dtype))
    zero = np.dtype(dtype).type(0)

    @cuda.jit
    def kernel(a, n, out):
        ss = cuda.shared.array(TPB, dtype=nbt)
        sm = cuda.shared.array(TPB, dtype=nbt)
        t = cuda.threadIdx.x
        i = cuda.grid(1)
        v = zero
        if i < n:
            v = a[i]
        ss[t] = v
        sm[t] = v
        cuda.syncthreads()
        s = TPB // 2
        while s > 0:
            if t < s:
                ss[t] += ss[t + s]
                sm[t] = max(sm[t], sm[t + s])
            cuda.syncthreads()
            s //= 2
        if t == 0:
            cuda.atomic.add(out, 0, ss[0])
            cuda.atomic.max(out, 1, sm[0])

    return RawLauncher(kernel, "sum_and_max")


@lru_cache(maxsize=4)
def _sum_max_buffer(dtype):
    """The device result and a page-locked host copy of it (a copy into pageable memory
    goes through a staging buffer)."""
    return cuda.device_array(2, dtype=dtype), cuda.pinned_array(2, dtype=dtype)


def sum_and_max(a, n) -> tuple[float, float]:
    """(sum, max) of the non-negative values a[:n], as host floats (solver errors): the
    one copy a solver iteration makes."""
    if n <= 0:
        return 0.0, 0.0
    dt = np.dtype(a.dtype).type
    out, h = _sum_max_buffer(dt)
    _fill(1, TPB, out, 0)
    _sum_max_kernel(dt)(_blocks(n), TPB, a, n, out)
    out.copy_to_host(h)
    return float(h[0]), float(h[1])


@cache
def _max_pair_kernel(dtype):
    nbt = from_dtype(np.dtype(dtype))
    zero = np.dtype(dtype).type(0)

    @cuda.jit
    def kernel(a, b, n, out):
        sa = cuda.shared.array(TPB, dtype=nbt)
        sb = cuda.shared.array(TPB, dtype=nbt)
        t = cuda.threadIdx.x
        i = cuda.grid(1)
        va = zero
        vb = zero
        if i < n:
            va = a[i]
            vb = b[i]
        sa[t] = va
        sb[t] = vb
        cuda.syncthreads()
        s = TPB // 2
        while s > 0:
            if t < s:
                sa[t] = max(sa[t], sa[t + s])
                sb[t] = max(sb[t], sb[t + s])
            cuda.syncthreads()
            s //= 2
        if t == 0:
            cuda.atomic.max(out, 0, sa[0])
            cuda.atomic.max(out, 1, sb[0])

    return RawLauncher(kernel, "max_pair")


def max_pair(a, b, n) -> tuple[float, float]:
    """(max a[:n], max b[:n]) of two non-negative arrays of one dtype, as host floats, in
    one pass and one copy (the neighbour lists' largest counts)."""
    if n <= 0:
        return 0.0, 0.0
    dt = np.dtype(a.dtype).type
    out, h = _sum_max_buffer(dt)
    _fill(1, TPB, out, 0)
    _max_pair_kernel(dt)(_blocks(n), TPB, a, b, n, out)
    out.copy_to_host(h)
    return float(h[0]), float(h[1])


def raw_kernels(dtype) -> dict:
    """The hand-written kernels of this module with a representative signature each
    (for the compile-only tests): name -> (python function, argument types)."""
    from numba import types as t

    f = from_dtype(np.dtype(dtype))
    i32 = t.int32[::1]
    vec = t.Array(f, 2, "C")
    sca = t.Array(f, 1, "C")
    return {
        "fill_int": (_fill.kernel.py_func, (i32, t.int32)),
        "fill_float": (_fill.kernel.py_func, (sca, f)),
        "bin": (_bin.kernel.py_func, (t.int64, vec, sca, i32, i32, i32, i32, i32)),
        "scan_block": (_scan_block.kernel.py_func, (i32, i32, i32, t.int64)),
        "add_block_offsets": (_add_block_offsets.kernel.py_func, (i32, i32, t.int64)),
        "scatter": (_scatter.kernel.py_func, (t.int64, i32, i32, i32, i32)),
        "link": (_link.kernel.py_func, (t.int64, i32, i32, i32)),
        "permute_vector": (_permute_vector.kernel.py_func, (t.int64, i32, vec, vec)),
        "permute_scalar": (_permute_scalar.kernel.py_func, (t.int64, i32, sca, sca)),
        "copy_prefix_vector": (_copy_prefix_vector.kernel.py_func, (t.int64, vec, vec)),
        "copy_prefix_scalar": (_copy_prefix_scalar.kernel.py_func, (t.int64, sca, sca)),
        "copy_prefix_int": (_copy_prefix_scalar.kernel.py_func, (t.int64, i32, i32)),
        "integrate": (_integrate_kernel(np.dtype(dtype).type).kernel.py_func,
                      (t.int64, vec, vec, vec, f, sca, sca, sca, vec)),
        "sum_and_max": (_sum_max_kernel(np.dtype(dtype).type).kernel.py_func, (sca, t.int64, sca)),
        "max_pair": (_max_pair_kernel(np.dtype(dtype).type).kernel.py_func,
                     (sca, sca, t.int64, sca)),
        "max_pair_int": (_max_pair_kernel(np.int32).kernel.py_func, (i32, i32, t.int64, i32)),
    }


@cache
def _permute_many_kernel(kinds: tuple[bool, ...]):
    """One kernel that gathers every field of a set (True: a (dim, n) vector field)."""
    args, body = [], []
    for k, vector in enumerate(kinds):
        args += [f"s{k}", f"d{k}"]
        if vector:
            body.append(f"        for a in range(s{k}.shape[0]):")
            body.append(f"            d{k}[a, j] = s{k}[a, o]")
        else:
            body.append(f"        d{k}[j] = s{k}[o]")
    src = (f"def permute_many(n, order, {', '.join(args)}):\n"
           "    j = cuda.grid(1)\n    if j < n:\n        o = order[j]\n" + "\n".join(body) + "\n")
    scope = {"cuda": cuda}
    exec(compile(src, "<sphnumba.cuda:permute_many>", "exec"), scope)
    return RawLauncher(cuda.jit(scope["permute_many"]), "permute_many")


def permute_fields(n, order, srcs, dsts, vector):
    """dst[..., k] = src[..., order[k]] for every (src, dst) pair, in one launch."""
    flat = [a for pair in zip(srcs, dsts, strict=True) for a in pair]
    _permute_many_kernel(tuple(vector))(_blocks(n), TPB, n, order, *flat)
