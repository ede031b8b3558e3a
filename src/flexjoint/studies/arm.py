"""Joint-torque tracking on every joint of a serial robot under gravity (``flexjoint study arm --robot panda``).

The robot is a preset of :mod:`flexjoint.config.robots` (drives sized from its URDF, docs/serial.md §2). Every joint
tracks its own torque reference while the arm moves under gravity (the references do not hold the arm up: the link
motion is the torque loops' disturbance): joints 1, 3, 5, ... a step of 20 % of the joint's effort limit at
t = 10 ms, joints 2, 4, ... a 4 Hz sine of 10 % of it. One run per controller that suits a serial arm with these
drives: the PD cascade (its gains scaled to the joint's drive, so that the loop gain k_p gamma k_t equals the
paper's, and the current limit at 1.5 I_max) and the DSMC (the paper's gains: they set the error dynamics, not the
drive). The SME is left out: its nominal model (a_hat, b_hat) exists for the paper's planar arm only.

Writes into DIR (each file atomically): ``metrics.csv`` (one row per run and joint: the study's metrics plus the
drive margins), ``fig_<controller>.png`` (torque and reference per joint), ``fig_margins.png``, ``report.md``.
Margins per joint: voltage margin = (4/3) U0 / peak |lambda0 omega_e| (> 1: the back-EMF never reaches the voltage
an active switching vector gives), current margin = I_max / peak |i_q| with I_max the sizing rule's 10 A; and the
URDF's position limits: the largest excursion beyond them [rad] (0 if kept).
"""

from __future__ import annotations

import math
import time
from pathlib import Path
from typing import Dict, Optional

import numpy as np
import pandas as pd

from .._atomic import atomic_write_text
from .._version import __version__
from ..analysis import metrics as _metrics
from ..analysis import plotting as _plot
from ..config import paper, robots
from ..config.controllers import DSMC, PD
from ..config.plant import Plant
from ..config.scenario import Scenario
from ..sim.operating import plant_constants
from ._common import StudyResult, check_settings, out_folder

CONTROLLERS = ("pd", "dsmc")
#: initial pose of each preset [rad] (Panda: its "ready" pose; UR5: upper arm up, forearm horizontal)
POSES = {"panda": [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785], "ur5": [0.0, -1.571, 1.571, 0.0, 0.0, 0.0]}
STEP_FRACTION, SINE_FRACTION, SINE_HZ, T_STEP = 0.2, 0.1, 4.0, 0.01


def controller(kind: str, plant: Plant, j: int) -> dict:
    """The controller of joint ``j`` (see the module docstring)."""
    if kind == "dsmc":
        return DSMC().model_dump()
    jp = plant.joints[j]
    k_t = plant_constants(plant)["k_t"][j]  # (3/2) P lambda0, as the core derives it
    scale = (paper.GAMMA * robots.KT_REF) / (jp.gamma * k_t)  # the paper's gamma k_t over this joint's
    pd0 = PD()
    return dict(pd0.model_dump(), k_p=pd0.k_p * scale, k_d=pd0.k_d * scale, i_max=1.5 * robots.I_MAX)


def references(plant: Plant) -> list:
    refs = []
    for i, eff in enumerate(plant.arm.effort):
        if i % 2 == 0:
            refs.append(dict(type="step", amplitude=STEP_FRACTION * eff, t_step=T_STEP))
        else:
            refs.append(dict(type="sine", amplitude=SINE_FRACTION * eff, frequency=SINE_HZ))
    return refs


def arm_scenarios(robot: str, duration: float, sample_time: float) -> Dict[str, Scenario]:
    plant = robots.arm(robot)
    n = plant.n
    q0 = POSES.get(robot, [0.0] * n)
    out = {}
    for kind in CONTROLLERS:
        out[kind] = Scenario.build(dict(
            name=f"{robot}-{kind}", plant=plant.model_dump(),
            controllers=[controller(kind, plant, j) for j in range(n)], references=references(plant),
            settings=dict(duration=duration, sample_time=sample_time, record_rate=min(1e5, 1.0 / sample_time),
                          t_steady=duration / 2),
            initial=dict(q=q0, theta=q0)))
    return out


def margins(result) -> pd.DataFrame:
    sc, ds = result.scenario, result.dataset
    arm = sc.plant.arm
    rows = []
    for j, joint in enumerate(ds["joint"].values):
        q = ds["q"].sel(joint=int(joint)).values
        lo, hi = arm.lower[j], arm.upper[j]
        beyond = 0.0
        if lo is not None:
            beyond = max(beyond, float(np.max(lo - q)))
        if hi is not None:
            beyond = max(beyond, float(np.max(q - hi)))
        jp = sc.plant.joints[j]
        pe = _metrics.peak_abs_emf(ds, int(joint))
        pi = _metrics.peak_iq(ds, int(joint))
        rows.append(dict(joint=int(joint), joint_name=arm.joint_names[j],
                         voltage_margin=(4.0 / 3.0) * jp.inverter.U0 / pe if pe > 0 else math.inf,
                         current_margin=robots.I_MAX / pi if pi > 0 else math.inf,
                         limit_excursion=max(beyond, 0.0), q_travel=float(np.ptp(q))))
    return pd.DataFrame(rows)


