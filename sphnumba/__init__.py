"""sphnumba: SPH fluids (WCSPH, PCISPH, IISPH) on the CPU and the GPU with Numba.

Importing this package never imports numba-cuda or touches a GPU driver.
"""
# ruff: noqa: E402

from . import _import_guard

_import_guard.install()

from .io.hdf5 import HDF5Writer, Results, load
from .scene import BoxTank, Fluid, FluidBlock, MeshError, Scene, SceneError, Solid
from .scene.cases import CASES, make_case
from .simulation import Simulation, SimulationError

__version__ = "0.1.0"

__all__ = [
    "Scene", "Fluid", "FluidBlock", "BoxTank", "SceneError", "Solid", "MeshError",
    "Simulation", "SimulationError", "HDF5Writer", "Results", "load",
    "CASES", "make_case", "__version__",
]
