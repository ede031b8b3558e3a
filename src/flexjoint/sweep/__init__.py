"""Robustness maps: parameter sweeps and Monte Carlo over any scenario field.

A sweep spec (TOML, see ``docs/sweeps.md``) names a *base* scenario (a scenario file or the paper preset), grid
*axes* over dotted scenario paths, an optional *Monte Carlo* block of randomly drawn parameters, a ``seed`` and the
``metrics`` to record. The runs are

    runs = (axis_1 values x axis_2 values x ... x axis_A values) x (Monte Carlo samples 0 .. N-1)

i.e. the grid is the Cartesian product of the axes and every grid point is run with the same N Monte Carlo draws
(common random numbers: two grid points see the same perturbed plants, so their difference is the effect of the
axes alone). Run ``index = grid_index * N + mc_index``; ``run_id`` is a SHA-1 of the base scenario, the index and
the run's parameter values, so a run keeps its id from one invocation to the next and a resumed sweep can skip
what is already on disk.

Everything is validated before the first run starts (paths, bounds, counts, distributions, metric names and every
generated scenario); errors are :class:`~flexjoint.errors.ConfigError` naming the field, the value and what is
allowed, and nothing is written to the output directory until the whole plan is valid.

Execution: :func:`run_sweep` cuts the runs still to do into batches (several runs per task, so scheduling overhead
stays small next to the simulation) and runs them on a local thread pool (the C engine releases the GIL) or on a
``dask.distributed`` cluster. Each completed batch becomes one Parquet file ``DIR/runs/part-*.parquet``, written to
a temporary name and renamed, so an interrupted sweep loses at most the batches that were in flight and a rerun
completes it with every run exactly once. A run that fails (e.g. :class:`~flexjoint.errors.SimulationDiverged`)
is a row with ``status = "failed"`` and its message.

The physics is not here: every run is :func:`flexjoint.simulate`, the metrics come from the C core's full-rate
accumulators in the Result's dataset, or from :func:`flexjoint.analysis.metrics.run_metrics` where that module
provides them.
"""

from __future__ import annotations

import contextlib
import copy
import glob
import hashlib
import itertools
import json
import math
import os
import sys
import time
import tomllib
import typing
from concurrent.futures import FIRST_COMPLETED, ThreadPoolExecutor, wait
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Dict, List, Optional, Sequence

import numpy as np

from .._atomic import atomic_path
from ..errors import ConfigError, FlexjointError
from ..config.presets import CASES, apply_case, match_case, paper_scenario
from ..config.scenario import Scenario, atomic_write_text

# ---------------------------------------------------------------------------------------------------- metrics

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
            # emf_ratio = peak |lambda0 omega_e| / ((4/3) U0)   [-]  (model.md §5)
            u0 = [jp.inverter.U0 for jp in result.scenario.plant.joints]
            out[name] = [float(e) / (4.0 / 3.0 * u) for e, u in zip(ds["peak_abs_emf"].values, u0)]
        elif name in _ACC_NAMES:
            var = ACCUMULATOR_METRICS.get(name, name)
            out[name] = [float(v) for v in ds[var].values]
        else:
            out[name] = [float(v) for v in rm[name].to_numpy(dtype=float)[:n]]
    return out


# ---------------------------------------------------------------------------------------------------- paths

_CASE_PATH = "case"


def _unwrap(tp):
    """Strip Optional[...] and Annotated[...] from a type annotation."""
    while True:
        origin = typing.get_origin(tp)
        if origin is typing.Annotated:
            tp = typing.get_args(tp)[0]
            continue
        if origin is typing.Union or (sys.version_info >= (3, 10) and origin is __import__("types").UnionType):
            args = [a for a in typing.get_args(tp) if a is not type(None)]
            if len(args) == 1:
                tp = args[0]
                continue
        return tp


def _is_model(tp) -> bool:
    from pydantic import BaseModel

    return isinstance(tp, type) and issubclass(tp, BaseModel)


def _union_models(tp) -> Optional[list]:
    origin = typing.get_origin(tp)
    if origin is typing.Union or (sys.version_info >= (3, 10) and origin is __import__("types").UnionType):
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        if args and all(_is_model(a) for a in args):
            return args
    return None


def check_path(path: str, where: str = "path") -> None:
    """Check a dotted path against the Scenario model: each segment must name a field of the model at that point
    (``plant.joints.0.motor.L``), a list index or ``*`` (all entries). Raises ConfigError naming the unknown
    segment and the names allowed there. ``case`` (a paper case a, b, c for every joint's reference) is special."""
    if not isinstance(path, str) or not path:
        raise ConfigError(f"{where} = {path!r}: must be a dotted scenario path such as 'plant.joints.*.k'")
    if path == _CASE_PATH:
        return
    segs = path.split(".")
    tp: Any = Scenario
    done: List[str] = []
    for seg in segs:
        tp = _unwrap(tp)
        here = ".".join(done) or "the scenario"
        if typing.get_origin(tp) in (list, List):
            if seg == "*" or (seg.isdigit()):
                tp = typing.get_args(tp)[0]
                done.append(seg)
                continue
            raise ConfigError(f"{where} = {path!r}: segment {seg!r} is not valid; {here} is a list: use an index "
                              f"(0, 1, ...) or '*' for every entry")
        variants = _union_models(tp)
        if variants is not None:
            fields: Dict[str, Any] = {}
            for v in variants:
                for k, f in v.model_fields.items():
                    fields.setdefault(k, f.annotation)
        elif _is_model(tp):
            fields = {k: f.annotation for k, f in tp.model_fields.items()}
        else:
            raise ConfigError(f"{where} = {path!r}: segment {seg!r} is not valid; {here} is a single value "
                              f"({getattr(tp, '__name__', tp)}) and has no fields")
        if seg not in fields:
            raise ConfigError(f"{where} = {path!r}: unknown segment {seg!r} after {here!r}; allowed there: "
                              f"{', '.join(sorted(fields))}")
        tp = fields[seg]
        done.append(seg)


