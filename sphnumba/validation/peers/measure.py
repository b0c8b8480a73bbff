"""The validation cases' measurements applied to a peer's particle positions."""

from __future__ import annotations

import numpy as np

from ..cases.dam_break import column_height, front_position, surge_metrics


def column_frame(pos0: np.ndarray, dx: float) -> dict:
    """Geometry of a dam-break column from its initial fluid positions ``pos0`` (dim,
    n) [m] on a lattice of spacing ``dx`` [m], x along the floor and the last axis up:
    the back-wall face x0 and the floor face y0 (half a spacing outside the outermost
    particles, where sphnumba's scenes put them), the width a, the height and n^2 =
    height / a."""
    x, y = pos0[0], pos0[-1]
    x0, y0 = float(x.min() - 0.5 * dx), float(y.min() - 0.5 * dx)
    a = float(x.max() - x.min() + dx)
    height = float(y.max() - y.min() + dx)
    return dict(x0=x0, y0=y0, a=a, height=height, n_squared=height / a)


def dam_break_from_frames(frames: list[tuple[float, np.ndarray]], dx: float,
                          g: float) -> tuple[dict, dict, dict]:
    """The ``dam-break-2d`` case's metrics and series from a peer's frames (time [s],
    fluid positions (dim, n) [m]), the first at t = 0, lattice spacing ``dx`` [m] and
    gravity ``g`` [m/s^2]: positions are moved so that the back wall and the floor are
    at 0 (``column_frame`` of the first frame), then measured with the case's own
    ``front_position`` and ``column_height`` and normalised with the peer's own column
    width. Returns (metrics, series, geometry)."""
    if not frames:
        raise ValueError("no frames to measure")
    frames = sorted(frames, key=lambda f: f[0])
    if frames[0][0] > 1e-12:
        raise ValueError(f"the first frame is at t = {frames[0][0]:g} s, not at 0: the "
                         "initial column is needed for the geometry")
    geo = column_frame(frames[0][1], dx)
    shift = np.zeros((frames[0][1].shape[0], 1))
    shift[0, 0], shift[-1, 0] = geo["x0"], geo["y0"]
    ts = np.array([t for t, _ in frames])
    fronts = np.array([front_position(p - shift, dx) for _, p in frames])
    heights = np.array([column_height(p - shift, dx) for _, p in frames])
    metrics, series = surge_metrics(ts, fronts, heights, geo["a"], g)
    last = frames[-1][1] - shift
    geo["escaped"] = int(np.count_nonzero((last[0] < -dx) | (last[-1] < -dx)))
    return metrics, series, geo
