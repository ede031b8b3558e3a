"""The metrics a sweep can record: the C core's full-rate accumulators (read from the Result's dataset), the
emf_ratio derived from them, and the shape metrics of :func:`flexjoint.analysis.metrics.run_metrics`."""

from __future__ import annotations

from typing import Dict, List, Optional, Sequence

from ..analysis.feasibility import MARGINS, simulated_margins
from ..analysis.metrics import UNITS, emf_ratio, run_metrics
from ..config.scenario import Scenario

#: metric name -> variable of the Result dataset (per joint) that holds it; computed in the C core at every sample
ACCUMULATOR_METRICS = {
    "rms_error": "rms_error_full",
    "rms_error_steady": "rms_error_steady_full",
    "max_error_steady": "max_error_steady_full",
    "peak_iq": "peak_abs_iq",
    "peak_emf": "peak_abs_emf",
    "emf_over_fraction": "emf_over_fraction",
    "sliding_lost_fraction": "sliding_lost_fraction",
    "switching_rate": "switching_rate",
    "n_transitions": "n_transitions",
    "dq_clipped_fraction": "dq_clipped_fraction",
    "energy_in": "energy_in",
    "energy_loss": "energy_loss",
}
#: metrics derived here from accumulators: emf_ratio = peak |lambda0 omega_e| / ((4/3) U0)  [-]
DERIVED_METRICS = ("emf_ratio",)
DEFAULT_METRICS = ["rms_error", "rms_error_steady", "max_error_steady", "peak_iq", "emf_ratio",
                   "sliding_lost_fraction", "switching_rate"]
#: the margins of docs/check.md (limit / demand, >= 1 feasible) from a run's records, and the smallest of a joint's
#: (``min_margin``): ``<margin>_margin`` for each of flexjoint.analysis.feasibility.MARGINS
MARGIN_METRICS = [f"{m}_margin" for m in MARGINS] + ["min_margin"]
#: dataset variables accepted under their own names too (e.g. ``rms_error_full``)
_RAW_VARS = set(ACCUMULATOR_METRICS.values())
_ACC_NAMES = set(ACCUMULATOR_METRICS) | set(DERIVED_METRICS) | _RAW_VARS


#: labels and scenario parameters among run_metrics' columns: not metrics
_NOT_METRICS = {"run", "status", "message", "controller", "joint", "reference", "stiffness", "supply_voltage",
                "duration", "sample_time", "t_steady"}


def _run_metrics_columns() -> set:
    """The numeric result columns of :func:`flexjoint.analysis.metrics.run_metrics` (its ``UNITS``), labels and
    scenario parameters (run, stiffness, ...) left out."""
    return set(UNITS) - _NOT_METRICS


def available_metrics(base: Optional[Scenario] = None) -> List[str]:
    """Names accepted in a spec's ``metrics`` list: the accumulator metrics, and with a ``base`` scenario the
    shape metrics of run_metrics too (they need its recorded time series)."""
    names = set(ACCUMULATOR_METRICS) | set(DERIVED_METRICS) | _RAW_VARS | set(MARGIN_METRICS)
    if base is not None:
        names |= _run_metrics_columns()
    return sorted(names)


def _extract_metrics(result, names: Sequence[str], use_rm: bool) -> Dict[str, List[float]]:
    """metric name -> one value per joint. Metrics the C core accumulates at every sample (and the emf_ratio made
    from them) are the result's per-joint values (Result.per_joint: the dataset's variables, without building the
    dataset), as flexjoint.analysis.metrics.run_metrics reads them; every other metric
    (overshoot, settling_time, delay, ...) comes from run_metrics, which reads the recorded time series."""
    n = result.scenario.plant.n
    out: Dict[str, List[float]] = {}
    rm = None
    if use_rm and any(m not in _ACC_NAMES and m not in MARGIN_METRICS for m in names):
        rm = run_metrics(result).sort_values("joint").reset_index(drop=True)
    margins = None
    if any(m in MARGIN_METRICS for m in names):
        margins = simulated_margins(result).pivot(index="joint", columns="margin", values="value").sort_index()
    for name in names:
        if name in MARGIN_METRICS:
            if name == "min_margin":
                out[name] = [float(v) for v in margins.min(axis=1, skipna=True).values]
            else:
                out[name] = [float(v) for v in margins[name[:-len("_margin")]].values]
        elif name == "emf_ratio":
            # emf_ratio = peak |lambda0 omega_e| / ((4/3) U0)   [-]  (docs/model.md §5, inverter)
            out[name] = [emf_ratio(float(e), float(u)) for e, u in zip(result.per_joint("peak_abs_emf"),
                                                                         result.per_joint("u_max"))]
        elif name in _ACC_NAMES:
            var = ACCUMULATOR_METRICS.get(name, name)
            out[name] = [float(v) for v in result.per_joint(var)]
        else:
            out[name] = [float(v) for v in rm[name].to_numpy(dtype=float)[:n]]
    return out
