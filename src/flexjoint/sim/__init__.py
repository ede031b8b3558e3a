"""The simulation layer: running validated scenarios in the C core (:func:`simulate`, :func:`simulate_many`) and
stepping a run by hand (:class:`Simulator`), and their outcome as labelled data (:class:`Result`, netCDF)."""

from .result import Result, write_netcdf
from .runner import simulate, simulate_many
from .stepper import Simulator

__all__ = ["Result", "Simulator", "simulate", "simulate_many", "write_netcdf"]
