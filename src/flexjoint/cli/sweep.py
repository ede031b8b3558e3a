"""``flexjoint sweep SPEC.toml --out DIR``: parameter sweeps and Monte Carlo (:func:`flexjoint.sweep.run_sweep`),
then the standard plots of the results."""

from __future__ import annotations

import sys
import time
from pathlib import Path

from ..errors import ConfigError


def add_arguments(p) -> None:
    p.add_argument("spec", help="sweep spec TOML file (see docs/sweeps.md, examples/sweeps/)")
    p.add_argument("--out", required=True, help="output folder; rerunning with the same folder resumes the sweep")
    p.add_argument("--scheduler", default=None,
                   help="dask.distributed scheduler address (e.g. tcp://host:8786); default: local threads")
    p.add_argument("--jobs", type=int, default=None, help="local threads (default: number of cores)")
    p.add_argument("--batch-size", type=int, default=None, help="runs per task (default: automatic)")
    p.add_argument("--no-lanes", action="store_true",
                   help="run every scenario scalar (default: the runs of a task that share a structure in batched "
                        "lanes, docs/batch.md; the same outputs)")
    p.add_argument("--no-progress", action="store_true", help="do not show a progress bar")
    p.add_argument("--no-plots", action="store_true", help="do not write the PNG maps")
    p.add_argument("--logy", action="store_true", default=None,
                   help="log y axis on the metric plots (default: when the values span a factor of 20 or more)")


def main(args) -> int:
    from ..sweep import completed_run_ids, load_spec, run_sweep

    if args.batch_size is not None and args.batch_size < 1:
        raise ConfigError(f"--batch-size = {args.batch_size}: must be >= 1")
    spec = load_spec(args.spec)
    t0 = time.perf_counter()
    n_before = len(set(completed_run_ids(args.out))) if Path(args.out).exists() else 0
    df = run_sweep(spec, args.out, jobs=args.jobs, scheduler=args.scheduler, progress=not args.no_progress,
                   batch_size=args.batch_size, lanes=not args.no_lanes)
    dt = time.perf_counter() - t0
    n_new = len(df) - n_before
    n_failed = int((df["status"] != "ok").sum()) if len(df) else 0
    written = []
    if not args.no_plots and len(df):
        from ..sweep.plots import write_plots

        written = write_plots(df, spec, args.out, logy=args.logy)
    if len(df) and spec.success_abs is not None:
        from ..sweep.summary import threshold_crossings

        numeric = [c for c in spec.axis_columns if c in df and df[c].dtype.kind in "fiu" and df[c].nunique() > 1]
        for c in threshold_crossings(df, spec, numeric[0]) if numeric else []:
            print(f"sweep {spec.name}: {c['sentence']}", file=sys.stderr)
    print(f"sweep {spec.name}: {len(df)} runs in {args.out} ({n_new} new, {n_before} already there, "
          f"{n_failed} failed); {n_new / dt if dt > 0 else 0:.2f} runs/s; {len(written)} plots", file=sys.stderr)
    return 0
