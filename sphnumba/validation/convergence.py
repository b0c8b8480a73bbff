"""Observed order of convergence: the slope of log|error| against log dx."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class OrderFit:
    """|error| ~ constant * dx^order, fitted by least squares in log-log over ``n`` points
    (order is NaN with fewer than two usable points)."""

    order: float
    constant: float
    n: int


def fit_order(dx: Sequence[float], error: Sequence[float]) -> OrderFit:
    """Fit |error| = C dx^p in log-log (least squares); dx [m], error in any unit.

    Points with a zero or non-finite error, or a non-positive dx, carry no slope
    information and are left out.
    """
    d = np.asarray(dx, dtype=np.float64)
    e = np.abs(np.asarray(error, dtype=np.float64))
    if d.shape != e.shape:
        raise ValueError(f"dx and error need the same length, got {d.size} and {e.size}")
    ok = np.isfinite(d) & np.isfinite(e) & (d > 0) & (e > 0)
    if np.unique(d[ok]).size < 2:
        return OrderFit(math.nan, math.nan, int(ok.sum()))
    p, c = np.polyfit(np.log(d[ok]), np.log(e[ok]), 1)
    return OrderFit(float(p), float(math.exp(c)), int(ok.sum()))
