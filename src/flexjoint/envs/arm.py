"""The arm environment (docs/envs.md §1, ``flexjoint/ArmResidual-v0``): a serial arm (a preset or any URDF) doing
the arm study's pick and place (docs/task.md §6) under the outer loop of docs/task.md §1 (joint impedance, gravity
compensation, feed-forward), each joint's torque loop the tuned controller of the study (FOC by default). The agent
adds a residual torque to every joint's tau_d at each outer-loop update (``fj_outer_state.tau_res``,
csrc/task/fj_task.h). Nothing here computes physics: the scenario is the study's, the channels name what the
engine leaves in a run's data."""

from __future__ import annotations

import copy
import json
import math
from functools import lru_cache
from pathlib import Path
from typing import List, Tuple

from ..config import robots, tuning
from ..config.motions import POSES, default_pose, pick_and_place
from ..config.scenario import Scenario
from ..core.complete import complete, tune
from ..core.env import MOTION_FIELDS, data_offset, meas_offset
from ..errors import ConfigError

__all__ = ["arm_scenario", "arm_spec", "ARM_CONTROLLERS"]

#: the torque controllers of the arm study (docs/task.md §6), each tuned by its rule
ARM_CONTROLLERS = ("foc", "pd", "dsmc", "sme")
#: the switched controllers' sample time [s] (the study's); FOC runs at its carrier's update period
SWITCHED_SAMPLE_TIME = 1e-6


def _merge(base: dict, over: dict) -> dict:
    out = dict(base)
    for k, v in over.items():
        out[k] = _merge(out[k], v) if isinstance(v, dict) and isinstance(out.get(k), dict) else copy.deepcopy(v)
    return out


def _plant(cfg):
    if cfg.urdf is not None:
        plant = robots.plant_from_urdf(Path(cfg.urdf), lock=list(cfg.lock))
        return plant.arm.name or Path(cfg.urdf).stem, plant, default_pose(plant.arm.lower, plant.arm.upper)
    name = cfg.robot or "panda"
    if name not in robots.ROBOTS:
        raise ConfigError(f"invalid environment config: robot = {name!r}: unknown preset; allowed: "
                          f"{', '.join(robots.ROBOTS)} (or urdf = a path)")
    plant = robots.arm(name)
    return name, plant, list(POSES.get(name, default_pose(plant.arm.lower, plant.arm.upper)))


#: the config fields the arm's scenario depends on (the cache's key)
_SCENARIO_FIELDS = ("robot", "urdf", "lock", "controller", "joint", "outer_period", "outer_periods",
                    "max_episode_steps", "sample_time")


@lru_cache(maxsize=8)
def _completed(key: str) -> Scenario:
    from types import SimpleNamespace

    cfg = SimpleNamespace(**json.loads(key))
    name, plant, home = _plant(cfg)
    kind = cfg.controller
    joints = []
    for jp in plant.joints:
        d = jp.model_dump(exclude_none=True)
        d["inverter"] = dict(d["inverter"], **(tuning.inverter_for(kind) or dict(kind="auto")))
        joints.append(_merge(d, cfg.joint))
    inv = plant.joints[0].inverter
    T_s = cfg.sample_time or (1.0 / (inv.updates * inv.f_pwm) if kind == "foc" else SWITCHED_SAMPLE_TIME)
    motion = pick_and_place(plant, home)
    data = dict(name=f"env-arm-{name}-{kind}", plant=dict(arm=plant.arm.model_dump(exclude_none=True), joints=joints),
                controllers=[dict(type="short")] * plant.n,
                outer=dict(type="impedance", rate=1.0 / cfg.outer_period), motion=motion,
                initial=dict(q=list(map(float, home))),
                settings=dict(duration=cfg.outer_period * cfg.outer_periods * cfg.max_episode_steps, sample_time=T_s,
                              t_steady=0.0))
    try:
        return complete(tune(Scenario.build(data), kind))
    except ConfigError as e:
        raise ConfigError(str(e).replace("invalid scenario:", "invalid environment config (the arm's scenario):", 1)) \
            from None


def arm_scenario(cfg) -> Scenario:
    """The completed scenario of the arm environment ``cfg`` (built once per config: tuning and completing a sized
    arm takes a while; every environment of a vector environment shares it)."""
    return _completed(json.dumps({k: getattr(cfg, k) for k in _SCENARIO_FIELDS}, sort_keys=True))


