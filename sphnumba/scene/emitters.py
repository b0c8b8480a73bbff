"""Emitters (inlets): a nozzle that adds fluid particles during a run.

An emitter is a nozzle centred at ``position`` [m] pointing along ``direction``, through
which fluid leaves at ``speed`` [m/s] with volume flow ``rate`` [m^d/s] through a nozzle of
``size`` [m] (the radius of a disc in 3D, the width of a slot in 2D), so that
rate = speed * area with area = pi size^2 (3D) or size (2D).

The fluid enters as layers of particles on the square lattice of spacing dx in the
nozzle's cross-section, one layer each time the previous one has moved dx along the jet,
so that the jet enters on the dx lattice at rest density (mass rho0 dx^d, density rho0).
A layer holds area / dx^(d-1) particles on average, rarely a whole number: every layer
holds the ``core`` (the complete rings of lattice points, by distance from the centre,
that fit the area) and a few points of the next ring (the ``band``), as many as keep the
emitted count the nearest integer to (layers so far) x area / dx^(d-1), taken in turn
around the ring. The emitted volume thus equals rate x time to within one particle per
emitter (plus the layer that enters at t = 0), and the jet's core is an exact lattice
(a stretched lattice, with the same particle volume but a spacing other than dx, sums
to a slightly different density, which a weakly compressible jet turns into a
spreading flow).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Emitter:
    """A nozzle adding fluid during the run (see the module docstring).

    position: nozzle centre [m]; direction: jet direction (any length, not zero);
    speed: exit speed [m/s]; rate: volume flow [m^d/s]; size: nozzle radius (3D) or
    width (2D) [m]. ``speed`` and ``size`` are canonical: ``rate`` = speed * area(size).
    Build it with ``Scene.add_emitter``, which validates it for the scene.
    """

    position: tuple[float, ...]
    direction: tuple[float, ...]
    speed: float
    rate: float
    size: float

    @property
    def unit_direction(self) -> np.ndarray:
        """The jet direction as a unit vector."""
        d = np.asarray(self.direction, dtype=np.float64)
        return d / np.linalg.norm(d)


def nozzle_area(dim: int, size: float) -> float:
    """Cross-section of a nozzle [m^(d-1)]: pi size^2 (3D disc of radius ``size``) or
    ``size`` (2D slot of width ``size``). The same expression as the scene-file loader's,
    so that a rate derived in either place is bitwise the same."""
    return math.pi * size * size if dim == 3 else size


def make_emitter(dim: int, dx: float, position, direction, speed=None, rate=None,
                 size=None) -> Emitter:
    """A validated Emitter for a ``dim``-D scene of spacing ``dx`` [m].

    Give two of speed [m/s], rate [m^d/s] and size [m]; the third is derived. All three
    are accepted if they agree (to 1e-9 relative), as the scene-file loader passes them.
    Raises SceneError naming the bad value.
    """
    from .scene import SceneError, _positive, _vec

    pos = _vec("Emitter.position", position, dim)
    dirn = _vec("Emitter.direction", direction, dim)
    if not any(dirn):
        raise SceneError("Emitter.direction must not be the zero vector (it gives the jet "
                         "direction)")
    unit = "m^3/s" if dim == 3 else "m^2/s"
    given = {k: _positive(f"Emitter.{k}", v) for k, v in
             (("speed", speed), ("rate", rate), ("size", size)) if v is not None}
    what = "radius" if dim == 3 else "width"
    if len(given) < 2:
        names = ", ".join(given) or "none"
        raise SceneError(f"an emitter needs two of speed [m/s], rate (volume flow [{unit}]) "
                         f"and size (nozzle {what} [m]); given: {names}")
    if "size" not in given:
        s = given["rate"] / given["speed"]
        size = math.sqrt(s / math.pi) if dim == 3 else s
    else:
        size = given["size"]
    if "speed" not in given:
        speed = given["rate"] / nozzle_area(dim, size)
    else:
        speed = given["speed"]
    flow = speed * nozzle_area(dim, size)
    if len(given) == 3 and not math.isclose(flow, given["rate"], rel_tol=1e-9):
        raise SceneError(f"Emitter speed {speed:g} m/s through a nozzle of {what} {size:g} m "
                         f"gives rate {flow:g} {unit}, not the rate {given['rate']:g} given; "
                         "give only two of speed, rate and size")
    if not all(math.isfinite(x) and x > 0 for x in (speed, size, flow)):
        raise SceneError(f"Emitter speed, rate and size must give finite positive values, "
                         f"got speed {speed!r} m/s, {what} {size!r} m, rate {flow!r} {unit}")
    e = Emitter(pos, dirn, speed, flow, size)
    nozzle_lattice(dim, dx, size)  # raises if the nozzle is too small for dx
    return e


def _rings(dim: int, dx: float, reach: float, shift: tuple[float, ...]) -> list[np.ndarray]:
    """Points (d-1, k) of the lattice dx (i + shift) in the nozzle plane within ``reach``
    [m] of the centre, grouped into rings of equal distance, nearest first."""
    k = int(math.ceil(reach / dx)) + 1
    i = np.arange(-k, k + 1)
    axes = np.meshgrid(*[(i + sh) * dx for sh in shift], indexing="ij")
    pts = np.stack([a.ravel() for a in axes])
    r = np.sqrt((pts**2).sum(axis=0))
    pts, r = pts[:, r <= reach], r[r <= reach]
    key = np.round(r / dx, 9)
    return [pts[:, key == v] for v in np.unique(key)]


def _spread_order(ring: np.ndarray) -> np.ndarray:
    """The ring's points reordered so that consecutive ones lie far apart around it
    (each next point the one farthest in angle from those already taken)."""
    if ring.shape[0] == 1:
        ang = np.where(ring[0] > 0, 0.0, math.pi)
    else:
        ang = np.arctan2(ring[1], ring[0])
    taken = [int(np.argmin(ang))]
    while len(taken) < ang.size:
        gap = np.abs(ang[:, None] - ang[taken][None, :])
        gap = np.minimum(gap, 2 * math.pi - gap).min(axis=1)
        gap[taken] = -1.0
        taken.append(int(np.argmax(gap)))
    return ring[:, taken]


@dataclass(frozen=True)
class NozzleLattice:
    """The lattice points of a nozzle's layers, in nozzle-plane coordinates (d-1, .) [m].

    core: in every layer; band: the next ring, in the order its points are taken;
    per_layer: area / dx^(d-1), the mean particle count of a layer.
    """

    core: np.ndarray
    band: np.ndarray
    per_layer: float

    def emitted(self, layers: int) -> int:
        """Particles in the first ``layers`` layers: the integer nearest to
        layers x per_layer."""
        return math.floor(layers * self.per_layer + 0.5)

    def count(self, k: int) -> int:
        """Particles in layer ``k`` (0 for the first)."""
        return self.emitted(k + 1) - self.emitted(k)

    def coords(self, k: int) -> np.ndarray:
        """Nozzle-plane coordinates (d-1, count(k)) [m] of layer ``k``: the core, then the
        next points of the band in turn."""
        c = self.core.shape[1]
        extra = self.count(k) - c
        if extra == 0:
            return self.core
        first = self.emitted(k) - c * k  # band points taken by the layers before
        pick = (first + np.arange(extra)) % self.band.shape[1]
        return np.concatenate([self.core, self.band[:, pick]], axis=1)

    @property
    def points(self) -> np.ndarray:
        """Every point any layer uses (core and band)."""
        return np.concatenate([self.core, self.band], axis=1)


def nozzle_lattice(dim: int, dx: float, size: float) -> NozzleLattice:
    """The layer lattice of a nozzle of ``size`` [m] at spacing ``dx`` [m] (see the module
    docstring). Of the lattice placements (a point at the centre, or the centre between
    points), the one whose complete rings cover most of the area is taken. Raises
    SceneError for a nozzle smaller than one particle's cross-section dx^(d-1)."""
    from .scene import SceneError

    per_layer = nozzle_area(dim, size) / dx ** (dim - 1)
    if per_layer < 1.0 - 1e-12:
        what = "radius" if dim == 3 else "width"
        least = dx / math.sqrt(math.pi) if dim == 3 else dx
        raise SceneError(f"an emitter nozzle of {what} {size:g} m is too small for dx = "
                         f"{dx:g} m: it would emit less than one particle per layer; give a "
                         f"{what} of at least {least:.3g} m or a smaller dx")
    shifts = [(0.0,), (0.5,)] if dim == 2 else [(0.0, 0.0), (0.5, 0.5), (0.5, 0.0)]
    best = None
    for shift in shifts:
        # reach: beyond the ring that completes the area (the area's radius plus dx)
        rings = _rings(dim, dx, size + 2 * dx, shift)
        count, k = 0, 0
        while count + rings[k].shape[1] <= per_layer * (1 + 1e-12):
            count += rings[k].shape[1]
            k += 1
        if best is None or count > best[0]:
            best = (count, rings[:k], rings[k])
    _, core, band = best
    return NozzleLattice(np.concatenate(core, axis=1), _spread_order(band), per_layer)


