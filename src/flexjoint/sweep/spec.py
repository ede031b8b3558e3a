"""A sweep spec: its parts (:class:`Axis`, :class:`MCParam`), the validated whole (:class:`SweepSpec`), and
:func:`read_spec`, which checks a spec dict (as read from TOML) field by field with errors that name the field, the
value and what is allowed."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Dict, List, Optional

import numpy as np

from ..config.controllers import resolve_sources
from ..config.settings import Settings
from ..config.presets import CASES, SCENARIO_PRESETS
from ..config.scenario import Scenario
from ..errors import ConfigError
from .metrics import _ACC_NAMES, DEFAULT_METRICS, MARGIN_METRICS, _run_metrics_columns, available_metrics
from .paths import _CASE_PATH, _locations, check_path

_TOP_KEYS = {"name", "description", "base", "axis", "montecarlo", "seed", "metrics", "keep_timeseries",
             "batch_size", "success"}
_AXIS_KEYS = {"path", "values", "start", "stop", "num", "spacing", "name"}
_MC_KEYS = {"samples", "param"}
#: largest number of runs one sweep may describe (grid points x Monte Carlo samples)
MAX_RUNS = 10_000_000
_DIST_PARAMS = {"uniform": ("low", "high"), "normal": ("mean", "std"), "lognormal": ("median", "sigma")}
_MC_PARAM_KEYS = {"path", "distribution", "mean", "std", "median", "sigma", "low", "high", "truncate", "relative"}
#: keys of a preset base besides the preset's own parameters
_BASE_KEYS = {"preset", "settings", "reference", "references"}


@dataclass
class Axis:
    """One grid axis: a dotted scenario ``path`` and its ``values`` (given, or start/stop/num linear or log)."""

    path: str
    values: list
    #: start/stop/num/spacing when the values were generated (spec_to_toml writes these, not millions of values)
    gen: Optional[dict] = None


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
    runs: List[Run] = field(default_factory=list)
    #: success.tracks_within: an absolute bound of the success metric in its own unit (replaces the percentage)
    success_abs: Optional[float] = None
    #: success.at_least: the bound success_abs is a lower one (a margin, docs/check.md: metric >= bound on every
    #: joint) instead of an upper one
    success_at_least: bool = False

    @property
    def success_label(self) -> str:
        """'within 0.5 N m', 'within 5 %' or 'at least 1'."""
        if self.success_at_least:
            return f"at least {self.success_abs:g}"
        if self.success_abs is not None:
            from ..analysis.metrics import UNITS

            return f"within {self.success_abs:g} {UNITS.get(self.success_metric, '')}".rstrip()
        return f"within {self.success_percent:g} %"

    @property
    def success_column(self) -> str:
        """The summary column of the success fraction: tracks_within_5pct, tracks_within_0.5Nm, at_least_1."""
        if self.success_at_least:
            return f"at_least_{self.success_abs:g}"
        if self.success_abs is not None:
            from ..analysis.metrics import UNITS

            return f"tracks_within_{self.success_abs:g}{UNITS.get(self.success_metric, '').replace(' ', '')}"
        return f"tracks_within_{self.success_percent:g}pct"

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
        return bool((set(self.metrics) - _ACC_NAMES) & _run_metrics_columns())

    @property
    def use_margins(self) -> bool:
        """Whether some requested metric is a margin of docs/check.md (computed from the records)."""
        return bool(set(self.metrics) & set(MARGIN_METRICS))

    @property
    def record(self) -> bool:
        """Whether runs must record time series: for kept time series, for run_metrics and the margins (which read
        them); the accumulator metrics need no recording."""
        return self.keep_timeseries or self.use_run_metrics or self.use_margins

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


def _preset_parameters(builder) -> tuple:
    """(required, optional) keyword parameters of a preset's builder, the settings fields left out (they come from
    ``base.settings``)."""
    import inspect

    required, optional = [], []
    for name, p in inspect.signature(builder).parameters.items():
        if p.kind in (p.VAR_KEYWORD, p.VAR_POSITIONAL) or name in Settings.model_fields:
            continue
        (required if p.default is p.empty else optional).append(name)
    return tuple(required), tuple(optional)


def _parse_base(base, base_dir: Path) -> Scenario:
    """The base scenario. A sweep names its base: a scenario file, or a preset of
    :data:`flexjoint.config.presets.SCENARIO_PRESETS` with the parameters it requires (no preset, case or controller
    is taken for granted)."""
    names = ", ".join(repr(n) for n in SCENARIO_PRESETS)
    if base is None:
        raise ConfigError(f"base: missing; give a scenario file path, or a preset ({names}) with its parameters, e.g. "
                          "{ preset = \"paper\", case = \"a\", controller = \"dsmc\" }")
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
        return sc
    preset = base.get("preset")
    if preset is None:
        raise ConfigError(f"base.preset: missing; allowed: {names} (or give base.file)")
    if not isinstance(preset, str) or preset not in SCENARIO_PRESETS:
        raise ConfigError(f"base.preset = {preset!r}: unknown; allowed: {names} (or give base.file)")
    builder = SCENARIO_PRESETS[preset]
    required, optional = _preset_parameters(builder)
    _check_keys(base, _BASE_KEYS | set(required) | set(optional), "base")
    missing = [k for k in required if k not in base]
    if missing:
        raise ConfigError(f"base: the preset {preset!r} needs {', '.join(required)}; missing: {', '.join(missing)}")
    settings = base.get("settings", {}) or {}
    _check_keys(settings, set(Settings.model_fields), "base.settings")
    fields = {k: base[k] for k in (*required, *optional) if k in base}
    try:
        sc = builder(**fields, **settings)
    except ConfigError as e:  # the preset names the parameter; say where it was given
        raise ConfigError(f"base (preset {preset!r}): {e}") from None
    # base.reference (one table for every joint) or base.references (one per joint) replace the case's references
    if "reference" in base and "references" in base:
        raise ConfigError("base: give reference (every joint) or references (one per joint), not both")
    if "reference" in base or "references" in base:
        refs = base.get("references") or [base["reference"]] * sc.plant.n
        if not isinstance(refs, list) or not all(isinstance(r, dict) for r in refs):
            raise ConfigError("base.references: must be a list of tables, one per joint (or give base.reference)")
        ref0 = refs[0]
        if isinstance(ref0, dict) and set(ref0) <= {"type", "amplitude", "frequency", "phase", "offset", "t_step"}:
            # fields left out keep the case's values: base.reference = { frequency = 5.0 } changes the frequency
            cur = [r.model_dump() for r in sc.references]
            refs = [dict(c, **r) if r.get("type", c["type"]) == c["type"] else r for c, r in zip(cur, refs)]
        sc = sc.with_updates(references=refs)
    return sc


def _axis_size(a, i: int) -> int:
    """The number of values axis ``i`` will have, from its ``values`` or ``num`` alone (nothing generated); 1 for
    an entry that _parse_axis will refuse."""
    if not isinstance(a, dict):
        return 1
    if isinstance(a.get("values"), list):
        return max(1, len(a["values"]))
    num = a.get("num")
    return num if isinstance(num, int) and not isinstance(num, bool) and 1 <= num <= MAX_RUNS else 1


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
    return Axis(path, vals.astype(float).tolist(), gen=dict(start=start, stop=stop, num=num, spacing=spacing))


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
    if dist == "uniform" and not (args[0] < args[1] and math.isfinite(args[1] - args[0])):
        raise ConfigError(f"{where} ({path}): uniform low = {args[0]:g}, high = {args[1]:g}; allowed: low < high with "
                          "a finite width high - low")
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


def read_spec(data: dict, base_dir: Path | str = ".", text: str = "") -> SweepSpec:
    """Validate a spec dict (as read from TOML) into a :class:`SweepSpec` without its runs (see
    :func:`flexjoint.sweep.plan.parse_spec`). ``base_dir``: where a relative base file path is resolved. Raises
    ConfigError before anything runs."""
    if not isinstance(data, dict):
        raise ConfigError("sweep spec must be a table")
    _check_keys(data, _TOP_KEYS, "spec")
    # a C controller's source, in the base or in an axis value, is relative to the spec's folder
    data = resolve_sources(data, Path(base_dir).resolve())
    base = _parse_base(data.get("base"), Path(base_dir))

    axes_raw = data.get("axis", [])
    if isinstance(axes_raw, dict):
        axes_raw = [axes_raw]
    if not isinstance(axes_raw, list):
        raise ConfigError(f"axis = {axes_raw!r}: must be a table or a list of tables ([[axis]])")
    # the run count from the axes' sizes before any value is generated: 20 axes of num = 1e7 would otherwise
    # build 2e8 values (gigabytes) before the count is refused
    sizes = [_axis_size(a, i) for i, a in enumerate(axes_raw)]
    n_grid = math.prod(sizes)
    if n_grid > MAX_RUNS:
        shown = " x ".join(str(z) for z in sizes[:8]) + (" x ..." if len(sizes) > 8 else "")
        raise ConfigError(f"the axes have {shown} = {n_grid:.3g} grid points; allowed at most {MAX_RUNS} runs: "
                          "split the sweep into several, or use fewer values per axis")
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
    _check_keys(succ, {"metric", "within_percent", "tracks_within", "at_least"}, "success")
    s_metric = succ.get("metric", "rms_error_steady")
    if s_metric not in avail:
        raise ConfigError(f"success.metric = {s_metric!r}: unknown metric; allowed: {', '.join(sorted(avail))}")
    s_pct = _num(succ.get("within_percent", 5.0), "success.within_percent")
    if s_pct <= 0:
        raise ConfigError(f"success.within_percent = {s_pct}: must be > 0")
    if s_metric not in metrics:
        metrics = list(metrics) + [s_metric]
    s_abs = _tracks_within(succ, s_metric) if "tracks_within" in succ else None
    at_least = "at_least" in succ
    if at_least:
        if "tracks_within" in succ or "within_percent" in succ:
            raise ConfigError("success: give at_least (a lower bound, for a margin) or tracks_within / within_percent "
                              "(upper bounds), not both")
        s_abs = float(_num(succ["at_least"], "success.at_least"))
        if not np.isfinite(s_abs):
            raise ConfigError(f"success.at_least = {succ['at_least']!r}: must be a finite number")

    n_grid = 1
    for a in axes:
        n_grid *= max(1, len(a.values))
    if n_grid * mc_samples > MAX_RUNS:
        raise ConfigError(f"the sweep has {n_grid} grid points x {mc_samples} Monte Carlo samples = "
                          f"{n_grid * mc_samples} runs; allowed at most {MAX_RUNS}: split it into several sweeps")
    spec = SweepSpec(name=str(data.get("name", "sweep")), text=text, base=base, axes=axes, mc_samples=mc_samples,
                     mc_params=mc_params, seed=seed, metrics=list(metrics), keep_timeseries=keep, batch_size=batch,
                     success_metric=s_metric, success_percent=float(s_pct),
                     success_abs=s_abs, success_at_least=at_least)
    return spec


def _tracks_within(succ: dict, metric: str) -> float:
    """success.tracks_within: "0.5 N m" (a number and the metric's unit) or a bare number in that unit."""
    from ..analysis.metrics import UNITS

    v = succ["tracks_within"]
    unit = UNITS.get(metric, "")
    if "within_percent" in succ:
        raise ConfigError("success: give tracks_within (an absolute bound) or within_percent, not both")
    if isinstance(v, str):
        parts = v.strip().split(None, 1)
        try:
            num = float(parts[0])
        except (ValueError, IndexError):
            raise ConfigError(f"success.tracks_within = {v!r}: must be a number and the unit of {metric}, "
                              f"e.g. \"0.5 {unit}\"") from None
        given = parts[1].strip() if len(parts) > 1 else ""
        if given.replace(" ", "") != unit.replace(" ", ""):
            raise ConfigError(f"success.tracks_within = {v!r}: the unit must be that of {metric}, {unit!r}")
    else:
        num = float(_num(v, "success.tracks_within"))
    if not (num > 0) or not np.isfinite(num):
        raise ConfigError(f"success.tracks_within = {v!r}: must be a finite number > 0 [{unit}]")
    return num


def spec_to_toml(spec: SweepSpec) -> str:
    """The spec as TOML, for a spec that was given as data rather than read from a file (base: the written
    ``base_scenario.toml``)."""
    import tomli_w

    data = {"name": spec.name, "base": {"file": "base_scenario.toml"}, "seed": spec.seed, "metrics": spec.metrics,
            "keep_timeseries": spec.keep_timeseries,
            "axis": [{"path": a.path, **(a.gen if a.gen else {"values": a.values})} for a in spec.axes]}
    if spec.mc_params:
        data["montecarlo"] = {"samples": spec.mc_samples, "param": [
            dict(path=p.path, distribution=p.distribution, relative=p.relative, truncate=p.truncate,
                 **dict(zip(_DIST_PARAMS[p.distribution], p.args)),
                 **({"low": p.low} if p.low is not None else {}), **({"high": p.high} if p.high is not None else {}))
            for p in spec.mc_params]}
    return tomli_w.dumps(data)
