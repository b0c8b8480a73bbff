"""Checkpoint and restart: the complete state of a Simulation in one HDF5 file.

Layout (format ``sphnumba-checkpoint-1``)::

    /               attrs: format, version, t [s], dt [s] (the next step's), step,
                    wall_time [s], header (JSON: scene and its class, Simulation
                    arguments, run description, diagnostics, failure message, metadata
                    such as t_end)
    /scene_arrays   array fields of the scene that ``to_dict`` leaves out (a scene of
                    explicit particles)
    /fluid, /walls  every registered field of the particle set, in the registry's
                    current order (attr ``order``) and the particles' current (sorted)
                    order; attrs vector, permuted, unit
    /neighbours     ``NeighbourSearch.state_dict()``: rebuild and reorder counters, the
                    motion bound since the last rebuild, the cell structure of that rebuild
    /state/NAME     ``sim.NAME.state_dict()`` for each name in ``STATEFUL`` that the
                    Simulation has (the solver; emitters and the like plug in here)
    /observers/NNN  each observer's schedule and, for restorable types (``HDF5Writer``;
                    see ``register_observer_type``), its ``state_dict()``
    /checkpointer   the periodic checkpoints' schedule

A tree of state is stored as datasets (numpy arrays), subgroups (dicts) and one JSON
attribute ``values`` for the plain values (Python floats survive JSON exactly).

Restoring builds the Simulation from the saved scene and arguments (construction
sorts the particles and primes the solver) and then overwrites every piece of state
with the saved one, in place, so a resumed run on the CPU continues bit for bit.
A checkpoint is written to ``NAME.tmp`` and renamed over ``NAME`` only when complete
(``os.replace`` is atomic): a kill while writing leaves the previous checkpoint intact.
"""

from __future__ import annotations

import dataclasses
import importlib
import json
import math
import os
import warnings
from pathlib import Path

import h5py
import numpy as np

from .io.diskspace import ensure_room
from .io.hdf5 import HDF5Writer, check_writable

FORMAT = "sphnumba-checkpoint-1"
#: observer classes a checkpoint can rebuild, by class name; each has ``state_dict()``
#: and a classmethod ``from_state_dict(state)``
OBSERVER_TYPES: dict[str, type] = {"HDF5Writer": HDF5Writer}
#: Simulation attributes whose ``state_dict()`` / ``load_state_dict()`` a checkpoint saves
#: and restores (state outside the registered particle fields); an attribute a
#: Simulation lacks, or without ``state_dict``, is skipped
STATEFUL: list[str] = ["solver", "step_log", "emitters", "outflow"]


class CheckpointError(ValueError):
    """A checkpoint file cannot be used; the message says why and what to do."""


def stateful_parts(sim) -> dict:
    """The objects of ``sim`` named in ``STATEFUL`` that have ``state_dict``."""
    parts = {}
    for name in STATEFUL:
        obj = getattr(sim, name, None)
        if callable(getattr(obj, "state_dict", None)):
            parts[name] = obj
    return parts


def _scene_class_name(scene) -> str:
    cls = type(scene)
    return f"{cls.__module__}:{cls.__qualname__}"


#: Scene classes a checkpoint can rebuild, by "module:qualname" (besides sphnumba's own,
#: which are imported on demand)
SCENE_TYPES: dict[str, type] = {}


def register_scene_type(cls: type) -> type:
    """Let checkpoints rebuild scenes of class ``cls`` (a Scene subclass whose
    ``from_dict`` accepts ``to_dict()`` plus its array fields); usable as a decorator."""
    SCENE_TYPES[f"{cls.__module__}:{cls.__qualname__}"] = cls
    return cls


def _scene_class(name: str) -> type:
    if name in SCENE_TYPES:
        return SCENE_TYPES[name]
    module, _, qualname = name.partition(":")
    if module == "sphnumba" or module.startswith("sphnumba."):
        return getattr(importlib.import_module(module), qualname)
    raise CheckpointError(f"the checkpoint's scene is a {name}, which is not registered: "
                          "call sphnumba.checkpoint.register_scene_type(cls) first")