def _locations(data: dict, path: str, where: str) -> List[tuple]:
    """Concrete locations (tuples of keys / list indices) that ``path`` addresses in the scenario dict ``data``."""
    segs = path.split(".")
    locs: List[tuple] = [()]
    for i, seg in enumerate(segs):
        last = i == len(segs) - 1
        nxt = []
        for loc in locs:
            node = _get(data, loc)
            here = ".".join(str(x) for x in loc) or "the scenario"
            if isinstance(node, list):
                if seg == "*":
                    nxt.extend(loc + (k,) for k in range(len(node)))
                else:
                    k = int(seg)
                    if not 0 <= k < len(node):
                        raise ConfigError(f"{where} = {path!r}: index {k} out of range; {here} has {len(node)} "
                                          f"entries (allowed 0..{len(node) - 1} or '*')")
                    nxt.append(loc + (k,))
            elif isinstance(node, dict):
                if seg not in node and not last:
                    raise ConfigError(f"{where} = {path!r}: {here}.{seg} is not set in the base scenario, so it has "
                                      f"no entries to address; set the whole of {here}.{seg} instead")
                nxt.append(loc + (seg,))
            else:
                raise ConfigError(f"{where} = {path!r}: {here} is a value ({node!r}), not a table or list")
        locs = nxt
    return locs


def _get(data, loc):
    for k in loc:
        data = data[k]
    return data


def _set(data: dict, loc: tuple, value) -> None:
    parent = _get(data, loc[:-1])
    key = loc[-1]
    # a controller's or reference's type: a new type starts from that type's defaults (its old fields would be
    # unknown to it); setting the type it already has keeps its fields
    if key == "type" and isinstance(parent, dict) and len(loc) >= 2 and loc[0] in ("controllers", "references"):
        if parent.get("type") != value:
            parent.clear()
    parent[key] = copy.deepcopy(value)


# ---------------------------------------------------------------------------------------------------- spec

_TOP_KEYS = {"name", "description", "base", "axis", "montecarlo", "seed", "metrics", "keep_timeseries",
             "batch_size", "success"}
_AXIS_KEYS = {"path", "values", "start", "stop", "num", "spacing", "name"}
_MC_KEYS = {"samples", "param"}
#: largest number of runs one sweep may describe (grid points x Monte Carlo samples)
MAX_RUNS = 10_000_000
_DIST_PARAMS = {"uniform": ("low", "high"), "normal": ("mean", "std"), "lognormal": ("median", "sigma")}
_MC_PARAM_KEYS = {"path", "distribution", "mean", "std", "median", "sigma", "low", "high", "truncate", "relative"}
_PRESET_KEYS = {"preset", "case", "controller", "stiffness", "supply_voltage", "settings"}


@dataclass
class Axis:
    """One grid axis: a dotted scenario ``path`` and its ``values`` (given, or start/stop/num linear or log)."""

    path: str
    values: list


@dataclass
class MCParam:
    """One Monte Carlo parameter.

    ``uniform``: low, high (the support). ``normal``: mean, std > 0. ``lognormal``: median > 0, sigma > 0 (the
    standard deviation of the logarithm), value = median exp(sigma z). Optional ``low``/``high`` truncate normal and
    lognormal draws, by resampling (``truncate = "resample"``, default: the exact truncated distribution) or
    clipping (``truncate = "clip"``: out-of-bound draws pile up on the bound). ``relative = true``: the draw
    multiplies the value the field has after the axes are applied (tolerances, e.g. normal mean 1 std 0.1);
    otherwise it replaces it. With '*' in the path every addressed entry gets the same draw.
    """

    path: str
    distribution: str
    args: tuple
    low: Optional[float] = None
    high: Optional[float] = None
    truncate: str = "resample"
    relative: bool = False

    @property
    def column(self) -> str:
        return "mc:" + self.path

    def draw(self, rng: np.random.Generator, n: int) -> np.ndarray:
        def raw(m):
            if self.distribution == "uniform":
                return rng.uniform(self.args[0], self.args[1], m)
            if self.distribution == "normal":
                return rng.normal(self.args[0], self.args[1], m)
            return self.args[0] * np.exp(self.args[1] * rng.standard_normal(m))

        x = raw(n)
        if self.distribution == "uniform" or (self.low is None and self.high is None):
            return x
        lo = -np.inf if self.low is None else self.low
        hi = np.inf if self.high is None else self.high
        if self.truncate == "clip":
            return np.clip(x, lo, hi)
        for _ in range(1000):
            bad = (x < lo) | (x > hi)
            if not bad.any():
                return x
            x[bad] = raw(int(bad.sum()))
        raise ConfigError(f"montecarlo.param {self.path!r}: fewer than 1 in 1000 draws of {self.distribution}"
                          f"{self.args} fall within low = {self.low}, high = {self.high}; widen the bounds")