def plane_basis(unit: np.ndarray) -> np.ndarray:
    """Orthonormal vectors (dim, d-1) spanning the plane perpendicular to ``unit``."""
    if unit.size == 2:
        return np.array([[-unit[1]], [unit[0]]])
    helper = np.zeros(3)
    helper[int(np.argmin(np.abs(unit)))] = 1.0
    t1 = np.cross(unit, helper)
    t1 /= np.linalg.norm(t1)
    t2 = np.cross(unit, t1)
    return np.stack([t1, t2], axis=1)


def nozzle_points(emitter: Emitter, dim: int, dx: float) -> np.ndarray:
    """Positions (dim, k) [m] of every lattice point the nozzle's layers use."""
    lattice = nozzle_lattice(dim, dx, emitter.size)
    return np.asarray(emitter.position)[:, None] + plane_basis(
        emitter.unit_direction) @ lattice.points


def emitter_max_speed(emitter: Emitter, gravity, bottom: float | None, up: int) -> float:
    """Largest speed [m/s] the jet can reach: its exit speed, plus the free fall from the
    nozzle down to ``bottom`` [m] (the lowest tank or block face; None: no fall)."""
    g = math.sqrt(sum(x * x for x in gravity))
    drop = 0.0 if bottom is None else max(0.0, emitter.position[up] - bottom)
    return math.sqrt(emitter.speed**2 + 2.0 * g * drop)