def _scene_arrays(scene) -> dict:
    return {f.name: getattr(scene, f.name) for f in dataclasses.fields(scene)
            if isinstance(getattr(scene, f.name), np.ndarray)}


def register_observer_type(cls: type) -> type:
    """Let checkpoints save and rebuild observers of class ``cls`` (usable as a class
    decorator); ``cls`` needs ``state_dict()`` and a classmethod ``from_state_dict``."""
    if not (callable(getattr(cls, "state_dict", None))
            and callable(getattr(cls, "from_state_dict", None))):
        raise TypeError(f"{cls.__name__} needs state_dict() and from_state_dict(state)")
    OBSERVER_TYPES[cls.__name__] = cls
    return cls


# -- trees of state <-> HDF5 ---------------------------------------------------------------
def _plain(v):
    if isinstance(v, np.generic):
        return v.item()
    if isinstance(v, (list, tuple)):
        return [_plain(x) for x in v]
    return v


def write_tree(group: h5py.Group, tree: dict) -> None:
    """Store ``tree`` in ``group``: arrays as datasets, dicts as subgroups, the rest
    (numbers, strings, None, lists) as JSON in the attribute ``values``."""
    plain = {}
    for key, v in tree.items():
        if isinstance(v, np.ndarray):
            group.create_dataset(key, data=v)
        elif isinstance(v, dict):
            write_tree(group.create_group(key), v)
        else:
            plain[key] = _plain(v)
    try:
        group.attrs["values"] = json.dumps(plain)
    except TypeError as e:
        raise TypeError(f"checkpoint state under {group.name} is not plain data: {e}") from e


def read_tree(group: h5py.Group) -> dict:
    """Inverse of ``write_tree``."""
    tree = json.loads(group.attrs.get("values", "{}"))
    for key, item in group.items():
        tree[key] = item[()] if isinstance(item, h5py.Dataset) else read_tree(item)
    return tree


# -- saving ---------------------------------------------------------------------------------
def _simulation_args(sim) -> dict:
    args = dict(sim.init_args)
    args["dtype"] = np.dtype(sim.dtype).name
    try:
        json.dumps(args)
    except TypeError as e:
        raise TypeError(f"cannot checkpoint this Simulation: an argument is not plain data "
                        f"({e}); arguments: {args!r}") from e
    return args


def _write_set(group: h5py.Group, pset) -> None:
    group.attrs["order"] = json.dumps(pset.fields)
    for name in pset.fields:
        info = pset.info(name)
        d = group.create_dataset(name, data=pset.host(name))
        d.attrs["vector"] = info.vector
        d.attrs["permuted"] = info.permuted
        d.attrs["unit"] = info.unit


def _observer_entry(ob) -> dict:
    fn = ob.fn
    kind = type(fn).__name__
    entry = {"type": kind if OBSERVER_TYPES.get(kind) is type(fn) else None,
             "name": getattr(fn, "__qualname__", kind), "every_steps": ob.every_steps,
             "every_time": ob.every_time, "next_time": ob.next_time}
    if entry["type"] is not None:
        entry["state"] = fn.state_dict()
    return entry


def checkpoint_nbytes(sim) -> int:
    """Estimated size of a checkpoint of ``sim`` [bytes]."""
    total = 64 * 1024  # metadata
    for pset in (sim.fluid, sim.walls):
        for name in pset.fields:
            info = pset.info(name)
            total += np.dtype(info.dtype).itemsize * pset.n * (pset.dim if info.vector else 1)
    return total + sim.neigh.nbytes()