@dataclass
class Run:
    index: int
    grid_index: int
    mc_index: int
    run_id: str
    seed: int
    params: Dict[str, Any]
    scenario: Scenario


@dataclass
class SweepSpec:
    """A parsed, validated sweep spec with its generated runs (``runs``)."""

    name: str
    text: str
    base: Scenario
    axes: List[Axis]
    mc_samples: int
    mc_params: List[MCParam]
    seed: int
    metrics: List[str]
    keep_timeseries: bool
    batch_size: Optional[int]
    success_metric: str
    success_percent: float
    preset_case: Optional[str] = None
    runs: List[Run] = field(default_factory=list)

    @property
    def axis_columns(self) -> List[str]:
        return [a.path for a in self.axes]

    @property
    def mc_columns(self) -> List[str]:
        return [p.column for p in self.mc_params]

    @property
    def use_run_metrics(self) -> bool:
        """Whether some requested metric comes from flexjoint.analysis.metrics.run_metrics (it wins where it has
        one)."""
        return bool((set(self.metrics) - _ACC_NAMES) & _run_metrics_columns(self.base))

    @property
    def record(self) -> bool:
        """Whether runs must record time series: for kept time series and for run_metrics (which reads them);
        the accumulator metrics need no recording."""
        return self.keep_timeseries or self.use_run_metrics

    @property
    def n_joints(self) -> int:
        return self.base.plant.n


def _num(v, where, integer=False):
    ok = isinstance(v, int) if integer else isinstance(v, (int, float))
    if isinstance(v, bool) or not ok or (isinstance(v, float) and not math.isfinite(v)):
        raise ConfigError(f"{where} = {v!r}: must be a finite {'integer' if integer else 'number'}")
    return v


def _check_keys(d: dict, allowed: set, where: str):
    if not isinstance(d, dict):
        raise ConfigError(f"{where} = {d!r}: must be a table")
    for k in d:
        if k not in allowed:
            raise ConfigError(f"{where}.{k}: unknown key; allowed: {', '.join(sorted(allowed))}")


def _parse_base(base, base_dir: Path):
    """The base scenario and, for the paper preset, its case."""
    if base is None:
        raise ConfigError("base: missing; give a scenario file path or { preset = \"paper\", case = \"a\", "
                          "controller = \"dsmc\", ... }")
    if isinstance(base, str):
        base = {"file": base}
    if not isinstance(base, dict):
        raise ConfigError(f"base = {base!r}: must be a scenario file path or a table")
    if "file" in base:
        _check_keys(base, {"file", "settings"}, "base")
        p = Path(base["file"])
        p = p if p.is_absolute() else base_dir / p
        sc = Scenario.load(p)
        if base.get("settings"):
            sc = sc.with_updates(settings=dict(sc.settings.model_dump(), **base["settings"]))
        return sc, None
    _check_keys(base, _PRESET_KEYS, "base")
    if base.get("preset") != "paper":
        raise ConfigError(f"base.preset = {base.get('preset')!r}: unknown; allowed: 'paper' (or give base.file)")
    from ..config.params import Settings

    settings = base.get("settings", {}) or {}
    _check_keys(settings, set(Settings.model_fields), "base.settings")
    case = base.get("case", "a")
    sc = paper_scenario(case, base.get("controller", "dsmc"),
                        stiffness=_num(base.get("stiffness", 10000.0), "base.stiffness"),
                        supply_voltage=_num(base.get("supply_voltage", 120.0), "base.supply_voltage"), **settings)
    return sc, case


def _parse_axis(a: dict, i: int) -> Axis:
    where = f"axis[{i}]"
    _check_keys(a, _AXIS_KEYS, where)
    path = a.get("path")
    check_path(path, f"{where}.path")
    if "values" in a:
        if any(k in a for k in ("start", "stop", "num", "spacing")):
            raise ConfigError(f"{where}: give either values or start/stop/num, not both")
        vals = a["values"]
        if not isinstance(vals, list) or not vals:
            raise ConfigError(f"{where}.values = {vals!r}: must be a non-empty list")
        if path == _CASE_PATH:
            for v in vals:
                if v not in CASES:
                    raise ConfigError(f"{where}.values: case {v!r} unknown; allowed: "
                                      f"{', '.join(repr(c) for c in CASES)}")
        return Axis(path, list(vals))
    missing = [k for k in ("start", "stop", "num") if k not in a]
    if missing:
        raise ConfigError(f"{where} ({path}): missing {', '.join(missing)}; give values = [...] or start, stop, num")
    start, stop = _num(a["start"], f"{where}.start"), _num(a["stop"], f"{where}.stop")
    num = _num(a["num"], f"{where}.num", integer=True)
    if num < 1 or num > MAX_RUNS:
        raise ConfigError(f"{where}.num = {num}: must be an integer from 1 to {MAX_RUNS}")
    spacing = a.get("spacing", "linear")
    if spacing not in ("linear", "log"):
        raise ConfigError(f"{where}.spacing = {spacing!r}: unknown; allowed: 'linear', 'log'")
    if num > 1 and start == stop:
        raise ConfigError(f"{where}: start = stop = {start} with num = {num}; give different start and stop")
    if spacing == "log":
        if start <= 0 or stop <= 0:
            raise ConfigError(f"{where}: spacing = 'log' needs start > 0 and stop > 0; got start = {start}, "
                              f"stop = {stop}")
        vals = np.geomspace(start, stop, num)
    else:
        vals = np.linspace(start, stop, num)
    return Axis(path, [float(v) for v in vals])