def arm_spec(cfg, sc: Scenario) -> Tuple[dict, List[str], List[str], list]:
    """The C spec of the arm environment on its scenario ``sc`` (with ``limit_names``: what ``info["why"]`` says),
    the observation's channel names, the action's element names and the tracked pairs."""
    arm = sc.plant.arm
    n = sc.plant.n
    jn = list(arm.joint_names) if getattr(arm, "joint_names", None) else [f"joint{j + 1}" for j in range(n)]
    every = int(round(1.0 / (sc.outer.rate * sc.settings.sample_time)))
    samples = every * cfg.outer_periods
    T_step = samples * sc.settings.sample_time
    inv = [jp.inverter for jp in sc.plant.joints]
    i_peak = [float(i.i_peak or 0.0) for i in inv]
    i_lim = [cfg.i_limit if cfg.i_limit is not None else (p if p > 0 else 30.0) for p in i_peak]
    effort = [float(e) if e is not None and math.isfinite(e) else math.nan for e in arm.effort]
    if any(not math.isfinite(e) for e in effort):
        j = next(j for j, e in enumerate(effort) if not math.isfinite(e))
        raise ConfigError(f"invalid environment config: joint {j + 1} ({jn[j]!r}) has no finite effort limit in its "
                          "URDF; allowed: an arm whose joints have effort limits (the residual's scale is a fraction "
                          "of them)")
    lower = [lo if lo is not None and math.isfinite(lo) else -math.inf for lo in arm.lower]
    upper = [hi if hi is not None and math.isfinite(hi) else math.inf for hi in arm.upper]
    if cfg.joint_limits is not None:
        if len(cfg.joint_limits) != n:
            raise ConfigError(f"invalid environment config: joint_limits has {len(cfg.joint_limits)} entries; the "
                              f"arm has {n} joints (give one (lo, hi) per joint)")
        lower = [float(lo) for lo, _ in cfg.joint_limits]
        upper = [float(hi) for _, hi in cfg.joint_limits]
    vel = [float(v) if v is not None and math.isfinite(v) else 10.0 for v in arm.velocity]
    chan, names = [], []

    def add(name, src, lo, hi, **kw):
        chan.append(dict(src=src, lo=lo, hi=hi, **kw))
        names.append(name)
        return len(chan) - 1

    def data(name, var, j, lo, hi):
        return add(name, "data", lo, hi, at=data_offset(var, j, n))

    span = [(hi - lo) if math.isfinite(hi - lo) else 4 * math.pi for lo, hi in zip(lower, upper)]
    q_lo = [lo if math.isfinite(lo) else -4 * math.pi for lo in lower]
    q_hi = [hi if math.isfinite(hi) else 4 * math.pi for hi in upper]
    # the observation: the motion's q_d (the reference the step is scored against is the next step's start: the
    # motion at the run's time), q, q_dot, the error q - q_d, the joint torque (what the drive measures), i_d, i_q
    c_qd = [add(f"q_d[{jn[j]}]", "motion", q_lo[j], q_hi[j], j=j, at=MOTION_FIELDS["q_d"]) for j in range(n)]
    c_q = [data(f"q[{jn[j]}]", "q", j, q_lo[j], q_hi[j]) for j in range(n)]
    for j in range(n):
        data(f"q_dot[{jn[j]}]", "q_dot", j, -2 * vel[j], 2 * vel[j])
    c_e = [add(f"q_err[{jn[j]}]", "diff", -span[j], span[j], a=c_q[j], b=c_qd[j]) for j in range(n)]
    for j in range(n):
        add(f"tau[{jn[j]}]", "meas", -4 * effort[j], 4 * effort[j], j=j, at=meas_offset("tau"))
    c_id = [data(f"i_d[{jn[j]}]", "i_d", j, -2 * i_lim[j], 2 * i_lim[j]) for j in range(n)]
    c_iq = [data(f"i_q[{jn[j]}]", "i_q", j, -2 * i_lim[j], 2 * i_lim[j]) for j in range(n)]
    n_obs = len(chan)
    terms, limits, why = [], [], []
    w_e = -cfg.w_error / (n * cfg.q_err_scale ** 2)
    terms += [dict(kind="sq", a=c_e[j], b=-1, w=w_e) for j in range(n)]
    if cfg.w_current > 0:
        terms += [dict(kind="sq", a=c_iq[j], b=-1, w=-cfg.w_current / (n * i_lim[j] ** 2)) for j in range(n)]
        terms += [dict(kind="sq", a=c_id[j], b=-1, w=-cfg.w_current / (n * i_lim[j] ** 2)) for j in range(n)]
    # the ends: the joint's position limits, the current beyond the rated peak (the inverter's own check of every
    # sample: its peak phase current so far; or |i_dq| beyond an explicit i_limit), the winding beyond T_max
    for j in range(n):
        if math.isfinite(lower[j]) or math.isfinite(upper[j]):
            limits.append(dict(c=c_q[j], lo=lower[j], hi=upper[j]))
            why.append(f"q_limit {jn[j]}")
    for j in range(n):
        if cfg.i_limit is None and i_peak[j] > 0:
            c = add(f"peak_i[{jn[j]}]", "data", 0.0, math.inf, at=data_offset("peak_i", j, n))
            limits.append(dict(c=c, lo=-math.inf, hi=i_peak[j]))
            why.append(f"i_peak {jn[j]}")
        else:
            c = add(f"|i_dq|[{jn[j]}]", "norm2", 0.0, math.inf, a=c_id[j], b=c_iq[j])
            limits.append(dict(c=c, lo=-math.inf, hi=i_lim[j]))
            why.append(f"i_limit {jn[j]}")
    for j, jp in enumerate(sc.plant.joints):
        th = jp.motor.thermal
        if th is not None:
            c = add(f"T_w[{jn[j]}]", "data", -math.inf, math.inf, at=data_offset("T_w", j, n))
            limits.append(dict(c=c, lo=-math.inf, hi=float(th.T_max)))
            why.append(f"T_max {jn[j]}")
    scale = [cfg.residual_scale * effort[j] for j in range(n)]
    act = [dict(kind="tau_res", j=j, index=0, ref_col=-1, scale=scale[j], offset=0.0) for j in range(n)]
    act_names = [f"tau_res[{jn[j]}] / {scale[j]:g} N m" for j in range(n)]
    spec = dict(act=act, chan=chan, term=terms, limit=limits, ref=[], n_obs=n_obs, samples=samples,
                max_steps=cfg.max_episode_steps, T_step=T_step, r_end=cfg.r_end, clip=int(cfg.clip_actions),
                limit_names=why)
    tracked = [(f"q[{jn[j]}]", c_q[j], c_qd[j]) for j in range(n)]
    return spec, names[:n_obs], act_names, tracked
