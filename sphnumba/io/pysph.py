"""PySPH interoperability without PySPH: its HDF5 output layout, written and read with h5py.

Writing (``PySPHWriter``, ``export_pysph``) gives a PySPH output folder::

    NAME_output/NAME_<count>.hdf5   one file per frame; count = the step number
    NAME_output/NAME.info           JSON, as PySPH's Application writes it

that ``pysph.solver.utils.load``/``get_files``, ``pysph dump_vtk`` and ``pysph dump_xdmf``
read (layout: shared/design/PYSPH_FORMAT.md). Particle arrays: ``fluid`` and, when the run
has walls, ``boundary``, with PySPH's property names ``x y z u v w rho p m h`` (2-D: z = w
= 0) and ``tag pid gid`` (gid = sphnumba's particle id); the boundary adds ``vol`` [m^d].
``h`` is sphnumba's smoothing length, whose kernels (cubic spline, Wendland C2) have support
2h, the convention of PySPH's CubicSpline and WendlandQuintic. ``/solver_data`` holds t, dt,
count and ``sphnumba_*`` attributes (dim, scene and run as JSON, the domain box), so that
``scene_from_pysph`` restarts our own files with the same settings.

Reading (``read_pysph``, ``scene_from_pysph``) accepts files PySPH wrote (real particles only,
tag 0) and builds a ``ParticleScene`` that our solvers run.
"""

from __future__ import annotations

import json
import os
import re
from dataclasses import dataclass
from pathlib import Path

import h5py
import numpy as np

from ..scene.particles import ParticleScene
from ..scene.scene import Fluid, Scene, SceneError
from .hdf5 import check_writable

H_CONVENTION = ("h is the smoothing length; kernel support 2h (cubic spline / Wendland C2), "
                "as PySPH's CubicSpline and WendlandQuintic")
PYSPH_TYPES = {np.dtype(np.float64): "double", np.dtype(np.float32): "float",
               np.dtype(np.int32): "int", np.dtype(np.uint32): "unsigned int",
               np.dtype(np.int64): "long"}
GID_DEFAULT = 2**32 - 1  # PySPH's default gid (unset)


# -- writing ----------------------------------------------------------------------------
def _xyz(vec: np.ndarray, names: tuple[str, str, str]) -> dict[str, np.ndarray]:
    """(dim, n) components as three 1-D arrays, zeros for the missing axes."""
    vec = np.asarray(vec)
    out = {}
    for a, name in enumerate(names):
        out[name] = vec[a] if a < vec.shape[0] else np.zeros(vec.shape[1], dtype=vec.dtype)
    return out


def _bookkeeping(n: int, gid: np.ndarray) -> dict[str, np.ndarray]:
    return {"tag": np.zeros(n, np.int32), "pid": np.zeros(n, np.int32),
            "gid": np.asarray(gid).astype(np.uint32)}


def fluid_properties(fields: dict[str, np.ndarray], h: float) -> dict[str, np.ndarray]:
    """PySPH properties of fluid particles from sphnumba fields (pos, vel (dim, n) [m, m/s],
    rho [kg/m^d], p [Pa], m [kg], id); h is the smoothing length [m]."""
    pos = np.asarray(fields["pos"])
    n = pos.shape[1]
    props = _xyz(pos, ("x", "y", "z"))
    vel = fields.get("vel", np.zeros_like(pos))
    props.update(_xyz(vel, ("u", "v", "w")))
    props["rho"] = np.asarray(fields["rho"])
    props["p"] = np.asarray(fields["p"])
    props["m"] = np.asarray(fields["m"])
    props["h"] = np.full(n, h, dtype=pos.dtype)
    props.update(_bookkeeping(n, fields.get("id", np.arange(n))))
    return props


def wall_properties(walls: dict[str, np.ndarray], h: float) -> dict[str, np.ndarray]:
    """PySPH properties of wall particles from sphnumba wall fields (pos (dim, n) [m], vol
    [m^d], mass [kg], p [Pa]); velocity zero, rho = mass / vol (the wall density)."""
    pos = np.asarray(walls["pos"])
    n = pos.shape[1]
    props = _xyz(pos, ("x", "y", "z"))
    props.update(_xyz(np.zeros_like(pos), ("u", "v", "w")))
    vol = np.asarray(walls["vol"])
    props["rho"] = np.asarray(walls["mass"]) / vol
    props["p"] = np.asarray(walls.get("p", np.zeros(n)))
    props["m"] = np.asarray(walls["mass"])
    props["h"] = np.full(n, h, dtype=pos.dtype)
    props["vol"] = vol
    props.update(_bookkeeping(n, np.arange(n)))
    return props