def _parse_mc_param(p: dict, i: int) -> MCParam:
    where = f"montecarlo.param[{i}]"
    _check_keys(p, _MC_PARAM_KEYS, where)
    path = p.get("path")
    check_path(path, f"{where}.path")
    if path == _CASE_PATH:
        raise ConfigError(f"{where}.path = 'case': the case is categorical; make it an axis, not a random draw")
    dist = p.get("distribution")
    if dist not in _DIST_PARAMS:
        raise ConfigError(f"{where}.distribution = {dist!r}: unknown; allowed: {', '.join(_DIST_PARAMS)}")
    names = _DIST_PARAMS[dist]
    for k in ("mean", "std", "median", "sigma"):
        if k in p and k not in names:
            raise ConfigError(f"{where}.{k}: not a parameter of {dist}; {dist} takes {', '.join(names)}")
    missing = [k for k in names if k not in p]
    if missing:
        raise ConfigError(f"{where} ({path}): {dist} needs {', '.join(names)}; missing {', '.join(missing)}")
    args = tuple(float(_num(p[k], f"{where}.{k}")) for k in names)
    low = float(_num(p["low"], f"{where}.low")) if "low" in p else None
    high = float(_num(p["high"], f"{where}.high")) if "high" in p else None
    if low is not None and high is not None and low >= high:
        raise ConfigError(f"{where} ({path}): low = {low} >= high = {high}; need low < high")
    if dist == "normal" and args[1] <= 0:
        raise ConfigError(f"{where}.std = {args[1]}: must be > 0")
    if dist == "lognormal":
        if args[0] <= 0:
            raise ConfigError(f"{where}.median = {args[0]}: must be > 0")
        if args[1] <= 0:
            raise ConfigError(f"{where}.sigma = {args[1]}: must be > 0")
    truncate = p.get("truncate", "resample")
    if truncate not in ("resample", "clip"):
        raise ConfigError(f"{where}.truncate = {truncate!r}: unknown; allowed: 'resample', 'clip'")
    relative = p.get("relative", False)
    if not isinstance(relative, bool):
        raise ConfigError(f"{where}.relative = {relative!r}: must be true or false")
    return MCParam(path, dist, args, low, high, truncate, relative)


def _column_values(vals: list):
    """Normalise one parameter column for Parquet: all numbers -> float, all bools -> bool, else strings."""
    if all(isinstance(v, bool) for v in vals):
        return vals, "bool"
    if all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in vals):
        return [float(v) for v in vals], "float64"
    return [v if isinstance(v, str) else json.dumps(v, sort_keys=True) for v in vals], "string"


def _run_id(base_hash: str, index: int, params: dict, seed: int) -> str:
    blob = json.dumps({"base": base_hash, "index": index, "params": params, "seed": seed}, sort_keys=True,
                      default=repr)
    return hashlib.sha1(blob.encode()).hexdigest()[:16]


