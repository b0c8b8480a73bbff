"""ParaView output: one ``.vtu`` per particle set and frame, indexed by a ``.pvd`` file.

Layout for ``VTKWriter("run.pvd")``::

    run.pvd                     the time series index ParaView opens (a VTK collection)
    run/fluid_000000.vtu        fluid particles of frame 0 (vertex cells, meshio)
    run/walls_000000.vtu        wall particles of frame 0 (a second block, "walls")

Every frame's ``.vtu`` files are written under a temporary name and renamed when complete,
then the index is rewritten the same way, so a run killed at any moment leaves a series
that opens. Points are always 3-D: 2-D runs get z = 0 (the last axis stays "up", as in the
simulation); vector fields become 3-component arrays, padded with zeros in 2-D.
"""

from __future__ import annotations

import os
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from .hdf5 import check_writable

BLOCKS = ("fluid", "walls")


def check_pvd_output(path: str | os.PathLike, overwrite: bool) -> tuple[Path, Path]:
    """Check a ``.pvd`` output (before any work); returns (index path, data folder).

    The data folder is the index's name without ``.pvd``; it must be absent or empty
    unless ``overwrite``.
    """
    path = Path(path)
    if path.suffix != ".pvd":
        raise ValueError(f"VTK output must be a .pvd index file, got {path.name!r}; "
                         f"try {path.with_suffix('.pvd').name!r}")
    check_writable(path, overwrite)
    folder = path.with_suffix("")
    if folder.exists():
        if not folder.is_dir():
            raise FileExistsError(f"{folder} exists and is not a folder; it is needed for the "
                                  f"frames of {path.name}")
        if any(folder.iterdir()) and not overwrite:
            raise FileExistsError(f"{folder} holds files; choose another --output or pass "
                                  "overwrite=True (--overwrite)")
    return path, folder


def _clear_frames(folder: Path) -> None:
    """Remove frames a previous series left in ``folder`` (only files this module writes)."""
    if folder.is_dir():
        for block in BLOCKS:
            for f in folder.glob(f"{block}_*.vtu"):
                f.unlink()


def points_3d(pos: np.ndarray) -> np.ndarray:
    """Positions (dim, n) [m] as VTK points (n, 3), z = 0 in 2-D."""
    pos = np.asarray(pos)
    out = np.zeros((pos.shape[1], 3), dtype=np.float64)
    out[:, : pos.shape[0]] = pos.T
    return out


def point_arrays(fields: dict[str, np.ndarray], dim: int, n: int) -> dict[str, np.ndarray]:
    """Particle fields as VTK point data: vectors (dim, n) become (n, 3), scalars stay (n,).

    ``pos`` is left out (it is the points); arrays of any other shape are skipped.
    """
    out = {}
    for name, v in fields.items():
        v = np.asarray(v)
        if name == "pos":
            continue
        if v.shape == (dim, n):
            vec = np.zeros((n, 3), dtype=v.dtype)
            vec[:, :dim] = v.T
            out[name] = vec
        elif v.shape == (n,):
            out[name] = v
    return out


def write_vtu(path: Path, fields: dict[str, np.ndarray], dim: int) -> None:
    """Write particles (``fields["pos"]`` (dim, n) [m] and point fields) as one ``.vtu``,
    atomically (a temporary file renamed when complete)."""
    import meshio

    pos = np.asarray(fields["pos"])
    n = pos.shape[1]
    mesh = meshio.Mesh(points_3d(pos), [("vertex", np.arange(n, dtype=np.int64)[:, None])],
                       point_data=point_arrays(fields, dim, n))
    tmp = path.with_name(f".{path.name}.tmp")
    meshio.write(tmp, mesh, file_format="vtu")
    os.replace(tmp, path)


def write_pvd(path: Path, entries: list[tuple[float, str, str]]) -> None:
    """Write the collection index: one ``DataSet`` per (time [s], block name, relative file),
    blocks numbered in the order of ``BLOCKS``; atomic (temporary file renamed)."""
    root = ET.Element("VTKFile", type="Collection", version="0.1", byte_order="LittleEndian")
    coll = ET.SubElement(root, "Collection")
    for t, block, file in entries:
        ET.SubElement(coll, "DataSet", timestep=repr(float(t)),
                      part=str(BLOCKS.index(block)), name=block, file=file)
    ET.indent(root)
    tmp = path.with_name(f".{path.name}.tmp")
    ET.ElementTree(root).write(tmp, encoding="utf-8", xml_declaration=True)
    os.replace(tmp, path)