def write_pysph_file(path: str | os.PathLike, arrays: dict[str, dict[str, np.ndarray]],
                     solver_data: dict, constants: dict | None = None) -> Path:
    """Write one file in PySPH's HDF5 layout: ``arrays`` maps a particle array's name to its
    1-D properties; ``solver_data`` must hold t [s], dt [s], count. Atomic (a temporary
    file renamed when complete)."""
    path = Path(path)
    missing = {"t", "dt", "count"} - set(solver_data)
    if missing:
        raise ValueError(f"solver_data needs t, dt and count; missing {sorted(missing)}")
    tmp = path.with_name(f".{path.name}.tmp")
    with h5py.File(tmp, "w") as f:
        sd = f.create_group("solver_data")
        sd.attrs["t"] = np.float64(solver_data["t"])
        sd.attrs["dt"] = np.float64(solver_data["dt"])
        sd.attrs["count"] = np.int64(solver_data["count"])
        for k, v in solver_data.items():
            if k not in ("t", "dt", "count"):
                sd.attrs[k] = v
        parts = f.create_group("particles")
        for name, props in arrays.items():
            g = parts.create_group(name)
            cg = g.create_group("constants")
            for cname, cval in (constants or {}).get(name, {}).items():
                cg.create_dataset(cname, data=np.atleast_1d(cval))
            ag = g.create_group("arrays")
            for prop, values in props.items():
                values = np.ascontiguousarray(values)
                if values.dtype not in PYSPH_TYPES:
                    raise TypeError(f"property {prop!r} of {name!r} has dtype {values.dtype}, "
                                    f"which PySPH cannot type; use one of {list(PYSPH_TYPES)}")
                ds = ag.create_dataset(prop, data=values)
                ds.attrs["name"] = prop
                ds.attrs["type"] = PYSPH_TYPES[values.dtype]
                ds.attrs["default"] = GID_DEFAULT if prop == "gid" else 0
                ds.attrs["stored"] = True
                ds.attrs["stride"] = 1  # dump_xdmf needs it written out
    os.replace(tmp, path)
    return path


def _sphnumba_attrs(dim: int, scene: Scene, run: dict, lo, hi) -> dict:
    attrs = {"sphnumba_dim": int(dim), "sphnumba_scene": json.dumps(scene.to_dict()),
             "sphnumba_run": json.dumps(run), "sphnumba_h_convention": H_CONVENTION}
    if lo is not None:
        attrs["sphnumba_domain_lo"] = np.asarray(lo, np.float64)
        attrs["sphnumba_domain_hi"] = np.asarray(hi, np.float64)
    return attrs


def check_pysph_output(path: str | os.PathLike, overwrite: bool) -> tuple[Path, str]:
    """Check a PySPH output folder (before any work); returns (folder, file name stem).

    The stem is the folder's name without a trailing ``_output`` (PySPH's convention, which
    ``get_files`` relies on). A folder that holds files is refused unless ``overwrite``.
    """
    folder = Path(path)
    if folder.suffix in (".hdf5", ".h5", ".npz"):
        raise ValueError(f"PySPH output is a folder of per-frame files; give a folder name "
                         f"such as {folder.with_suffix('').name + '_output'!r}, not "
                         f"{folder.name!r}")
    check_writable(folder, overwrite=True)
    if folder.exists():
        if not folder.is_dir():
            raise FileExistsError(f"{folder} exists and is not a folder")
        if any(folder.iterdir()) and not overwrite:
            raise FileExistsError(f"{folder} holds files; choose another --output or pass "
                                  "overwrite=True (--overwrite)")
    stem = folder.name.removesuffix("_output") or folder.name
    return folder, stem


class PySPHSeries:
    """A growing PySPH output folder: ``add(count, t, dt, arrays)`` writes one file."""

    def __init__(self, path: str | os.PathLike, overwrite: bool = False):
        self.folder, self.fname = check_pysph_output(path, overwrite)
        self.frames = 0
        self.files: list[Path] = []
        self._started = False
        self.info: dict = {}

    def _start(self) -> None:
        if self.folder.is_dir():
            for old in self.folder.glob(f"{self.fname}_*.hdf5"):
                old.unlink()
        self.folder.mkdir(exist_ok=True)
        self._started = True

    def add(self, count: int, t: float, dt: float, arrays: dict, extra: dict) -> Path:
        """Write frame ``count`` (step number) at time ``t`` [s]."""
        if not self._started:
            self._start()
        path = self.folder / f"{self.fname}_{int(count):05d}.hdf5"
        if path in self.files:
            raise ValueError(f"frame count {count} written twice to {self.folder}")
        write_pysph_file(path, arrays, dict(extra, t=t, dt=dt, count=count))
        self.files.append(path)
        self.frames += 1
        return path

    def write_info(self, completed: bool, **kw) -> None:
        """Write ``NAME.info`` (JSON read by PySPH's ``Application.read_info``)."""
        info = dict(fname=self.fname, output_dir=str(self.folder.resolve()), args=[],
                    completed=completed, **kw)
        path = self.folder / f"{self.fname}.info"
        tmp = path.with_name(f".{path.name}.tmp")
        tmp.write_text(json.dumps(info))
        os.replace(tmp, path)


