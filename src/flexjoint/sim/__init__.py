"""The simulation layer: running validated scenarios in the C core (:func:`simulate`, :func:`simulate_many`) and
their outcome as labelled data (:class:`Result`, netCDF)."""

from .runner import Result, simulate, simulate_many, write_netcdf

__all__ = ["Result", "simulate", "simulate_many", "write_netcdf"]
