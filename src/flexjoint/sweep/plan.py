"""The runs of a sweep: the grid (Cartesian product of the axes) times the Monte Carlo samples, each a validated
scenario with a stable ``run_id``; and what a worker needs for one run (:func:`_task`)."""

from __future__ import annotations

import copy
import hashlib
import json
import os
from pathlib import Path
from collections.abc import Sequence
from typing import Any, Dict, Iterator, List, Optional

import numpy as np

from ..config._toml import read_toml
from ..config.presets import apply_case, match_case
from ..config.scenario import Scenario
from ..errors import ConfigError
from .paths import _CASE_PATH, _get, _locations, _set
from .spec import Run, SweepSpec, read_spec
from .store import _axis_kind, _column_values

def _run_id(base_hash: str, index: int, params: dict, seed: int) -> str:
    blob = json.dumps({"base": base_hash, "index": index, "params": params, "seed": seed}, sort_keys=True,
                      default=repr)
    return hashlib.sha1(blob.encode()).hexdigest()[:16]


def parse_spec(data: dict, base_dir: Path | str = ".", text: str = "") -> SweepSpec:
    """Validate a spec dict (as read from TOML) and generate its runs. ``base_dir``: where a relative base file
    path is resolved. Raises ConfigError before anything runs."""
    spec = read_spec(data, base_dir, text)
    spec.runs = _generate(spec)
    return spec


def load_spec(path: str | os.PathLike) -> SweepSpec:
    """Read and validate a sweep spec TOML file (a relative base file is resolved against the spec's folder)."""
    p = Path(path)
    data, text = read_toml(p, "sweep spec")
    return parse_spec(data, p.resolve().parent, text)


#: sweeps of at most this many runs are generated and validated whole when the spec is read; larger ones are
#: planned lazily (each run built when its batch is submitted), so memory stays bounded whatever the run count
EAGER_RUNS = 20_000
#: runs of a lazily planned sweep validated up front: the first, the last and evenly spaced ones in between
SAMPLE_RUNS = 200


class Runs(Sequence):
    """The runs of a sweep, in order: ``len()``, indexing and iteration build each :class:`Run` (a validated
    scenario) on demand; a small sweep keeps them (see EAGER_RUNS). ``run_id(i)`` gives a run's id without building
    its scenario."""

    def __init__(self, spec: SweepSpec):
        self.spec = spec
        self._base_dict = spec.base.to_dict()
        self._base_hash = hashlib.sha1(spec.base.to_toml().encode()).hexdigest()
        # the Monte Carlo draws: one stream per parameter, from the spec seed
        self._draws = {}
        for k, p in enumerate(spec.mc_params):
            rng = np.random.default_rng(np.random.SeedSequence([spec.seed, 1, k]))
            self._draws[p.path] = p.draw(rng, spec.mc_samples)
        self._sizes = [len(a.values) for a in spec.axes]
        self._n_grid = int(np.prod(self._sizes)) if spec.axes else 1
        # axes that set a case or a type go first, so fields of the new controller/reference can be set after them
        self._order = sorted(range(len(spec.axes)), key=lambda i: (spec.axes[i].path != _CASE_PATH,
                                                                   not spec.axes[i].path.endswith(".type")))
        # paths the spec sets itself: a sensing seed set by an axis or a Monte Carlo parameter is not overwritten
        self._sets_sensing_seed = any(p.startswith("sensing.") and p.endswith(".seed")
                                      for p in [a.path for a in spec.axes] + [q.path for q in spec.mc_params])
        self._seeds = {}
        self._cache: Optional[List[Run]] = None
        n = len(self)
        if n <= EAGER_RUNS:
            self._cache = [self._build(i) for i in range(n)]
        else:
            for i in sorted({0, n - 1, *np.linspace(0, n - 1, SAMPLE_RUNS).astype(np.int64).tolist()}):
                self._build(int(i))

    def __len__(self) -> int:
        return self._n_grid * self.spec.mc_samples

    def __getitem__(self, i):
        if isinstance(i, slice):
            return [self[k] for k in range(*i.indices(len(self)))]
        n = len(self)
        if isinstance(i, bool) or not isinstance(i, (int, np.integer)):
            raise TypeError(f"run indices are integers, not {type(i).__name__}")
        i = int(i) + n if i < 0 else int(i)
        if not 0 <= i < n:
            raise IndexError(f"run {i} of a sweep of {n} runs")
        return self._cache[i] if self._cache is not None else self._build(i)

    def __iter__(self) -> Iterator[Run]:
        if self._cache is not None:
            return iter(self._cache)
        return (self._build(i) for i in range(len(self)))

    # ------------------------------------------------------------------ one run
    def _point(self, g: int) -> tuple:
        """The g-th grid point of itertools.product(*axes) (the last axis varies fastest)."""
        idx = []
        for size in reversed(self._sizes):
            g, r = divmod(g, size)
            idx.append(r)
        idx.reverse()
        return tuple(a.values[k] for a, k in zip(self.spec.axes, idx))

    def _seed(self, m: int) -> int:
        # the noise seed of Monte Carlo sample m: the same at every grid point (common random numbers), so that
        # grid points differ by their axis values only
        if m not in self._seeds:
            if len(self._seeds) > 4096:
                self._seeds.clear()
            self._seeds[m] = int(np.random.SeedSequence([self.spec.seed, 2, m]).generate_state(1)[0])  # uint32
        return self._seeds[m]

    def _params(self, i: int) -> Dict[str, Any]:
        spec = self.spec
        g, m = divmod(i, spec.mc_samples)
        point = self._point(g)
        params: Dict[str, Any] = {}
        for k in self._order:
            params[spec.axes[k].path] = point[k]
        for p in spec.mc_params:
            params[p.column] = float(self._draws[p.path][m])
        return params

    def run_id(self, i: int) -> str:
        return _run_id(self._base_hash, i, self._params(i), self._seed(i % self.spec.mc_samples))

    def _build(self, index: int) -> Run:
        spec = self.spec
        g, m = divmod(index, spec.mc_samples)
        params = self._params(index)
        data = copy.deepcopy(self._base_dict)
        for i in self._order:
            a = spec.axes[i]
            v = params[a.path]
            if a.path == _CASE_PATH:
                apply_case(data, v)
                continue
            for loc in _locations(data, a.path, f"axis[{i}].path"):
                _set(data, loc, v)
        for k, p in enumerate(spec.mc_params):
            x = params[p.column]
            for loc in _locations(data, p.path, f"montecarlo.param[{k}].path"):
                if p.relative:
                    cur = _get(data, loc)
                    if isinstance(cur, bool) or not isinstance(cur, (int, float)):
                        raise ConfigError(f"montecarlo.param[{k}] ({p.path}): relative = true needs a number "
                                          f"there; the scenario has {cur!r}")
                    _set(data, loc, cur * x)
                else:
                    _set(data, loc, x)
        # the Monte Carlo sample's seed seeds every joint's sensors (the core mixes in the joint index) unless the
        # spec sets a sensing seed itself
        seed = self._seed(m)
        if not self._sets_sensing_seed and isinstance(data.get("sensing"), list):
            for s in data["sensing"]:
                if isinstance(s, dict):
                    s["seed"] = seed
        run_id = _run_id(self._base_hash, index, params, seed)
        data["name"] = f"{spec.name}-{run_id}"
        try:
            sc = Scenario.build(data)
        except ConfigError as e:
            desc = ", ".join(f"{k} = {v!r}" for k, v in params.items())
            raise ConfigError(f"sweep run {index} ({desc}) is not a valid scenario: {e}") from None
        return Run(index, g, m, run_id, seed, params, sc)