class PySPHWriter:
    """Observer writing PySPH's output layout: a folder ``NAME_output`` with one
    ``NAME_<step>.hdf5`` per frame and ``NAME.info``.

    Use as ``sim.add_observer(PySPHWriter("run_output"), every_time=0.02)``.
    """

    def __init__(self, path: str | os.PathLike, overwrite: bool = False):
        self.folder, _ = check_pysph_output(path, overwrite)
        self.overwrite = overwrite
        self._series: PySPHSeries | None = None
        self._sim = None

    @property
    def frames(self) -> int:
        """Frames written so far."""
        return 0 if self._series is None else self._series.frames

    def __call__(self, sim) -> None:
        if self._series is None:
            self._series = PySPHSeries(self.folder, self.overwrite)
            self._extra = _sphnumba_attrs(sim.dim, sim.scene, sim.describe(), sim.lo, sim.hi)
        self._sim = sim
        h = sim.scene.h
        arrays = {"fluid": fluid_properties(sim.fields(), h)}
        if sim.n_wall:
            arrays["boundary"] = wall_properties(sim.wall_fields(), h)
        self._series.add(sim.step_count, sim.t, sim.dt, arrays, self._extra)
        if self._series.frames == 1:
            self._series.write_info(False, sphnumba=sim.describe())

    def close(self) -> None:
        """Mark the run completed in ``NAME.info`` (the frames are complete without this)."""
        if self._series is not None and self._sim is not None:
            self._series.write_info(True, cpu_time=self._sim.wall_time,
                                    sphnumba=self._sim.describe())
            self._sim = None


def export_pysph(h5_path: str | os.PathLike, out: str | os.PathLike | None = None,
                 overwrite: bool = False) -> Path:
    """Convert a sphnumba HDF5 file into a PySPH output folder (default: ``STEM_output``
    beside it). Walls are stored once in the HDF5 file, so every frame carries them as
    written at the start. Returns the folder."""
    from .hdf5 import load

    res = load(h5_path)
    out = Path(h5_path).with_name(Path(h5_path).stem + "_output") if out is None else Path(out)
    series = PySPHSeries(out, overwrite)
    scene = res.scene
    h = float(res.run.get("h", scene.h))
    try:
        lo, hi = scene.domain_box()
    except SceneError:  # a run of explicit particles: its scene record has no geometry
        lo = hi = None
    extra = _sphnumba_attrs(res.dim, scene, res.run, lo, hi)
    walls = None
    if res.walls["pos"].shape[1]:
        walls = wall_properties(res.walls, h)
    for k in range(len(res)):
        frame = res.frame(k)
        arrays = {"fluid": fluid_properties(frame, h)}
        if walls is not None:
            arrays["boundary"] = walls
        series.add(int(frame["step"]), float(frame["t"]), float(frame["dt"]), arrays, extra)
    series.write_info(True, sphnumba=res.run)
    return series.folder


# -- reading ----------------------------------------------------------------------------
@dataclass
class PySPHFile:
    """Contents of one PySPH output file: ``arrays[name][prop]`` (1-D numpy, stored
    properties only), ``constants[name][const]`` and ``solver_data`` (t, dt, count, ...)."""

    path: Path
    arrays: dict[str, dict[str, np.ndarray]]
    constants: dict[str, dict[str, np.ndarray]]
    solver_data: dict


def _count(path: Path) -> int:
    m = re.search(r"(\d+)$", path.stem)
    return int(m.group(1)) if m else -1


def pysph_files(folder: str | os.PathLike) -> list[Path]:
    """The ``.hdf5`` files of a PySPH output folder, sorted on their trailing count."""
    return sorted(Path(folder).glob("*.hdf5"), key=lambda p: (_count(p), p.name))


