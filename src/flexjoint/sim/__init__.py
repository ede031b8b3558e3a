"""The simulation layer: running validated scenarios in the C core (:func:`simulate`, :func:`simulate_many`) and
stepping a run by hand (:class:`Simulator`, with controllers written in Python: :class:`PyController`), and their
outcome as labelled data (:class:`Result`, netCDF)."""

from .pycontrol import ControllerEnv, Measurement, PyController
from .result import Result, write_netcdf
from .runner import simulate, simulate_many
from .stepper import Simulator

__all__ = ["ControllerEnv", "Measurement", "PyController", "Result", "Simulator", "simulate", "simulate_many", "write_netcdf"]
