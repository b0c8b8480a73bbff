"""HDF5 time series: written incrementally, flushed every frame, read back as numpy.

Layout (format ``sphnumba-1``)::

    /                 attrs: format, version, dim, scene (JSON), run (JSON)
    /walls/pos        (dim, n_wall) wall particle positions [m]
    /walls/vol, mass  (n_wall,) wall particle volume [m^d] and mass at the start [kg]
    /frames/NNNNNN    group per frame, attrs t [s], dt [s], step;
                      datasets pos, vel (dim, n) [m, m/s], rho [kg/m^d], p [Pa],
                      m [kg], id (particles in the solver's Z-order; ``id`` is stable)
    /steps/NAME       (n_steps,) per-step diagnostics, one entry per step, appended at
                      every frame: step, t [s], dt [s], iterations, error [-] (the
                      solver's controlled density error), vmax [m/s]
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import h5py
import numpy as np

from ..steplog import COLUMNS

FORMAT = "sphnumba-1"
FRAME_FIELDS = ("pos", "vel", "rho", "p", "m", "id")


def check_writable(path: str | os.PathLike, overwrite: bool) -> Path:
    """Fail early (before any work) if ``path`` exists or cannot be written."""
    path = Path(path)
    if path.exists() and not overwrite:
        raise FileExistsError(f"{path} exists; choose another --output or pass overwrite=True "
                              "(--overwrite)")
    parent = path.parent if str(path.parent) else Path(".")
    if not parent.is_dir():
        raise FileNotFoundError(f"folder {parent} for output {path.name} does not exist")
    if not os.access(parent, os.W_OK):
        raise PermissionError(f"folder {parent} is not writable; choose another --output")
    return path


class HDF5Writer:
    """Observer appending a frame per call.

    Use as ``sim.add_observer(HDF5Writer(path), every_time=0.02)``.
    """

    def __init__(self, path: str | os.PathLike, overwrite: bool = False,
                 fields: tuple[str, ...] = FRAME_FIELDS):
        self.path = check_writable(path, overwrite)
        self.fields = fields
        self._file: h5py.File | None = None
        self.frames = 0
        self._steps_seen = 0

    def _open(self, sim) -> h5py.File:
        from .. import __version__

        # no file lock, so a running simulation's frames can be read (every one is flushed)
        f = h5py.File(self.path, "w", locking=False)
        f.attrs["format"] = FORMAT
        f.attrs["version"] = __version__
        f.attrs["dim"] = sim.dim
        f.attrs["scene"] = json.dumps(sim.scene.to_dict())
        f.attrs["run"] = json.dumps(sim.describe())
        w = f.create_group("walls")
        wf = sim.wall_fields()
        for k, v in wf.items():
            w.create_dataset(k, data=v)
        f.create_group("frames")
        steps = f.create_group("steps")
        steps.attrs["doc"] = "per-step diagnostics: " + ", ".join(COLUMNS)
        for name in COLUMNS:
            steps.create_dataset(name, shape=(0,), maxshape=(None,), dtype="f8",
                                 chunks=(4096,))
        f.flush()
        return f

    def _append_steps(self, sim) -> None:
        rows = sim.step_log.since(self._steps_seen)
        self._steps_seen = sim.step_log.count
        if len(rows) == 0:
            return
        g = self._file["steps"]
        for k, name in enumerate(COLUMNS):
            d = g[name]
            n0 = d.shape[0]
            d.resize((n0 + len(rows),))
            d[n0:] = rows[:, k]

    def __call__(self, sim) -> None:
        if self._file is None:
            self._file = self._open(sim)
        data = sim.fluid.host_all()
        g = self._file["frames"].create_group(f"{self.frames:06d}")
        g.attrs["t"] = sim.t
        g.attrs["dt"] = sim.dt
        g.attrs["step"] = sim.step_count
        for k, v in sim.diagnostics.items():
            if isinstance(v, (int, float, np.integer, np.floating)):
                g.attrs[f"diag_{k}"] = v
        for name in self.fields:
            if name in data:
                g.create_dataset(name, data=data[name])
        self._append_steps(sim)
        self.frames += 1
        self._file.flush()

    def close(self) -> None:
        """Close the file (frames already written stay readable without this)."""
        if self._file is not None:
            self._file.close()
            self._file = None

    def __del__(self):
        try:
            self.close()
        except Exception:
            pass


class Results:
    """Read a sphnumba HDF5 file: ``times``, ``steps``, ``frame(k)``, ``walls``, ``scene``."""

    def __init__(self, path: str | os.PathLike):
        self.path = Path(path)
        if not self.path.exists():
            raise FileNotFoundError(f"no such results file: {self.path}")
        with h5py.File(self.path, "r", locking=False) as f:
            if f.attrs.get("format") != FORMAT:
                raise ValueError(f"{self.path} is not a sphnumba file (format "
                                 f"{f.attrs.get('format')!r}, expected {FORMAT!r})")
            self.dim = int(f.attrs["dim"])
            self.scene_dict = json.loads(f.attrs["scene"])
            self.run = json.loads(f.attrs["run"])
            self._names = sorted(f["frames"].keys())
            self.times = np.array([f["frames"][k].attrs["t"] for k in self._names])
            self.steps = np.array([f["frames"][k].attrs["step"] for k in self._names], dtype=int)
            self.walls = {k: f["walls"][k][()] for k in f["walls"]}

    def __len__(self) -> int:
        return len(self._names)

    def step_diagnostics(self) -> dict[str, np.ndarray]:
        """Per-step diagnostics (step, t, dt, iterations, error, vmax) up to the last frame."""
        with h5py.File(self.path, "r", locking=False) as f:
            if "steps" not in f:
                return {k: np.zeros(0) for k in COLUMNS}
            return {k: f["steps"][k][()] for k in COLUMNS}

    @property
    def scene(self):
        """The Scene that produced this file."""
        from ..scene.scene import Scene

        return Scene.from_dict(self.scene_dict)

    def frame(self, k: int, sort_by_id: bool = True) -> dict[str, np.ndarray]:
        """Fields of frame ``k`` (negative counts from the end), in id order by default."""
        name = self._names[k]
        with h5py.File(self.path, "r", locking=False) as f:
            g = f["frames"][name]
            out = {key: g[key][()] for key in g}
            out.update({key: g.attrs[key] for key in g.attrs})
        if sort_by_id and "id" in out:
            o = np.argsort(out["id"], kind="stable")
            for key in FRAME_FIELDS:
                if key in out:
                    v = out[key]
                    out[key] = v[:, o] if v.ndim == 2 else v[o]
        return out


def load(path: str | os.PathLike) -> Results:
    """Open a results file written by ``HDF5Writer``."""
    return Results(path)