def read_pysph(path: str | os.PathLike) -> PySPHFile:
    """Read a PySPH HDF5 output file (or the last file of an output folder) with h5py."""
    path = Path(path)
    if path.is_dir():
        files = pysph_files(path)
        if not files:
            raise FileNotFoundError(f"no .hdf5 files in the PySPH output folder {path}")
        path = files[-1]
    if not path.exists():
        raise FileNotFoundError(f"no such PySPH file: {path}")
    arrays, constants = {}, {}
    with h5py.File(path, "r", locking=False) as f:
        if "particles" not in f or "solver_data" not in f:
            raise ValueError(f"{path} is not a PySPH output file (it needs the groups "
                             "/particles and /solver_data); .npz output is not read")
        solver_data = {k: (v.decode() if isinstance(v, bytes) else v)
                       for k, v in f["solver_data"].attrs.items()}
        for name, g in f["particles"].items():
            props = {}
            for key, ds in g["arrays"].items():
                stored = bool(ds.attrs.get("stored", ds.shape[0] > 0))
                if stored and int(ds.attrs.get("stride", 1)) == 1:
                    pname = ds.attrs.get("name", key)
                    props[pname.decode() if isinstance(pname, bytes) else str(pname)] = ds[()]
            arrays[name] = props
            constants[name] = {k: v[()] for k, v in g["constants"].items()} \
                if "constants" in g else {}
    return PySPHFile(path, arrays, constants, solver_data)


def _real(props: dict[str, np.ndarray], name: str, path: Path) -> dict[str, np.ndarray]:
    """Keep the real particles (tag 0) of an array; checks x is present."""
    if "x" not in props:
        raise ValueError(f"particle array {name!r} in {path} has no stored x property")
    n = props["x"].shape[0]
    keep = props["tag"] == 0 if "tag" in props else np.ones(n, bool)
    return {k: v[keep] for k, v in props.items() if v.shape == (n,)}


def _vec(props: dict, names: tuple[str, ...], dim: int) -> np.ndarray:
    n = props["x"].shape[0]
    return np.stack([props.get(c, np.zeros(n)).astype(np.float64) for c in names[:dim]])


def _detect_dim(parts: list[dict]) -> int:
    z = np.concatenate([p.get("z", np.zeros(0)) for p in parts])
    w = np.concatenate([p.get("w", np.zeros(0)) for p in parts])
    flat = z.size == 0 or np.ptp(z) == 0.0
    return 2 if flat and not np.any(w) else 3


