"""The simulation layer: running validated scenarios in the C core (:func:`simulate`, :func:`simulate_many`, the latter
in batched lanes where scenarios share a structure), stepping a run by hand (:class:`Simulator`, with controllers
written in Python: :class:`PyController`) or many of one structure side by side (:class:`BatchSimulator`), and their
outcome as labelled data (:class:`Result`, netCDF); what a serial arm's scenario may leave out, filled in
(:func:`complete`), and the tuning rules applied (:func:`tune`)."""

from ..core.complete import complete, tune
from .pycontrol import ControllerEnv, Measurement, PyController
from .result import Result, write_netcdf
from .runner import RatingWarning, simulate, simulate_many
from .lanes import BatchSimulator
from .stepper import Simulator

__all__ = ["BatchSimulator", "ControllerEnv", "Measurement", "PyController", "RatingWarning", "Result", "Simulator",
           "complete", "simulate", "simulate_many", "tune", "write_netcdf"]
