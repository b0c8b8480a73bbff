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
    from .diskspace import probe_writable

    probe_writable(parent)
    return path


class HDF5Writer:
    """Observer appending a frame per call.

    Use as ``sim.add_observer(HDF5Writer(path), every_time=0.02)``. Before each frame it
    checks that the disk has room for it (``sphnumba.io.diskspace.ensure_room``), so that a
    full disk stops the run between two complete frames.
    """

    #: step and time [s] of the last frame written (None before the first)
    last_step: int | None = None
    last_t: float | None = None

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
        from .diskspace import ensure_room

        k = self.frames
        ensure_room(self.path, self.frame_nbytes(sim), f"frame {k}")
        try:
            self._write_frame(sim)
        except (OSError, RuntimeError) as e:  # h5py reports failed writes as either
            self.frames = k
            raise OSError(f"writing frame {k} to {self.path} failed: {e}") from e
        self.last_step, self.last_t = sim.step_count, sim.t

    def frame_nbytes(self, sim) -> int:
        """Estimated bytes one frame of ``sim`` takes in the file."""
        from .diskspace import FRAME_OVERHEAD

        f = sim.fluid
        data = sum(np.dtype(f.info(k).dtype).itemsize * f.n * (f.dim if f.info(k).vector else 1)
                   for k in self.fields if k in f)
        return data + FRAME_OVERHEAD

    # -- restart ------------------------------------------------------------------------
    def state_dict(self) -> dict:
        """What a checkpoint needs to continue this file: its path, fields, frame count and
        the lengths of its appendable (first axis unlimited) datasets outside the frames."""
        series = {}
        if self._file is not None:
            for key, item in self._file.items():
                if key in ("frames", "walls") or not isinstance(item, h5py.Group):
                    continue
                for name, d in item.items():
                    if isinstance(d, h5py.Dataset) and d.maxshape and d.maxshape[0] is None:
                        series[f"{key}/{name}"] = d.shape[0]
        return {"path": str(self.path.resolve()), "fields": list(self.fields),
                "frames": self.frames, "last_step": self.last_step, "last_t": self.last_t,
                "series": series, "steps_seen": self._steps_seen}

    @classmethod
    def from_state_dict(cls, state: dict) -> HDF5Writer:
        """Reopen the file of ``state`` to append after its first ``frames`` frames; later
        frames (written after the checkpoint that is being resumed) are deleted, so the
        file holds each simulated time once."""
        path, frames = Path(state["path"]), int(state["frames"])
        if frames and not path.exists():
            raise FileNotFoundError(f"the output {path} of the run being resumed is missing "
                                    f"(it held {frames} frames)")
        w = cls(path, overwrite=True, fields=tuple(state["fields"]))
        w.frames, w.last_step, w.last_t = frames, state["last_step"], state["last_t"]
        w._steps_seen = int(state.get("steps_seen", 0))
        if not path.exists():
            return w
        f = h5py.File(w.path, "r+", locking=False)
        names = sorted(f["frames"]) if f.attrs.get("format") == FORMAT else None
        if names is None or names[:w.frames] != [f"{k:06d}" for k in range(w.frames)]:
            f.close()
            raise ValueError(f"{w.path} is not the output of the run being resumed (it does "
                             f"not hold the {w.frames} frames written before the checkpoint)")
        for name in names[w.frames:]:
            del f["frames"][name]
        for name, length in state.get("series", {}).items():
            if name in f and f[name].shape[0] > length:
                f[name].resize(length, axis=0)
        f.flush()
        w._file = f
        return w

    def _write_frame(self, sim) -> None:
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
