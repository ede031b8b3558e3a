"""The simulation layer: running validated scenarios in the C core (:func:`simulate`, :func:`simulate_many`, the latter
in batched lanes where scenarios share a structure), stepping a run by hand (:class:`Simulator`) or many of one
structure side by side (:class:`BatchSimulator`), and their outcome as labelled data (:class:`Result`, netCDF)."""

from .result import Result, write_netcdf
from .runner import simulate, simulate_many
from .lanes import BatchSimulator
from .stepper import Simulator

__all__ = ["BatchSimulator", "Result", "Simulator", "simulate", "simulate_many", "write_netcdf"]
