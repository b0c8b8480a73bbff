"""Outflow: fluid particles that leave the domain are removed instead of stopping the run.

A scene with ``Scene(outflow=True)`` lets water leave: a splash that flies over the side
walls of an open tank (the MARIN dam break's tank has no roof), a jet that runs off the
picture. Without it a particle outside ``Scene.domain`` is an error (the run stops and
names it). The integrator counts the particles outside the domain or NaN in every step
(its statistics, copied to the host anyway); only in a step that counted some does
``Outflow.remove`` look at the particles: one host copy of pos and vel, the kept
particles moved to the front in their (Z-)order by one device permutation of every
permuted field, the count lowered and the neighbour search told to rebuild. A NaN is
still an error: it is a failure of the method, not water leaving.

The removed particles' count and mass are kept (``removed``, ``mass_removed``), reported
by ``Simulation.describe`` and saved in checkpoints.
"""

from __future__ import annotations

import numpy as np


class Outflow:
    """The removal of particles that left the domain, and its tally."""

    def __init__(self, fluid) -> None:
        #: the fluid's ParticleSet
        self.fluid = fluid
        #: particles removed so far
        self.removed = 0
        #: their mass [kg]
        self.mass_removed = 0.0

    def remove(self, sim) -> int:
        """Remove the fluid particles of ``sim`` outside its domain; returns how many.

        Returns 0 (removes nothing) when any particle's position or velocity is not
        finite, or when every particle left: the caller reports those as failures.
        """
        f = sim.fluid
        pos, vel = f.host("pos"), f.host("vel")
        if not (np.isfinite(pos).all() and np.isfinite(vel).all()):
            return 0
        lo, hi = sim._check_bounds
        inside = np.all((pos >= lo[:, None]) & (pos < hi[:, None]), axis=0)
        keep, gone = np.flatnonzero(inside), np.flatnonzero(~inside)
        if gone.size == 0 or keep.size == 0:
            return 0
        self.mass_removed += float(f.host("m")[gone].sum())
        order = np.concatenate([keep, gone]).astype(np.int32)
        f.permute(sim.be.asarray(order))
        f.set_count(keep.size)
        sim.neigh.count_changed()
        self.removed += int(gone.size)
        return int(gone.size)

    # -- restart ----------------------------------------------------------------------
    def state_dict(self) -> dict:
        """The tally and the fluid's count (which a restart must set before loading)."""
        return {"removed": self.removed, "mass_removed": self.mass_removed, "n": self.fluid.n}

    def prepare_restore(self, sim, state: dict) -> None:
        """Before a restart loads the saved fields: lower the fluid's count to the saved
        one, so that the saved arrays fit."""
        sim.fluid.set_count(int(state["n"]))
        sim.neigh.count_changed()

    def load_state_dict(self, state: dict) -> None:
        """Restore what ``state_dict`` returned (after ``prepare_restore``)."""
        self.removed = int(state["removed"])
        self.mass_removed = float(state["mass_removed"])