def parse_spec(data: dict, base_dir: Path | str = ".", text: str = "") -> SweepSpec:
    """Validate a spec dict (as read from TOML) and generate its runs. ``base_dir``: where a relative base file
    path is resolved. Raises ConfigError before anything runs."""
    if not isinstance(data, dict):
        raise ConfigError("sweep spec must be a table")
    _check_keys(data, _TOP_KEYS, "spec")
    base, preset_case = _parse_base(data.get("base"), Path(base_dir))

    axes_raw = data.get("axis", [])
    if isinstance(axes_raw, dict):
        axes_raw = [axes_raw]
    axes = [_parse_axis(a, i) for i, a in enumerate(axes_raw)]
    seen = set()
    for a in axes:
        if a.path in seen:
            raise ConfigError(f"axis path {a.path!r} appears twice; merge the values into one axis")
        seen.add(a.path)

    mc = data.get("montecarlo")
    mc_samples, mc_params = 1, []
    if mc is not None:
        _check_keys(mc, _MC_KEYS, "montecarlo")
        mc_samples = _num(mc.get("samples", 1), "montecarlo.samples", integer=True)
        if mc_samples < 1 or mc_samples > MAX_RUNS:
            raise ConfigError(f"montecarlo.samples = {mc_samples}: must be an integer from 1 to {MAX_RUNS}")
        raw = mc.get("param", [])
        if isinstance(raw, dict):
            raw = [raw]
        mc_params = [_parse_mc_param(p, i) for i, p in enumerate(raw)]
        if len({p.path for p in mc_params}) != len(mc_params):
            raise ConfigError("montecarlo.param: a path appears twice; give each path once")
        if not mc_params and mc_samples > 1:
            raise ConfigError(f"montecarlo.samples = {mc_samples} but no montecarlo.param is given; add "
                              "[[montecarlo.param]] entries or drop [montecarlo]")
        # a draw that replaces (not scales) a value an axis sets would silently undo the axis
        base_data = base.to_dict()
        axis_locs = {}
        for i, a in enumerate(axes):
            if a.path != _CASE_PATH:
                for loc in _locations(base_data, a.path, f"axis[{i}].path"):
                    axis_locs.setdefault(loc, a.path)
        for k, p in enumerate(mc_params):
            if p.relative:
                continue
            for loc in _locations(base_data, p.path, f"montecarlo.param[{k}].path"):
                if loc in axis_locs:
                    raise ConfigError(f"montecarlo.param[{k}].path = {p.path!r} sets a value that axis "
                                      f"{axis_locs[loc]!r} also sets, so the draw would replace the axis value; "
                                      "use relative = true (the draw scales the axis value) or another path")

    seed = _num(data.get("seed", 0), "seed", integer=True)
    if seed < 0:
        raise ConfigError(f"seed = {seed}: must be an integer >= 0")
    metrics = data.get("metrics", DEFAULT_METRICS)
    if not isinstance(metrics, list) or not metrics or not all(isinstance(m, str) for m in metrics):
        raise ConfigError(f"metrics = {metrics!r}: must be a non-empty list of metric names")
    avail = set(available_metrics(base))
    for m in metrics:
        if m not in avail:
            raise ConfigError(f"metrics: unknown metric {m!r}; allowed: {', '.join(sorted(avail))}")
    keep = data.get("keep_timeseries", False)
    if not isinstance(keep, bool):
        raise ConfigError(f"keep_timeseries = {keep!r}: must be true or false")
    batch = data.get("batch_size")
    if batch is not None and _num(batch, "batch_size", integer=True) < 1:
        raise ConfigError(f"batch_size = {batch}: must be an integer >= 1")
    succ = data.get("success", {}) or {}
    _check_keys(succ, {"metric", "within_percent"}, "success")
    s_metric = succ.get("metric", "rms_error_steady")
    if s_metric not in avail:
        raise ConfigError(f"success.metric = {s_metric!r}: unknown metric; allowed: {', '.join(sorted(avail))}")
    s_pct = _num(succ.get("within_percent", 5.0), "success.within_percent")
    if s_pct <= 0:
        raise ConfigError(f"success.within_percent = {s_pct}: must be > 0")
    if s_metric not in metrics:
        metrics = list(metrics) + [s_metric]

    n_grid = 1
    for a in axes:
        n_grid *= max(1, len(a.values))
    if n_grid * mc_samples > MAX_RUNS:
        raise ConfigError(f"the sweep has {n_grid} grid points x {mc_samples} Monte Carlo samples = "
                          f"{n_grid * mc_samples} runs; allowed at most {MAX_RUNS}: split it into several sweeps")
    spec = SweepSpec(name=str(data.get("name", "sweep")), text=text, base=base, axes=axes, mc_samples=mc_samples,
                     mc_params=mc_params, seed=seed, metrics=list(metrics), keep_timeseries=keep, batch_size=batch,
                     success_metric=s_metric, success_percent=float(s_pct), preset_case=preset_case)
    spec.runs = _generate(spec)
    return spec


def load_spec(path: str | os.PathLike) -> SweepSpec:
    """Read and validate a sweep spec TOML file (a relative base file is resolved against the spec's folder)."""
    p = Path(path)
    try:
        text = p.read_text()
    except FileNotFoundError:
        raise ConfigError(f"sweep spec not found: {p}") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise ConfigError(f"{p}: not valid TOML: {e}") from None
    return parse_spec(data, p.resolve().parent, text)


def _generate(spec: SweepSpec) -> List[Run]:
    """Every run of the sweep, validated (pydantic) up front."""
    base_dict = spec.base.to_dict()
    base_hash = hashlib.sha1(spec.base.to_toml().encode()).hexdigest()
    # the Monte Carlo draws: one stream per parameter, from the spec seed
    draws = {}
    for k, p in enumerate(spec.mc_params):
        rng = np.random.default_rng(np.random.SeedSequence([spec.seed, 1, k]))
        draws[p.path] = p.draw(rng, spec.mc_samples)
    grid = list(itertools.product(*[a.values for a in spec.axes])) if spec.axes else [()]
    # axes that set a case or a type go first, so fields of the new controller/reference can be set after them
    order = sorted(range(len(spec.axes)), key=lambda i: (spec.axes[i].path != _CASE_PATH,
                                                          not spec.axes[i].path.endswith(".type")))
    runs: List[Run] = []
    # paths the spec sets itself: a sensing seed set by an axis or a Monte Carlo parameter is not overwritten
    sets_sensing_seed = any(p.startswith("sensing.") and p.endswith(".seed")
                            for p in [a.path for a in spec.axes] + [q.path for q in spec.mc_params])
    for g, point in enumerate(grid):
        for m in range(spec.mc_samples):
            index = g * spec.mc_samples + m
            data = copy.deepcopy(base_dict)
            params: Dict[str, Any] = {}
            for i in order:
                a, v = spec.axes[i], point[i]
                params[a.path] = v
                if a.path == _CASE_PATH:
                    apply_case(data, v)
                    continue
                for loc in _locations(data, a.path, f"axis[{i}].path"):
                    _set(data, loc, v)
            for k, p in enumerate(spec.mc_params):
                x = float(draws[p.path][m])
                params[p.column] = x
                for loc in _locations(data, p.path, f"montecarlo.param[{k}].path"):
                    if p.relative:
                        cur = _get(data, loc)
                        if isinstance(cur, bool) or not isinstance(cur, (int, float)):
                            raise ConfigError(f"montecarlo.param[{k}] ({p.path}): relative = true needs a number "
                                              f"there; the scenario has {cur!r}")
                        _set(data, loc, cur * x)
                    else:
                        _set(data, loc, x)
            # the noise seed of Monte Carlo sample m: the same at every grid point (common random numbers), so that
            # grid points differ by their axis values only; it seeds every joint's sensors (the core mixes in the
            # joint index) unless the spec sets a sensing seed itself
            seed = int(np.random.SeedSequence([spec.seed, 2, m]).generate_state(1)[0])  # uint32: fits int64
            if not sets_sensing_seed and isinstance(data.get("sensing"), list):
                for s in data["sensing"]:
                    if isinstance(s, dict):
                        s["seed"] = seed
            run_id = _run_id(base_hash, index, params, seed)
            data["name"] = f"{spec.name}-{run_id}"
            try:
                sc = Scenario.build(data)
            except ConfigError as e:
                desc = ", ".join(f"{k} = {v!r}" for k, v in params.items())
                raise ConfigError(f"sweep run {index} ({desc}) is not a valid scenario: {e}") from None
            runs.append(Run(index, g, m, run_id, seed, params, sc))
    return runs


