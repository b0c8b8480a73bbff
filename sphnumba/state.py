"""Particle state: structure-of-arrays per particle set, with a field registry.

Vector fields are shaped (dim, n) so that each component is contiguous
(coalesced on the GPU); scalar fields are shaped (n,). Every registered field
that is ``permuted`` follows a reordering, solver arrays included, and the
``id`` field keeps each particle's identity across sorts.

A set holds ``n`` active particles in arrays allocated for ``capacity >= n`` (the last
axis); kernels take ``n`` and never look past it. Without emitters capacity == n.
``reserve`` grows the capacity (emitters double it when a layer does not fit), ``append``
writes new particles after the active ones.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class FieldInfo:
    """Metadata of a registered field."""

    vector: bool
    dtype: np.dtype
    permuted: bool
    unit: str


class ParticleSet:
    """One set of particles (``fluid`` or ``boundary``) living on one backend."""

    def __init__(self, name: str, backend, n: int, dim: int, capacity: int | None = None):
        self.name = name
        self.backend = backend
        self.n = n
        self.dim = dim
        self.capacity = max(n, capacity or 0)
        #: how often ``reserve`` reallocated the arrays
        self.reallocations = 0
        self._arrays: dict[str, object] = {}
        self._info: dict[str, FieldInfo] = {}
        self._spare: dict[tuple, object] = {}

    def _shape(self, vector: bool, length: int | None = None) -> tuple[int, ...]:
        length = self.capacity if length is None else length
        return (self.dim, length) if vector else (length,)

    def register(self, name: str, values=None, *, vector: bool = False, dtype=None,
                 permuted: bool = True, unit: str = "") -> object:
        """Register a field from host ``values`` of the ``n`` active particles (or zeros of
        ``dtype``); returns the array (allocated at the capacity, the rest zero)."""
        if name in self._arrays:
            raise KeyError(f"field {name!r} is already registered on {self.name}")
        shape = self._shape(vector, self.n)
        if values is None:
            values = np.zeros(shape, dtype=dtype)
        values = np.asarray(values, dtype=dtype)
        if values.shape != shape:
            raise ValueError(f"field {name!r} must have shape {shape}, got {values.shape}")
        if self.capacity > self.n:
            full = np.zeros(self._shape(vector), dtype=values.dtype)
            full[..., : self.n] = values
            values = full
        arr = self.backend.asarray(values)
        self._arrays[name] = arr
        self._info[name] = FieldInfo(vector, values.dtype, permuted, unit)
        return arr

    def __getitem__(self, name: str):
        return self._arrays[name]

    def __contains__(self, name: str) -> bool:
        return name in self._arrays

    @property
    def fields(self) -> list[str]:
        """Registered field names."""
        return list(self._arrays)

    def info(self, name: str) -> FieldInfo:
        """Metadata of field ``name``."""
        return self._info[name]

    def permute(self, order) -> None:
        """Reorder every permuted field: new[k] = old[order[k]] (``order`` on the backend).

        All fields move in one backend call (one kernel launch on CUDA); each lands in a
        spare buffer of its shape and dtype, which then becomes the field.
        """
        be = self.backend
        names = [k for k, info in self._info.items() if info.permuted]
        srcs, dsts, vector = [], [], []
        for name in names:
            info = self._info[name]
            key = (name, info.vector, info.dtype.str)
            dst = self._spare.get(key)
            if dst is None:
                dst = be.empty(self._shape(info.vector), info.dtype)
            srcs.append(self._arrays[name])
            dsts.append(dst)
            vector.append(info.vector)
        if names:
            be.permute_fields(self.n, order, srcs, dsts, vector)
        for name, src, dst in zip(names, srcs, dsts, strict=True):
            info = self._info[name]
            self._arrays[name] = dst
            self._spare[(name, info.vector, info.dtype.str)] = src

    def replace(self, name: str, array) -> object:
        """Make ``array`` (same shape and dtype, on this backend) the field ``name``;
        returns the array it replaces (solvers ping-pong iterates this way)."""
        old = self._arrays[name]
        if tuple(array.shape) != tuple(old.shape) or np.dtype(array.dtype) != np.dtype(old.dtype):
            raise ValueError(f"field {name!r} must keep shape {old.shape} and dtype {old.dtype}")
        self._arrays[name] = array
        return old

    def assign(self, name: str, values: np.ndarray) -> None:
        """Overwrite field ``name`` of the ``n`` active particles in place with host
        ``values`` (same dtype, last axis n), so that references to the array held
        elsewhere stay valid (used by restarts)."""
        arr = self._arrays[name]
        if self.capacity == self.n:
            self.backend.copy_into(arr, values)
            return
        values = np.asarray(values)
        info = self._info[name]
        if values.shape != self._shape(info.vector, self.n) or values.dtype != arr.dtype:
            raise ValueError(f"assign {name!r}: {values.shape} {values.dtype} into "
                             f"{self._shape(info.vector, self.n)} {np.dtype(arr.dtype)}")
        self.backend.write_slice(arr, 0, values)

    def host(self, name: str) -> np.ndarray:
        """Host copy of a field, its ``n`` active particles."""
        a = self.backend.to_host(self._arrays[name])
        return a if a.shape[-1] == self.n else np.ascontiguousarray(a[..., : self.n])

    def host_all(self) -> dict[str, np.ndarray]:
        """Host copies of every field (the ``n`` active particles)."""
        return {k: self.host(k) for k in self._arrays}

    # -- growth ---------------------------------------------------------------------
    def reserve(self, capacity: int) -> bool:
        """Make room for ``capacity`` particles: reallocate every field (active values
        kept, one device-side copy per field) and drop the spare buffers (``permute``
        reallocates them). Returns whether it reallocated (not if already large enough)."""
        if capacity <= self.capacity:
            return False
        be = self.backend
        self.capacity = int(capacity)
        for name, old in self._arrays.items():
            info = self._info[name]
            new = be.empty(self._shape(info.vector), info.dtype)
            be.copy_prefix(self.n, old, new)
            self._arrays[name] = new
        self._spare.clear()
        self.reallocations += 1
        return True

    def append(self, values: dict[str, np.ndarray]) -> int:
        """Add particles after the active ones: ``values`` maps field names to host arrays
        of the new particles (last axis k, the same for all); fields not given are zero.
        Needs capacity >= n + k (``reserve``). One host-to-device copy per field; returns
        the index of the first new particle."""
        k = {np.shape(v)[-1] for v in values.values()}
        if len(k) != 1:
            raise ValueError(f"append: the fields' particle counts differ: {sorted(k)}")
        (k,) = k
        if self.n + k > self.capacity:
            raise ValueError(f"append: {self.n} + {k} particles exceed the capacity "
                             f"{self.capacity}; call reserve first")
        unknown = set(values) - set(self._arrays)
        if unknown:
            raise KeyError(f"append: {sorted(unknown)} are not fields of {self.name}")
        start = self.n
        for name, arr in self._arrays.items():
            info = self._info[name]
            shape = self._shape(info.vector, k)
            v = values.get(name)
            v = np.zeros(shape, info.dtype) if v is None else np.asarray(v, dtype=info.dtype)
            if v.shape != shape:
                raise ValueError(f"append: field {name!r} needs shape {shape}, got {v.shape}")
            self.backend.write_slice(arr, start, v)
        self.n += k
        return start

    def set_count(self, n: int) -> None:
        """Set the number of active particles (at most the capacity; restarts)."""
        if not 0 <= n <= self.capacity:
            raise ValueError(f"{self.name}: {n} particles do not fit the capacity "
                             f"{self.capacity}")
        self.n = int(n)

    def nbytes(self) -> int:
        """Bytes held by this set's arrays, spare buffers included."""
        total = 0
        for arr in list(self._arrays.values()) + list(self._spare.values()):
            total += int(np.prod(arr.shape)) * np.dtype(arr.dtype).itemsize
        return total
