"""Figures: one run (:func:`plot_result`, behind ``Result.plot()``) and the study figures laid out like the seed
paper's Figures 1-6 (:func:`fig_case`: panel (a) joint 1, panel (b) joint 2; the reference and the three
controllers). Every function returns the matplotlib ``Figure``; :func:`savefig_atomic` writes one to a temporary
name and renames it into place. The Agg backend is used (no display needed).

Units on every axis: time [s], torque [N m], current [A], voltage [V].
"""

from __future__ import annotations

import textwrap
from pathlib import Path
from typing import Mapping, Optional

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from .._atomic import atomic_path  # noqa: E402
from . import metrics as _metrics  # noqa: E402

#: drawing style of each controller in the study figures (colour-blind safe colours, distinct dashes)
STYLE = {
    "pd": dict(color="#0072B2", ls="-", lw=1.3, label="PD"),
    "dsmc": dict(color="#D55E00", ls="-", lw=1.3, label="DSMC"),
    "sme": dict(color="#009E73", ls="-.", lw=1.3, label="SME"),
    "foc": dict(color="#CC79A7", ls=":", lw=1.3, label="FOC"),  # the figures add the run's carrier frequency
}
REF_STYLE = dict(color="black", ls="--", lw=1.6, label=r"reference $\tau_d$")


def _new_figure(figsize) -> Figure:
    # a Figure not registered with pyplot: no global state, freed when dropped
    fig = Figure(figsize=figsize, layout="constrained")
    return fig


# ---------------------------------------------------------------------------------------------- one run
#: joints side by side in Result.plot(); more go to further rows
GRID_COLUMNS = 4


def joint_grid(n: int) -> tuple:
    """The rows and columns of n joint panels, GRID_COLUMNS side by side."""
    cols = min(GRID_COLUMNS, n)
    return int(np.ceil(n / cols)), cols


def joint_axes(fig: Figure, n: int, sharex: bool = False) -> tuple:
    """n joint panels on ``fig`` (:func:`joint_grid`; the cells beyond n hidden): the n axes, and the grid of all."""
    rows, cols = joint_grid(n)
    axes = fig.subplots(rows, cols, squeeze=False, sharex=sharex)
    flat = axes.reshape(-1)
    for ax in flat[n:]:
        ax.set_visible(False)
    return flat[:n], axes


