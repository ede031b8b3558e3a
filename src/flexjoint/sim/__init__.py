"""The simulation layer: running validated scenarios in the C core (:func:`simulate`, :func:`simulate_many`) and
stepping a run by hand (:class:`Simulator`, with controllers written in Python: :class:`PyController`), and their
outcome as labelled data (:class:`Result`, netCDF); what a serial arm's scenario may leave out, filled in
(:func:`complete`), and the tuning rules applied (:func:`tune`)."""

from ..core.complete import complete, tune
from .pycontrol import ControllerEnv, Measurement, PyController
from .result import Result, write_netcdf
from .runner import RatingWarning, simulate, simulate_many
from .stepper import Simulator

__all__ = ["ControllerEnv", "Measurement", "PyController", "RatingWarning", "Result", "Simulator", "complete",
           "simulate", "simulate_many", "tune", "write_netcdf"]
