"""Plots of a sweep's results (:func:`flexjoint.sweep.run_sweep` rows): robustness maps.

- :func:`plot_metric_vs_param`: a metric against one axis, one line per controller, the median over the Monte
  Carlo samples with a 5-95 % band (and a darker 25-75 % band); one panel column per joint, one panel row per
  value of a categorical axis (e.g. the paper case).
- :func:`plot_heatmap`: a metric over two axes (median over Monte Carlo samples, worst joint), one panel per
  controller.
- :func:`plot_success_map`: over the same two axes, the fraction of runs that "track within X %" (the spec's
  ``success`` block: ``metric`` <= X % of the reference amplitude on every joint; failed runs count as not
  tracking).

Every function returns the matplotlib figure; :func:`write_plots` picks sensible plots for a spec and writes them
as PNG (atomically) into the sweep's folder. Analysis only: nothing is simulated here.
"""

from __future__ import annotations

from pathlib import Path
from typing import List, Optional

import numpy as np

from ..analysis.metrics import UNITS

_LABELS = {
    "plant.joints.*.k": "joint stiffness k [N m/rad]",
    "plant.joints.*.inverter.U0": "supply U0 [V]",
    "controllers.*.type": "controller",
    "settings.sample_time": "sample time T_s [s]",
}
#: unit of each metric: those of the metrics table, and the sweep's name of the peak back-EMF
_UNITS = {**UNITS, "peak_emf": UNITS["peak_abs_emf"]}


def _label(col: str) -> str:
    return _LABELS.get(col, col)


def _mlabel(m: str) -> str:
    u = _UNITS.get(m)
    return f"{m} [{u}]" if u else m


def _numeric(df, col) -> bool:
    return df[col].dtype.kind in "fiu"


def _is_log(vals) -> bool:
    v = np.asarray([x for x in vals if np.isfinite(x)], float)
    return v.size > 1 and (v > 0).all() and v.max() / v.min() >= 20


def _metric_frame(df, metric: str, joint):
    """Column of a metric for one joint (int, 1-based) or the worst joint ('max')."""
    cols = sorted(c for c in df.columns if c.startswith(metric + ".j"))
    if joint == "max":
        return df[cols].max(axis=1, skipna=False)
    return df[f"{metric}.j{joint}"]


def _n_joints(df, metric) -> int:
    return len([c for c in df.columns if c.startswith(metric + ".j")])


def plot_metric_vs_param(df, metric: str, x: str, by: str = "controller", row: Optional[str] = None,
                         bands=((0.05, 0.95), (0.25, 0.75)), threshold: Optional[float] = None,
                         logy: Optional[bool] = None, crossings=()):
    """``metric`` (per joint) against the axis column ``x``: median over everything else at each x (the Monte
    Carlo samples), shaded quantile bands; lines by ``by``, panel rows by ``row``, panel columns by joint. Failed
    runs are left out and marked with a red x at the bottom of the panel. ``threshold``: a horizontal line at that
    value (the sweep's absolute success bound); ``logy``: log y axis (default: when the positive values span a
    factor of 20 or more); ``crossings``: x values marked by dotted vertical lines."""
    import matplotlib.pyplot as plt

    nj = _n_joints(df, metric)
    rows = [None] if row is None else list(dict.fromkeys(df[row]))
    groups = list(dict.fromkeys(df[by])) if by in df else [None]
    fig, axs = plt.subplots(len(rows), nj, figsize=(4.8 * nj, 3.0 * len(rows) + 0.6), squeeze=False,
                            sharex=True)
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    logx = _numeric(df, x) and _is_log(df[x].unique())
    for r, rv in enumerate(rows):
        dr = df if rv is None else df[df[row] == rv]
        for j in range(1, nj + 1):
            ax = axs[r][j - 1]
            for gi, g in enumerate(groups):
                d = dr if g is None else dr[dr[by] == g]
                ok = d[d["status"] == "ok"]
                y = _metric_frame(ok, metric, j)
                grp = y.groupby(ok[x], sort=True)
                xs = np.asarray(list(grp.groups.keys()))
                if xs.size == 0:
                    continue
                c = colors[gi % len(colors)]
                med = grp.median().to_numpy()
                ax.plot(xs, med, "o-", color=c, ms=3, label=str(g) if g is not None else metric)
                for k, (lo, hi) in enumerate(bands):
                    ql, qh = grp.quantile(lo).to_numpy(), grp.quantile(hi).to_numpy()
                    if np.any(qh > ql):
                        ax.fill_between(xs, ql, qh, color=c, alpha=0.12 + 0.12 * k, lw=0)
                bad = d[d["status"] != "ok"]
                if len(bad):
                    ax.plot(bad[x], np.full(len(bad), np.nanmin(med) if np.isfinite(med).any() else 0), "x",
                            color="red", ms=6)
            if logx:
                ax.set_xscale("log")
            if threshold is not None:
                ax.axhline(threshold, color="black", ls="--", lw=1.0,
                           label=f"bound {threshold:g} {_UNITS.get(metric, '')}".rstrip())
            for xc in crossings:
                ax.axvline(xc, color="0.4", ls=":", lw=1.0)
            vals = _metric_frame(dr[dr["status"] == "ok"], metric, j).to_numpy(float)
            if logy or (logy is None and _is_log(vals)):
                ax.set_yscale("log")
            title = f"joint {j}" + (f", {row} = {rv}" if rv is not None else "")
            ax.set_title(title, fontsize=9)
            ax.grid(True, alpha=0.3)
            if j == 1:
                ax.set_ylabel(_mlabel(metric))
            if r == len(rows) - 1:
                ax.set_xlabel(_label(x))
    axs[0][0].legend(fontsize=8)
    multi = "mc_index" in df and df["mc_index"].nunique() > 1
    fig.suptitle(f"{metric}: median, 5-95 % and 25-75 % bands over Monte Carlo samples" if multi else
                 f"{metric} (one run per point: no Monte Carlo samples, so no bands)", fontsize=10)
    fig.tight_layout()
    return fig


