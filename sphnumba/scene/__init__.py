"""Scene description: what a case needs (geometry, material, forces)."""

from .emitters import Emitter
from .particles import ParticleScene
from .scene import BoxTank, Fluid, FluidBlock, Scene, SceneError

__all__ = ["Scene", "Fluid", "FluidBlock", "BoxTank", "SceneError", "ParticleScene",
           "Emitter"]
