"""Running a sweep: the runs still to do, cut into batches, on a local thread pool (the C engine releases the
GIL) or a ``dask.distributed`` cluster; each finished batch is written as one Parquet part, then the summary."""

from __future__ import annotations

import glob
import itertools
import math
import os
import sys
import time
from concurrent.futures import FIRST_COMPLETED, ThreadPoolExecutor, wait
from pathlib import Path
from typing import Callable, List, Optional

from .. import _checks
from .._atomic import atomic_write_text, check_destination, clean_stale
from ..config.scenario import Scenario
from ..errors import ConfigError, FlexjointError
from .metrics import _extract_metrics
from .plan import _task, load_spec, parse_spec
from .spec import SweepSpec, spec_to_toml
from .store import _folder_lock, _parts, _schema, _write_part, completed_run_ids, read_results
from .summary import summarize

def run_batch(tasks: List[dict], metrics: List[str], record: bool, keep_timeseries: bool,
              use_run_metrics: bool = False, lanes: bool = True) -> List[tuple]:
    """Run a batch of sweep tasks through :func:`flexjoint.simulate_many` in the calling thread (its runs of one
    structure in batched lanes, docs/batch.md; ``lanes=False``: each run scalar); returns ``[(row, dataset or
    None), ...]``. A run that raises is a row with ``status = "failed"``, its message and exception type (and, if it
    diverged, the time [s]). ``elapsed``: the task's time shared evenly among its runs."""
    from ..errors import SimulationDiverged
    from ..sim.runner import simulate_many

    t0 = time.perf_counter()
    rows, scenarios, slots = [], [], []
    for t in tasks:
        rows.append(dict(t["row"]))
        try:
            scenarios.append(Scenario.build(t["scenario"]))
            slots.append(len(rows) - 1)
        except Exception as e:  # noqa: BLE001 - a scenario that does not validate is a failed run
            rows[-1].update(status="failed", error=str(e), error_type=type(e).__name__, failed_at=math.nan)
    results = simulate_many(scenarios, jobs=1, return_exceptions=True, batch=lanes, record=record)
    out: List[tuple] = [(row, None) for row in rows]
    for k, res in zip(slots, results):
        row = rows[k]
        if isinstance(res, BaseException):
            row.update(status="failed", error=str(res), error_type=type(res).__name__,
                       failed_at=res.t if isinstance(res, SimulationDiverged) else math.nan)
            continue
        try:
            for m, vals in _extract_metrics(res, metrics, use_rm=use_run_metrics).items():
                for j, v in enumerate(vals, start=1):
                    row[f"{m}.j{j}"] = v
            row.update(status="ok", error="", error_type="", failed_at=math.nan)
            out[k] = (row, res.dataset if keep_timeseries else None)
        except Exception as e:  # noqa: BLE001 - every failure is recorded, the sweep goes on
            row.update(status="failed", error=str(e), error_type=type(e).__name__, failed_at=math.nan)
    elapsed = (time.perf_counter() - t0) / max(1, len(rows))
    for row in rows:
        row["elapsed"] = elapsed
    return out


def run_sweep(spec, out_dir, jobs: Optional[int] = None, scheduler=None, progress: bool = True,
              batch_size: Optional[int] = None, on_batch: Optional[Callable[[Path, List[dict]], None]] = None,
              lanes: bool = True):
    """Run a sweep and return all its rows (pandas DataFrame, one row per run, ordered by index).

    ``spec``: a :class:`SweepSpec`, a spec file path or a spec dict. ``out_dir``: the output folder; runs already
    there (same run_ids) are skipped, so rerunning an interrupted sweep completes it. ``jobs``: local threads
    (default: number of cores). ``scheduler``: a dask.distributed scheduler address or Client; then the batches run
    on that cluster. ``batch_size``: runs per task (default: the spec's, else about four tasks per worker, at most
    16 runs). ``on_batch(path, rows)``: called after each batch file is written (an exception from it stops the
    sweep like an interruption). ``lanes``: the runs of a task that share a structure run in batched lanes
    (docs/batch.md), each with the bits of its scalar run; False: every run scalar. Writes
    ``runs/part-*.parquet``, ``spec.toml``, ``summary.csv`` and, with keep_timeseries, ``timeseries/<run_id>.nc``.
    """
    if not isinstance(spec, SweepSpec):
        spec = load_spec(spec) if isinstance(spec, (str, os.PathLike)) else parse_spec(spec)
    try:
        import pyarrow  # noqa: F401
    except ImportError:
        raise FlexjointError("sweeps write Parquet and need pyarrow: pip install 'flexjoint[sweep]'") from None
    out_dir = Path(out_dir)
    # inputs and destination are checked, and the cluster reached, before anything is created in out_dir
    _checks.jobs(jobs)
    if batch_size is not None and (isinstance(batch_size, bool) or not isinstance(batch_size, int) or batch_size < 1):
        raise ConfigError(f"batch_size = {batch_size!r}: must be an integer >= 1")
    check_destination(out_dir, kind="folder", what="--out")
    check_controllers(spec)
    client = _connect(scheduler)
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
        with _folder_lock(out_dir):
            return _run_sweep(spec, out_dir, jobs, client, progress, batch_size, on_batch, lanes)
    finally:
        if client is not None and client is not scheduler:
            client.close()