def _fig_tracking(result, title):
    ds = result.dataset
    joints = list(ds["joint"].values)
    fig = _plot._new_figure((3.2 * len(joints), 3.2))
    axes = fig.subplots(1, len(joints), squeeze=False)[0]
    t = ds["time"].values
    for ax, joint in zip(axes, joints):
        ax.plot(t, ds["tau_ref"].sel(joint=joint), color="black", ls="--", lw=1.0, label=r"$\tau_d$")
        ax.plot(t, ds["tau"].sel(joint=joint), color="#D55E00", lw=1.0, label=r"$\tau$")
        ax.set_title(f"joint {int(joint)}", fontsize=9)
        ax.set_xlabel("time [s]")
        ax.grid(True, alpha=0.3)
    axes[0].set_ylabel("joint torque [N m]")
    axes[0].legend(fontsize=8)
    fig.suptitle(title)
    return fig


def _fig_margins(table: pd.DataFrame, title):
    fig = _plot._new_figure((8.0, 3.4))
    axes = fig.subplots(1, 2)
    for ax, col, label in ((axes[0], "voltage_margin", "voltage margin (4/3)U0 / peak EMF"),
                           (axes[1], "current_margin", "current margin I_max / peak |i_q|")):
        for k, (ctrl, sub) in enumerate(table.groupby("controller")):
            ax.bar(sub["joint"] + 0.4 * (k - 0.5), sub[col].clip(upper=20), width=0.4, label=ctrl.upper())
        ax.axhline(1.0, color="black", lw=0.8, ls="--")
        ax.set_xlabel("joint")
        ax.set_ylabel(label, fontsize=8)
        ax.grid(True, alpha=0.3)
    axes[0].legend(fontsize=8)
    fig.suptitle(title)
    return fig


def arm_study(out_dir, robot: str = "panda", duration: float = 0.3, sample_time: float = 1e-6,
              jobs: Optional[int] = None, progress: bool = True) -> StudyResult:
    """Run the study of ``robot`` and write metrics, figures and report into ``out_dir``; returns a
    :class:`~flexjoint.studies._common.StudyResult` (the files, the table of metrics.csv, the failed runs)."""
    from ..sim.runner import simulate_many

    check_settings(duration=duration, sample_time=sample_time, jobs=jobs)
    out = out_folder(out_dir, create=False)
    scs = arm_scenarios(robot, duration, sample_time)  # the robot and every scenario checked before a file is made
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    results = simulate_many(list(scs.values()), jobs=jobs, progress=progress, return_exceptions=True)
    wall = time.perf_counter() - t0
    files: Dict[str, Path] = {}
    frames, failed = [], []
    for (kind, sc), res in zip(scs.items(), results):
        if isinstance(res, BaseException):
            failed.append(sc.name)
            frames.append(_metrics.failed_metrics(sc, res))
            continue
        m = _metrics.run_metrics(res).merge(margins(res), on="joint")
        frames.append(m)
        fig = _fig_tracking(res, f"{robot}, {kind.upper()}: joint torque and reference")
        files[f"fig_{kind}.png"] = _plot.savefig_atomic(fig, out / f"fig_{kind}.png")
        _plot.close(fig)
    df = pd.concat(frames, ignore_index=True)
    files["metrics.csv"] = atomic_write_text(out / "metrics.csv", df.to_csv(index=False))
    ok = df[df["status"] == "ok"]
    if len(ok):
        fig = _fig_margins(ok, f"{robot}: drive margins per joint (> 1: margin left)")
        files["fig_margins.png"] = _plot.savefig_atomic(fig, out / "fig_margins.png")
        _plot.close(fig)
    files["report.md"] = atomic_write_text(out / "report.md", _report(robot, df, duration, sample_time, wall,
                                                                     failed))
    return StudyResult(files=files, table=df, failed=failed,
                       settings=dict(robot=robot, duration=duration, sample_time=sample_time, wall_time=wall))


def _report(robot, df, duration, sample_time, wall, failed) -> str:
    cols = ["controller", "joint", "joint_name", "reference", "rms_error_steady", "max_error_steady", "rise_time",
            "overshoot", "delay", "peak_iq", "voltage_margin", "current_margin", "limit_excursion"]
    have = [c for c in cols if c in df.columns]
    lines = [f"# Joint-torque tracking on the {robot} under gravity", "",
             f"flexjoint {__version__}; {duration:g} s per run at T_s = {sample_time:g} s (RK4, switched inverter), "
             f"{len(df['controller'].unique())} runs in {wall:.1f} s wall time.", "",
             "Drives sized from the URDF (docs/serial.md §2); references: steps of 20 % of the effort limit on joints "
             "1, 3, 5, ..., 4 Hz sines of 10 % on joints 2, 4, ...; the arm starts at rest and moves under gravity. "
             "Voltage margin (4/3) U0 / peak back-EMF and current margin I_max / peak |i_q| (I_max = 10 A): below 1 "
             "the drive is at its limit. limit_excursion: how far [rad] the joint went beyond its URDF limits.", ""]
    if failed:
        lines += [f"Failed runs: {', '.join(failed)}", ""]
    lines.append("| " + " | ".join(have) + " |")
    lines.append("|" + "---|" * len(have))
    for _, r in df.iterrows():
        cells = []
        for c in have:
            v = r[c]
            cells.append(f"{v:.4g}" if isinstance(v, float) else str(v))
        lines.append("| " + " | ".join(cells) + " |")
    lines += ["", "Figures: " + ", ".join(f"`fig_{c}.png`" for c in df["controller"].unique()) +
              ", `fig_margins.png`.", ""]
    exceeded = df[(df.get("limit_excursion", pd.Series(dtype=float)) > 0)] if "limit_excursion" in df else []
    if len(exceeded):
        lines.append("Diagnostic: joint limits exceeded in " + ", ".join(
            f"{r.controller} joint {r.joint} ({r.limit_excursion:.3g} rad)" for r in exceeded.itertuples()) +
            " (the simulation does not stop the joints at their limits).")
    return "\n".join(lines) + "\n"
