"""Bode diagrams of measured frequency responses (:class:`flexjoint.analysis.frequency.FrequencyResponse`):
magnitude [dB], phase [deg] and coherence over frequency [Hz, log axis], one column per joint, one line per
amplitude, the linear prediction dashed."""

from __future__ import annotations

from typing import Optional

import numpy as np

from .plotting import _new_figure

_COLORS = ["#0072B2", "#D55E00", "#009E73", "#CC79A7", "#E69F00", "#56B4E9"]


def plot_bode(ds, pair: Optional[str] = None, prediction=None, title: Optional[str] = None, figsize=None,
              axes=None, label_prefix: str = "", color=None):
    """Bode diagram of ``ds`` (a FrequencyResponse dataset) for ``pair`` (default the first). ``prediction``: a
    complex DataArray (frequency x joint) drawn dashed. ``axes``: a 3 x n_joints array of axes to draw into (the
    figure is then not created). Returns the Figure."""
    pair = pair or str(ds.pair.values[0])
    sub = ds.sel(pair=pair)
    joints = list(ds.joint.values)
    if axes is None:
        fig = _new_figure(figsize or (5.0 * len(joints), 7.5))
        axes = fig.subplots(3, len(joints), sharex=True, squeeze=False,
                            gridspec_kw=dict(height_ratios=[3, 2, 1.2]))
    else:
        fig = axes[0, 0].figure
    f = ds.frequency.values
    for c, j in enumerate(joints):
        am, ap, ac = axes[0, c], axes[1, c], axes[2, c]
        for k, a in enumerate(ds.amplitude.values):
            h = sub.response.sel(amplitude=a, joint=j).values
            col = color or _COLORS[k % len(_COLORS)]
            ok = np.isfinite(h)
            lab = f"{label_prefix}{a:g}"
            am.semilogx(f[ok], 20 * np.log10(np.abs(h[ok])), "o-", ms=3, lw=1.2, color=col, label=lab)
            ph = np.degrees(np.unwrap(np.angle(h[ok]))) if ok.any() else []
            ap.semilogx(f[ok], ph, "o-", ms=3, lw=1.2, color=col)
            ac.semilogx(f, sub.coherence.sel(amplitude=a, joint=j).values, "o-", ms=3, lw=1.0, color=col)
        if prediction is not None:
            hp = prediction.sel(joint=j).values
            fp = prediction.frequency.values
            am.semilogx(fp, 20 * np.log10(np.abs(hp)), "k--", lw=1.2, label="linear model")
            ap.semilogx(fp, np.degrees(np.unwrap(np.angle(hp))), "k--", lw=1.2)
        am.axhline(-3.0 if pair == "tau/tau_ref" else np.nan, color="0.5", lw=0.8, ls=":")
        am.set_ylabel(f"|{pair}| [dB]")
        ap.set_ylabel("phase [deg]")
        ac.set_ylabel("coherence")
        ac.set_ylim(-0.05, 1.05)
        ac.set_xlabel("frequency [Hz]")
        am.set_title(f"joint {int(j)}" if title is None else f"{title}, joint {int(j)}")
        for ax in (am, ap, ac):
            ax.grid(True, which="both", lw=0.3, alpha=0.6)
        am.legend(fontsize=7, title="amplitude" if not label_prefix else None, title_fontsize=7, loc="lower left")
    return fig