def check_controllers(spec: SweepSpec) -> None:
    """Compile the sweep's C controllers and check their parameters before anything is written, when the base or an
    axis has one: of a sweep planned whole (its runs are built already) each run with a distinct set of C
    controllers (file, precision, parameter names) is built into a C model once; of a lazily planned one the first
    and the last run. A ConfigError names the run."""
    from ..sim.runner import prepare

    if not _has_c(spec.base.to_dict()) and not any(_has_c(a.values) for a in spec.axes):
        return
    runs = spec.runs
    n = len(runs)
    idx = range(n) if getattr(runs, "_cache", None) is not None or isinstance(runs, list) else sorted({0, n - 1})
    seen = set()
    for i in idx:
        sc = runs[i].scenario
        sig = tuple((c.code, c.precision, tuple(sorted(c.params))) for c in sc.controllers if c.type == "c")
        if not sig or sig in seen:
            continue
        seen.add(sig)
        try:
            prepare(sc)
        except ConfigError as e:
            raise type(e)(f"sweep run {i} ({sc.name}): {e}") from None


def _has_c(data) -> bool:
    """Some controller table in ``data`` (plain data) is a C controller (``type = "c"``)."""
    if isinstance(data, dict):
        return data.get("type") == "c" or any(_has_c(v) for v in data.values())
    if isinstance(data, list):
        return any(_has_c(v) for v in data)
    return False


#: seconds to wait for a dask scheduler before giving up (dask's own default is 30 s)
CONNECT_TIMEOUT = 10


def _connect(scheduler):
    """None (local threads), or a dask.distributed Client: the given one, or one connected to the address, with a
    short timeout and a FlexjointError naming the address when it cannot be reached."""
    if scheduler is None:
        return None
    try:
        from distributed import Client
    except ImportError:
        raise FlexjointError("--scheduler needs dask.distributed: pip install 'flexjoint[sweep]'") from None
    if isinstance(scheduler, Client):
        return scheduler
    try:
        return Client(scheduler, timeout=CONNECT_TIMEOUT)
    except (OSError, ValueError, TimeoutError) as e:
        raise FlexjointError(f"--scheduler {scheduler}: cannot connect ({type(e).__name__}: {e}); is the scheduler "
                             "running and the address right (e.g. tcp://host:8786)? nothing was written") from None


#: seconds a sweep waits while the cluster has no worker at all before it stops with a message (the scheduler
#: itself would wait for a worker forever)
NO_WORKER_TIMEOUT = 60.0
#: seconds between the checks for finished batches and for workers
_POLL = 1.0


class _Watch:
    """Waits on a cluster's futures, and raises FlexjointError when the cluster has had no worker for
    NO_WORKER_TIMEOUT seconds (a result held by a worker that goes away is lost and recomputed, which with no
    worker left never happens)."""

    def __init__(self, client, out_dir: Path):
        self.client, self.out_dir, self.since = client, out_dir, None

    def _check(self, n_left: int) -> None:
        try:
            n_workers = len(self.client.scheduler_info().get("workers", {}))
        except Exception:  # noqa: BLE001 - the scheduler itself is gone: the same outcome, no worker
            n_workers = 0
        if n_workers:
            self.since = None
            return
        self.since = self.since or time.monotonic()
        if time.monotonic() - self.since >= NO_WORKER_TIMEOUT:
            raise FlexjointError(f"the cluster has had no worker for {NO_WORKER_TIMEOUT:g} s with {n_left} batches "
                                 f"still to run; the finished batches are saved in {self.out_dir}: start workers "
                                 "and run the same command again to do the rest")

    def completed(self, pending: set):
        """Yield the futures of ``pending`` as they finish (futures added to the set meanwhile are waited for
        too)."""
        from distributed import wait

        while pending:
            try:
                done, _ = wait(list(pending), timeout=_POLL, return_when="FIRST_COMPLETED")
            except TimeoutError:
                done = set()
            if not done:
                self._check(len(pending))
                continue
            self.since = None
            for f in done:
                pending.discard(f)
                yield f

    def result(self, fut, n_left: int):
        """``fut.result()``, waiting in steps so that a cluster without workers is noticed."""
        while True:
            try:
                return fut.result(timeout=_POLL)
            except TimeoutError:
                self._check(n_left)


