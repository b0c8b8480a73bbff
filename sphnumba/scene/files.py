"""Scene files: a Scene and its run settings as TOML or JSON, every field validated.

The file extension picks the format (``.toml`` or ``.json``). Top level (SI units, the
last axis up)::

    format = "sphnumba-scene-1"        # optional marker
    name = "dam-break-2d"
    dim = 2                            # required: 2 or 3
    dx = 0.01                          # required: particle spacing [m]
    h_factor = 1.3                     # h = h_factor dx, 1.0 .. 2.0
    kernel = "cubic_spline"            # or "wendland_c2"
    gravity = [0.0, -9.81]             # [m/s^2], dim components
    c0 = 40.0                          # optional speed of sound [m/s]
    max_speed = 4.0                    # optional expected top speed [m/s]
    domain = { lo = [..], hi = [..] }  # optional box particles stay in [m]
    periodic = ["x"]                   # optional axes along which the domain is a period
    outflow = false                    # true: particles leaving the domain are removed
    [fluid]      rho0 [kg/m^3], nu [m^2/s], alpha, wall_alpha, wall_nu [m^2/s] (optional)
    [[blocks]]   lo, hi [m], hydrostatic (bool)            fluid boxes
    [[tanks]]    lo, hi [m], open (sides), layers (1..10)  box tanks of wall particles
    [[obstacles]] lo, hi [m], layers (1..10)               solid boxes of wall particles
    [[solids]]   mesh (path relative to this file), translate [m], scale, rotate [deg],
                 layers (1..10; default: a closed mesh filled like a tank wall, an open
                 one a single layer)
    [vortex]     centre [m], axis (3D only), strength [1/s], radius [m], enabled
    [[emitters]] position [m], direction, two of speed [m/s] / rate [m^d/s] /
                 nozzle size (radius [m] in 3D, width [m] in 2D)
    [run]        t_end [s] (required), solver, backend, neighbours, dtype, dt, cfl,
                 force_cfl, max_dt, density, skin, rebuild_every, reorder_every,
                 clamp_negative_pressure, lattice_normalise, shifting, compensated
    [run.output] path (relative to this file), format ("hdf5"), every [s]
    [run.solver_options]  keyword options of the solver's constructor

Unknown keys are errors (with the closest valid key suggested); a JSON null counts as
an absent key. Beyond the rules of each field, lengths, speeds, densities and gravity
are bounded (``MAX_COORDINATE`` etc. below) so that derived constants cannot overflow.
Every error is a
``SceneFileError`` (a ``SceneError``) whose message names the file, the field's dotted
path (``tanks[1].hi``), its value and what is allowed. Sizes are bounded before anything
is built (``Limits``): the file's size, array lengths, string lengths, the particle count
implied by dx and the geometry, and the neighbour grid's cell count.

Solids, a vortex and emitters map onto ``Scene.add_solid(mesh, translate=, scale=,
rotate=, name=)``, ``Scene.set_vortex(centre=, axis=, strength=, radius=, enabled=)`` and
``Scene.add_emitter(position=, direction=, speed=, rate=, size=)`` (emitters first: the
particle count they add by t_end and the speed of their jets enter the size checks);
where this version's Scene lacks the method, a valid table raises
``SceneFeatureUnsupported``.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..backends import BACKENDS
from ..neighbours.grid import STRATEGIES, periodic_cell
from ..physics.kernels import KERNELS
from ..simulation import DENSITY
from ..solvers import SOLVERS
from .file_checks import (
    DEFAULT_LIMITS,
    MISSING,
    Limits,
    SceneFeatureUnsupported,
    SceneFileError,
    Table,
    boolean,
    choice,
    integer,
    real,
    string,
    vector,
)
from .periodic import check_periodic_scene
from .run_settings import RunSettings
from .scene import SIDE_ALIASES, SIDES, Scene, SceneError, _check_overlap
from .toml_write import dumps_toml

__all__ = [
    "FORMAT", "Limits", "DEFAULT_LIMITS", "RunSettings", "SceneFile", "SceneFileError",
    "SceneFeatureUnsupported", "load_scene_file", "loads_scene", "save_scene_file",
    "dumps_scene", "scene_file_data", "parse_text", "is_scene_file", "scene_format",
    "estimate_particles", "check_scene_size",
]

FORMAT = "sphnumba-scene-1"
SUFFIXES = {".toml": "toml", ".json": "json"}

# Physical sanity bounds: beyond them a run is meaningless and derived constants overflow.
MAX_COORDINATE = 1e6  # |x| of any point [m]
MAX_SPEED = 299_792_458.0  # c0, max_speed, emitter speed [m/s]
MAX_DENSITY = 1e6  # rho0 [kg/m^3]
MAX_GRAVITY = 1e6  # |g| per component [m/s^2]
MAX_VISCOSITY = 1e6  # nu [m^2/s]


_RUN_KEYS = [f.name for f in dataclasses.fields(RunSettings)
             if not f.name.startswith("output")] + ["output"]
_OUTPUT_KEYS = ("path", "format", "every")


def _run_settings(t: Table) -> RunSettings:
    need = "the file needs a [run] table with at least t_end (simulated time [s])"
    run = Table(t.get("run", required=need), "run", _RUN_KEYS, "a table ([run])")
    kw = {k: run.get(k) for k in _RUN_KEYS if k != "output" and run.get(k) is not None}
    if "t_end" not in kw:
        run.get("t_end", required="the simulated time [s] to run to, a number > 0")
    out = run.table("output", _OUTPUT_KEYS)
    if out is not None:
        for k in _OUTPUT_KEYS:
            if out.get(k) is not None:
                kw["output" if k == "path" else f"output_{k}"] = out.get(k)
    return RunSettings(**kw)


# -- the scene ------------------------------------------------------------------------
_TOP_KEYS = ("format", "name", "dim", "dx", "h_factor", "kernel", "gravity", "c0",
             "max_speed", "domain", "periodic", "outflow", "fluid", "blocks", "tanks", "obstacles",
             "solids", "vortex",
             "emitters", "run")
_SCENE_DEFAULTS = {f.name: f.default for f in dataclasses.fields(Scene)}
_FLUID_KEYS = ("rho0", "nu", "alpha", "wall_alpha", "wall_nu")
_BLOCK_KEYS = ("lo", "hi", "hydrostatic")
_TANK_KEYS = ("lo", "hi", "open", "layers")
_OBSTACLE_KEYS = ("lo", "hi", "layers")
_SOLID_KEYS = ("mesh", "translate", "scale", "rotate", "name", "layers")
_VORTEX_KEYS = ("centre", "axis", "strength", "radius", "enabled")
_EMITTER_KEYS = ("position", "direction", "speed", "rate", "radius", "width")


def _box(t: Table, dim: int, dx: float | None = None) -> tuple[tuple, tuple]:
    why = f" (one per axis of the {dim}D scene) [m]"
    lo = vector(t.at("lo"), t.get("lo", required=f"the low corner, {dim} numbers [m]"), dim,
                why, bound=MAX_COORDINATE)
    hi = vector(t.at("hi"), t.get("hi", required=f"the high corner, {dim} numbers [m]"), dim,
                why, bound=MAX_COORDINATE)
    for a in range(dim):
        if hi[a] <= lo[a]:
            raise SceneFileError(t.at("hi"), t.get("hi"), f"must exceed lo = {list(lo)} on every "
                                 f"axis (axis {'xyz'[a]}: {hi[a]:g} <= {lo[a]:g})")
        if dx is not None and hi[a] - lo[a] < dx:
            raise SceneFileError(t.at("hi"), t.get("hi"), f"the box is thinner than dx = {dx:g} "
                                 f"along {'xyz'[a]} (hi - lo = {hi[a] - lo[a]:g}); make it at "
                                 "least dx thick")
    return lo, hi


def _sides(t: Table, dim: int) -> tuple[str, ...]:
    v = t.get("open", ["top"])
    allowed = list(SIDES[dim]) + [a for a in SIDE_ALIASES if dim == 3 or a not in
                                  ("front", "back")]
    if not isinstance(v, list):
        raise SceneFileError(t.at("open"), v, f"must be a list of sides from {', '.join(allowed)}"
                                              " (an empty list closes every side)")
    return tuple(choice(f"{t.at('open')}[{i}]", s, allowed) for i, s in enumerate(v))


def _periodic(t: Table, dim: int, has_domain: bool) -> tuple[str, ...]:
    v = t.get("periodic")
    axes = "xyz"[:dim]
    if not isinstance(v, list):
        raise SceneFileError("periodic", v, f"must be a list of axis names from "
                             f"{', '.join(axes)} (e.g. [\"x\"])")
    names = tuple(choice(f"periodic[{i}]", a, axes) for i, a in enumerate(v))
    if len(set(names)) != len(names):
        raise SceneFileError("periodic", v, "names an axis twice")
    if names and not has_domain:
        raise SceneFileError("periodic", v, "needs a domain = { lo = [...], hi = [...] }: its "
                             "lo and hi along each periodic axis are the period [m]")
    return names


def _fluid(t: Table) -> dict:
    f = t.table("fluid", _FLUID_KEYS)
    if f is None:
        return {}
    out = {}
    if f.get("rho0") is not None:
        out["rho0"] = real(f.at("rho0"), f.get("rho0"), 0.0, MAX_DENSITY, lo_open=True,
                           unit="kg/m^3")
    if f.get("nu") is not None:
        out["nu"] = real(f.at("nu"), f.get("nu"), 0.0, MAX_VISCOSITY, unit="m^2/s")
    if f.get("alpha") is not None:
        out["alpha"] = real(f.at("alpha"), f.get("alpha"), 0.0, 1.0)
    if f.get("wall_alpha") is not None:
        out["wall_alpha"] = real(f.at("wall_alpha"), f.get("wall_alpha"), 0.0, 1.0)
    if f.get("wall_nu") is not None:
        out["wall_nu"] = real(f.at("wall_nu"), f.get("wall_nu"), 0.0, MAX_VISCOSITY,
                              unit="m^2/s")
    return out


def _solids(t: Table, dim: int, base: Path, limits: Limits) -> list[dict]:
    out = []
    for s in t.tables("solids", _SOLID_KEYS, limits):
        mesh = string(s.at("mesh"), s.get("mesh", required="a mesh file path relative to the "
                                                              "scene file"), limits)
        where = Path(os.path.normpath(base / mesh))
        if not where.is_file():
            raise SceneFileError(s.at("mesh"), mesh, f"no such mesh file {where}")
        out.append(dict(
            mesh=str(where), mesh_as_given=mesh,
            translate=vector(s.at("translate"), s.get("translate", [0.0] * dim), dim,
                             " [m]", bound=MAX_COORDINATE),
            scale=real(s.at("scale"), s.get("scale", 1.0), 0.0, MAX_COORDINATE, lo_open=True),
            rotate=vector(s.at("rotate"), s.get("rotate", [0.0, 0.0, 0.0]), 3,
                          " (degrees about x, y, z)", bound=360.0),
            name=string(s.at("name"), s.get("name", Path(mesh).stem or "solid"), limits),
            layers=None if s.get("layers") is None else
            integer(s.at("layers"), s.get("layers"), 1, 10),
        ))
    return out


def _vortex(t: Table, dim: int) -> dict | None:
    v = t.table("vortex", _VORTEX_KEYS)
    if v is None:
        return None
    out = dict(centre=vector(v.at("centre"), v.get("centre", required=f"the vortex centre, "
                                                   f"{dim} numbers [m]"), dim, " [m]",
                             bound=MAX_COORDINATE))
    if dim == 3:
        out["axis"] = vector(v.at("axis"), v.get("axis", required="the rotation axis, "
                                                 "3 numbers"), 3, nonzero=True)
    elif v.get("axis") is not None:
        raise SceneFileError(v.at("axis"), v.get("axis"), "a 2D vortex turns in the x-y plane; "
                                                         "leave axis out")
    out["strength"] = real(v.at("strength"), v.get("strength", required="the angular "
                           "velocity at the centre [1/s]; its sign sets the sense (right hand "
                           "about axis)"), -1e6, 1e6, unit="1/s")
    out["radius"] = real(v.at("radius"), v.get("radius", required="the vortex radius [m]"),
                         0.0, MAX_COORDINATE, lo_open=True, unit="m")
    out["enabled"] = boolean(v.at("enabled"), v.get("enabled", True))
    return out


def _emitters(t: Table, dim: int, limits: Limits) -> list[dict]:
    size_key, other = ("radius", "width") if dim == 3 else ("width", "radius")
    out = []
    for e in t.tables("emitters", _EMITTER_KEYS, limits):
        if e.get(other) is not None:
            raise SceneFileError(e.at(other), e.get(other), f"a {dim}D emitter's nozzle is "
                                 f"given by {size_key} [m]" + (" (a circle)" if dim == 3
                                                               else " (a slot)"))
        d = dict(
            position=vector(e.at("position"), e.get("position", required=f"the nozzle centre, "
                            f"{dim} numbers [m]"), dim, " [m]", bound=MAX_COORDINATE),
            direction=vector(e.at("direction"), e.get("direction", required=f"the jet "
                             f"direction, {dim} numbers"), dim, nonzero=True),
        )
        given = {}
        if e.get("speed") is not None:
            given["speed"] = real(e.at("speed"), e.get("speed"), 0.0, MAX_SPEED, lo_open=True,
                                  unit="m/s")
        if e.get("rate") is not None:
            given["rate"] = real(e.at("rate"), e.get("rate"), 0.0, lo_open=True,
                                 unit=f"m^{dim}/s")
        if e.get(size_key) is not None:
            given["size"] = real(e.at(size_key), e.get(size_key), 0.0, MAX_COORDINATE,
                                 lo_open=True, unit="m")
        if len(given) != 2:
            names = ", ".join(sorted(k if k != "size" else size_key for k in given)) or "none"
            raise SceneFileError(e.path, e.d, f"give exactly two of speed [m/s], rate "
                                 f"(volume flow [m^{dim}/s]) and {size_key} [m]; given: {names}")
        area = (lambda s: math.pi * s * s) if dim == 3 else (lambda s: s)
        if "size" not in given:
            given["size"] = (given["rate"] / given["speed"] / math.pi) ** 0.5 if dim == 3 \
                else given["rate"] / given["speed"]
        elif "rate" not in given:
            given["rate"] = given["speed"] * area(given["size"])
        else:
            given["speed"] = given["rate"] / area(given["size"])
        d.update(speed=given["speed"], rate=given["rate"], size=given["size"])
        if not all(math.isfinite(x) and x > 0 for x in (d["speed"], d["rate"], d["size"])) \
                or d["speed"] > MAX_SPEED:
            raise SceneFileError(e.path, e.d, f"speed, rate and {size_key} must give a finite "
                                 f"exit speed within (0, {MAX_SPEED:g}] m/s")
        out.append(d)
    return out


@dataclass
class SceneFile:
    """A loaded scene file: the Scene, its run settings, and where it came from.

    solids, vortex, emitters: the validated tables (absolute mesh paths), as handed to
    the Scene.
    """

    scene: Scene
    run: RunSettings
    path: Path | None = None
    solids: list[dict] = field(default_factory=list)
    vortex: dict | None = None
    emitters: list[dict] = field(default_factory=list)

    def output_path(self) -> Path:
        """Output file: run.output (relative to the scene file's folder), or the scene
        file's name with the output format's suffix next to it."""
        base = self.path.parent if self.path is not None else Path(".")
        if self.run.output is not None:
            return base / self.run.output
        stem = self.path.stem if self.path is not None else self.scene.name
        suffix = {"hdf5": ".h5", "vtk": ".pvd", "pysph": "_output"}[self.run.output_format]
        return base / f"{stem}{suffix}"


def _scene_from_data(data, base: Path, limits: Limits) -> SceneFile:
    t = Table(data, "", _TOP_KEYS, "a table (a JSON object) at the top level")
    fmt = t.get("format")
    if fmt is not None and fmt != FORMAT:
        raise SceneFileError("format", fmt, f"must be {FORMAT!r} (the only format this "
                                            "version reads)")
    dim = t.get("dim", required="the dimension, 2 or 3")
    if not isinstance(dim, int) or isinstance(dim, bool) or dim not in (2, 3):
        raise SceneFileError("dim", dim, "must be the integer 2 or 3")
    dx = real("dx", t.get("dx", required="the particle spacing [m], a number > 0"), 0.0,
              MAX_COORDINATE, lo_open=True, unit="m")
    d: dict[str, Any] = dict(dim=dim, dx=dx)
    d["name"] = string("name", t.get("name", _SCENE_DEFAULTS["name"]), limits)
    d["h_factor"] = real("h_factor", t.get("h_factor", _SCENE_DEFAULTS["h_factor"]), 1.0, 2.0)
    d["kernel"] = choice("kernel", t.get("kernel", _SCENE_DEFAULTS["kernel"]), KERNELS)
    if t.get("gravity") is not None:
        d["gravity"] = vector("gravity", t.get("gravity"), dim, " [m/s^2]", bound=MAX_GRAVITY)
    for k in ("c0", "max_speed"):
        if t.get(k) is not None:
            d[k] = real(k, t.get(k), 0.0, MAX_SPEED, lo_open=True, unit="m/s")
    dom = t.table("domain", ("lo", "hi"))
    if dom is not None:
        d["domain"] = _box(dom, dim)
    if t.get("periodic") is not None:
        d["periodic"] = _periodic(t, dim, dom is not None)
    if t.get("outflow") is not None:
        d["outflow"] = boolean("outflow", t.get("outflow"))
    d["fluid"] = _fluid(t)
    d["blocks"] = [dict(zip(("lo", "hi"), _box(b, dim, dx), strict=True),
                        hydrostatic=boolean(b.at("hydrostatic"), b.get("hydrostatic", True)))
                   for b in t.tables("blocks", _BLOCK_KEYS, limits)]
    d["tanks"] = [dict(zip(("lo", "hi"), _box(k, dim), strict=True), open=_sides(k, dim),
                       layers=None if k.get("layers") is None else
                       integer(k.at("layers"), k.get("layers"), 1, 10))
                  for k in t.tables("tanks", _TANK_KEYS, limits)]
    obstacles = [dict(zip(("lo", "hi"), _box(o, dim, dx), strict=True),
                      layers=None if o.get("layers") is None else
                      integer(o.at("layers"), o.get("layers"), 1, 10))
                 for o in t.tables("obstacles", _OBSTACLE_KEYS, limits)]
    if obstacles:  # only then, so that a Scene without obstacles reads the data as before
        d["obstacles"] = obstacles
    solids = _solids(t, dim, base, limits)
    vortex = _vortex(t, dim)
    emitters = _emitters(t, dim, limits)
    if not d["blocks"] and not emitters:
        raise SceneFileError("blocks", MISSING, "the scene has no fluid: add a [[blocks]] "
                                                "table with lo and hi [m]")
    run = _run_settings(t)
    scene = Scene.from_dict(d)
    _add_emitters(scene, emitters)
    check_scene_size(scene, run, limits)  # before solids are sampled
    _attach(scene, solids, vortex)
    return SceneFile(scene, run, None, solids, vortex, emitters)


def _add_emitters(scene: Scene, emitters: list[dict]) -> None:
    """Hand the emitter tables to the Scene (``Scene.add_emitter``)."""
    for i, e in enumerate(emitters):
        try:
            scene.add_emitter(**e)
        except SceneError as err:
            raise SceneFileError(f"emitters[{i}]", e, str(err)) from None


def _attach(scene: Scene, solids: list[dict], vortex: dict | None) -> None:
    """Hand the solid and vortex tables to the Scene, or say this version cannot hold
    them."""
    wants = [("solids", solids, "add_solid", "solids need sphnumba with mesh support"),
             ("vortex", vortex, "set_vortex", "a vortex needs sphnumba with vortex forcing")]
    for key, value, method, need in wants:
        if value and not hasattr(scene, method):
            raise SceneFeatureUnsupported(key, value, f"{need} (Scene.{method}); this version "
                                          f"cannot build it: remove the {key} table(s)")
    for i, s in enumerate(solids):
        try:
            scene.add_solid(s["mesh"], translate=s["translate"], scale=s["scale"],
                            rotate=s["rotate"], name=s["name"], layers=s.get("layers"))
        except SceneError as e:
            raise SceneFileError(f"solids[{i}]", s, str(e)) from None
        except Exception as e:  # noqa: BLE001 - mesh readers raise their own error types
            raise SceneFileError(f"solids[{i}].mesh", s["mesh_as_given"], f"{s['mesh']} cannot "
                                 f"be read as a mesh ({type(e).__name__}: {str(e)[:200]})") \
                from None
    if vortex:
        scene.set_vortex(**vortex)


def estimate_particles(scene: Scene, t_end: float = 0.0) -> tuple[float, float]:
    """Upper bounds on the fluid and wall particle counts of ``scene`` (floats, possibly
    inf), computed from the geometry without sampling anything; with emitters, the
    fluid count includes what they emit up to ``t_end`` [s]."""
    dx, dim = scene.dx, scene.dim

    def cells(lo, hi) -> list[float]:
        out = []
        for a in range(dim):
            n = (hi[a] - lo[a]) / dx
            out.append(float(math.floor(n + 1e-9)) if math.isfinite(n) else math.inf)
        return out

    fluid = 0.0
    for b in scene.blocks:
        fluid += math.prod(cells(b.lo, b.hi))
    if getattr(scene, "emitters", None):
        from .emitters import emitted_particles

        fluid += emitted_particles(scene, t_end)
    walls = 0.0
    for t in scene.tanks:
        n = cells(t.lo, t.hi)
        lay = t.layers or scene.default_layers()
        walls += math.prod(x + 2 * lay for x in n) - (0.0 if math.inf in n else math.prod(n))
    for o in getattr(scene, "obstacles", None) or []:
        walls += math.prod(max(1.0, round((h - l) / dx)) for l, h in zip(o.lo, o.hi,
                                                                          strict=True))
    for sol in getattr(scene, "solids", None) or []:
        # a filled solid's rows behind the surface hold no more than its surface samples
        # each (one lattice point per dx^(d-1) against the bound's denser packing)
        rows = getattr(sol, "layers", None) or scene.default_layers()
        walls += rows * _solid_bound(sol, dim, dx)
    return fluid, walls


def _solid_bound(sol, dim: int, dx: float) -> float:
    """Upper bound on a solid's samples: they stand >= 0.5 dx apart, so a surface of area
    A holds at most A / (sqrt(3)/2 (0.5 dx)^2) of them (hexagonal packing of discs of
    radius dx/4) plus one row along its edges; 2D: length / (0.5 dx) + 1 per segment.
    Reads the mesh (its size only; nothing is sampled)."""
    from .mesh import read_mesh

    try:
        mesh = read_mesh(sol.mesh, dim)
    except Exception:
        return 0.0  # add_solid has read it already; a failure here is reported there
    scale = np.broadcast_to(np.asarray(sol.scale if len(np.atleast_1d(sol.scale)) else 1.0,
                                       dtype=float), (3,))[:dim]
    v = np.asarray(mesh.points, dtype=float)[:, :dim] * scale
    c = np.asarray(mesh.cells)
    if dim == 2:
        length = float(np.linalg.norm(v[c[:, 1]] - v[c[:, 0]], axis=1).sum())
        return length / (0.5 * dx) + len(c)
    e1, e2 = v[c[:, 1]] - v[c[:, 0]], v[c[:, 2]] - v[c[:, 0]]
    area = 0.5 * float(np.linalg.norm(np.cross(e1, e2), axis=1).sum())
    edges = float(sum(np.linalg.norm(v[c[:, (k + 1) % 3]] - v[c[:, k]], axis=1).sum()
                      for k in range(3)))
    return area / (math.sqrt(3) / 2 * (0.5 * dx) ** 2) + edges / (0.5 * dx) + 3 * len(c)


def check_scene_size(scene: Scene, run: RunSettings, limits: Limits = DEFAULT_LIMITS) -> None:
    """Raise SceneFileError if ``scene`` implies more particles or grid cells than
    ``limits`` allow, its blocks overlap tank walls, or its speed of sound is out of range;
    nothing is sampled or allocated."""
    fluid, walls = estimate_particles(scene, run.t_end)
    total = fluid + walls
    if not math.isfinite(total) or total > limits.max_particles:
        raise SceneFileError("dx", scene.dx, f"the scene would hold about {total:.3g} particles "
                             f"({fluid:.3g} fluid, {walls:.3g} wall), over the limit of "
                             f"{limits.max_particles}; increase dx, shrink the blocks and tanks"
                             + (", emit less (rate, t_end)" if getattr(scene, "emitters", None)
                                else "")
                             + ", or raise the limit (--max-particles, Limits.max_particles)")
    _check_overlap(scene)
    try:
        c0 = scene.speed_of_sound()
    except SceneError:
        raise SceneFileError("c0", MISSING, "the speed of sound cannot be derived (no gravity "
                             "or no fall height): set c0 or max_speed [m/s]") from None
    if not math.isfinite(c0) or c0 > MAX_SPEED:
        raise SceneFileError("c0", MISSING, f"the derived speed of sound {c0:g} m/s is out of "
                             "range; set c0 or max_speed [m/s]")
    lo, hi = scene.domain_box()
    cell = scene.support + run.skin
    if scene.periodic:
        check_periodic_scene(scene)
        try:
            periodic_cell({a: float(hi[a] - lo[a]) for a in scene.periodic_axes}, cell)
        except ValueError as e:
            raise SceneFileError("periodic", list(scene.periodic), str(e)) from None
    ncell = math.prod(max(1.0, float(h - l) / cell) for l, h in zip(lo, hi, strict=True))
    if not math.isfinite(ncell) or ncell > limits.max_cells:
        field_ = "domain" if scene.domain is not None else "dx"
        raise SceneFileError(field_, scene.domain if scene.domain is not None else scene.dx,
                             f"the neighbour grid over the domain {lo.tolist()}..{hi.tolist()} "
                             f"would need about {ncell:.3g} cells, over the limit of "
                             f"{limits.max_cells}; shrink the domain or increase dx")


# -- reading --------------------------------------------------------------------------
def _no_duplicates(pairs):
    out = {}
    for k, v in pairs:
        if k in out:
            raise SceneFileError(str(k)[:200], v, "is given twice in the same JSON object")
        out[k] = v
    return out


def parse_text(raw: str | bytes, fmt: str, limits: Limits = DEFAULT_LIMITS) -> dict:
    """Parse TOML or JSON text into plain data (no validation of the content)."""
    if fmt not in SUFFIXES.values():
        raise SceneFileError(None, MISSING, f"unknown scene file format {fmt!r}; use toml or json")
    if len(raw) > limits.max_file_bytes:
        raise SceneFileError(None, MISSING, f"the file is {len(raw)} bytes; scene files are "
                             f"limited to {limits.max_file_bytes} (Limits.max_file_bytes)")
    if isinstance(raw, bytes):
        try:
            raw = raw.decode("utf-8")
        except UnicodeDecodeError as e:
            raise SceneFileError(None, MISSING, f"not UTF-8 text ({e})") from None
    try:
        if fmt == "toml":
            return tomllib.loads(raw)
        return json.loads(raw, object_pairs_hook=_no_duplicates)
    except SceneFileError:
        raise
    except RecursionError:
        raise SceneFileError(None, MISSING, f"not valid {fmt.upper()}: nested too deeply") \
            from None
    except ValueError as e:  # TOMLDecodeError, JSONDecodeError, over-long integer literals
        raise SceneFileError(None, MISSING, f"not valid {fmt.upper()}: {str(e)[:300]}") from None


def _override(data, overrides: dict[str, Any]) -> None:
    """Set dotted keys (``"run.solver"``) in the parsed data, making tables as needed."""
    for key, value in overrides.items():
        *tables, last = key.split(".")
        d = data
        for k in tables:
            if not isinstance(d, dict):
                break
            d = d.setdefault(k, {})
        if isinstance(d, dict):
            d[last] = value


def loads_scene(raw: str | bytes, fmt: str = "toml", base_dir: str | os.PathLike = ".",
                limits: Limits = DEFAULT_LIMITS, source: str | None = None,
                overrides: dict[str, Any] | None = None) -> SceneFile:
    """Scene and run settings from TOML or JSON text; paths in it are relative to
    ``base_dir``. ``overrides`` maps dotted keys (``"dx"``, ``"run.backend"``) to values
    that replace the file's before validation. Raises SceneFileError (its message naming
    ``source``) on any problem."""
    try:
        data = parse_text(raw, fmt, limits)
        if overrides and isinstance(data, dict):
            _override(data, overrides)
        return _scene_from_data(data, Path(base_dir), limits)
    except SceneFileError as e:
        last = (e.field or "").rsplit(".", 1)[-1]
        if fmt == "toml" and e.problem.startswith("unknown key") and "." in (e.field or "") \
                and last in _TOP_KEYS:
            e = SceneFileError(e.field, e.value, e.problem + f"; in TOML, top-level keys such "
                               f"as {last} go before the first [table] header")
        raise e.in_file(source) if source else e from None
    except SceneError as e:  # a check of Scene itself (e.g. blocks overlapping tank walls)
        raise SceneFileError(None, MISSING, str(e), source) from None


def scene_format(path: str | os.PathLike) -> str | None:
    """"toml" or "json" from the file's extension, or None for anything else."""
    return SUFFIXES.get(Path(path).suffix.lower())


