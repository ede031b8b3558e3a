"""The analysis layer: metrics of a run (:mod:`.metrics`) and figures (:mod:`.plotting`). General: nothing here
simulates, and nothing knows the seed paper's study beyond the case labels of :mod:`flexjoint.config.presets`."""

from ..sim.result import register_view
from .metrics import run_metrics


def _plot(result, **kw):
    # matplotlib is loaded on the first plot, not with the package
    from .plotting import plot_result

    return plot_result(result, **kw)


# Result.plot() and Result.metrics() (the simulation layer below does not import this one)
register_view("metrics", run_metrics)
register_view("plot", _plot)

# frequency responses (docs/bandwidth.md): flexjoint.analysis.frequency_response(scenario, joint=..., ...)
from .frequency import FrequencyResponse, bandwidth_metrics, frequency_response  # noqa: E402
from .linear import linear_model, linear_prediction  # noqa: E402
