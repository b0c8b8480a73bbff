"""Validation cases: each module runs one case at any resolution, solver, backend and
precision and returns the measured numbers next to their reference."""