def _run_sweep(spec: "SweepSpec", out_dir: Path, jobs, client, progress, batch_size, on_batch, lanes=True):
    out_dir = Path(out_dir)
    runs = spec.runs
    done_ids = set(completed_run_ids(out_dir)) if out_dir.exists() else set()
    # which runs are done, from the run ids alone (no scenario is built for them)
    done_idx = set()
    if done_ids:
        rid = runs.run_id if hasattr(runs, "run_id") else (lambda i: runs[i].run_id)
        done_idx = {i for i in range(len(runs)) if rid(i) in done_ids}
    if len(done_idx) != len(done_ids):
        raise ConfigError(f"--out {out_dir} already holds {len(done_ids) - len(done_idx)} runs that are not part of "
                          "this sweep (another spec or base scenario); choose another output folder or delete its "
                          "runs/")
    n_todo = len(runs) - len(done_idx)
    if done_ids:
        import pyarrow.parquet as pq

        have = set(pq.read_schema(_parts(out_dir)[0]).names)
        missing = [n for n in _schema(spec).names if n not in have]
        if missing:
            raise ConfigError(f"--out {out_dir} holds runs of this sweep recorded without {', '.join(missing)}; "
                              "the metrics list changed since: choose another output folder, or delete its runs/ to "
                              "redo every run with the new metrics")
    # left by a killed sweep: never renamed, so unused (no other sweep is writing here: we hold the folder's lock)
    for tmp in glob.glob(str(out_dir / "runs" / ".part-*.tmp")):
        os.unlink(tmp)
    atomic_write_text(out_dir / "spec.toml", spec.text or spec_to_toml(spec))
    schema = _schema(spec)
    record = spec.record

    clean_stale(out_dir)
    clean_stale(out_dir / "timeseries")
    if client is not None:
        workers = max(1, sum(client.nthreads().values()))
    else:
        workers = jobs or os.cpu_count() or 1
    size = batch_size or spec.batch_size or max(1, min(16, math.ceil(n_todo / (4 * workers))))
    if lanes and not (batch_size or spec.batch_size):
        # whole vectors of lanes: the automatic size up to a multiple of the lanes per vector (at most 16)
        from ..sim.runner import MAX_LANES, lane_width

        w = lane_width()
        size = min(MAX_LANES, -(-size // w) * w)

    def batches():
        """The batches still to do, built as they are submitted (memory bounded by the batches in flight)."""
        b = []
        for i in range(len(runs)):
            if i in done_idx:
                continue
            b.append(_task(runs[i], spec))
            if len(b) == size:
                yield b
                b = []
        if b:
            yield b

    in_flight = 4 * workers  # batches submitted ahead of the ones finished

    from tqdm import tqdm

    bar = tqdm(total=len(runs), initial=len(runs) - n_todo, unit="run", desc=spec.name,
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

    args = (spec.metrics, record, spec.keep_timeseries, spec.use_run_metrics, lanes)
    try:
        if client is not None:
            gen = batches()
            futs = [client.submit(run_batch, b, *args, pure=False) for b in itertools.islice(gen, in_flight)]
            n_sub, lost = len(futs), []
            try:
                # a batch whose worker died (KilledWorker) or failed is counted; the others are still collected
                pending, watch = set(futs), _Watch(client, out_dir)
                for fut in watch.completed(pending):
                    for b in itertools.islice(gen, 1):
                        futs.append(client.submit(run_batch, b, *args, pure=False))
                        pending.add(futs[-1])
                        n_sub += 1
                    try:
                        res = watch.result(fut, len(pending) + 1)
                    except FlexjointError:
                        raise
                    except Exception as e:  # noqa: BLE001 - reported below, after the finished batches are kept
                        lost.append(e)
                        continue
                    finish(res)
            finally:
                client.cancel([f for f in futs if not f.done()])
            if lost:
                e = lost[0]
                raise FlexjointError(f"{len(lost)} of {n_sub} batches did not finish on the cluster (first: "
                                     f"{type(e).__name__}: {str(e)[:200]}); the finished ones are saved in "
                                     f"{out_dir}: run the same command again to do the rest")
        else:
            with ThreadPoolExecutor(max_workers=workers) as ex:
                gen = batches()
                pending = {ex.submit(run_batch, b, *args) for b in itertools.islice(gen, in_flight)}
                try:
                    while pending:
                        doneset, pending = wait(pending, return_when=FIRST_COMPLETED)
                        for f in doneset:
                            finish(f.result())
                            for b in itertools.islice(gen, 1):
                                pending.add(ex.submit(run_batch, b, *args))
                finally:
                    for f in pending:
                        f.cancel()
    finally:
        bar.close()

    df = read_results(out_dir)
    atomic_write_text(out_dir / "summary.csv", summarize(df, spec).to_csv(index=False))
    return df
