"""Can my drives do this motion? (``flexjoint check MOTION --robot NAME | --urdf PATH``; docs/check.md)

A motion file (a CSV with a ``t`` column and one column per joint, an NPZ with ``t`` and ``q``, or a TOML file with
a motion table: the motions of docs/task.md §1) on a preset robot or any serial arm's URDF, with the drives sized
from its limits or from a drive-set file (``--drives``). The static check (:func:`flexjoint.analysis.feasibility.
static_check`) gives per joint the margins of torque, torque rate, speed, voltage, peak and continuous current,
I2t, winding temperature over N repetitions (or in the periodic steady state) and gear life, each with its
verdict; ``--simulate CONTROLLER`` runs the motion in closed loop (the robot-task setup of docs/task.md: the
impedance outer loop with gravity compensation and feed-forward, the controller tuned by its rule on every joint,
the motors started at the temperatures of the repetition the static check evaluates) and computes the same margins
from its records, side by side with the static ones, with the tracking achieved. Writes into DIR (each file
atomically): ``margins.csv``, ``fig_speed_torque.png``, ``fig_temperature.png`` (not with ``figures=False``),
``comparison.csv`` (with ``simulate``), ``report.md``.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Dict, List, Optional, Sequence

import numpy as np
import pandas as pd

from .._atomic import atomic_write_text
from .._version import __version__
from ..analysis import feasibility as _f
from ..config import robots
from ..config.motions import Motion, check_limits, load_motion, order_columns
from ..config.plant import Plant, SerialArm
from ..config.tuning import RULES
from ..errors import ConfigError

#: the controllers a simulated check runs, tuned by their rules (as the arm study's, studies/arm.py)
CONTROLLERS = tuple(RULES)

#: published limits of the presets that a URDF does not carry: the Panda's torque rate, 1 000 N m/s on every joint
#: (Franka Control Interface documentation, "Robot and interface specifications", joint space limits: the
#: derivative of the commanded torque, tau_dot_max = 1000 N m/s)
TORQUE_RATE = {"panda": [1000.0] * 7}


@dataclass
class CheckResult:
    """What ``flexjoint check`` found: the static check, the simulated margins and their comparison (None without
    ``--simulate``), the tracking achieved, the verdict (``feasible``; ``failures``: one sentence per margin below
    1), the files written, the exit status it asks for (0 feasible, 1 infeasible)."""

    static: _f.StaticCheck
    simulated: Optional[pd.DataFrame] = None
    comparison: Optional[pd.DataFrame] = None
    tracking: Optional[pd.DataFrame] = None
    result: object = None
    feasible: bool = True
    failures: List[str] = field(default_factory=list)
    files: Dict[str, Path] = field(default_factory=dict)
    settings: Dict[str, object] = field(default_factory=dict)

    @property
    def exit_status(self) -> int:
        return 0 if self.feasible else 1


def plant_of(robot: Optional[str] = None, urdf=None, lock: Optional[Sequence[str]] = None, drives=None) -> tuple:
    """(name, plant) of a preset ``robot`` or of the URDF ``urdf``, its drives sized from its limits, with the
    per-joint file ``drives`` laid over them (docs/task.md §2)."""
    if (robot is None) == (urdf is None):
        raise ConfigError("give a preset robot or a URDF (--robot NAME or --urdf PATH), one of the two")
    if drives is not None and not Path(drives).is_file():
        raise ConfigError(f"--drives {drives}: no such file; give a drive-set TOML file ([joints.<name>] tables)")
    if robot is not None:
        return robot, robots.arm(robot, joints=drives)
    plant = robots.plant_from_urdf(Path(urdf), lock=list(lock or []), joints=drives)
    return plant.arm.name or Path(urdf).stem, plant


def load_check_motion(path, plant: Plant):
    """The motion of ``path`` for ``plant``: CSV or NPZ (its columns named by the arm's joints in any order, or taken
    in order), or TOML with a ``[motion]`` table (or the motion's fields at the top); checked against the arm's
    position and velocity limits (ConfigError naming the file, row, column, joint, time, value and limit)."""
    from pydantic import TypeAdapter, ValidationError

    p = Path(path)
    if not p.is_file():
        raise ConfigError(f"motion {str(p)!r}: no such file; give a CSV (t column and one column per joint), an NPZ "
                          "(t, q) or a TOML file with a [motion] table")
    names = plant.arm.joint_names if isinstance(plant.arm, SerialArm) else [f"joint{j + 1}" for j in range(plant.n)]
    if p.suffix.lower() == ".toml":
        from ..config._toml import read_toml
        from ..config.scenario import format_validation_error

        data, _ = read_toml(p, "motion file")
        data = data.get("motion", data)
        try:
            motion = TypeAdapter(Motion).validate_python(data, context={"base_dir": p.parent})
        except ValidationError as e:
            raise ConfigError(format_validation_error(e).replace("invalid scenario:", f"motion {str(p)!r}:", 1)) \
                from None
        if motion.n != plant.n:
            raise ConfigError(f"motion {str(p)!r}: {motion.n} joints; the arm has {plant.n} {names}")
        if getattr(motion, "columns", None):
            motion = order_columns(motion, names)
    else:
        motion = load_motion(p, names)
    if isinstance(plant.arm, SerialArm):
        a = plant.arm
        check_limits(motion, names, a.lower, a.upper, a.velocity)
    return motion


def check(motion_file, robot: Optional[str] = None, urdf=None, lock: Optional[Sequence[str]] = None, drives=None,
          repeat: int = 1, periodic: bool = False, simulate: Optional[str] = None, out_dir=None,
          dt: float = _f.DT, torque_rate: Optional[float] = None, life_hours: float = _f.LIFE_HOURS,
          sample_time: Optional[float] = None, outer_rate: Optional[float] = None, progress: bool = True,
          figures: bool = True) -> CheckResult:
    """Check ``motion_file`` on the robot (docs/check.md); every argument is checked before anything runs or is
    written (ConfigError otherwise: the command's exit status 2). ``repeat``: back-to-back repetitions for the
    thermal margins, or ``periodic`` (the periodic steady state); ``simulate``: a torque controller of
    :data:`CONTROLLERS` for the closed-loop run; ``torque_rate``: a torque rate limit [N m/s] for every joint (the
    preset's published one by default, none for a URDF); ``sample_time`` the closed loop's (default: the FOC's
    carrier update period, 1 us for the switching controllers), ``outer_rate`` its outer loop's [Hz] (default
    1 kHz)."""
    from .. import _checks

    if isinstance(repeat, bool) or not isinstance(repeat, int) or repeat < 1:
        raise ConfigError(f"repeat = {repeat!r}: must be an integer >= 1")
    if periodic and repeat != 1:
        raise ConfigError("--periodic and --repeat: give one (the periodic steady state is the limit of repeating "
                          "for ever)")
    _checks.positive("dt", dt, "s")
    _checks.positive("life", life_hours, "h")
    if torque_rate is not None:
        _checks.positive("torque_rate", torque_rate, "N m/s")
    if sample_time is not None:
        _checks.positive("sample_time", sample_time, "s")
    if outer_rate is not None:
        _checks.positive("outer_rate", outer_rate, "Hz")
    if simulate is not None and simulate not in CONTROLLERS:
        raise ConfigError(f"--simulate {simulate!r}: unknown controller; allowed: {', '.join(CONTROLLERS)}")
    out = None
    if out_dir is not None:
        from ._common import out_folder

        out = out_folder(out_dir, create=False)
    name, plant = plant_of(robot, urdf, lock, drives)
    motion = load_check_motion(motion_file, plant)
    rates = [torque_rate] * plant.n if torque_rate is not None else TORQUE_RATE.get(robot)
    static = _f.static_check(plant, motion, dt=dt, repeats=repeat, periodic=periodic, torque_rate=rates,
                             life_hours=life_hours)
    res = CheckResult(static=static, feasible=static.verdict["feasible"],
                      failures=[f"static: {s}" for s in static.verdict["failures"]],
                      settings=dict(robot=name, motion=str(motion_file), dt=dt, repeat=repeat, periodic=periodic,
                                    life_hours=life_hours, static_seconds=static.seconds,
                                    torque_rate=rates))
    if simulate is not None:
        _simulated(res, name, plant, motion, simulate, rates, life_hours, sample_time, outer_rate, progress)
    if out is not None:
        _write(res, out, name, figures)
    return res


def _simulated(res: CheckResult, name, plant, motion, controller, rates, life_hours, sample_time, outer_rate,
               progress) -> None:
    """The closed-loop run and its margins (docs/check.md §5)."""
    import warnings

    from ..analysis.metrics import task_metrics
    from ..sim.runner import simulate
    from .arm import OUTER_RATE, RECORD_RATE, task_scenarios

    st = res.static
    joints = []
    for j, jp in enumerate(plant.joints):
        d = jp.model_dump(exclude_none=True)
        th = jp.motor.thermal
        if th is not None and math.isfinite(st.thermal["T_w0"][j]):
            # start at the temperatures of the repetition the static margins use
            d["motor"]["thermal"] = dict(d["motor"]["thermal"], T_w0=float(st.thermal["T_w0"][j]),
                                         **({"T_h0": float(st.thermal["T_h0"][j])} if th.two_nodes else {}))
        joints.append(d)
    warm = Plant.model_validate(dict(arm=plant.arm.model_dump(exclude_none=True), joints=joints))
    home = [float(v) for v in motion.sample([motion.t_start])[0][0]]
    scs = task_scenarios(name, warm, home, [controller], motion=motion.model_dump(exclude_none=True),
                         sample_time=sample_time or 1e-6,
                         foc_sample_time=sample_time if controller == "foc" else None,
                         outer_rate=outer_rate or OUTER_RATE)
    sc = scs[controller]
    T_s = sc.settings.sample_time
    sc = sc.with_updates(settings=dict(record_rate=min(RECORD_RATE, 1.0 / T_s)))
    t0 = time.perf_counter()
    with warnings.catch_warnings():  # the margins report every rating passed
        warnings.simplefilter("ignore", UserWarning)
        result = simulate(sc, progress=progress)
    wall = time.perf_counter() - t0
    sim = _f.simulated_margins(result, rates, life_hours, i2t_start=st.thermal["i2t_0"])
    res.result = result
    res.simulated = sim
    res.comparison = _f.side_by_side(st.table, sim)
    res.tracking = task_metrics(result)
    v = _f.verdicts(sim)
    res.failures += [f"simulated ({controller}): {s}" for s in v["failures"]]
    ds = result.dataset
    for j in range(plant.n):
        if "fault" in ds and int(ds["fault"].values[j]):
            res.failures.append(f"simulated ({controller}): joint {j + 1}: the inverter tripped at t = "
                                f"{float(ds['fault_time'].values[j]):.4g} s")
        if "dq_clipped_fraction" in ds and float(np.nan_to_num(ds["dq_clipped_fraction"].values[j])) > 0:
            res.failures.append(f"simulated ({controller}): joint {j + 1}: the drive's voltage limit clipped "
                                f"{100 * float(ds['dq_clipped_fraction'].values[j]):.3g} % of its updates")
    res.feasible = res.feasible and not any(f.startswith("simulated") for f in res.failures)
    res.settings.update(controller=controller, sample_time=T_s, outer_rate=sc.outer.rate, simulated_seconds=wall)


# ---------------------------------------------------------------------------------------------- files
def _fmt(v) -> str:
    if isinstance(v, (float, np.floating)):
        if not math.isfinite(v):
            return "inf" if v == math.inf else "n/a"
        return f"{v:.4g}"
    return str(v)


def margin_summary(table: pd.DataFrame) -> str:
    """The margins as a markdown table: one row per margin, one column per joint (n/a: no limit known)."""
    piv = table.pivot(index="margin", columns="joint", values="value")
    piv = piv.reindex([m for m in _f.MARGINS if m in piv.index])
    head = "| margin | " + " | ".join(f"j{j}" for j in piv.columns) + " |"
    lines = [head, "|" + "---|" * (len(piv.columns) + 1)]
    for m, r in piv.iterrows():
        cells = []
        for v in r.values:
            s = _fmt(v)
            cells.append(f"**{s}**" if isinstance(v, float) and v < 1 else s)
        lines.append(f"| {m} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def _write(res: CheckResult, out: Path, name: str, figures: bool) -> None:
    from ..analysis import plotting as _plot

    out.mkdir(parents=True, exist_ok=True)
    st = res.static
    tab = st.table.assign(check="static")
    if res.simulated is not None:
        tab = pd.concat([tab, res.simulated.assign(check="simulated")], ignore_index=True)
    res.files["margins.csv"] = atomic_write_text(out / "margins.csv", tab.to_csv(index=False))
    if res.comparison is not None:
        res.files["comparison.csv"] = atomic_write_text(out / "comparison.csv", res.comparison.to_csv(index=False))
    if figures:
        for fname, fn in (("fig_speed_torque.png", _f.fig_speed_torque), ("fig_temperature.png", _f.fig_temperature)):
            fig = fn(st, res.result, title=f"{name}: {Path(res.settings['motion']).name}")
            res.files[fname] = _plot.savefig_atomic(fig, out / fname)
            _plot.close(fig)
    res.files["report.md"] = atomic_write_text(out / "report.md", report(res, name))


def report(res: CheckResult, name: str) -> str:
    """The check's report (markdown)."""
    st, s = res.static, res.settings
    rep = (f"{st.repeats} repetition(s) back to back" if not st.periodic else
           "the periodic steady state (repeated for ever)")
    lines = [f"# flexjoint check: {name}, {Path(s['motion']).name}", "",
             f"flexjoint {__version__}. Motion {s['motion']}: {st.t[-1] - st.t[0]:.4g} s, sampled every "
             f"{s['dt']:g} s; thermal margins over {rep}; gear life asked: {s['life_hours']:g} h. "
             f"Static check: {st.seconds:.3g} s.", "",
             f"**Verdict: {'feasible' if res.feasible else 'infeasible'}**", ""]
    if res.failures:
        lines += ["Limits passed:", ""] + [f"- {f}" for f in res.failures] + [""]
    lines += ["## Static margins (limit / demand; >= 1 feasible)", "", margin_summary(st.table), ""]
    if res.simulated is not None:
        lines += [f"## Simulated margins ({s['controller']}, T_s = {s['sample_time']:g} s, outer loop "
                  f"{s['outer_rate']:g} Hz; {s['simulated_seconds']:.3g} s)", "", margin_summary(res.simulated), ""]
        c = res.comparison.dropna(subset=["static", "simulated"])
        c = c[np.isfinite(c["static"]) & np.isfinite(c["simulated"])]
        lines += ["### Static against simulated", "",
                  "| margin | largest relative difference | joint |", "|---|---|---|"]
        for m, g in c.groupby("margin", sort=False):
            k = g["rel_diff"].idxmax()
            lines.append(f"| {m} | {100 * g['rel_diff'].max():.3g} % | {int(g.loc[k, 'joint'])} |")
        tr = res.tracking
        lines += ["", "### Tracking", "", "| joint | RMS error / peak tau_d [%] | max \\|q_d - q\\| [rad] |",
                  "|---|---|---|"]
        for _, r in tr.iterrows():
            lines.append(f"| {int(r['joint'])} | {_fmt(r['rms_error_pct'])} | {_fmt(r['position_error_max'])} |")
        lines.append("")
    lines += ["## Files", "", "`margins.csv` (every margin: value, demand, limit, unit, time of the worst demand, "
              "first time the limit was passed)"
              + "".join(f", `{f}`" for f in res.files if f not in ("margins.csv", "report.md")) + ".", ""]
    return "\n".join(lines)
