"""Per-step diagnostics kept for observers: a ring buffer of the last steps.

Each step appends (step, t [s], dt [s], iterations, error [-], vmax [m/s]); writers
read what came after the step they saw last. ``iterations`` and ``error`` are 0 for
solvers that do not iterate.
"""

from __future__ import annotations

import numpy as np

COLUMNS = ("step", "t", "dt", "iterations", "error", "vmax")


class StepLog:
    """Ring buffer of per-step diagnostics (``capacity`` steps)."""

    def __init__(self, capacity: int = 1 << 16):
        self.capacity = capacity
        self._data = np.zeros((capacity, len(COLUMNS)))
        self.count = 0  # steps appended so far

    def append(self, step: int, t: float, diag: dict) -> None:
        """Record one step's diagnostics."""
        row = self._data[self.count % self.capacity]
        row[0] = step
        row[1] = t
        row[2] = diag.get("dt", 0.0)
        row[3] = diag.get("iterations", 0)
        row[4] = diag.get("error", 0.0)
        row[5] = diag.get("vmax", 0.0)
        self.count += 1

    def since(self, seen: int) -> np.ndarray:
        """Rows appended after the first ``seen`` ones (only the last ``capacity`` are
        kept), shaped (k, len(COLUMNS))."""
        first = max(seen, self.count - self.capacity)
        idx = np.arange(first, self.count) % self.capacity
        return self._data[idx].copy()

    def state_dict(self) -> dict:
        """The buffer and its count (for checkpoints)."""
        return {"count": self.count, "data": self._data.copy()}

    def load_state_dict(self, state: dict) -> None:
        """Restore what ``state_dict`` returned."""
        data = np.asarray(state["data"], dtype=float)
        if data.shape != self._data.shape:
            raise ValueError(f"step log of shape {data.shape}, expected {self._data.shape}")
        self._data[...] = data
        self.count = int(state["count"])
