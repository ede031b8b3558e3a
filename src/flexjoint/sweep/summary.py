"""The summary of a sweep: per grid point, failures, the fraction of runs that track within the success bound and
the median (and Monte Carlo quantiles) of every metric."""

from __future__ import annotations

import math

from .spec import SweepSpec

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