def read_pvd(path: str | os.PathLike) -> list[dict]:
    """Entries of a ``.pvd`` index: dicts with ``t`` [s], ``name``, ``part`` and ``file``
    (an absolute Path), in file order."""
    path = Path(path)
    root = ET.parse(path).getroot()
    out = []
    for ds in root.iter("DataSet"):
        out.append({"t": float(ds.get("timestep", "0")), "name": ds.get("name", ""),
                    "part": int(ds.get("part", "0")), "file": path.parent / ds.get("file")})
    return out


class PVDSeries:
    """A growing ``.pvd`` time series: ``add(t, {block: fields})`` writes a frame's files and
    rewrites the index. Used by ``VTKWriter`` and ``export_vtk``."""

    def __init__(self, path: str | os.PathLike, dim: int, overwrite: bool = False):
        self.path, self.folder = check_pvd_output(path, overwrite)
        self.dim = dim
        self.entries: list[tuple[float, str, str]] = []
        self.frames = 0
        self._started = False

    def _start(self) -> None:
        _clear_frames(self.folder)
        self.folder.mkdir(exist_ok=True)
        self._started = True

    def add(self, t: float, blocks: dict[str, dict[str, np.ndarray] | str]) -> None:
        """Append frame at time ``t`` [s]. Each block is a fields dict (written now as
        ``<block>_<frame>.vtu``) or the relative file name of a block written before."""
        if not self._started:
            self._start()
        for block in BLOCKS:
            if block not in blocks:
                continue
            data = blocks[block]
            if isinstance(data, str):
                rel = data
            else:
                rel = f"{self.folder.name}/{block}_{self.frames:06d}.vtu"
                write_vtu(self.path.parent / rel, data, self.dim)
            self.entries.append((t, block, rel))
        self.frames += 1
        write_pvd(self.path, self.entries)


class VTKWriter:
    """Observer writing a ParaView time series (``.pvd`` + one ``.vtu`` per block and frame).

    Use as ``sim.add_observer(VTKWriter("run.pvd"), every_time=0.02)``. Fluid blocks carry
    every fluid field of the run (vel, acc [m/s, m/s^2] as 3-vectors; rho, p, m, id); wall
    blocks carry vol, mass and the wall pressure p [Pa] of that frame.
    """

    def __init__(self, path: str | os.PathLike, overwrite: bool = False):
        self.path, _ = check_pvd_output(path, overwrite)
        self.overwrite = overwrite
        self._series: PVDSeries | None = None

    @property
    def frames(self) -> int:
        """Frames written so far."""
        return 0 if self._series is None else self._series.frames

    def __call__(self, sim) -> None:
        if self._series is None:
            self._series = PVDSeries(self.path, sim.dim, self.overwrite)
        blocks = {"fluid": sim.fields()}
        if sim.n_wall:
            blocks["walls"] = sim.wall_fields()
        self._series.add(sim.t, blocks)

    def close(self) -> None:
        """Nothing to flush (every frame is complete on disk); kept for symmetry with
        ``HDF5Writer``."""


def export_vtk(h5_path: str | os.PathLike, out: str | os.PathLike | None = None,
               overwrite: bool = False) -> Path:
    """Convert a sphnumba HDF5 file into a ``.pvd`` series (default: same name, ``.pvd``).

    The HDF5 file stores the walls once, so one wall ``.vtu`` is written and referenced by
    every frame. Returns the index path.
    """
    from .hdf5 import load

    res = load(h5_path)
    out = Path(h5_path).with_suffix(".pvd") if out is None else Path(out)
    series = PVDSeries(out, res.dim, overwrite)
    walls: dict | str | None = res.walls if res.walls["pos"].shape[1] else None
    for k in range(len(res)):
        frame = res.frame(k)
        blocks: dict = {"fluid": {key: v for key, v in frame.items()
                                  if isinstance(v, np.ndarray) and v.ndim >= 1}}
        if walls is not None:
            blocks["walls"] = walls
        series.add(float(frame["t"]), blocks)
        if isinstance(walls, dict):
            walls = series.entries[-1][2]  # the file just written, for every later frame
    return series.path
