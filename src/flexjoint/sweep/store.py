"""A sweep's results on disk: one Parquet file per completed batch (``DIR/runs/part-*.parquet``, written to a
temporary name and renamed), their schema, reading them back, and the lock that keeps a second sweep out of a
folder."""

from __future__ import annotations

import contextlib
import glob
import json
import os
import time
from pathlib import Path
from typing import List

from .._atomic import atomic_path
from ..errors import FlexjointError
from .spec import SweepSpec

_FIXED_COLUMNS = [("run_id", "string"), ("index", "int64"), ("grid_index", "int64"), ("mc_index", "int64"),
                  ("seed", "int64"), ("status", "string"), ("error", "string"), ("error_type", "string"),
                  ("failed_at", "float64"), ("elapsed", "float64"), ("controller", "string"), ("case", "string")]


def _column_values(vals: list):
    """Normalise one parameter column for Parquet: all numbers -> float, all bools -> bool, else strings."""
    if all(isinstance(v, bool) for v in vals):
        return vals, "bool"
    if all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in vals):
        return [float(v) for v in vals], "float64"
    return [v if isinstance(v, str) else json.dumps(v, sort_keys=True) for v in vals], "string"


def _axis_kind(spec: SweepSpec, a) -> str:
    """The Parquet column type of axis ``a`` (computed once per spec: an axis may hold millions of values)."""
    kinds = spec.__dict__.setdefault("_axis_kinds", {})
    if a.path not in kinds:
        kinds[a.path] = _column_values(a.values)[1]
    return kinds[a.path]


def _schema(spec: SweepSpec):
    import pyarrow as pa

    types = {"string": pa.string(), "int64": pa.int64(), "float64": pa.float64(), "bool": pa.bool_()}
    cols = list(_FIXED_COLUMNS)
    fixed = {n for n, _ in _FIXED_COLUMNS}
    for a in spec.axes:
        if a.path not in fixed:  # the 'case' axis is the fixed 'case' column
            cols.append((a.path, _axis_kind(spec, a)))
    for p in spec.mc_params:
        cols.append((p.column, "float64"))
    for j in range(1, spec.n_joints + 1):
        cols.append((f"ref_amplitude.j{j}", "float64"))
    for m in spec.metrics:
        for j in range(1, spec.n_joints + 1):
            cols.append((f"{m}.j{j}", "float64"))
    return pa.schema([(n, types[t]) for n, t in cols])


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