def scene_from_pysph(path: str | os.PathLike, fluid_array: str = "fluid",
                     boundary_arrays: tuple[str, ...] | None = None, *, dim: int | None = None,
                     dx: float | None = None, h_factor: float | None = None,
                     fluid: Fluid | None = None, **scene_kw) -> ParticleScene:
    """A ``ParticleScene`` holding the particles of a PySPH output file (or the last file of
    an output folder), ready for ``Simulation``.

    fluid_array: name of the fluid particle array; boundary_arrays: the arrays that become
    wall particles (default: every other array). Only real particles (tag 0) are taken.
    Files written by sphnumba carry their scene and run settings, which are the defaults
    here (so a restart continues with the same dx, h, c0, kernel, material and domain).
    For other files:

    - dim: 3 if the z or w of any particle differs from the others / from 0, else 2
      (PySPH stores 2-D runs with z = w = 0; the last axis is "up", y in 2-D);
    - fluid: Fluid() (water, rho0 = 1000 kg/m^3); the median fluid density must lie within
      10 % of rho0, or pass fluid=Fluid(rho0=...);
    - dx [m]: the median over fluid particles of (m / rho0)^(1/dim). PySPH's examples set
      m = rho0 dx^dim, and mass does not change during a run, so this is the initial
      lattice spacing in any frame (m / rho would drift with the density);
    - h_factor: median(h) / dx (PySPH sets h = hdx dx); it must lie in 1.0 .. 2.0, as for
      PySPH's 2h-support kernels (CubicSpline, WendlandQuintic); otherwise pass h_factor;
    - fluid densities: rho if stored and positive, else m / dx^dim;
    - wall volumes [m^d]: ``vol`` if stored, else m / rho0, else dx^dim.

    Velocities u, v(, w) start the run. Further keywords (gravity, c0, max_speed, domain,
    kernel, name) go to the scene. The simulation clock starts at 0; the file's time is
    ``read_pysph(path).solver_data["t"]``.
    """
    data = read_pysph(path)
    p = data.path
    if fluid_array not in data.arrays:
        raise ValueError(f"{p} has no particle array {fluid_array!r}; it holds "
                         f"{sorted(data.arrays)}: pass fluid_array=")
    if boundary_arrays is None:
        boundary_arrays = tuple(k for k in data.arrays if k != fluid_array)
    for b in boundary_arrays:
        if b not in data.arrays:
            raise ValueError(f"{p} has no particle array {b!r}; it holds {sorted(data.arrays)}")
    fl = _real(data.arrays[fluid_array], fluid_array, p)
    walls = [_real(data.arrays[b], b, p) for b in boundary_arrays]
    sd = data.solver_data
    meta_scene = json.loads(sd["sphnumba_scene"]) if "sphnumba_scene" in sd else None
    meta_run = json.loads(sd["sphnumba_run"]) if "sphnumba_run" in sd else {}

    if dim is None:
        dim = int(sd["sphnumba_dim"]) if "sphnumba_dim" in sd else _detect_dim([fl, *walls])
    if dim not in (2, 3):
        raise SceneError(f"dim must be 2 or 3, got {dim!r}")
    n = fl["x"].shape[0]
    if n == 0:
        raise ValueError(f"particle array {fluid_array!r} in {p} has no real particles")
    mass = fl.get("m")
    if mass is None or not np.all(mass > 0):
        raise ValueError(f"particle array {fluid_array!r} in {p} needs a stored, positive "
                         "mass m")
    if fluid is None:
        fluid = Fluid(**meta_scene["fluid"]) if meta_scene is not None else Fluid()
    rho = fl.get("rho")
    if rho is not None and np.all(rho > 0):
        rho_med = float(np.median(rho))
        if abs(rho_med / fluid.rho0 - 1.0) > 0.1:
            raise SceneError(f"the fluid in {p} has median density {rho_med:.4g} kg/m^3, more "
                             f"than 10 % from rho0 = {fluid.rho0:g}; pass fluid=Fluid(rho0=...)")
    if dx is None:
        dx = (float(meta_scene["dx"]) if meta_scene is not None
              else float(np.median((mass / fluid.rho0) ** (1.0 / dim))))
    if rho is None or not np.all(rho > 0):
        rho = mass / dx**dim
    if h_factor is None:
        if meta_scene is not None:
            h_factor = float(meta_scene["h_factor"])
        elif "h" in fl:
            h_factor = float(np.median(fl["h"])) / dx
            if not 1.0 - 1e-6 <= h_factor <= 2.0 + 1e-6:
                raise SceneError(f"h/dx = {h_factor:.3g} in {p} (h = {np.median(fl['h']):.3g} m, "
                                 f"dx = {dx:.3g} m) is outside 1.0 .. 2.0; sphnumba's kernels "
                                 "have support 2h: pass h_factor (and dx)")
            h_factor = min(max(h_factor, 1.0), 2.0)
        else:
            h_factor = 1.3
    if meta_scene is not None:
        for key in ("gravity", "kernel", "max_speed"):
            scene_kw.setdefault(key, meta_scene[key])
        scene_kw.setdefault("c0", meta_run.get("c0", meta_scene["c0"]))
        if "sphnumba_domain_lo" in sd:
            scene_kw.setdefault("domain", (tuple(sd["sphnumba_domain_lo"]),
                                           tuple(sd["sphnumba_domain_hi"])))
    scene_kw.setdefault("name", f"pysph:{p.name}")
    if walls:
        wall_pos = np.concatenate([_vec(w, ("x", "y", "z"), dim) for w in walls], axis=1)
        wall_vol = np.concatenate([_wall_volume(w, dx, dim, fluid.rho0) for w in walls])
    else:
        wall_pos, wall_vol = np.zeros((dim, 0)), np.zeros(0)
    return ParticleScene(dim=dim, dx=dx, fluid=fluid, h_factor=h_factor,
                         fluid_pos=_vec(fl, ("x", "y", "z"), dim),
                         fluid_vel=_vec(fl, ("u", "v", "w"), dim),
                         fluid_rho=rho.astype(np.float64), fluid_mass=mass.astype(np.float64),
                         wall_pos=wall_pos, wall_vol=wall_vol, **scene_kw)


def _wall_volume(props: dict, dx: float, dim: int, rho0: float) -> np.ndarray:
    """Wall particle volumes [m^d]: stored ``vol``, else m / rho0, else dx^dim."""
    n = props["x"].shape[0]
    if "vol" in props:
        return props["vol"].astype(np.float64)
    m = props.get("m")
    if m is not None and np.all(m > 0):
        return (m / rho0).astype(np.float64)
    return np.full(n, dx**dim)


__all__ = ["PySPHWriter", "PySPHFile", "export_pysph", "read_pysph", "scene_from_pysph",
           "write_pysph_file", "fluid_properties", "wall_properties", "pysph_files",
           "H_CONVENTION"]
