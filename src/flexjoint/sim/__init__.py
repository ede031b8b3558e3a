"""The simulation layer: running validated scenarios in the C core (:func:`simulate`, :func:`simulate_many`) and
their outcome as labelled data (:class:`Result`, netCDF)."""

from .result import Result, write_netcdf
from .runner import simulate, simulate_many

__all__ = ["Result", "simulate", "simulate_many", "write_netcdf"]