def is_scene_file(arg: str | os.PathLike) -> bool:
    """Whether a command-line argument names a scene file (ends in .toml or .json)."""
    return scene_format(arg) is not None


def load_scene_file(path: str | os.PathLike, limits: Limits = DEFAULT_LIMITS,
                    overrides: dict[str, Any] | None = None) -> SceneFile:
    """Read and validate a scene file (``.toml`` or ``.json``); nothing is built or written.

    overrides: dotted keys replacing the file's values before validation (as
    ``loads_scene``); the command line's options use it.

    Raises SceneFileError (a SceneError) naming the file, the field, its value and what
    is allowed; SceneFeatureUnsupported for valid solids/vortex/emitters this version's
    Scene cannot hold.
    """
    path = Path(path)
    fmt = scene_format(path)
    if fmt is None:
        raise SceneFileError(None, MISSING, f"{path}: a scene file must end in .toml or .json")
    try:
        size = path.stat().st_size
        if size > limits.max_file_bytes:
            raise SceneFileError(None, MISSING, f"the file is {size} bytes; scene files are "
                                 f"limited to {limits.max_file_bytes} (Limits.max_file_bytes)",
                                 str(path))
        raw = path.read_bytes()
    except OSError as e:
        raise SceneFileError(None, MISSING, f"cannot read {path}: {e.strerror or e}") from None
    sf = loads_scene(raw, fmt, path.parent, limits, str(path), overrides)
    sf.path = path
    return sf


