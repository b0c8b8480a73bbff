"""CPU backend: numba ``parallel=True`` loop skeletons.

``sphnumba.cuda`` exposes the same names with the same signatures (tested).
Arrays are numpy arrays; positions and vectors are shaped (dim, n).
"""

from __future__ import annotations

from functools import cache

import numpy as np
from numba import njit, prange

from .._jit import cpu_kernel_options
from .._skeleton import body_arguments, skeleton_source
from ..loops.traversal import particle_cell
from ..physics.integrate import kick_drift, kick_drift_compensated

NAME = "cpu"
_OPTS = cpu_kernel_options()


def available() -> tuple[bool, str]:
    """Whether this backend can run here, and why not."""
    return True, ""


def asarray(host: np.ndarray) -> np.ndarray:
    """Put a host array on this backend (a contiguous copy)."""
    return np.ascontiguousarray(host).copy()


def empty(shape, dtype) -> np.ndarray:
    """Uninitialised array on this backend."""
    return np.empty(shape, dtype=dtype)


def to_host(a) -> np.ndarray:
    """Copy of a backend array as numpy."""
    return np.array(a, copy=True)


def copy_into(dst, host: np.ndarray) -> None:
    """Overwrite the backend array ``dst`` in place with ``host`` (same shape and dtype)."""
    host = np.asarray(host)
    if host.shape != dst.shape or host.dtype != dst.dtype:
        raise ValueError(f"copy_into: {host.shape} {host.dtype} into {dst.shape} {dst.dtype}")
    np.copyto(dst, host)


def write_slice(dst, start: int, host: np.ndarray) -> None:
    """dst[..., start:start + k] = host (k = host's last axis; same dtype): new particles
    written after the active ones."""
    host = np.asarray(host)
    k = host.shape[-1]
    if host.dtype != dst.dtype or host.shape[:-1] != dst.shape[:-1] \
            or start + k > dst.shape[-1]:
        raise ValueError(f"write_slice: {host.shape} {host.dtype} at {start} into "
                         f"{dst.shape} {dst.dtype}")
    dst[..., start:start + k] = host


def copy_prefix(n, src, dst) -> None:
    """dst[..., :n] = src[..., :n] on the backend (arrays of one dtype and leading shape;
    used when a particle set grows)."""
    dst[..., :n] = src[..., :n]


def synchronize() -> None:
    """Wait for queued work (nothing to wait for on the CPU)."""


@cache
def compile_body(body, name: str | None = None):
    """Wrap a per-particle body in a parallel loop; returns ``launch(n, *args)``."""
    args = body_arguments(body)
    kname = name or f"{body.py_func.__name__}_loop"
    src = skeleton_source(kname, args, ["for i in prange(n):"], f"body(i, {', '.join(args)})")
    scope = {"prange": prange, "body": body}
    exec(compile(src, f"<sphnumba.cpu:{kname}>", "exec"), scope)
    return njit(**_OPTS)(scope[kname])


@njit(**_OPTS)
def fill(a, value):
    """a[:] = value (1-D)."""
    for k in prange(a.shape[0]):
        a[k] = value


@njit(cache=False)
def bin_particles(n, pos, gf, gi, rank, cell, local, counts):
    """Cell rank of each particle (``cell``), its slot within the cell (``local``) and the
    count per cell; ``counts`` must be zero on entry. Serial, so the order is stable."""
    for i in range(n):
        r = rank[particle_cell(pos, i, gf, gi)]
        cell[i] = r
        local[i] = counts[r]
        counts[r] += 1


@njit(cache=False)
def exclusive_scan(counts, start):
    """start[r] = sum of counts[:r]."""
    s = 0
    for r in range(counts.shape[0]):
        start[r] = s
        s += counts[r]


@njit(**_OPTS)
def scatter_order(n, cell, local, start, order):
    """order[k] = old index of the particle that goes to sorted slot k."""
    for i in prange(n):
        order[start[cell[i]] + local[i]] = i


@njit(cache=False)
def build_linked_list(n, cell, head, nxt):
    """Per-cell singly linked lists (thesis's pointer method); ``head`` must be -1 on entry.
    Lists run in increasing particle index."""
    for i in range(n - 1, -1, -1):
        r = cell[i]
        nxt[i] = head[r]
        head[r] = i


@njit(**_OPTS)
def permute_vector(n, order, src, dst):
    """dst[:, k] = src[:, order[k]] for k < n (fields shaped (dim, n))."""
    for k in prange(n):
        o = order[k]
        for a in range(src.shape[0]):
            dst[a, k] = src[a, o]


@njit(**_OPTS)
def permute_scalar(n, order, src, dst):
    """dst[k] = src[order[k]] for k < n."""
    for k in prange(n):
        dst[k] = src[order[k]]


@njit(**_OPTS)
def integrate(n, pos, vel, acc, dt, lo, hi, stats, perr):
    """Symplectic Euler, v += a dt then x += v dt (thesis algorithm 4.2), and the step's
    statistics: stats = [max |v|^2, max |a|^2, particles outside [lo, hi) or NaN].
    ``perr`` (the shape of ``pos``, or with no columns) holds the positions' rounding
    residuals: with columns the drift is compensated (``kick_drift_compensated``)."""
    dim = pos.shape[0]
    comp = perr.shape[1] > 0
    vmax = 0.0
    amax = 0.0
    bad = 0
    for i in prange(n):
        v2 = 0.0
        a2 = 0.0
        out = 0
        for a in range(dim):
            ai = acc[a, i]
            if comp:
                xi, ei, vi = kick_drift_compensated(pos[a, i], perr[a, i], vel[a, i], ai, dt)
                perr[a, i] = ei
            else:
                xi, vi = kick_drift(pos[a, i], vel[a, i], ai, dt)
            vel[a, i] = vi
            pos[a, i] = xi
            v2 += vi * vi
            a2 += ai * ai
            if not (xi >= lo[a] and xi < hi[a]):
                out = 1
        vmax = max(vmax, v2)
        amax = max(amax, a2)
        bad += out
    stats[0] = vmax
    stats[1] = amax
    stats[2] = bad


@njit(**_OPTS)
def _sum_and_max(a, n):
    total = 0.0
    top = 0.0
    for i in prange(n):
        total += a[i]
        top = max(top, a[i])
    return total, top


def sum_and_max(a, n) -> tuple[float, float]:
    """(sum, max) of the non-negative values a[:n], as host floats (solver errors)."""
    if n <= 0:
        return 0.0, 0.0
    total, top = _sum_and_max(a, n)
    return float(total), float(top)


def max_pair(a, b, n) -> tuple[float, float]:
    """(max a[:n], max b[:n]) of two non-negative arrays, as host floats (the neighbour
    lists' largest counts)."""
    if n <= 0:
        return 0.0, 0.0
    return float(a[:n].max()), float(b[:n].max())


def permute_fields(n, order, srcs, dsts, vector):
    """dst[..., k] = src[..., order[k]] for every (src, dst) pair (``vector``: which pairs
    are (dim, n) fields)."""
    for src, dst, vec in zip(srcs, dsts, vector, strict=True):
        (permute_vector if vec else permute_scalar)(n, order, src, dst)