def save_checkpoint(sim, path: str | os.PathLike, failure: str | None = None) -> Path:
    """Write the complete state of ``sim`` to ``path`` (HDF5), atomically: the data go to
    ``path.tmp``, which is synced and renamed over ``path`` only when complete.

    failure: the message of a failed step; marks the file as the failing state (kept for
    inspection, refused by ``restore`` unless ``allow_failed``). Returns the path.
    """
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    ensure_room(tmp, checkpoint_nbytes(sim), "a checkpoint")
    from . import __version__

    cp = sim.checkpointer
    header = {
        "scene": sim.scene.to_dict(),
        "scene_class": _scene_class_name(sim.scene),
        "simulation": _simulation_args(sim),
        "run": sim.describe(),
        "diagnostics": {k: _plain(v) for k, v in sim.diagnostics.items()
                        if isinstance(v, (int, float, np.integer, np.floating))},
        "failed": failure is not None,
        "failure": failure,
        "meta": dict(cp.meta) if cp is not None else {},
    }
    try:
        with h5py.File(tmp, "w", locking=False) as f:
            f.attrs["format"] = FORMAT
            f.attrs["version"] = __version__
            f.attrs["t"] = float(sim.t)
            f.attrs["dt"] = float(sim.dt)
            f.attrs["step"] = int(sim.step_count)
            f.attrs["wall_time"] = float(sim.wall_time)
            f.attrs["header"] = json.dumps(header)
            write_tree(f.create_group("scene_arrays"), _scene_arrays(sim.scene))
            _write_set(f.create_group("fluid"), sim.fluid)
            _write_set(f.create_group("walls"), sim.walls)
            write_tree(f.create_group("neighbours"), sim.neigh.state_dict())
            state = f.create_group("state")
            for name, obj in stateful_parts(sim).items():
                write_tree(state.create_group(name), obj.state_dict())
            obs = f.create_group("observers")
            for k, ob in enumerate(sim._observers):
                write_tree(obs.create_group(f"{k:03d}"), _observer_entry(ob))
            if cp is not None:
                write_tree(f.create_group("checkpointer"), cp.state_dict())
        with open(tmp, "rb+") as fh:
            os.fsync(fh.fileno())
        os.replace(tmp, path)
        _sync_folder(path.parent)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return path