# -- writing --------------------------------------------------------------------------
COMMENTS = {
    "dim": "2 or 3 (the last axis points up)",
    "dx": "particle spacing [m]",
    "h_factor": "smoothing length h = h_factor dx, 1.0 .. 2.0",
    "kernel": ", ".join(KERNELS),
    "gravity": "[m/s^2]",
    "c0": "speed of sound [m/s]",
    "max_speed": "expected largest flow speed [m/s]",
    "domain.lo": "box particles must stay in [m]",
    "periodic": "axes along which the domain is a period",
    "outflow": "remove particles that leave the domain (else an error)",
    "fluid.rho0": "rest density [kg/m^3]",
    "fluid.nu": "kinematic viscosity [m^2/s], 0 = off",
    "fluid.alpha": "artificial viscosity, 0 .. 1",
    "fluid.wall_alpha": "artificial viscosity at walls, 0 = free slip",
    "fluid.wall_nu": "kinematic viscosity at walls (no slip) [m^2/s], 0 = off",
    "blocks.lo": "fluid box corners [m]",
    "blocks.hydrostatic": "start from the hydrostatic state",
    "tanks.lo": "inner faces of the tank [m]",
    "tanks.open": "sides without a wall: " + ", ".join(SIDES[3]) + ", top, bottom, ...",
    "tanks.layers": "wall thickness in particles, 1 .. 10",
    "obstacles.lo": "faces of a solid box [m]",
    "solids.mesh": "path relative to this file",
    "solids.rotate": "degrees about x, y, z",
    "solids.layers": "rows of boundary particles, 1 .. 10 (closed meshes only above 1)",
    "vortex.strength": "angular velocity [1/s]",
    "vortex.radius": "[m]",
    "emitters.speed": "exit speed [m/s]",
    "emitters.rate": "volume flow [m^d/s]",
    "run.t_end": "simulated time [s]",
    "run.solver": ", ".join(SOLVERS),
    "run.backend": ", ".join(BACKENDS),
    "run.neighbours": ", ".join(STRATEGIES),
    "run.dtype": "float32 | float64 (default: float64 on cpu, float32 on cuda)",
    "run.dt": "fixed time step [s] (default: adaptive)",
    "run.cfl": "acoustic CFL number, (0, 1]",
    "run.max_dt": "largest time step [s]",
    "run.density": ", ".join(DENSITY),
    "run.skin": "neighbour-list skin [m]",
    "run.shifting": "particle shifting coefficient (0 = off; no free surface)",
    "run.compensated": "compensated (Kahan) position update (default: off)",
    "run.output.path": "relative to this file",
    "run.output.every": "simulated seconds between frames",
}