# ---------------------------------------------------------------------------------------------------- running

_FIXED_COLUMNS = [("run_id", "string"), ("index", "int64"), ("grid_index", "int64"), ("mc_index", "int64"),
                  ("seed", "int64"), ("status", "string"), ("error", "string"), ("error_type", "string"),
                  ("failed_at", "float64"), ("elapsed", "float64"), ("controller", "string"), ("case", "string")]


def _run_case(sc: Scenario, spec_case: Optional[str], params: dict) -> str:
    if _CASE_PATH in params:
        return str(params[_CASE_PATH])
    return match_case([r.model_dump(exclude_none=True) for r in sc.references]) or ""


def _ref_amplitude(ref) -> float:
    """Scale of a reference for the 'tracks within X %' maps [N m]: |amplitude| (+|offset|) or max |values|."""
    if ref.type == "step":
        return abs(ref.amplitude)
    if ref.type == "sine":
        return abs(ref.amplitude) + abs(ref.offset)
    return float(np.max(np.abs(ref.values)))


def _schema(spec: SweepSpec):
    import pyarrow as pa

    types = {"string": pa.string(), "int64": pa.int64(), "float64": pa.float64(), "bool": pa.bool_()}
    cols = list(_FIXED_COLUMNS)
    fixed = {n for n, _ in _FIXED_COLUMNS}
    for a in spec.axes:
        if a.path not in fixed:  # the 'case' axis is the fixed 'case' column
            cols.append((a.path, _column_values(a.values)[1]))
    for p in spec.mc_params:
        cols.append((p.column, "float64"))
    for j in range(1, spec.n_joints + 1):
        cols.append((f"ref_amplitude.j{j}", "float64"))
    for m in spec.metrics:
        for j in range(1, spec.n_joints + 1):
            cols.append((f"{m}.j{j}", "float64"))
    return pa.schema([(n, types[t]) for n, t in cols])


def _task(run: Run, spec: SweepSpec) -> dict:
    """What a worker needs for one run (plain data: it crosses process boundaries under dask)."""
    row = dict(run_id=run.run_id, index=run.index, grid_index=run.grid_index, mc_index=run.mc_index, seed=run.seed,
               controller=",".join(sorted({c.type for c in run.scenario.controllers})),
               case=_run_case(run.scenario, spec.preset_case, run.params))
    for a in spec.axes:
        v = run.params[a.path]
        row[a.path] = v if _column_values(a.values)[1] != "string" else _column_values([v])[0][0]
        if _column_values(a.values)[1] == "float64":
            row[a.path] = float(v)
    for p in spec.mc_params:
        row[p.column] = run.params[p.column]
    for j, ref in enumerate(run.scenario.references, start=1):
        row[f"ref_amplitude.j{j}"] = _ref_amplitude(ref)
    return dict(row=row, scenario=run.scenario.to_dict())


def run_batch(tasks: List[dict], metrics: List[str], record: bool, keep_timeseries: bool,
              use_run_metrics: bool = False) -> List[tuple]:
    """Run a batch of sweep tasks one after another; returns ``[(row, dataset or None), ...]``. A run that raises is
    a row with ``status = "failed"``, its message and exception type (and, if it diverged, the time [s])."""
    from ..errors import SimulationDiverged
    from ..sim.runner import simulate

    out = []
    for t in tasks:
        row = dict(t["row"])
        t0 = time.perf_counter()
        ds = None
        try:
            sc = Scenario.build(t["scenario"])
            res = simulate(sc, record=record)
            for m, vals in _extract_metrics(res, metrics, use_rm=use_run_metrics).items():
                for j, v in enumerate(vals, start=1):
                    row[f"{m}.j{j}"] = v
            row.update(status="ok", error="", error_type="", failed_at=math.nan)
            ds = res.dataset if keep_timeseries else None
        except Exception as e:  # noqa: BLE001 - every failure is recorded, the sweep goes on
            row.update(status="failed", error=str(e), error_type=type(e).__name__,
                       failed_at=e.t if isinstance(e, SimulationDiverged) else math.nan)
        row["elapsed"] = time.perf_counter() - t0
        out.append((row, ds))
    return out


def _parts(out_dir: Path) -> List[Path]:
    return sorted(Path(p) for p in glob.glob(str(out_dir / "runs" / "part-*.parquet")))