def _grid(df, values, x, y, facet):
    """(facet values, x values, y values, dict facet -> 2-D array over (y, x))."""
    fv = list(dict.fromkeys(df[facet])) if facet else [None]
    xv = sorted(df[x].unique()) if _numeric(df, x) else list(dict.fromkeys(df[x]))
    yv = sorted(df[y].unique()) if _numeric(df, y) else list(dict.fromkeys(df[y]))
    out = {}
    for f in fv:
        d = df if f is None else df[df[facet] == f]
        a = np.full((len(yv), len(xv)), np.nan)
        v = values.loc[d.index]
        agg = v.groupby([d[y], d[x]]).median()
        for (yy, xx), val in agg.items():
            a[yv.index(yy), xv.index(xx)] = val
        out[f] = a
    return fv, xv, yv, out


def _fmt(v):
    return f"{v:.3g}" if isinstance(v, (float, np.floating)) else str(v)


def _draw_maps(fv, xv, yv, arrs, x, y, facet, title, cbar, vmin=None, vmax=None, cmap="viridis", log=False,
               annotate=True):
    import matplotlib.pyplot as plt
    from matplotlib.colors import LogNorm

    width = max(6.0, 1.5 + max(3.0, 0.55 * len(xv)) * len(fv))
    fig, axs = plt.subplots(1, len(fv), figsize=(width, 2.4 + 0.45 * len(yv)), squeeze=False,
                            layout="constrained")
    allv = np.concatenate([a[np.isfinite(a)].ravel() for a in arrs.values()] + [np.array([])])
    norm = None
    if log and allv.size and (allv > 0).all():
        norm = LogNorm(vmin=allv.min(), vmax=max(allv.max(), allv.min() * 1.0001))
        vmin = vmax = None
    im = None
    for k, f in enumerate(fv):
        ax = axs[0][k]
        a = arrs[f]
        im = ax.imshow(np.ma.masked_invalid(a), origin="lower", aspect="auto", cmap=cmap, vmin=vmin, vmax=vmax,
                       norm=norm)
        ax.set_xticks(range(len(xv)), [_fmt(v) for v in xv], rotation=45, fontsize=7)
        ax.set_yticks(range(len(yv)), [_fmt(v) for v in yv], fontsize=7)
        ax.set_xlabel(_label(x))
        if k == 0:
            ax.set_ylabel(_label(y))
        ax.set_title(f"{facet} = {f}" if facet else "", fontsize=9)
        if annotate and a.size <= 120:
            for (i, jj), val in np.ndenumerate(a):
                ax.text(jj, i, "fail" if not np.isfinite(val) else f"{val:.2g}", ha="center", va="center",
                        fontsize=6, color="w" if np.isfinite(val) else "r")
    fig.colorbar(im, ax=axs[0].tolist(), label=cbar, shrink=0.9)
    fig.suptitle(title, fontsize=10)
    return fig


def plot_heatmap(df, metric: str, x: str, y: str, facet: Optional[str] = "controller", joint="max"):
    """Median of ``metric`` over the Monte Carlo samples on the (x, y) grid of two axis columns, one panel per
    ``facet`` value; ``joint`` = 1, 2, ... or 'max' (the worse joint). Cells with no successful run read 'fail'."""
    ok = df[df["status"] == "ok"]
    vals = _metric_frame(ok, metric, joint)
    fv, xv, yv, arrs = _grid(ok if len(ok) else df, vals, x, y, facet if facet in df else None)
    # grid positions from every run, so failed cells show up
    fv2, xv2, yv2, _ = _grid(df, _metric_frame(df, metric, joint), x, y, facet if facet in df else None)
    full = {}
    for f in fv2:
        a = np.full((len(yv2), len(xv2)), np.nan)
        if f in arrs:
            for i, yy in enumerate(yv):
                for jj, xx in enumerate(xv):
                    a[yv2.index(yy), xv2.index(xx)] = arrs[f][i, jj]
        full[f] = a
    jl = "worst joint" if joint == "max" else f"joint {joint}"
    return _draw_maps(fv2, xv2, yv2, full, x, y, facet if facet in df else None,
                      f"{metric} ({jl})\nmedian over Monte Carlo samples", _mlabel(metric), log=True)


