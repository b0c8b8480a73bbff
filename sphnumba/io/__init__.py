"""Output: HDF5 time series (ours), ParaView series (.pvd + .vtu), PySPH's HDF5 layout."""

from .hdf5 import HDF5Writer, Results, load
from .pysph import PySPHWriter, export_pysph, read_pysph, scene_from_pysph
from .vtk import VTKWriter, export_vtk

__all__ = ["HDF5Writer", "Results", "load", "VTKWriter", "export_vtk", "PySPHWriter",
           "export_pysph", "read_pysph", "scene_from_pysph"]
