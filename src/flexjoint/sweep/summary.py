"""The summary of a sweep: per grid point, failures, the fraction of runs that track within the success bound and
the median (and Monte Carlo quantiles) of every metric."""

from __future__ import annotations

import math

from .spec import SweepSpec

def tracks_within(df, spec: SweepSpec):
    """Boolean Series: the run is ok and, on every joint, ``success.metric`` <= within_percent % of that joint's
    reference amplitude (or <= ``success.tracks_within``, an absolute bound in the metric's unit)."""
    ok = df["status"] == "ok"
    if spec.success_at_least:  # a margin: metric >= the bound on every joint (a NaN margin, no limit known, passes)
        for j in range(1, spec.n_joints + 1):
            ok &= ~(df[f"{spec.success_metric}.j{j}"] < spec.success_abs)
        return ok
    if spec.success_abs is not None:
        for j in range(1, spec.n_joints + 1):
            ok &= (df[f"{spec.success_metric}.j{j}"] <= spec.success_abs).fillna(False)
        return ok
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
        row[spec.success_column] = float(g["_tracks"].mean())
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


def threshold_crossings(df, spec: SweepSpec, x: str, by: str = "controller") -> list:
    """Where the worse joint's median ``success.metric`` crosses the absolute bound ``success.tracks_within`` (or,
    ``success.at_least``, the lower bound of a margin: the worse joint is then the smaller value) along the numeric
    axis ``x``, per ``by`` group (and per case when the sweep has several): linear interpolation between the two
    grid points around the crossing (in log x when the axis is log spaced). Returns dicts (group, case, x,
    direction 'below'/'above': the side of x on which the bound is NOT met, sentence)."""
    import numpy as np

    if spec.success_abs is None or x not in df or df[x].dtype.kind not in "fiu":
        return []
    from ..analysis.metrics import UNITS

    thr, m = spec.success_abs, spec.success_metric
    cols = [c for c in df.columns if c.startswith(m + ".j")]
    ok = df[df["status"] == "ok"].copy()
    if ok.empty or not cols:
        return []
    lower = spec.success_at_least
    ok["_worst"] = ok[cols].min(axis=1, skipna=True) if lower else ok[cols].max(axis=1, skipna=False)
    keys = [by] + (["case"] if "case" in ok and ok["case"].nunique() > 1 else [])
    out = []
    for key, g in ok.groupby(keys, sort=True):
        key = key if isinstance(key, tuple) else (key,)
        med = g.groupby(x, sort=True)["_worst"].median()
        xs, ys = med.index.to_numpy(float), med.to_numpy(float)
        logx = xs.size > 1 and (xs > 0).all() and xs.max() / xs.min() >= 20
        for i in range(len(xs) - 1):
            a, b = ys[i] - thr, ys[i + 1] - thr
            if lower:  # a margin misses where it is below the bound
                a, b = -a, -b
            if not (np.isfinite(a) and np.isfinite(b)) or a * b > 0 or a == b:
                continue
            f = a / (a - b)
            if logx:
                xc = float(np.exp(np.log(xs[i]) + f * (np.log(xs[i + 1]) - np.log(xs[i]))))
            else:
                xc = float(xs[i] + f * (xs[i + 1] - xs[i]))
            direction = "below" if a > 0 else "above"  # the bound is missed on that side of xc
            grp = ", ".join(str(k) for k in key)
            unit = UNITS.get(m, "")
            what = (f"misses {m} >= {thr:g} {unit}".rstrip() if lower else
                    f"stops tracking within {thr:g} {unit}")
            out.append(dict(group=key[0], case=key[1] if len(key) > 1 else None, x=xc, direction=direction,
                            sentence=f"{grp} {what} {direction} {x} \u2248 {xc:.4g} "
                                     f"({m} of the worse joint, median over the Monte Carlo samples, "
                                     f"interpolated between {xs[i]:g} and {xs[i + 1]:g})"))
    return out