def plot_success_map(df, spec, x: str, y: str, facet: Optional[str] = "controller"):
    """Fraction of runs (over the Monte Carlo samples) that track within ``spec.success_percent`` % (see
    :func:`flexjoint.sweep.tracks_within`) on the (x, y) grid, one panel per ``facet`` value."""
    from .summary import tracks_within

    t = tracks_within(df, spec).astype(float)
    fv, xv, yv, arrs = _grid(df, t, x, y, facet if facet in df else None)
    # mean, not median: the fraction of samples that succeed
    for f in fv:
        d = df if f is None else df[df[facet] == f]
        a = np.full((len(yv), len(xv)), np.nan)
        for (yy, xx), val in t.loc[d.index].groupby([d[y], d[x]]).mean().items():
            a[yv.index(yy), xv.index(xx)] = val
        arrs[f] = a
    return _draw_maps(fv, xv, yv, arrs, x, y, facet if facet in df else None,
                      f"tracks {spec.success_label}\n({spec.success_metric} <= "
                      + (f"{spec.success_label[7:]} on every joint)" if spec.success_abs is not None else
                         f"{spec.success_percent:g} % of the reference amplitude on every joint)"),
                      "fraction of runs", vmin=0, vmax=1, cmap="RdYlGn")


def _save(fig, path: Path) -> Path:
    import matplotlib.pyplot as plt

    from ..analysis.plotting import savefig_atomic

    try:
        return savefig_atomic(fig, path, dpi=110)
    finally:
        plt.close(fig)


def write_plots(df, spec, out_dir, logy: Optional[bool] = None) -> List[Path]:
    """The standard plots of a sweep into ``out_dir`` (PNG, Agg backend): for each metric, metric vs the first
    numeric axis (or Monte Carlo parameter) per controller; with two more axes than the controller, a heat map of
    each metric and a success map over the first two of them (else over the numeric axis and the controller)."""
    import matplotlib

    matplotlib.use("Agg", force=True)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    written: List[Path] = []
    axes = [c for c in spec.axis_columns if c in df and df[c].nunique() > 1]
    numeric = [c for c in axes if _numeric(df, c) and not _controller_axis(c)]
    cat = [c for c in axes if c not in numeric and not _controller_axis(c)]
    x = numeric[0] if numeric else next((c for c in spec.mc_columns if c in df), None)
    row = cat[0] if cat else None
    by = "controller"
    if x is not None:
        from .summary import threshold_crossings

        for m in spec.metrics:
            if df[[c for c in df.columns if c.startswith(m + ".j")]].notna().any().any() or (df.status != "ok").any():
                is_s = m == spec.success_metric and spec.success_abs is not None
                xc = [c["x"] for c in threshold_crossings(df, spec, x)] if is_s else []
                written.append(_save(plot_metric_vs_param(df, m, x, by=by, row=row, logy=logy,
                                                          threshold=spec.success_abs if is_s else None,
                                                          crossings=xc),
                                     out_dir / f"{m}_vs_{_safe(x)}.png"))
    others = [c for c in axes if not _controller_axis(c)]
    if len(others) >= 2:
        xa, ya, facet = others[0] if others[0] in numeric else others[1], None, "controller"
        ya = others[1] if xa == others[0] else others[0]
    elif len(others) == 1 and df["controller"].nunique() > 1:
        xa, ya, facet = others[0], "controller", None
    else:
        xa = ya = None
    if xa is not None:
        for m in spec.metrics:
            written.append(_save(plot_heatmap(df, m, xa, ya, facet=facet), out_dir / f"map_{m}.png"))
        written.append(_save(plot_success_map(df, spec, xa, ya, facet=facet), out_dir / "map_tracks_within.png"))
    return written


def _controller_axis(col: str) -> bool:
    """An axis that chooses the controller (its type, or the whole controller table of a joint or of every joint):
    the plots show it through the runs' ``controller`` column."""
    import re

    return col == "controllers.*.type" or re.fullmatch(r"controllers\.(\*|\d+)", col) is not None


def _safe(col: str) -> str:
    return col.replace(".*.", "_").replace(".", "_").replace(":", "_").replace("*", "all")
