"""A dependency-free progress bar: step, simulated time, steps/s, ETA."""

from __future__ import annotations

import sys
import time


class ProgressBar:
    """Redraws one line on stderr at most ``interval`` seconds apart."""

    def __init__(self, stream=None, interval: float = 0.5, width: int = 30):
        self.stream = stream or sys.stderr
        self.interval = interval
        self.width = width
        self._start = time.perf_counter()
        self._last = 0.0
        self._steps0 = None

    def __call__(self, sim, t_end: float) -> None:
        now = time.perf_counter()
        if self._steps0 is None:
            self._steps0 = sim.step_count - 1
        if now - self._last < self.interval and sim.t < t_end:
            return
        self._last = now
        elapsed = now - self._start
        frac = min(1.0, sim.t / t_end) if t_end > 0 else 1.0
        rate = (sim.step_count - self._steps0) / max(elapsed, 1e-9)
        eta = elapsed * (1 - frac) / frac if frac > 0 else float("inf")
        bar = "#" * int(self.width * frac) + "-" * (self.width - int(self.width * frac))
        d = sim.diagnostics
        solver = ""
        if "iterations" in d:
            solver = f"it {d['iterations']}  err {100 * d['error']:.3f} %  "
            if not d.get("converged", True):
                solver += "(not converged)  "
        self.stream.write(
            f"\r[{bar}] step {sim.step_count}  t={sim.t:.4f}/{t_end:g} s  "
            f"dt {sim.dt:.2e} s  {solver}{rate:.0f} steps/s  ETA {eta:.0f} s "
        )
        self.stream.flush()

    def close(self) -> None:
        """Finish the line."""
        self.stream.write("\n")
        self.stream.flush()
