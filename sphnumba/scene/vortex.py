"""The vortex force field (thesis: a switchable vortex in the middle of the scene).

A vortex of angular velocity ``strength`` = Omega [1/s] about an axis through ``centre``
drives the velocity across the axis towards solid-body rotation, with a Gaussian
reach of ``radius`` R [m]:

    a = |Omega| exp(-|r_perp|^2 / R^2) (Omega axis x r_perp - v_perp),

where r_perp and v_perp are the position (from the centre) and the velocity with their
components along the axis removed. Fluid at rest within R spins up on the time scale
1/|Omega| towards rotation at Omega; the sign of Omega gives the sense (right hand about
the axis; 2D: the axis points out of the x-y plane, Omega > 0 turns anticlockwise).
Explicit in time, stable for |Omega| dt < 1 (the time step respects 0.5/|Omega|).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .scene import SceneError


@dataclass
class Vortex:
    """centre [m], strength Omega [1/s], radius R [m], axis (3D; unit after checking),
    enabled (switchable between steps with ``Simulation.set_vortex``)."""

    centre: tuple[float, ...]
    strength: float
    radius: float
    axis: tuple[float, ...] | None = None
    enabled: bool = True

    def checked(self, dim: int) -> Vortex:
        """A validated copy with a unit axis; SceneError names the bad field."""
        try:
            centre = tuple(float(x) for x in self.centre)
        except (TypeError, ValueError):
            raise SceneError(f"Vortex.centre must be {dim} numbers [m], got {self.centre!r}") \
                from None
        if len(centre) != dim or not all(math.isfinite(x) for x in centre):
            raise SceneError(f"Vortex.centre must be {dim} finite numbers [m], got {self.centre!r}")
        if isinstance(self.strength, bool) or not isinstance(self.strength, (int, float)) \
                or not math.isfinite(self.strength):
            raise SceneError(f"Vortex.strength must be a finite angular velocity [1/s], got "
                             f"{self.strength!r}")
        if isinstance(self.radius, bool) or not isinstance(self.radius, (int, float)) \
                or not (math.isfinite(self.radius) and self.radius > 0):
            raise SceneError(f"Vortex.radius must be a positive length [m], got {self.radius!r}")
        if not isinstance(self.enabled, bool):
            raise SceneError(f"Vortex.enabled must be true or false, got {self.enabled!r}")
        if dim == 2:
            if self.axis is not None:
                raise SceneError("a 2D vortex turns in the x-y plane: leave Vortex.axis out")
            axis = None
        else:
            try:
                a = tuple(float(x) for x in (self.axis if self.axis is not None else (0, 0, 1)))
            except (TypeError, ValueError):
                raise SceneError(f"Vortex.axis must be 3 numbers, got {self.axis!r}") from None
            norm = math.sqrt(sum(x * x for x in a))
            if len(a) != 3 or not math.isfinite(norm) or norm == 0:
                raise SceneError(f"Vortex.axis must be 3 numbers, not all zero, got {self.axis!r}")
            axis = tuple(x / norm for x in a)
        return Vortex(centre, float(self.strength), float(self.radius), axis, self.enabled)
