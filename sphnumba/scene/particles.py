"""A scene given as explicit particles (for example read from another code's output).

``ParticleScene`` is a ``Scene`` whose ``build()`` returns the particle arrays it holds
instead of sampling blocks and tanks; everything else (material, kernel, h, gravity, the
speed of sound and the domain) works as for any scene.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from .periodic import check_periodic_scene
from .scene import BuiltScene, Scene, SceneError


def _array(name: str, value, shape: tuple[int, ...], positive: bool = False) -> np.ndarray:
    a = np.asarray(value, dtype=np.float64)
    if a.shape != shape:
        raise SceneError(f"ParticleScene.{name} must have shape {shape}, got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise SceneError(f"ParticleScene.{name} holds {int((~np.isfinite(a)).sum())} "
                         "non-finite values")
    if positive and a.size and a.min() <= 0:
        k = int(np.argmin(a))
        raise SceneError(f"ParticleScene.{name} must be > 0 everywhere; particle {k} has "
                         f"{a[k]!r}")
    return a


@dataclass(eq=False)
class ParticleScene(Scene):
    """A scene of explicit particles: positions (dim, n) [m], velocities (dim, n) [m/s],
    densities (n,) [kg/m^d] and masses (n,) [kg] of the fluid, positions (dim, n_wall) [m]
    and volumes (n_wall,) [m^d] of the wall particles.

    Defaults: fluid_vel zero, fluid_rho rho0, fluid_mass fluid_rho dx^d, no walls, wall_vol
    dx^d. ``dx`` is the spacing the particles were laid out with (it sets h = h_factor dx
    and the lattice normalisation). Blocks and tanks cannot be added. The default domain is
    the particles' bounding box padded by the kernel support, with room above (twice the
    box's height) for splashes; particles leaving it stop the run, so give ``domain`` for
    flows that spread sideways.
    """

    fluid_pos: np.ndarray | None = None
    fluid_vel: np.ndarray | None = None
    fluid_rho: np.ndarray | None = None
    fluid_mass: np.ndarray | None = None
    wall_pos: np.ndarray | None = None
    wall_vol: np.ndarray | None = None

    def __post_init__(self) -> None:
        super().__post_init__()
        dim = self.dim
        if self.fluid_pos is None:
            raise SceneError("ParticleScene needs fluid_pos, shape (dim, n) [m]")
        pos = np.asarray(self.fluid_pos, dtype=np.float64)
        if pos.ndim != 2 or pos.shape[0] != dim or pos.shape[1] == 0:
            raise SceneError(f"ParticleScene.fluid_pos must have shape ({dim}, n) with n > 0 "
                             f"for a {dim}D scene, got {pos.shape}")
        n = pos.shape[1]
        self.fluid_pos = _array("fluid_pos", pos, (dim, n))
        vel = np.zeros((dim, n)) if self.fluid_vel is None else self.fluid_vel
        self.fluid_vel = _array("fluid_vel", vel, (dim, n))
        rho = np.full(n, self.fluid.rho0) if self.fluid_rho is None else self.fluid_rho
        self.fluid_rho = _array("fluid_rho", rho, (n,), positive=True)
        mass = self.fluid_rho * self.dx**dim if self.fluid_mass is None else self.fluid_mass
        self.fluid_mass = _array("fluid_mass", mass, (n,), positive=True)
        wpos = np.zeros((dim, 0)) if self.wall_pos is None else np.asarray(self.wall_pos)
        if wpos.ndim != 2 or wpos.shape[0] != dim:
            raise SceneError(f"ParticleScene.wall_pos must have shape ({dim}, n_wall), got "
                             f"{wpos.shape}")
        nw = wpos.shape[1]
        self.wall_pos = _array("wall_pos", wpos, (dim, nw))
        vol = np.full(nw, self.dx**dim) if self.wall_vol is None else self.wall_vol
        self.wall_vol = _array("wall_vol", vol, (nw,), positive=True)

    def add_block(self, *args, **kw) -> Scene:
        """Not available: a ParticleScene holds explicit particles only."""
        raise SceneError("a ParticleScene holds explicit particles; fluid blocks cannot be "
                         "added (build a Scene for block geometry)")

    def add_tank(self, *args, **kw) -> Scene:
        """Not available: a ParticleScene holds explicit particles only."""
        raise SceneError("a ParticleScene holds explicit particles; tanks cannot be added "
                         "(pass their particles as wall_pos)")

    def add_obstacle(self, *args, **kw) -> Scene:
        """Not available: a ParticleScene holds explicit particles only."""
        raise SceneError("a ParticleScene holds explicit particles; obstacles cannot be "
                         "added (pass their particles as wall_pos)")

    def fall_height(self) -> float:
        """Vertical extent of the fluid [m]: lowest to highest particle plus one dx (the
        particles sit dx/2 inside the faces of the volume they fill)."""
        up = self.fluid_pos[self.dim - 1]
        return float(up.max() - up.min()) + self.dx

    def speed_of_sound(self) -> float:
        """c0 [m/s]: given, or 10 x the larger of sqrt(2 g H) and the fastest initial
        particle (see ``Scene.speed_of_sound``)."""
        if self.c0 is not None or self.max_speed is not None:
            return super().speed_of_sound()
        g = math.sqrt(sum(x * x for x in self.gravity))
        u = max(math.sqrt(2 * g * self.fall_height()),
                float(np.sqrt((self.fluid_vel**2).sum(axis=0)).max()))
        if u <= 0:
            raise SceneError("cannot derive the speed of sound: no gravity and no initial "
                             "velocity; set c0 or max_speed")
        return 10.0 * u

    def domain_box(self) -> tuple[np.ndarray, np.ndarray]:
        """The box particles must stay in [m] (see the class docstring)."""
        if self.domain is not None:
            return np.array(self.domain[0]), np.array(self.domain[1])
        allpos = np.concatenate([self.fluid_pos, self.wall_pos], axis=1)
        lo = allpos.min(axis=1) - self.support
        hi = allpos.max(axis=1) + self.support
        up = self.dim - 1
        hi[up] += 2.0 * (hi[up] - lo[up])
        return lo, hi

    def to_dict(self) -> dict:
        """Plain-data form of the scene's settings (the particle arrays are not included)."""
        base = {f.name: getattr(self, f.name) for f in dataclasses.fields(Scene)}
        return Scene(**base).to_dict()

    def build(self, compressible: bool = True) -> BuiltScene:
        """The held particles (host float64) and derived constants, checked to be runnable."""
        check_periodic_scene(self)
        c0 = self.speed_of_sound()
        lo, hi = self.domain_box()
        for what, p in (("fluid", self.fluid_pos), ("wall", self.wall_pos)):
            outside = ~np.all((p >= lo[:, None]) & (p < hi[:, None]), axis=0)
            if outside.any():
                k = int(np.argmax(outside))
                raise SceneError(
                    f"{int(outside.sum())} {what} particles lie outside the domain {tuple(lo)}.."
                    f"{tuple(hi)} (first at {tuple(p[:, k])}); enlarge ParticleScene.domain"
                )
        return BuiltScene(self, self.fluid_pos.copy(), self.fluid_rho.copy(),
                          self.fluid_mass.copy(), self.wall_pos.copy(), self.wall_vol.copy(),
                          c0, lo, hi, fluid_vel=self.fluid_vel.copy())