def completed_run_ids(out_dir: str | os.PathLike) -> List[str]:
    """run_ids present in the Parquet parts under ``out_dir`` (with repeats, if any: there should be none)."""
    import pyarrow.parquet as pq

    ids: List[str] = []
    for p in _parts(Path(out_dir)):
        try:
            ids.extend(pq.read_table(p, columns=["run_id"]).column("run_id").to_pylist())
        except Exception as e:  # noqa: BLE001
            raise FlexjointError(f"cannot read {p}: {e}; delete that file and rerun to redo its runs") from None
    return ids


def read_results(out_dir: str | os.PathLike):
    """All rows of a sweep's Parquet dataset as a pandas DataFrame, ordered by run index."""
    import pandas as pd
    import pyarrow as pa
    import pyarrow.parquet as pq

    parts = _parts(Path(out_dir))
    if not parts:
        return pd.DataFrame()
    tab = pa.concat_tables([pq.read_table(p) for p in parts], promote_options="default")
    df = tab.to_pandas().sort_values("index", kind="stable")
    # a run is recorded once (run_sweep holds a lock on the folder); should a part file have been copied in twice,
    # the first row of each run_id stands
    return df.drop_duplicates("run_id", keep="first").reset_index(drop=True)


def _write_part(out_dir: Path, rows: List[dict], schema) -> Path:
    import pyarrow as pa
    import pyarrow.parquet as pq

    runs = out_dir / "runs"
    runs.mkdir(parents=True, exist_ok=True)
    first = min(r["index"] for r in rows)
    name = f"part-{first:07d}-{rows[0]['run_id'][:8]}-{os.getpid()}-{time.time_ns() % 10**9:09d}.parquet"
    table = pa.Table.from_pylist(rows, schema=schema)
    with atomic_path(runs / name, prefix=".part-") as tmp:
        pq.write_table(table, tmp)
    return runs / name


def _batches(items: list, size: int) -> List[list]:
    return [items[i:i + size] for i in range(0, len(items), size)]


def run_sweep(spec, out_dir, jobs: Optional[int] = None, scheduler=None, progress: bool = True,
              batch_size: Optional[int] = None, on_batch: Optional[Callable[[Path, List[dict]], None]] = None):
    """Run a sweep and return all its rows (pandas DataFrame, one row per run, ordered by index).

    ``spec``: a :class:`SweepSpec`, a spec file path or a spec dict. ``out_dir``: the output folder; runs already
    there (same run_ids) are skipped, so rerunning an interrupted sweep completes it. ``jobs``: local threads
    (default: number of cores). ``scheduler``: a dask.distributed scheduler address or Client; then the batches run
    on that cluster. ``batch_size``: runs per task (default: the spec's, else about four tasks per worker, at most
    16 runs). ``on_batch(path, rows)``: called after each batch file is written (an exception from it stops the
    sweep like an interruption). Writes ``runs/part-*.parquet``, ``spec.toml``, ``summary.csv`` and, with
    keep_timeseries, ``timeseries/<run_id>.nc``.
    """
    if not isinstance(spec, SweepSpec):
        spec = load_spec(spec) if isinstance(spec, (str, os.PathLike)) else parse_spec(spec)
    try:
        import pyarrow  # noqa: F401
    except ImportError:
        raise FlexjointError("sweeps write Parquet and need pyarrow: pip install 'flexjoint[sweep]'") from None
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    with _folder_lock(out_dir):
        return _run_sweep(spec, out_dir, jobs, scheduler, progress, batch_size, on_batch)


