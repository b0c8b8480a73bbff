"""sphnumba: SPH fluids (WCSPH, PCISPH, IISPH) on the CPU and the GPU with Numba.

Importing this package never imports numba-cuda or touches a GPU driver.
"""
# ruff: noqa: E402

from . import _import_guard

_import_guard.install()

from .io.hdf5 import HDF5Writer, Results, load
from .io.pysph import PySPHWriter, scene_from_pysph
from .io.vtk import VTKWriter
from .scene import BoxTank, Fluid, FluidBlock, MeshError, ParticleScene, Scene, SceneError, Solid
from .scene.cases import CASES, make_case
from .scene.files import RunSettings, SceneFileError, load_scene_file, save_scene_file
from .simulation import Simulation, SimulationError

__version__ = "0.1.0"

__all__ = [
    "Scene", "Fluid", "FluidBlock", "BoxTank", "SceneError", "ParticleScene", "Solid",
    "MeshError",
    "Simulation", "SimulationError", "HDF5Writer", "Results", "load",
    "VTKWriter", "PySPHWriter", "scene_from_pysph",
    "CASES", "make_case", "load_scene_file", "save_scene_file", "RunSettings",
    "SceneFileError", "__version__",
]
