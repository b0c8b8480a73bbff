"""Scene description: what a case needs (geometry, material, forces)."""

from .emitters import Emitter
from .mesh import MeshError
from .obstacles import BoxObstacle
from .particles import ParticleScene
from .scene import BoxTank, Fluid, FluidBlock, Scene, SceneError
from .solids import Solid, data_mesh

__all__ = ["Scene", "Fluid", "FluidBlock", "BoxTank", "SceneError", "ParticleScene", "Solid",
           "MeshError", "data_mesh", "Emitter", "BoxObstacle"]