@contextlib.contextmanager
def _folder_lock(out_dir: Path):
    """Hold an exclusive lock on ``out_dir`` for a whole sweep: a second sweep on the same folder at the same time
    would record runs twice and could delete the other's temporary part file."""
    try:
        import fcntl
    except ImportError:  # pragma: no cover - not POSIX: no lock, one sweep per folder is then the user's job
        yield
        return
    f = open(out_dir / ".sweep.lock", "a")
    try:
        try:
            fcntl.flock(f.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise FlexjointError(f"another sweep is running in {out_dir} (it holds {out_dir / '.sweep.lock'}); "
                                 "wait for it or choose another output folder") from None
        yield
    finally:
        f.close()


def _run_sweep(spec: "SweepSpec", out_dir: Path, jobs, scheduler, progress, batch_size, on_batch):
    out_dir = Path(out_dir)
    expected = {r.run_id for r in spec.runs}
    done_ids = set(completed_run_ids(out_dir)) if out_dir.exists() else set()
    stray = done_ids - expected
    if stray:
        raise ConfigError(f"--out {out_dir} already holds {len(stray)} runs that are not part of this sweep (another "
                          "spec or base scenario); choose another output folder or delete its runs/")
    todo = [r for r in spec.runs if r.run_id not in done_ids]
    if done_ids:
        import pyarrow.parquet as pq

        have = set(pq.read_schema(_parts(out_dir)[0]).names)
        missing = [n for n in _schema(spec).names if n not in have]
        if missing:
            raise ConfigError(f"--out {out_dir} holds runs of this sweep recorded without {', '.join(missing)}; "
                              "the metrics list changed since: choose another output folder, or delete its runs/ to "
                              "redo every run with the new metrics")
    if jobs is not None and jobs < 1:
        raise ConfigError(f"jobs = {jobs}: must be >= 1")

    # left by a killed sweep: never renamed, so unused (no other sweep is writing here: we hold the folder's lock)
    for tmp in glob.glob(str(out_dir / "runs" / ".part-*.tmp")):
        os.unlink(tmp)
    atomic_write_text(out_dir / "spec.toml", spec.text or _spec_to_toml(spec))
    schema = _schema(spec)
    record = spec.record

    client = own_client = None
    if scheduler is not None:
        try:
            from distributed import Client
        except ImportError:
            raise FlexjointError("--scheduler needs dask.distributed: pip install 'flexjoint[sweep]'") from None
        if isinstance(scheduler, Client):
            client = scheduler
        else:
            client = own_client = Client(scheduler)
        workers = max(1, sum(client.nthreads().values()))
    else:
        workers = jobs or os.cpu_count() or 1
    size = batch_size or spec.batch_size or max(1, min(16, math.ceil(len(todo) / (4 * workers))))
    batches = [[_task(r, spec) for r in b] for b in _batches(todo, size)]

    from tqdm import tqdm

    bar = tqdm(total=len(spec.runs), initial=len(spec.runs) - len(todo), unit="run", desc=spec.name,
               disable=not progress, file=sys.stderr)

    def finish(results):
        rows = [r for r, _ in results]
        if spec.keep_timeseries:
            from ..sim.result import write_netcdf

            for row, ds in results:
                if ds is not None:
                    write_netcdf(ds, out_dir / "timeseries" / f"{row['run_id']}.nc")
        path = _write_part(out_dir, rows, schema)
        bar.update(len(rows))
        if on_batch is not None:
            on_batch(path, rows)

    args = (spec.metrics, record, spec.keep_timeseries, spec.use_run_metrics)
    try:
        if client is not None:
            from distributed import as_completed

            futs = [client.submit(run_batch, b, *args, pure=False) for b in batches]
            try:
                for fut in as_completed(futs):
                    finish(fut.result())
            finally:
                client.cancel([f for f in futs if not f.done()])
        else:
            with ThreadPoolExecutor(max_workers=workers) as ex:
                pending = {ex.submit(run_batch, b, *args) for b in batches}
                try:
                    while pending:
                        doneset, pending = wait(pending, return_when=FIRST_COMPLETED)
                        for f in doneset:
                            finish(f.result())
                finally:
                    for f in pending:
                        f.cancel()
    finally:
        bar.close()
        if own_client is not None:
            own_client.close()

    df = read_results(out_dir)
    atomic_write_text(out_dir / "summary.csv", summarize(df, spec).to_csv(index=False))
    return df


def _spec_to_toml(spec: SweepSpec) -> str:
    import tomli_w

    data = {"name": spec.name, "base": {"file": "base_scenario.toml"}, "seed": spec.seed, "metrics": spec.metrics,
            "keep_timeseries": spec.keep_timeseries,
            "axis": [{"path": a.path, "values": a.values} for a in spec.axes]}
    if spec.mc_params:
        data["montecarlo"] = {"samples": spec.mc_samples, "param": [
            dict(path=p.path, distribution=p.distribution, relative=p.relative, truncate=p.truncate,
                 **dict(zip(_DIST_PARAMS[p.distribution], p.args)),
                 **({"low": p.low} if p.low is not None else {}), **({"high": p.high} if p.high is not None else {}))
            for p in spec.mc_params]}
    return tomli_w.dumps(data)


def tracks_within(df, spec: SweepSpec):
    """Boolean Series: the run is ok and, on every joint, ``success.metric`` <= within_percent % of that joint's
    reference amplitude."""
    ok = df["status"] == "ok"
    for j in range(1, spec.n_joints + 1):
        amp = df[f"ref_amplitude.j{j}"].where(df[f"ref_amplitude.j{j}"] > 0)
        ok &= (df[f"{spec.success_metric}.j{j}"] <= spec.success_percent / 100.0 * amp).fillna(False)
    return ok


def summarize(df, spec: SweepSpec):
    """One row per grid point: number of runs and failures, the fraction that tracks within the success bound
    and, per metric and joint, the median and (with Monte Carlo) the 5 % and 95 % quantiles over the samples."""
    import pandas as pd

    if df.empty:
        return pd.DataFrame()
    keys = ["grid_index", "controller", "case"] + spec.axis_columns
    keys = list(dict.fromkeys(keys))
    d = df.copy()
    d["_failed"] = d["status"] != "ok"
    d["_tracks"] = tracks_within(d, spec)
    rows = []
    for key, g in d.groupby(keys, sort=True, dropna=False):
        row = dict(zip(keys, key if isinstance(key, tuple) else (key,)))
        row["n_runs"] = len(g)
        row["n_failed"] = int(g["_failed"].sum())
        row[f"tracks_within_{spec.success_percent:g}pct"] = float(g["_tracks"].mean())
        okg = g[~g["_failed"]]
        for m in spec.metrics:
            for j in range(1, spec.n_joints + 1):
                c = f"{m}.j{j}"
                v = okg[c]
                row[f"{c}.median"] = float(v.median()) if len(v) else math.nan
                if spec.mc_samples > 1:
                    row[f"{c}.q05"] = float(v.quantile(0.05)) if len(v) else math.nan
                    row[f"{c}.q95"] = float(v.quantile(0.95)) if len(v) else math.nan
        rows.append(row)
    return pd.DataFrame(rows)
