"""The runs of a sweep: the grid (Cartesian product of the axes) times the Monte Carlo samples, each a validated
scenario with a stable ``run_id``; and what a worker needs for one run (:func:`_task`)."""

from __future__ import annotations

import copy
import hashlib
import itertools
import json
import os
import tomllib
from pathlib import Path
from typing import Any, Dict, List, Optional

import numpy as np

from ..config.presets import apply_case, match_case
from ..config.scenario import Scenario
from ..errors import ConfigError
from .paths import _CASE_PATH, _get, _locations, _set
from .spec import Run, SweepSpec, read_spec
from .store import _column_values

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
    try:
        text = p.read_text()
    except FileNotFoundError:
        raise ConfigError(f"sweep spec not found: {p}") from None
    except IsADirectoryError:
        raise ConfigError(f"sweep spec {p}: is a folder; give the spec's TOML file") from None
    except UnicodeDecodeError as e:
        raise ConfigError(f"sweep spec {p}: not a UTF-8 text file ({e.reason} at byte {e.start})") from None
    except OSError as e:
        raise ConfigError(f"cannot read sweep spec {p}: {e.strerror or e}") from None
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
