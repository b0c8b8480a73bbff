"""Periodic axes of a scene: their validation and what they ask of the geometry.

Along a periodic axis the scene's domain [lo, hi) is the period: a particle leaving
through hi re-enters at lo, and particles near one face interact with those near the
other (minimum image). Walls may exist along the other axes (a channel periodic in x
with a floor); along a periodic axis there can be no wall, so tanks must be open on
both of its sides.
"""

from __future__ import annotations

AXES = "xyz"
#: relative rounding within which a period counts as a whole number of dx
LATTICE_RTOL = 1e-6


def periodic_names(value, dim: int) -> tuple[str, ...]:
    """The periodic axes as names ("x", "y", "z"), in axis order; SceneError naming the
    problem for anything else (unknown or repeated axes, not a list of names)."""
    from .scene import SceneError

    if isinstance(value, str):
        value = (value,)
    try:
        names = tuple(value)
    except TypeError:
        raise SceneError(f"Scene.periodic must be a list of axis names from "
                         f"{', '.join(AXES[:dim])}, got {value!r:.100}") from None
    allowed = AXES[:dim]
    for a in names:
        if not isinstance(a, str) or a not in allowed:
            raise SceneError(f"Scene.periodic: unknown axis {a!r:.50} for a {dim}D scene; "
                             f"allowed: {', '.join(allowed)}")
    if len(set(names)) != len(names):
        raise SceneError(f"Scene.periodic names an axis twice: {list(names)}")
    return tuple(sorted(names, key=AXES.index))


def axis_numbers(names: tuple[str, ...]) -> tuple[int, ...]:
    """("x", "z") -> (0, 2)."""
    return tuple(AXES.index(a) for a in names)


def check_periodic_scene(scene) -> None:
    """Raise SceneError unless the scene's periodic axes can be honoured: a domain is
    given (its extent is the period), no tank has a wall across a periodic axis, and a
    fluid block filling a period does so with a whole number of lattice spacings (else
    the particles facing each other across the boundary would not stand dx apart)."""
    from .scene import SceneError

    if not scene.periodic:
        return
    if scene.domain is None:
        raise SceneError(f"Scene.periodic = {list(scene.periodic)} needs Scene.domain: its lo "
                         "and hi along each periodic axis are the period [m]")
    lo, hi = scene.domain
    for a in axis_numbers(scene.periodic):
        name, period = AXES[a], hi[a] - lo[a]
        for i, t in enumerate(getattr(scene, "tanks", ())):
            closed = [s for s in (f"{name}-", f"{name}+") if s not in t.open]
            if closed:
                raise SceneError(
                    f"tanks[{i}] has a wall on side(s) {', '.join(closed)}, across the periodic "
                    f"axis {name}; open them (open = [..., '{name}-', '{name}+']): a periodic "
                    "axis has no walls")
        for i, b in enumerate(getattr(scene, "blocks", ())):
            eps = 1e-9 * max(1.0, abs(period))
            if b.lo[a] > lo[a] + eps or b.hi[a] < hi[a] - eps:
                continue  # the block does not fill the period along this axis
            spacings = period / scene.dx
            if abs(spacings - round(spacings)) > LATTICE_RTOL * spacings:
                n = max(1, round(spacings))
                raise SceneError(
                    f"blocks[{i}] fills the period {period:.6g} m along the periodic axis "
                    f"{name}, but dx = {scene.dx:.6g} m does not divide it ({spacings:.4f} "
                    f"spacings): the particles facing each other across the boundary would "
                    f"not stand dx apart; use dx = period / N, e.g. {period / n:.6g} m "
                    f"(N = {n})")