HEADER = f"""sphnumba scene file (format {FORMAT}); SI units, the last axis points up.
Run it with: sphnumba run THIS_FILE.toml   (options given there override [run])
Optional keys not shown: c0, max_speed, domain = {{ lo = [...], hi = [...] }}, periodic, outflow,
fluid.wall_alpha, fluid.wall_nu, tanks.layers, run.dt, run.dtype, [run.solver_options],
[[obstacles]], [[solids]], [vortex], [[emitters]] (see sphnumba/scene/files.py)."""


def _rel(path: str, base: Path) -> str:
    try:
        return os.path.relpath(path, base)
    except ValueError:  # another drive on Windows
        return str(path)


def _feature_data(scene: Scene, base: Path) -> dict:
    """solids / vortex / emitters of a Scene that has them, in file form."""
    out: dict[str, Any] = {}
    solids = []
    for i, s in enumerate(getattr(scene, "solids", None) or []):
        mesh = getattr(s, "mesh", None)
        if not isinstance(mesh, (str, os.PathLike)):
            raise SceneError(f"cannot write solids[{i}]: its mesh is a {type(mesh).__name__}, "
                             "not a file path; add the solid from a mesh file")
        scale = [float(x) for x in np.atleast_1d(s.scale)]
        if len(set(scale)) > 1:
            raise SceneError(f"cannot write solids[{i}]: scene files take one scale factor, "
                             f"this solid is scaled by {scale} per axis")
        entry = dict(mesh=_rel(os.fspath(mesh), base), scale=scale[0] if scale else 1.0,
                     rotate=[float(x) for x in s.rotate])
        if len(s.translate):
            entry["translate"] = [float(x) for x in s.translate]
        if s.name is not None:
            entry["name"] = str(s.name)
        if getattr(s, "layers", None) is not None:
            entry["layers"] = int(s.layers)
        solids.append(entry)
    if solids:
        out["solids"] = solids
    v = getattr(scene, "vortex", None)
    if v is not None:
        v = v if isinstance(v, dict) else dataclasses.asdict(v)
        out["vortex"] = {k: (list(v[k]) if isinstance(v[k], tuple) else v[k])
                         for k in _VORTEX_KEYS if v.get(k) is not None}
    emitters = []
    for e in getattr(scene, "emitters", None) or []:
        e = e if isinstance(e, dict) else dataclasses.asdict(e)
        size_key = "radius" if scene.dim == 3 else "width"
        e = dict(e, **{size_key: e.get("size", e.get(size_key))})
        emitters.append({k: (list(e[k]) if isinstance(e[k], tuple) else e[k])
                         for k in ("position", "direction", "speed", size_key)
                         if e.get(k) is not None})
    if emitters:
        out["emitters"] = emitters
    return out


