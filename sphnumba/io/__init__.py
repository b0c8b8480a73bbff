"""Output: HDF5 time series."""