def check_emitters(scene) -> None:
    """Each nozzle's layer must lie inside the domain and inside a tank's inner box or
    clear of its walls (the rule for fluid blocks); raises SceneError."""
    from .scene import SceneError

    lo, hi = scene.domain_box()
    for i, e in enumerate(scene.emitters):
        pts = nozzle_points(e, scene.dim, scene.dx)
        out = ~np.all((pts >= lo[:, None]) & (pts < hi[:, None]), axis=0)
        if out.any():
            raise SceneError(f"emitters[{i}] at {e.position}: its nozzle reaches outside the "
                             f"domain {lo.tolist()}..{hi.tolist()}; enlarge Scene.domain")
        eps = 1e-9 * scene.dx
        for j, t in enumerate(scene.tanks):
            layers = (t.layers or scene.default_layers()) * scene.dx
            tlo, thi = np.asarray(t.lo)[:, None], np.asarray(t.hi)[:, None]
            inside = np.all((pts >= tlo - eps) & (pts <= thi + eps), axis=0)
            clear = np.any((pts <= tlo - layers + eps) | (pts >= thi + layers - eps), axis=0)
            if not np.all(inside | clear):
                raise SceneError(f"emitters[{i}] at {e.position} overlaps the walls of tank "
                                 f"tanks[{j}] {t.lo}..{t.hi}; place the nozzle inside the "
                                 "tank's inner faces or clear of its walls")


def emitted_particles(scene, t_end: float) -> float:
    """Number of particles the scene's emitters add up to time ``t_end`` [s] (an upper
    bound: one extra layer each)."""
    total = 0.0
    for e in scene.emitters:
        per_layer = nozzle_area(scene.dim, e.size) / scene.dx ** (scene.dim - 1)
        total += math.ceil(per_layer) * (math.floor(e.speed * t_end / scene.dx) + 2)
    return total
