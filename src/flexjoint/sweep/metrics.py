"""The metrics a sweep can record: the C core's full-rate accumulators (read from the Result's dataset), the
emf_ratio derived from them, and the shape metrics of :func:`flexjoint.analysis.metrics.run_metrics`."""

from __future__ import annotations

from typing import Dict, List, Optional, Sequence

from ..analysis.metrics import emf_ratio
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
#: dataset variables accepted under their own names too (e.g. ``rms_error_full``)
_RAW_VARS = set(ACCUMULATOR_METRICS.values())
_ACC_NAMES = set(ACCUMULATOR_METRICS) | set(DERIVED_METRICS) | _RAW_VARS


def _metrics_module():
    """flexjoint.analysis.metrics if it exists and provides run_metrics, else None (imported lazily)."""
    try:
        from ..analysis import metrics as mod
    except ImportError:
        return None
    return mod if hasattr(mod, "run_metrics") else None


_RM_COLUMNS: Optional[set] = None


_NOT_METRICS = {"run", "status", "message", "case", "controller", "joint", "reference", "stiffness",
                "supply_voltage", "duration", "sample_time", "t_steady"}


def _run_metrics_columns(base: Scenario) -> set:
    """Numeric result columns of flexjoint.analysis.metrics.run_metrics (empty if the module is not there).

    Taken from the module's ``UNITS`` (its numeric columns) or ``COLUMNS``, else by calling run_metrics on a
    20-sample run of the base scenario; labels and scenario parameters (run, case, stiffness, ...) are not
    metrics."""
    global _RM_COLUMNS
    if _RM_COLUMNS is not None:
        return _RM_COLUMNS
    mod = _metrics_module()
    cols: set = set()
    if mod is not None:
        for attr in ("UNITS", "COLUMNS", "METRICS", "METRIC_NAMES"):
            v = getattr(mod, attr, None)
            if isinstance(v, (list, tuple, dict, set)) and v:
                cols = set(v)
                break
        else:
            from ..sim.runner import simulate

            s = base.settings
            probe = base.with_updates(settings=dict(s.model_dump(), duration=20 * s.sample_time))
            try:
                df = mod.run_metrics(simulate(probe))
                cols = {c for c in df.columns if df[c].dtype.kind in "fiu"}
            except Exception:  # noqa: BLE001 - a broken metrics module must not stop sweeps on accumulators
                cols = set()
    _RM_COLUMNS = cols - _NOT_METRICS
    return _RM_COLUMNS


def available_metrics(base: Optional[Scenario] = None) -> List[str]:
    """Names accepted in a spec's ``metrics`` list."""
    names = set(ACCUMULATOR_METRICS) | set(DERIVED_METRICS) | _RAW_VARS
    if base is not None:
        names |= _run_metrics_columns(base)
    return sorted(names)


def _extract_metrics(result, names: Sequence[str], use_rm: bool) -> Dict[str, List[float]]:
    """metric name -> one value per joint. Metrics the C core accumulates at every sample (and the emf_ratio made
    from them) are read from the dataset, as flexjoint.analysis.metrics.run_metrics itself does; every other metric
    (overshoot, settling_time, delay, ...) comes from run_metrics, which reads the recorded time series."""
    ds = result.dataset
    n = ds.sizes["joint"]
    out: Dict[str, List[float]] = {}
    rm = None
    if use_rm and any(m not in _ACC_NAMES for m in names):
        mod = _metrics_module()
        if mod is not None:
            rm = mod.run_metrics(result)
            if "joint" in rm.columns:
                rm = rm.sort_values("joint").reset_index(drop=True)
    for name in names:
        if name == "emf_ratio":
            # emf_ratio = peak |lambda0 omega_e| / ((4/3) U0)   [-]  (docs/model.md §2, inverter)
            out[name] = [emf_ratio(float(e), float(u)) for e, u in zip(ds["peak_abs_emf"].values, ds["u_max"].values)]
        elif name in _ACC_NAMES:
            var = ACCUMULATOR_METRICS.get(name, name)
            out[name] = [float(v) for v in ds[var].values]
        else:
            out[name] = [float(v) for v in rm[name].to_numpy(dtype=float)[:n]]
    return out
