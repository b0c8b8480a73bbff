"""Particle state: structure-of-arrays per particle set, with a field registry.

Vector fields are shaped (dim, n) so that each component is contiguous
(coalesced on the GPU); scalar fields are shaped (n,). Every registered field
that is ``permuted`` follows a reordering, solver arrays included, and the
``id`` field keeps each particle's identity across sorts.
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

    def __init__(self, name: str, backend, n: int, dim: int):
        self.name = name
        self.backend = backend
        self.n = n
        self.dim = dim
        self._arrays: dict[str, object] = {}
        self._info: dict[str, FieldInfo] = {}
        self._spare: dict[tuple, object] = {}

    def register(self, name: str, values=None, *, vector: bool = False, dtype=None,
                 permuted: bool = True, unit: str = "") -> object:
        """Register a field from host ``values`` (or zeros of ``dtype``); returns the array."""
        if name in self._arrays:
            raise KeyError(f"field {name!r} is already registered on {self.name}")
        shape = (self.dim, self.n) if vector else (self.n,)
        if values is None:
            values = np.zeros(shape, dtype=dtype)
        values = np.asarray(values, dtype=dtype)
        if values.shape != shape:
            raise ValueError(f"field {name!r} must have shape {shape}, got {values.shape}")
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
                shape = (self.dim, self.n) if info.vector else (self.n,)
                dst = be.empty(shape, info.dtype)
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
        """Overwrite field ``name`` in place with host ``values`` (same shape and dtype), so
        that references to the array held elsewhere stay valid (used by restarts)."""
        self.backend.copy_into(self._arrays[name], values)

    def host(self, name: str) -> np.ndarray:
        """Host copy of a field."""
        return self.backend.to_host(self._arrays[name])

    def host_all(self) -> dict[str, np.ndarray]:
        """Host copies of every field."""
        return {k: self.host(k) for k in self._arrays}

    def nbytes(self) -> int:
        """Bytes held by this set's arrays, spare buffers included."""
        total = 0
        for arr in list(self._arrays.values()) + list(self._spare.values()):
            total += int(np.prod(arr.shape)) * np.dtype(arr.dtype).itemsize
        return total
