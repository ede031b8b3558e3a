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

Modules, in dependency order: :mod:`.paths` (dotted scenario paths), :mod:`.metrics` (what a run can record),
:mod:`.spec` (the validated spec), :mod:`.store` (Parquet parts, schema, folder lock), :mod:`.plan` (the runs),
:mod:`.summary`, :mod:`.execute` (:func:`run_sweep`) and :mod:`.plots` (robustness maps).

The physics is not here: every run is :func:`flexjoint.simulate`, the metrics come from the C core's full-rate
accumulators in the Result's dataset, and the shape metrics (overshoot, delay, ...) from
:func:`flexjoint.analysis.metrics.run_metrics`.
"""

from .execute import run_batch, run_sweep
from .metrics import ACCUMULATOR_METRICS, DEFAULT_METRICS, DERIVED_METRICS, available_metrics
from .paths import check_path
from .plan import load_spec, parse_spec
from .spec import MAX_RUNS, Axis, MCParam, Run, SweepSpec, read_spec
from .store import completed_run_ids, read_results
from .summary import summarize, tracks_within

__all__ = [
    "run_sweep", "run_batch", "load_spec", "parse_spec", "read_spec", "SweepSpec", "Axis", "MCParam", "Run",
    "MAX_RUNS", "check_path", "available_metrics", "ACCUMULATOR_METRICS", "DERIVED_METRICS", "DEFAULT_METRICS",
    "completed_run_ids", "read_results", "summarize", "tracks_within",
]