def plot_result(result, joints=None, figsize=None) -> Figure:
    """One run: per joint a column of four panels: the joint torque tau and its reference tau_d [N m]; the tracking
    error on a log axis; the currents i_d, i_q and the inner-loop reference i_q* [A]; the back-EMF lambda0 omega_e
    with the available voltage +-(4/3) U0 [V]. Up to :data:`GRID_COLUMNS` joints side by side; more are laid out
    as a grid of such columns (7 joints: two rows of four). ``joints``: joint numbers to show (default all).
    Returns the Figure."""
    ds = result.dataset
    sc = result.scenario
    joints = list(ds["joint"].values) if joints is None else list(joints)
    n = len(joints)
    cols = min(n, GRID_COLUMNS)
    rows = -(-n // cols)
    fig = _new_figure(figsize or ((5.5 * cols, 10.0) if rows == 1 else (4.5 * cols, 8.0 * rows)))
    grid = fig.subplots(4 * rows, cols, sharex=True, squeeze=False)
    for c in range(n, rows * cols):  # the empty places of the last row
        for k in range(4):
            grid[4 * (rows - 1) + k, c % cols].set_visible(False)
    t = ds["time"].values
    for c, joint in enumerate(joints):
        j = int(joint)
        jp = sc.plant.joints[j - 1]
        ctrl = sc.controllers[j - 1].type
        axes = grid[4 * (c // cols): 4 * (c // cols) + 4, :]
        c = c % cols
        ax = axes[0, c]
        ax.plot(t, ds["tau_ref"].sel(joint=j), **REF_STYLE)
        ax.plot(t, ds["tau"].sel(joint=j), color="#D55E00", lw=1.2, label=r"$\tau$")
        ax.set_ylabel("joint torque [N m]")
        ax.set_title(f"joint {j} ({ctrl.upper()}, k = {jp.k:g} N m/rad)")
        ax.legend(loc="best", fontsize=8)
        ax = axes[1, c]
        err = np.abs(ds["tau_ref"].sel(joint=j).values - ds["tau"].sel(joint=j).values)
        ax.semilogy(t, _floor(err), color="#D55E00", lw=1.0, label=r"$|\tau_d - \tau|$")
        ax.set_ylabel("tracking error [N m]")
        ax.legend(loc="upper right", fontsize=8)
        ax = axes[2, c]
        ax.plot(t, ds["i_q"].sel(joint=j), color="#0072B2", lw=1.0, label=r"$i_q$")
        ax.plot(t, ds["i_d"].sel(joint=j), color="#009E73", lw=1.0, label=r"$i_d$")
        if ctrl in ("pd", "sme"):
            ax.plot(t, ds["i_q_ref"].sel(joint=j), color="black", ls=":", lw=1.0, label=r"$i_q^*$")
        ax.set_ylabel("current [A]")
        ax.legend(loc="best", fontsize=8)
        ax = axes[3, c]
        umax = _metrics.u_max(ds, j, jp.inverter.U0)
        ax.plot(t, ds["u_q"].sel(joint=j), color="0.75", lw=0.5, label=r"$u_q$ (sampled)")
        ax.plot(t, ds["emf"].sel(joint=j), color="#D55E00", lw=1.2, label=r"back-EMF $\lambda_0\omega_e$")
        for s in (1, -1):
            ax.axhline(s * umax, color="black", ls="--", lw=0.8, label=r"$\pm\frac{4}{3}U_0$" if s > 0 else None)
        ax.set_ylabel("voltage [V]")
        ax.set_xlabel("time [s]")
        ax.legend(loc="best", fontsize=8)
        ax.tick_params(labelbottom=True)  # each column of panels has its time axis (shared x hides inner ones)
    for ax in grid.flat:
        ax.grid(True, alpha=0.3)
    fig.suptitle(sc.name)
    return fig


def _carrier(result, joint: int) -> str:
    """' (20 kHz)' for a run whose drive on ``joint`` sets duties on a PWM carrier (its inverter's f_pwm), else ''."""
    from ..sim.drives import drive_pwm

    if not drive_pwm(result.scenario.controllers[joint - 1].c_kind):
        return ""
    return f" ({result.scenario.plant.joints[joint - 1].inverter.f_pwm / 1e3:g} kHz)"


def _floor(err: np.ndarray) -> np.ndarray:
    """|error| for a log axis: exact zeros (a reference met exactly, e.g. at t = 0) drawn at the smallest
    positive value of the series, or 1e-12 N m."""
    pos = err[err > 0]
    return np.maximum(err, pos.min() if pos.size else 1e-12)


# ---------------------------------------------------------------------------------------------- study figures
def _ylim(amplitude: float, step: bool, lo: float, hi: float):
    """Axis range covering the data, at most 2.5 amplitudes either side (a runaway run is clipped)."""
    a = abs(amplitude)
    cap_lo, cap_hi = (-0.5 * a, 2.5 * a) if step else (-2.5 * a, 2.5 * a)
    base_lo, base_hi = (-0.05 * a, 1.15 * a) if step else (-1.15 * a, 1.15 * a)
    lo = max(cap_lo, min(base_lo, lo - 0.05 * a))
    hi = min(cap_hi, max(base_hi, hi + 0.05 * a))
    return lo, hi


def fig_case(runs: Mapping[str, object], title: Optional[str] = None, inset: Optional[float] = None,
             figsize=(8.0, 7.0)) -> Figure:
    """A study figure like the paper's Figures 1-6: panel (a) joint 1, panel (b) joint 2, each with the reference
    tau_d and the joint torque tau [N m] of every controller over time [s].

    ``runs``: controller name ('pd', 'dsmc', 'sme') -> :class:`~flexjoint.sim.Result`, or the exception of a
    run that failed (shown in the legend with its failure time). ``inset``: for step references, the length [s]
    of the start-up window magnified in an inset (default 0.06 s for steps, none for sines). The y range covers the
    data up to 2.5 reference amplitudes (a runaway response is clipped and marked "clipped" in the legend).
    """
    fig = _new_figure(figsize)
    axes = fig.subplots(2, 1, sharex=True)
    first = next((r for r in runs.values() if hasattr(r, "dataset")), None)
    if first is None:
        for ax in axes:
            ax.text(0.5, 0.5, "every run failed", ha="center", va="center", transform=ax.transAxes)
        if title:
            fig.suptitle(title)
        return fig
    ref0 = first.scenario.references[0]
    step = ref0.type == "step"
    amplitude = getattr(ref0, "amplitude", 1.0) or 1.0
    if inset is None and step:
        inset = 0.06
    for p, ax in enumerate(axes):
        joint = p + 1
        t = first.dataset["time"].values
        tref = first.dataset["tau_ref"].sel(joint=joint).values
        lo, hi = float(np.min(tref)), float(np.max(tref))
        lines = []
        for name, res in runs.items():
            style = dict(STYLE.get(name, dict(label=name.upper())))
            if not hasattr(res, "dataset"):
                t_fail = getattr(res, "t", None)
                style["label"] += f" (failed{f' at t = {t_fail:.4g} s' if t_fail is not None else ''})"
                ax.plot([], [], **style)
                continue
            style["label"] += _carrier(res, joint)
            tau = res.dataset["tau"].sel(joint=joint).values
            lines.append((res.dataset["time"].values, tau, style))
            lo, hi = min(lo, float(np.min(tau))), max(hi, float(np.max(tau)))
        ylo, yhi = _ylim(amplitude, step, lo, hi)
        for tt, tau, style in lines:
            if np.min(tau) < ylo or np.max(tau) > yhi:
                style["label"] += " (clipped)"
            ax.plot(tt, tau, **style)
        ax.plot(t, tref, **REF_STYLE)
        ax.set_ylim(ylo, yhi)
        ax.set_xlim(t[0], t[-1])
        ax.set_ylabel(r"joint torque $\tau_%d$ [N m]" % joint)
        ax.set_title(f"({'ab'[p]}) joint {joint}", loc="left")
        ax.grid(True, alpha=0.3)
        ax.legend(loc="center right" if step else "upper right", fontsize=8, ncol=1 if step else 2,
                  framealpha=0.9)
        if step and inset and inset < t[-1]:
            ins = ax.inset_axes([0.30, 0.10, 0.36, 0.55])
            for tt, tau, style in lines:
                s = {k: v for k, v in style.items() if k != "label"}
                ins.plot(tt, tau, **s)
            ins.plot(t, tref, **{k: v for k, v in REF_STYLE.items() if k != "label"})
            ins.set_xlim(0, inset)
            ins.set_ylim(ylo, yhi)
            ins.set_xticks(np.linspace(0, inset, 4))
            ins.tick_params(labelsize=7)
            ins.set_title(f"first {inset * 1e3:g} ms", fontsize=7)
            ins.grid(True, alpha=0.3)
    axes[-1].set_xlabel("time [s]")
    if title:
        # long titles break before their parenthesis (the plant settings), not in the middle of a quantity
        fig.suptitle(title.replace(" (", "\n(", 1) if len(title) > 75 else title)
    return fig


def fig_error(runs: Mapping[str, object], title: Optional[str] = None, figsize=(8.0, 6.0)) -> Figure:
    """The companion of :func:`fig_case`: the tracking error |tau_d - tau| [N m] of every controller on a log
    scale, panel (a) joint 1, (b) joint 2, so that differences of orders of magnitude (which controller tracks
    best) can be seen. Failed runs are named in the legend."""
    fig = _new_figure(figsize)
    axes = fig.subplots(2, 1, sharex=True)
    for p, ax in enumerate(axes):
        joint = p + 1
        for name, res in runs.items():
            style = dict(STYLE.get(name, dict(label=name.upper())))
            if not hasattr(res, "dataset"):
                style["label"] += " (failed)"
                ax.plot([], [], **style)
                continue
            style["label"] += _carrier(res, joint)
            ds = res.dataset
            err = np.abs(ds["tau_ref"].sel(joint=joint).values - ds["tau"].sel(joint=joint).values)
            ax.semilogy(ds["time"].values, _floor(err), **style)
        ax.set_ylabel(r"$|\tau_{d,%d} - \tau_%d|$ [N m]" % (joint, joint))
        ax.set_title(f"({'ab'[p]}) joint {joint}", loc="left")
        ax.grid(True, which="major", alpha=0.3)
    axes[-1].set_xlabel("time [s]")
    handles, labels = axes[0].get_legend_handles_labels()
    if handles:  # one legend for both panels, outside the data
        fig.legend(handles, labels, loc="outside lower center", ncol=len(labels), fontsize=8)
    if title:
        fig.suptitle(title.replace(" (", "\n(", 1) if len(title) > 75 else title)
    return fig


def fig_emf(runs: Mapping[str, object], joint: int = 2, title: Optional[str] = None, figsize=(8.0, 3.6)) -> Figure:
    """Back-EMF |lambda0 omega_e| [V] of one joint for every controller against the available voltage (4/3) U0
    (the physical limit of docs/study.md). ``runs`` as in :func:`fig_case`."""
    fig = _new_figure(figsize)
    ax = fig.subplots()
    umax = None
    for name, res in runs.items():
        if not hasattr(res, "dataset"):
            continue
        ds = res.dataset
        ax.plot(ds["time"].values, np.abs(ds["emf"].sel(joint=joint).values), **STYLE.get(name, dict(label=name)))
        umax = _metrics.u_max(ds, joint, res.scenario.plant.joints[joint - 1].inverter.U0)
    if umax is not None:
        ax.axhline(umax, color="black", ls="--", lw=1.2, label=rf"available $\frac{{4}}{{3}}U_0$ = {umax:g} V")
    ax.set_xlabel("time [s]")
    ax.set_ylabel(r"back-EMF $|\lambda_0\omega_e|$ [V]")
    ax.grid(True, alpha=0.3)
    handles, labels = ax.get_legend_handles_labels()
    if handles:  # below the axes: the curves reach the top right corner, where a legend inside covered them
        fig.legend(handles, labels, loc="outside lower center", ncol=len(labels), fontsize=8)
    if title:
        ax.set_title(textwrap.fill(title, 90), fontsize=10)
    return fig


# ---------------------------------------------------------------------------------------------- files
def savefig_atomic(fig: Figure, path, dpi: int = 120) -> Path:
    """Save ``fig`` to ``path`` (format from the suffix: .png, .svg, .pdf) through a temporary file in the same
    directory, renamed into place when complete."""
    path = Path(path)
    fmt = path.suffix.lstrip(".") or "png"
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format=fmt, dpi=dpi)
    return path


def close(fig: Figure) -> None:
    """Release a figure made here (they are not registered with pyplot; this drops its canvas state)."""
    fig.clear()
    plt.close(fig)