def _sync_folder(folder: Path) -> None:
    try:
        fd = os.open(folder if str(folder) else ".", os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass  # some file systems cannot sync a folder; the rename is still atomic
    finally:
        os.close(fd)


# -- reading and restoring ------------------------------------------------------------------
def _open(path: Path) -> h5py.File:
    if not path.exists():
        raise FileNotFoundError(f"no such checkpoint: {path}")
    try:
        f = h5py.File(path, "r", locking=False)
    except OSError as e:
        raise CheckpointError(f"{path} is not a readable HDF5 file ({e})") from e
    if f.attrs.get("format") != FORMAT:
        fmt = f.attrs.get("format")
        f.close()
        raise CheckpointError(f"{path} is not a sphnumba checkpoint (format {fmt!r}, expected "
                              f"{FORMAT!r})")
    return f


def read_checkpoint(path: str | os.PathLike) -> dict:
    """Everything in checkpoint ``path`` as host data: ``header`` (dict), ``t`` [s],
    ``dt`` [s], ``step``, ``wall_time`` [s], ``scene_arrays``, ``fluid`` and ``walls``
    (field -> array, in the saved particle order), ``neighbours``, ``state`` (name -> the
    ``state_dict`` of that part: ``solver``, ...), ``observers`` (list), ``checkpointer``
    (dict or None)."""
    with _open(Path(path)) as f:
        out = {"header": json.loads(f.attrs["header"]), "t": float(f.attrs["t"]),
               "dt": float(f.attrs["dt"]), "step": int(f.attrs["step"]),
               "wall_time": float(f.attrs["wall_time"])}
        for name in ("fluid", "walls"):
            g = f[name]
            out[name] = {k: g[k][()] for k in json.loads(g.attrs["order"])}
        out["scene_arrays"] = read_tree(f["scene_arrays"])
        out["neighbours"] = read_tree(f["neighbours"])
        out["state"] = {k: read_tree(g) for k, g in f["state"].items()}
        out["observers"] = [read_tree(f["observers"][k]) for k in sorted(f["observers"])]
        out["checkpointer"] = read_tree(f["checkpointer"]) if "checkpointer" in f else None
    return out


def _load_set(pset, saved: dict, path: Path) -> None:
    if set(saved) != set(pset.fields):
        raise CheckpointError(f"{path}: the {pset.name} fields {sorted(saved)} of the "
                              f"checkpoint differ from this simulation's {sorted(pset.fields)} "
                              "(written by another version of sphnumba or solver?)")
    for name, values in saved.items():
        pset.assign(name, values)


def load_state(sim, data: dict, path: str | os.PathLike = "checkpoint") -> None:
    """Overwrite the state of ``sim`` (built from the same scene and arguments) with
    ``data`` from ``read_checkpoint``: fields, neighbour search, the ``STATEFUL`` parts
    (solver, ...), time, step, dt.
    Call it after construction (which primes the solver), never before."""
    path = Path(path)
    run = data["header"]["run"]
    # emitted and removed particles: the saved fluid may hold more or fewer particles
    # than the new run starts with (emitters first: they grow the capacity)
    for name in ("emitters", "outflow"):
        part = getattr(sim, name, None)
        if part is not None and name in data["state"]:
            part.prepare_restore(sim, data["state"][name])
    if (run["n_fluid"], run["n_wall"]) != (sim.n_fluid, sim.n_wall):
        raise CheckpointError(f"{path} holds {run['n_fluid']} fluid and {run['n_wall']} wall "
                              f"particles, this simulation {sim.n_fluid} and {sim.n_wall}")
    _load_set(sim.fluid, data["fluid"], path)
    if sim.n_wall:
        _load_set(sim.walls, data["walls"], path)
    sim.neigh.load_state_dict(data["neighbours"])
    parts = stateful_parts(sim)
    for name, state in data["state"].items():
        if name not in parts:
            raise CheckpointError(f"{path} holds state of {name!r}, which this simulation "
                                  "lacks (written by another version of sphnumba?)")
        parts[name].load_state_dict(state)
    sim.t = data["t"]
    sim.dt = data["dt"]
    sim.step_count = data["step"]
    sim._wall_time = data["wall_time"]
    sim.diagnostics = dict(data["header"]["diagnostics"])


def restore(path: str | os.PathLike, allow_failed: bool = False, observers: bool = True):
    """Rebuild the Simulation saved in checkpoint ``path`` and restore its state.

    observers: also re-attach the observers of restorable types (``HDF5Writer`` goes on
    appending to its file, whose frames after the checkpoint are deleted) with their
    schedules, and the periodic checkpoints, which go on writing to ``path``. Observers of
    other types are listed in a warning and in ``sim.unrestored_observers``: add them
    again with ``add_observer``.
    allow_failed: accept a checkpoint of a failed step (for inspection).
    """
    from .simulation import Simulation

    path = Path(path)
    data = read_checkpoint(path)
    header = data["header"]
    if header["failed"] and not allow_failed:
        raise CheckpointError(
            f"{path} holds the state of a failed step, kept for inspection "
            f"(sphnumba.checkpoint.read_checkpoint), not for resuming: {header['failure']} "
            "Resume from the last periodic checkpoint instead.")
    scene = _scene_class(header["scene_class"]).from_dict(
        {**header["scene"], **data["scene_arrays"]})
    sim = Simulation(scene, **header["simulation"])
    load_state(sim, data, path)
    sim.unrestored_observers = [] if observers else [e["name"] for e in data["observers"]]
    if not observers:
        return sim
    skipped = []
    for entry in data["observers"]:
        if entry["type"] is None or entry["type"] not in OBSERVER_TYPES:
            skipped.append(entry["name"])
            continue
        fn = OBSERVER_TYPES[entry["type"]].from_state_dict(entry["state"])
        sim.add_observer(fn, every_steps=entry["every_steps"], every_time=entry["every_time"])
        sim._observers[-1].next_time = entry["next_time"]
    sim.unrestored_observers = skipped
    if skipped:
        warnings.warn(f"observers {', '.join(skipped)} of the checkpointed run were not "
                      "restored (not a registered type); add them again with add_observer",
                      stacklevel=2)
    cp = data["checkpointer"]
    if cp is not None:
        sim.checkpointer = Checkpointer(path, cp["every_time"], overwrite=True)
        sim.checkpointer.load_state_dict(cp)
        sim.checkpointer.saved_t, sim.checkpointer.saved_step = sim.t, sim.step_count
    return sim


# -- periodic checkpoints -------------------------------------------------------------------
def check_checkpoint_paths(path: str | os.PathLike, overwrite: bool) -> tuple[Path, Path]:
    """Fail early unless checkpoint ``path`` and its failure file ``NAME.failed.h5`` can be
    written (folder exists and is writable; no file there unless ``overwrite``); returns
    both, absolute."""
    path = check_writable(path, overwrite).resolve()
    failure = path.with_name(path.name.removesuffix(".h5") + ".failed.h5")
    return path, check_writable(failure, overwrite)


class Checkpointer:
    """Writes ``path`` every ``every_time`` simulated seconds (None: only when asked, or
    when a step fails), after the step's observers, so that their schedules are saved as
    they stand. A failed step's state goes to ``NAME.failed.h5`` next to ``path``.

    Attach with ``Simulation.enable_checkpoints``; ``meta`` (plain data) is saved in
    every checkpoint's header (the command line keeps the run's ``t_end`` there).
    """

    def __init__(self, path: str | os.PathLike, every_time: float | None = None,
                 overwrite: bool = False, start: float = 0.0):
        if every_time is not None and not (isinstance(every_time, (int, float))
                                           and math.isfinite(every_time) and every_time > 0):
            raise ValueError(f"checkpoint interval must be a positive time in seconds or None, "
                             f"got {every_time!r}")
        self.path, self.failure_path = check_checkpoint_paths(path, overwrite)
        self.every_time = every_time
        self.next_time = start + every_time if every_time is not None else math.inf
        self.meta: dict = {}
        self.saved_t: float | None = None  # time [s] and step of the last checkpoint written
        self.saved_step: int | None = None

    def after_notify(self, sim) -> None:
        """Write a checkpoint if one is due (called by ``Simulation._notify``)."""
        t = sim.t
        if t < self.next_time - 1e-12 * max(1.0, t):
            return
        self.next_time += self.every_time * max(
            1, math.floor((t - self.next_time) / self.every_time) + 1)
        self.save(sim)

    def save(self, sim) -> Path:
        """Write a checkpoint of ``sim`` now."""
        save_checkpoint(sim, self.path)
        self.saved_t, self.saved_step = sim.t, sim.step_count
        return self.path

    def save_failure(self, sim, message: str) -> str:
        """Save the state of a failed step; returns a sentence for the error message."""
        last = (f"the last good checkpoint is {self.path} (t = {self.saved_t:.6g} s)"
                if self.saved_t is not None else "no periodic checkpoint was written before")
        try:
            save_checkpoint(sim, self.failure_path, failure=message)
        except Exception as e:  # the error being reported matters more than this one
            return f"Could not save the failing state ({e}); {last}."
        return (f"The failing state (positions and velocities after the failed step's "
                f"integration, time and step before it) is saved for inspection in "
                f"{self.failure_path}; {last}.")

    def state_dict(self) -> dict:
        """The schedule and metadata (the path is where the checkpoint is resumed from)."""
        return {"every_time": self.every_time, "next_time": self.next_time,
                "meta": dict(self.meta), "saved_t": self.saved_t, "saved_step": self.saved_step}

    def load_state_dict(self, state: dict) -> None:
        """Restore what ``state_dict`` returned."""
        self.every_time = state["every_time"]
        self.next_time = state["next_time"]
        self.meta = dict(state["meta"])
        self.saved_t, self.saved_step = state["saved_t"], state["saved_step"]