def scene_file_data(scene: Scene, run: RunSettings, base_dir: str | os.PathLike = ".") -> dict:
    """The plain data a scene file holds for ``scene`` and ``run`` (mesh paths made
    relative to ``base_dir``). Built on ``Scene.to_dict``."""
    d = scene.to_dict()
    out: dict[str, Any] = {"format": FORMAT, "name": d["name"], "dim": d["dim"], "dx": d["dx"],
                           "h_factor": d["h_factor"], "kernel": d["kernel"],
                           "gravity": list(d["gravity"])}
    for k in ("c0", "max_speed"):
        if d[k] is not None:
            out[k] = d[k]
    if d["domain"] is not None:
        out["domain"] = {"lo": list(d["domain"][0]), "hi": list(d["domain"][1])}
    if d.get("periodic"):
        out["periodic"] = list(d["periodic"])
    if d.get("outflow"):
        out["outflow"] = True
    out["fluid"] = {k: v for k, v in d["fluid"].items() if v is not None}
    out["blocks"] = [{"lo": list(b["lo"]), "hi": list(b["hi"]), "hydrostatic": b["hydrostatic"]}
                     for b in d["blocks"]]
    out["tanks"] = [{"lo": list(t["lo"]), "hi": list(t["hi"]), "open": list(t["open"]),
                     **({"layers": t["layers"]} if t["layers"] is not None else {})}
                    for t in d["tanks"]]
    if d.get("obstacles"):
        out["obstacles"] = [{"lo": list(o["lo"]), "hi": list(o["hi"]),
                             **({"layers": o["layers"]} if o["layers"] is not None else {})}
                            for o in d["obstacles"]]
    out.update(_feature_data(scene, Path(base_dir)))
    r = {f.name: getattr(run, f.name) for f in dataclasses.fields(RunSettings)
         if not f.name.startswith("output") and f.name != "solver_options"
         and getattr(run, f.name) is not None}
    t_end = r.pop("t_end")
    r = {"t_end": t_end, **r}
    if run.solver_options:
        r["solver_options"] = dict(run.solver_options)
    output = {"format": run.output_format, "every": run.output_every}
    if run.output is not None:
        output = {"path": run.output, **output}
    r["output"] = output
    out["run"] = r
    return out


