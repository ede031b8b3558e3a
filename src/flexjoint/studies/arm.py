"""A serial robot doing a task (``flexjoint study arm --robot panda | --urdf PATH``; docs/task.md §6).

The robot is a preset of :mod:`flexjoint.config.robots` or any URDF, its drives sized from the URDF's limits
(docs/task.md §2). It runs a pick-and-place motion (:func:`pick_and_place`: home, above the pick, pick, above the
place, place, home; minimum-jerk segments, 2.5 s) under the outer loop of docs/task.md §1 at 1 kHz: joint impedance
around the motion with gravity compensation and the computed-torque feed-forward, its K and D by the rule of
docs/task.md §3. Each torque controller runs on every joint, tuned by its rule (docs/task.md §3):

* FOC (PI current loops, PD torque loop with torque feed-forward) on the averaged PWM model at its update period
  (20 kHz carrier, two duty loads per period: T_s = 25 us);
* the PD cascade, DSMC and SME, which switch the bridge directly, on the switched inverter at T_s = 1 us (their
  sliding-mode current loops and surfaces need the microsecond sample; at 25 us they chatter at a ripple of
  tens of N m).

The arm starts at rest in static equilibrium at the motion's first point. Writes into DIR (each file atomically):
``metrics.csv`` (one row per controller and joint: :func:`flexjoint.analysis.metrics.task_metrics`, with the
controller and its sample time), ``drives.csv`` (the sized data sheet of every joint), ``fig_torque_<c>.png``
(tau_d and tau per joint), ``fig_error.png`` (tau_d - tau per joint, every controller), ``fig_position.png``
(q_d - q per joint), ``fig_current.png`` (peak phase current against the rating), ``report.md``.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Dict, List, Optional, Sequence

import numpy as np
import pandas as pd

from .._atomic import atomic_write_text
from .._version import __version__
from ..analysis import metrics as _metrics
from ..analysis import plotting as _plot
from ..config import robots, tuning
from ..config.motions import DURATIONS, LIFT, PICK, PLACE, POSES, default_pose, pick_and_place  # noqa: F401
from ..config.plant import Plant
from ..config.scenario import Scenario
from ..errors import ConfigError
from ._common import StudyResult, check_choices, check_settings, out_folder

CONTROLLERS = tuple(tuning.RULES)  # ("foc", "pd", "dsmc", "sme"): every rule
#: the run length: the whole motion [s]
DURATION = float(sum(DURATIONS))
#: the switched controllers' sample time [s]; FOC runs at its carrier's update period
SWITCHED_SAMPLE_TIME = 1e-6
#: the outer loop's rate [Hz] and the records' rate [Hz]
OUTER_RATE = 1000.0
RECORD_RATE = 2000.0
#: the verdict's bound on FOC's torque-tracking RMS error, relative to the joint's peak |tau_d| [%]
FOC_BOUND_PCT = 5.0


def plant_of(robot: Optional[str] = None, urdf=None, lock: Optional[Sequence[str]] = None) -> tuple:
    """(name, plant, home pose) of a preset ``robot`` or of the URDF ``urdf`` (its joints in ``lock`` frozen)."""
    if (robot is None) == (urdf is None):
        raise ConfigError("give a preset robot or a URDF (--robot NAME or --urdf PATH), one of the two")
    if robot is not None:
        plant = robots.arm(robot)
        return robot, plant, list(POSES.get(robot, default_pose(plant.arm.lower, plant.arm.upper)))
    plant = robots.plant_from_urdf(Path(urdf), lock=list(lock or []))
    return plant.arm.name or Path(urdf).stem, plant, default_pose(plant.arm.lower, plant.arm.upper)


def task_scenarios(name: str, plant: Plant, home, controllers=CONTROLLERS, duration: Optional[float] = None,
                   sample_time: float = SWITCHED_SAMPLE_TIME, foc_sample_time: Optional[float] = None,
                   motion: Optional[dict] = None, outer_rate: float = OUTER_RATE) -> Dict:
    """The study's scenario of every controller (completed: tuned drives, impedance, equilibrium start), on the
    pick-and-place motion or on ``motion`` (a motion table; ``home`` its first point)."""
    from ..sim import complete, tune

    if motion is None:
        motion = pick_and_place(plant, home)  # checked against the URDF's limits as each scenario is built
    T = float(_motion_end(motion)) if duration is None else duration
    out = {}
    for kind in controllers:
        joints = []
        for jp in plant.joints:
            d = jp.model_dump(exclude_none=True)
            d["inverter"] = dict(d["inverter"], **(tuning.inverter_for(kind) or dict(kind="auto")))
            joints.append(d)
        inv = plant.joints[0].inverter
        T_s = (foc_sample_time or 1.0 / (inv.updates * inv.f_pwm)) if kind == "foc" else sample_time
        sc = Scenario.build(dict(
            name=f"{name}-{kind}", plant=dict(arm=plant.arm.model_dump(exclude_none=True), joints=joints),
            controllers=[dict(type="short")] * plant.n, outer=dict(type="impedance", rate=outer_rate),
            motion=motion, initial=dict(q=list(map(float, home))),
            settings=dict(duration=T, sample_time=T_s, record_rate=min(RECORD_RATE, 1.0 / T_s), t_steady=0.0)))
        out[kind] = complete(tune(sc, kind))
    return out


def _motion_end(motion: dict) -> float:
    """When a motion table ends [s] (its model's ``end``)."""
    from pydantic import TypeAdapter

    from ..config.motions import Motion

    return TypeAdapter(Motion).validate_python(motion).end


def arm_study(out_dir, robot: Optional[str] = "panda", urdf=None, lock: Optional[Sequence[str]] = None,
              controllers: Sequence[str] = CONTROLLERS, duration: float = DURATION,
              sample_time: float = SWITCHED_SAMPLE_TIME, foc_sample_time: Optional[float] = None,
              jobs: Optional[int] = None, progress: bool = True) -> StudyResult:
    """Run the study of a preset ``robot`` or of ``urdf`` and write metrics, figures and report into ``out_dir``;
    returns a :class:`~flexjoint.studies._common.StudyResult` (files, the table of metrics.csv, failed runs,
    verdicts). ``duration``: the run [s] (default the whole motion, 2.5 s); ``sample_time``: the switched
    controllers' [s]; ``foc_sample_time`` None: FOC's carrier update period."""
    from ..sim.runner import simulate_many

    if urdf is not None:
        robot = None
    controllers = check_choices("controllers", controllers, CONTROLLERS)
    check_settings(jobs=jobs, duration=duration, sample_time=sample_time,
                   **({} if foc_sample_time is None else dict(foc_sample_time=foc_sample_time)))
    out = out_folder(out_dir, create=False)
    name, plant, home = plant_of(robot, urdf, lock)
    scs = task_scenarios(name, plant, home, controllers, duration, sample_time, foc_sample_time)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    import warnings

    with warnings.catch_warnings():  # the table reports every rating passed (over_rating_samples, faults)
        warnings.simplefilter("ignore", UserWarning)
        results = simulate_many(list(scs.values()), jobs=jobs, progress=progress, return_exceptions=True)
    wall = time.perf_counter() - t0
    files: Dict[str, Path] = {}
    frames, failed, ok = [], [], {}
    for (kind, sc), res in zip(scs.items(), results):
        if isinstance(res, BaseException):
            failed.append(sc.name)
            frames.append(pd.DataFrame([dict(controller=kind, joint=j + 1, status="failed",
                                             message=f"{type(res).__name__}: {res}") for j in range(plant.n)]))
            continue
        m = _metrics.task_metrics(res)
        m.insert(0, "controller", kind)
        m.insert(1, "sample_time", sc.settings.sample_time)
        m["status"], m["message"] = "ok", ""
        frames.append(m)
        ok[kind] = res
        fig = _fig_torque(res, f"{name}, {kind.upper()}: joint torque and its reference")
        files[f"fig_torque_{kind}.png"] = _plot.savefig_atomic(fig, out / f"fig_torque_{kind}.png")
        _plot.close(fig)
    df = pd.concat(frames, ignore_index=True)
    files["metrics.csv"] = atomic_write_text(out / "metrics.csv", df.to_csv(index=False))
    sheets = robots.drive_sheets(plant)
    drv = pd.DataFrame([dict(joint=j + 1, joint_name=nm, **{k: v for k, v, _ in s.rows()}, source=s.source)
                        for j, (nm, s) in enumerate(sheets.items())])
    files["drives.csv"] = atomic_write_text(out / "drives.csv", drv.to_csv(index=False))
    if ok:
        for fname, fn in (("fig_error.png", _fig_error), ("fig_position.png", _fig_position),
                          ("fig_current.png", _fig_current)):
            fig = fn(ok, df, name)
            files[fname] = _plot.savefig_atomic(fig, out / fname)
            _plot.close(fig)
    verdicts = _verdicts(df)
    files["report.md"] = atomic_write_text(out / "report.md", _report(name, plant, scs, df, drv, wall, failed,
                                                                     verdicts))
    return StudyResult(files=files, table=df, failed=failed, verdicts=verdicts,
                       settings=dict(robot=name, duration=next(iter(scs.values())).settings.duration,
                                     sample_time=sample_time, wall_time=wall))


# ---------------------------------------------------------------------------------------------- verdicts, report
def _verdicts(df: pd.DataFrame) -> dict:
    out = {}
    for kind, sub in df.groupby("controller", sort=False):
        if (sub["status"] != "ok").any():
            out[kind] = "failed"
            continue
        worst = float(sub["rms_error_pct"].max())
        over = int(sub["over_rating_samples"].fillna(0).sum())
        faults = int(sub["faults"].fillna(0).sum())
        good = worst <= FOC_BOUND_PCT and over == 0 and faults == 0
        out[kind] = (f"{'holds' if good else 'does not hold'}: worst joint RMS error {worst:.3g} % of its peak "
                     f"|tau_d| (bound {FOC_BOUND_PCT:g} %), {over} samples above a rated peak current, {faults} "
                     "faults")
    return out


def _table(df: pd.DataFrame, cols: List[str]) -> List[str]:
    have = [c for c in cols if c in df.columns]
    units = {**_metrics.TASK_UNITS, "sample_time": "s"}
    lines = ["| " + " | ".join(f"{c} [{units[c]}]" if units.get(c, "-") != "-" else c for c in have) + " |",
             "|" + "---|" * len(have)]
    for _, r in df.iterrows():
        cells = []
        for c in have:
            v = r[c]
            cells.append(f"{v:.4g}" if isinstance(v, (float, np.floating)) else str(v))
        lines.append("| " + " | ".join(cells) + " |")
    return lines


def _report(name, plant, scs, df, drv, wall, failed, verdicts) -> str:
    sc0 = next(iter(scs.values()))
    motion = sc0.motion
    lines = [f"# {name} doing a pick-and-place task", "",
             f"flexjoint {__version__}; {len(scs)} runs of {sc0.settings.duration:g} s in {wall:.1f} s wall time.",
             "",
             "The arm follows a pick-and-place motion (minimum-jerk segments through home, above the pick, the pick, "
             f"above the place, the place and home; {sum(motion.durations):g} s) under joint impedance with "
             f"gravity compensation and computed-torque feed-forward at {OUTER_RATE:g} Hz (docs/task.md §1), K and "
             "D by the rule of docs/task.md §3, starting at rest in static equilibrium. Each torque controller runs "
             "on every joint, tuned by its rule: FOC on the averaged PWM model at its update period, the PD cascade, "
             "DSMC and SME on the switched inverter (sample times in the table). Drives sized from the URDF "
             "(docs/task.md §2, `drives.csv`); every inverter trips on a phase current above its rated peak "
             "(docs/task.md §4).", ""]
    if failed:
        lines += [f"Failed runs: {', '.join(failed)}", ""]
    lines += ["## Verdicts", ""] + [f"- **{k.upper()}**: {v}" for k, v in verdicts.items()] + [""]
    lines += ["## Metrics per controller and joint (`metrics.csv`)", ""]
    lines += _table(df, ["controller", "sample_time", "joint", "joint_name", "rms_error", "max_error", "peak_tau_d",
                         "rms_error_pct", "peak_iq", "peak_i_phase", "rated_peak_current", "voltage_margin",
                         "position_error_max", "faults"])
    lines += ["", "## The sized drives (`drives.csv`)", ""]
    cols = [c for c in drv.columns if c != "source"]
    lines += ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    for _, r in drv.iterrows():
        lines.append("| " + " | ".join(f"{r[c]:.4g}" if isinstance(r[c], float) else str(r[c]) for c in cols) + " |")
    lines += ["", "Units: R_terminal [ohm], L_terminal [mH], k_t [N m/A], J_rotor [kg cm^2], I_rated and I_peak [A], "
              "U_bus [V]. Source of each: " + (drv["source"].iloc[0] if len(drv) else "") + ".", "",
              "## The motion", "", "| point | " + " | ".join(f"q{j + 1} [rad]" for j in range(plant.n)) + " |",
              "|" + "---|" * (plant.n + 1)]
    for i, p in enumerate(motion.points):
        lines.append(f"| {i} | " + " | ".join(f"{v:.4g}" for v in p) + " |")
    lines += ["", "Figures: " + ", ".join(f"`fig_torque_{k}.png`" for k in scs) +
              ", `fig_error.png`, `fig_position.png`, `fig_current.png`.", ""]
    return "\n".join(lines) + "\n"


# ---------------------------------------------------------------------------------------------- figures
def _names(res) -> List[str]:
    return getattr(res.scenario.plant.arm, "joint_names", None) or [f"joint {j + 1}" for j in range(res.scenario.plant.n)]


def _fig_torque(res, title):
    ds = res.dataset
    n = ds.sizes["joint"]
    rows, cols = _plot.joint_grid(n)
    fig = _plot._new_figure((3.6 * cols, 2.7 * rows + 0.6))
    axes, grid = _plot.joint_axes(fig, n, sharex=True)
    t = ds["time"].values
    for j, ax in enumerate(axes):
        ax.plot(t, ds["tau_ref"].isel(joint=j), **dict(_plot.REF_STYLE, lw=1.2))
        ax.plot(t, ds["tau"].isel(joint=j), color="#D55E00", lw=1.0, label=r"$\tau$")
        ax.set_title(f"joint {j + 1} ({_names(res)[j]})", fontsize=9)
        ax.set_ylabel("joint torque [N m]", fontsize=8)
        ax.grid(True, alpha=0.3)
    for ax in grid[-1]:
        ax.set_xlabel("time [s]")
    axes[0].legend(fontsize=7)
    fig.suptitle(title)
    return fig


def _fig_each(ok, title, ylabel, value):
    first = next(iter(ok.values()))
    n = first.dataset.sizes["joint"]
    rows, cols = _plot.joint_grid(n)
    fig = _plot._new_figure((3.6 * cols, 2.7 * rows + 0.6))
    axes, grid = _plot.joint_axes(fig, n, sharex=True)
    for kind, res in ok.items():
        ds = res.dataset
        st = _plot.STYLE.get(kind, {})
        for j, ax in enumerate(axes):
            ax.plot(ds["time"].values, value(ds, j), color=st.get("color"), ls=st.get("ls", "-"), lw=1.0,
                    label=kind.upper())
    for j, ax in enumerate(axes):
        ax.set_title(f"joint {j + 1} ({_names(first)[j]})", fontsize=9)
        ax.set_ylabel(ylabel, fontsize=8)
        ax.grid(True, alpha=0.3)
    for ax in grid[-1]:
        ax.set_xlabel("time [s]")
    axes[0].legend(fontsize=7)
    fig.suptitle(title)
    return fig


def _fig_error(ok, df, name):
    return _fig_each(ok, f"{name}: torque-tracking error per joint", r"$\tau_d - \tau$ [N m]",
                     lambda ds, j: (ds["tau_ref"] - ds["tau"]).isel(joint=j).values)


def _fig_position(ok, df, name):
    return _fig_each(ok, f"{name}: position error q_d - q per joint", r"$q_d - q$ [rad]",
                     lambda ds, j: (ds["q_ref"] - ds["q"]).isel(joint=j).values)


def _fig_current(ok, df, name):
    sub = df[df["status"] == "ok"]
    n = int(sub["joint"].max())
    fig = _plot._new_figure((max(6.0, 1.1 * n + 2), 3.6))
    ax = fig.subplots()
    kinds = list(ok)
    w = 0.8 / max(1, len(kinds))
    for k, kind in enumerate(kinds):
        s = sub[sub["controller"] == kind]
        st = _plot.STYLE.get(kind, {})
        val = s["peak_i_phase"].where(np.isfinite(s["peak_i_phase"]), s["peak_iq"])
        ax.bar(s["joint"] + w * (k - (len(kinds) - 1) / 2), val, width=w, color=st.get("color"), label=kind.upper())
    first = sub[sub["controller"] == kinds[0]]
    ax.scatter(first["joint"], first["rated_peak_current"], marker="_", s=400, color="black", zorder=3,
               label="rated peak")
    ax.set_xlabel("joint")
    ax.set_ylabel("peak phase current [A]")
    ax.set_xticks(range(1, n + 1))
    ax.grid(True, axis="y", alpha=0.3)
    ax.legend(fontsize=7)
    fig.suptitle(f"{name}: peak phase current per joint against its rating")
    return fig