def _generate(spec: SweepSpec) -> Runs:
    """Every run of the sweep: validated up front when there are at most EAGER_RUNS, else planned lazily with a
    sample validated up front."""
    return Runs(spec)


def _run_case(sc: Scenario, params: dict) -> str:
    """The ``case`` column of a run: its case axis value, else the preset case all its references match, else ''."""
    if _CASE_PATH in params:
        return str(params[_CASE_PATH])
    if sc.references is None:  # under an outer loop
        return ""
    return match_case([r.model_dump(exclude_none=True) for r in sc.references]) or ""


def _ref_amplitude(ref) -> float:
    """Scale of a reference for the 'tracks within X %' maps [N m]: |amplitude| (+|offset|) or max |values|."""
    if ref.type == "step":
        return abs(ref.amplitude)
    if ref.type == "sine":
        return abs(ref.amplitude) + abs(ref.offset)
    return float(np.max(np.abs(ref.values)))


def _controller_label(c) -> str:
    """A run's ``controller`` column: the type, and for a C controller its name (``c:pi``)."""
    return f"c:{c.name}" if c.type == "c" else c.type


def _task(run: Run, spec: SweepSpec) -> dict:
    """What a worker needs for one run (plain data: it crosses process boundaries under dask)."""
    row = dict(run_id=run.run_id, index=run.index, grid_index=run.grid_index, mc_index=run.mc_index, seed=run.seed,
               controller=",".join(sorted({_controller_label(c) for c in run.scenario.controllers or ()})),
               case=_run_case(run.scenario, run.params))
    for a in spec.axes:
        v = run.params[a.path]
        kind = _axis_kind(spec, a)
        row[a.path] = v if kind != "string" else _column_values([v])[0][0]
        if kind == "float64":
            row[a.path] = float(v)
    for p in spec.mc_params:
        row[p.column] = run.params[p.column]
    for j, ref in enumerate(run.scenario.references or (), start=1):  # none under an outer loop
        row[f"ref_amplitude.j{j}"] = _ref_amplitude(ref)
    return dict(row=row, scenario=run.scenario.to_dict())