def _json_text(v, indent: str = "") -> str:
    """JSON with one key per line and arrays of plain values on one line."""
    inner = indent + "  "
    if isinstance(v, dict) and v:
        items = [f"{inner}{json.dumps(k)}: {_json_text(x, inner)}" for k, x in v.items()]
        return "{\n" + ",\n".join(items) + f"\n{indent}}}"
    if isinstance(v, list) and any(isinstance(x, (dict, list)) for x in v):
        return "[\n" + ",\n".join(inner + _json_text(x, inner) for x in v) + f"\n{indent}]"
    return json.dumps(v, allow_nan=False, ensure_ascii=False)


def dumps_scene(scene: Scene, run: RunSettings | None = None, fmt: str = "toml",
                base_dir: str | os.PathLike = ".") -> str:
    """TOML or JSON text of a scene file for ``scene`` and ``run`` (default: RunSettings
    with t_end = 1 s)."""
    data = scene_file_data(scene, run if run is not None else RunSettings(t_end=1.0), base_dir)
    if fmt == "toml":
        return dumps_toml(data, HEADER, COMMENTS)
    if fmt == "json":
        return _json_text(data) + "\n"
    raise ValueError(f"unknown scene file format {fmt!r}; use toml or json")


def save_scene_file(path: str | os.PathLike, scene: Scene, run: RunSettings | None = None,
                    overwrite: bool = False) -> Path:
    """Write ``scene`` and ``run`` to ``path`` (``.toml`` or ``.json``); an existing file
    is kept unless ``overwrite``. Returns the path."""
    path = Path(path)
    fmt = scene_format(path)
    if fmt is None:
        raise ValueError(f"{path}: a scene file must end in .toml or .json")
    if path.exists() and not overwrite:
        raise FileExistsError(f"{path} exists; choose another name or pass overwrite=True "
                              "(--overwrite)")
    text = dumps_scene(scene, run, fmt, path.parent)
    path.write_text(text, encoding="utf-8")
    return path
