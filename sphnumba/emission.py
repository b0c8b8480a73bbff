"""Emitters at run time: layers of new fluid particles between steps, and the growth of
the fluid's capacity they need.

``EmitterSet`` holds, for each of the scene's emitters (``sphnumba.scene.emitters``),
its layer lattice and the jet's travel since the last layer. After each step the travel
grows by speed * dt; every time it reaches dx a layer enters, placed travel - dx past the
nozzle plane (where a layer that crossed the plane that long ago would be), so
consecutive layers are dx apart along the jet. New particles get the jet velocity, mass
rho0 dx^d, density rho0, pressure and every other field zero, and the next ids (ids stay
0 .. n-1). All layers due in a step are written with one host-to-device copy per field.

When the new particles do not fit, the capacity doubles (``reserve_fluid``): every
field, the neighbour search's per-particle arrays and the solver's scratch arrays are
reallocated, so reallocations happen about log2(final / initial count) times.
"""

from __future__ import annotations

import math

import numpy as np

from .scene.emitters import nozzle_lattice, plane_basis


def reserve_fluid(sim, needed: int, exact: bool = False) -> bool:
    """Make room for ``needed`` fluid particles in ``sim``: if they do not fit, grow the
    capacity to max(2 x capacity, needed) (``exact``: to ``needed``) and reallocate the
    fluid's fields, the neighbour search's and the solver's per-particle arrays.
    Returns whether it reallocated."""
    f = sim.fluid
    if needed <= f.capacity:
        return False
    capacity = needed if exact else max(2 * f.capacity, needed)
    f.reserve(capacity)
    for part in ("neigh", "solver"):
        obj = getattr(sim, part, None)
        if obj is not None:
            obj.resize(capacity)
    return True


class EmitterSet:
    """The emitters of a running Simulation and their state (see the module docstring).

    n_initial: the fluid particles the scene starts with (emitted ids follow them).
    """

    def __init__(self, scene, n_initial: int):
        self.dim = scene.dim
        self.emitters = list(scene.emitters)
        self.mass = scene.fluid.rho0 * scene.dx**scene.dim
        self.rho0 = scene.fluid.rho0
        self.dx = scene.dx
        self.lattices = [nozzle_lattice(scene.dim, scene.dx, e.size) for e in self.emitters]
        self.bases = [plane_basis(e.unit_direction) for e in self.emitters]
        self.n_initial = int(n_initial)
        #: jet travel since the last layer [m]; starting at dx, a layer enters at t = 0
        self.travel = [self.dx] * len(self.emitters)
        #: layers emitted by each emitter
        self.layers = [0] * len(self.emitters)
        #: particles emitted so far (all emitters)
        self.emitted = 0

    @property
    def max_speed(self) -> float:
        """The fastest exit speed [m/s] (the time step must resolve it from the start)."""
        return max(e.speed for e in self.emitters)

    def due_count(self) -> int:
        """Particles that enter without any further travel (the layers due now)."""
        total = 0
        for lat, travel, done in zip(self.lattices, self.travel, self.layers, strict=True):
            due = math.floor(travel / self.dx)
            total += lat.emitted(done + due) - lat.emitted(done)
        return total

    def _due_layers(self) -> list[tuple[int, float]]:
        """(emitter, distance past the nozzle [m]) of each layer due, oldest first."""
        due = []
        for k in range(len(self.emitters)):
            while self.travel[k] >= self.dx:
                self.travel[k] -= self.dx
                due.append((k, self.travel[k]))
        return due

    def start(self, sim) -> None:
        """Emit the layers due at the start into ``sim.fluid``, which this set then
        reports on (called before the search and solver exist; the fluid's capacity
        already holds them: ``due_count``)."""
        self.fluid = sim.fluid
        self._emit(sim, self._due_layers())

    def emit(self, sim, dt: float) -> int:
        """After a step of ``dt`` [s]: advance each jet by speed * dt and add the layers
        that entered; returns the number of particles added."""
        for k, e in enumerate(self.emitters):
            self.travel[k] += e.speed * dt
        return self._emit(sim, self._due_layers())

    def _emit(self, sim, due: list[tuple[int, float]]) -> int:
        if not due:
            return 0
        pos, vel = [], []
        for k, past in due:
            e = self.emitters[k]
            off = self.bases[k] @ self.lattices[k].coords(self.layers[k])
            u = e.unit_direction[:, None]
            pos.append(np.asarray(e.position)[:, None] + off + past * u)
            vel.append(np.broadcast_to(e.speed * u, off.shape))
            self.layers[k] += 1
        pos = np.concatenate(pos, axis=1)
        vel = np.concatenate(vel, axis=1)
        k = pos.shape[1]
        f = sim.fluid
        reserve_fluid(sim, f.n + k)
        first = self.n_initial + self.emitted
        f.append({"pos": pos, "vel": vel, "m": np.full(k, self.mass),
                  "rho": np.full(k, self.rho0), "id": np.arange(first, first + k)})
        self.emitted += k
        neigh = getattr(sim, "neigh", None)
        if neigh is not None:
            neigh.count_changed()
        return k

    # -- restart ----------------------------------------------------------------------
    def state_dict(self) -> dict:
        """The jets' travel [m], layer counts, particles emitted, and the fluid's count,
        capacity and reallocation count (so a resumed run grows at the same steps)."""
        return {"travel": [float(x) for x in self.travel], "layers": list(self.layers),
                "emitted": self.emitted, "n_initial": self.n_initial,
                "n": self.fluid.n, "capacity": self.fluid.capacity,
                "reallocations": self.fluid.reallocations}

    def prepare_restore(self, sim, state: dict) -> None:
        """Before a restart loads the saved fields: grow the fluid to the saved capacity
        and set its count, so that the saved arrays fit."""
        reserve_fluid(sim, int(state["capacity"]), exact=True)
        sim.fluid.set_count(int(state["n"]))
        sim.neigh.count_changed()

    def load_state_dict(self, state: dict) -> None:
        """Restore what ``state_dict`` returned (after ``prepare_restore``)."""
        if len(state["travel"]) != len(self.emitters):
            raise ValueError(f"the saved state has {len(state['travel'])} emitters, this "
                             f"scene {len(self.emitters)}")
        self.travel = [float(x) for x in state["travel"]]
        self.layers = [int(x) for x in state["layers"]]
        self.emitted = int(state["emitted"])
        self.n_initial = int(state["n_initial"])
        self.fluid.reallocations = int(state["reallocations"])
