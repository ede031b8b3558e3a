"""The analysis layer: metrics of a run (:mod:`.metrics`), figures (:mod:`.plotting`, :mod:`.bode`), frequency
responses and linear models (:mod:`.frequency`, :mod:`.linear`; docs/bandwidth.md). General: nothing here knows the
seed paper's study. ``Result.plot()`` and ``Result.metrics()`` call :func:`.plotting.plot_result` and
:func:`.metrics.run_metrics`."""

from .frequency import FrequencyResponse, bandwidth_metrics, frequency_response
from .linear import linear_model, linear_prediction
from .metrics import run_metrics

__all__ = ["FrequencyResponse", "bandwidth_metrics", "frequency_response", "linear_model", "linear_prediction",
           "run_metrics"]
