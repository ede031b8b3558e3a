"""What an environment is made of (docs/envs.md §2): :class:`EnvConfig` (validated; bad input is a ConfigError naming
the field, the value and what is allowed), the scenario of one run (a drive on an elastic joint whose link turns
freely about a vertical axis: the test bench), and the C spec of its observation channels, actions, reward terms
and limits. Nothing here computes physics: channels name what the engine leaves in a run's data."""

from __future__ import annotations

import math
from typing import Dict, List, Literal, Optional, Tuple, Union

import numpy as np
from pydantic import Field, field_validator, model_validator

from ..config._base import _Strict
from ..config.plant import Joint
from ..config.sensing import Sensing, preset as sensing_preset
from ..config.scenario import Scenario, validate
from ..core.build import derived_plant
from ..core.env import data_offset, meas_offset
from ..errors import ConfigError

__all__ = ["EnvConfig", "RANDOMIZABLE", "make_config", "scenario_of", "spec_of", "draw_params"]

#: the parameters a vector environment may draw per environment (``randomize``): name -> where it sits in a joint
RANDOMIZABLE = {"k": ("k",), "J": ("J",), "gamma": ("gamma",), "k_omega": ("k_omega",), "k_v": ("k_v",),
                "k_c": ("k_c",), "d": ("d",), "R": ("motor", "R"), "L": ("motor", "L"),
                "lambda0": ("motor", "lambda0"),
                "torque_noise": ("sensing", "torque", "noise_std"), "current_noise": ("sensing", "currents", "noise_std")}


class EnvConfig(_Strict):
    """An environment's configuration (docs/envs.md §2 lists every field with its unit and default)."""

    task: Literal["current", "torque", "arm"] = Field("current", description="what the agent tracks")
    command: Literal["dq", "duty", "inner", "residual"] = Field(
        "dq", description="what an action sets: dq voltages, leg duties (current task), the torque reference of "
                          "an inner loop (torque task), residual joint torques (arm task)")
    inner: Dict = Field(default_factory=lambda: {"type": "dsmc"},
                        description="the inner loop's controller table (command = 'inner')")
    inverter: Literal["auto", "averaged", "pwm", "pwm_averaged", "switched"] = Field(
        "auto", description="the joint's inverter (auto: averaged for dq, pwm_averaged for duty, the inner loop's)")
    control_period: Optional[float] = Field(None, gt=0, description="the agent's period [s]")
    sample_time: Optional[float] = Field(None, gt=0, description="the engine's sample time [s]")
    max_episode_steps: int = Field(1000, ge=1, le=10**9, description="the time limit [steps]")
    i_limit: Optional[float] = Field(
        None, gt=0, description="|i_dq| beyond it terminates the episode [A] (default: the inverter's rated peak "
                                "i_peak where it has one, which the inverter checks every sample; else 30 A)")
    q_limit: Optional[float] = Field(None, gt=0, description="|q| (the link's angle) beyond it terminates [rad]")
    i_ref_max: float = Field(10.0, gt=0, description="current references within +/- it [A] (i_d in [-it/2, 0])")
    tau_ref_max: float = Field(20.0, gt=0, description="torque references within +/- it [N m]")
    tau_max: float = Field(60.0, gt=0, description="the inner loop's reference at action +/- 1 [N m]")
    speed_max: float = Field(400.0, gt=0, description="observation bound of motor and link speeds [rad/s]")
    reference: Literal["steps", "ou", "const"] = Field("steps", description="the reference generator")
    hold: Tuple[int, int] = Field((50, 200), description="steps a level of the 'steps' reference holds (lo, hi)")
    ou: Tuple[float, float] = Field((0.98, 0.1), description="OU reference: (a, b / half range)")
    w_error: float = Field(1.0, ge=0, description="weight of the squared tracking errors (normalised)")
    w_loss: float = Field(0.0, ge=0, description="weight of the mean loss power per step [1/W]")
    r_end: float = Field(-10.0, le=0, description="reward added on termination")
    clip_actions: bool = Field(False, description="clip actions outside [-1, 1] (counted) instead of refusing them")
    joint: Dict = Field(default_factory=dict, description="the joint's fields (flexjoint.Joint: k, J, motor, ...); "
                                                           "arm task: merged into every sized joint")
    link: Tuple[float, float, float] = Field((2.0, 0.25, 0.01), description="the link: mass [kg], centre [m], "
                                                                             "inertia about its centre [kg m^2]")
    brake: float = Field(20.0, ge=0, description="the test bench's viscous brake on the link: the joint's k_v "
                                                 "unless ``joint`` sets it [N m s/rad]")
    sensing: Optional[Union[str, Dict]] = Field(
        None, description="the joint's sensing: flexjoint.Sensing fields, or a preset name ('ideal', 'realistic')")
    # the arm task (docs/envs.md §1)
    robot: Optional[str] = Field(None, description="arm task: a preset robot (default 'panda')")
    urdf: Optional[str] = Field(None, description="arm task: a serial arm's URDF instead of a preset")
    lock: List[str] = Field(default_factory=list, description="arm task: URDF joints frozen at 0")
    controller: Literal["foc", "pd", "dsmc", "sme"] = Field(
        "foc", description="arm task: every joint's torque controller, tuned by its rule (docs/task.md §3)")
    outer_period: float = Field(1e-3, gt=0, description="arm task: the outer loop's period [s]")
    outer_periods: int = Field(1, ge=1, le=1000, description="arm task: outer-loop periods per step")
    residual_scale: float = Field(0.1, gt=0, le=10, description="arm task: the residual at action +/- 1 as a "
                                                                "fraction of each joint's URDF effort limit")
    q_err_scale: float = Field(0.01, gt=0, description="arm task: the position error of reward -w_error [rad]")
    w_current: float = Field(0.0, ge=0, description="arm task: weight of the squared currents over their limit")
    joint_limits: Optional[List[Tuple[float, float]]] = Field(
        None, description="arm task: the position limits that terminate (lo, hi) per joint [rad]; default the "
                          "URDF's")
    randomize: Dict[str, Tuple[float, float]] = Field(
        default_factory=dict, description="vector environment: per-environment parameters drawn uniformly in "
                                          "(lo, hi)")

    @field_validator("hold", "ou", "link", mode="before")
    @classmethod
    def _list_is_a_tuple(cls, v):
        # TOML and JSON give lists; the items stay strictly typed
        return tuple(v) if isinstance(v, list) else v

    @field_validator("joint_limits", mode="before")
    @classmethod
    def _pairs_as_tuples(cls, v):
        return [tuple(r) if isinstance(r, list) else r for r in v] if isinstance(v, list) else v

    @field_validator("randomize", mode="before")
    @classmethod
    def _ranges_as_tuples(cls, v):
        return {k: tuple(r) if isinstance(r, list) else r for k, r in v.items()} if isinstance(v, dict) else v

    @model_validator(mode="after")
    def _consistent(self):
        if self.task == "arm" or self.command == "residual":
            if self.task != "arm" or self.command != "residual":
                raise ValueError(f"command = {self.command!r} with task = {self.task!r}: command = 'residual' goes "
                                 "with task = 'arm' only, and the arm task takes command = 'residual'")
            if self.robot is not None and self.urdf is not None:
                raise ValueError("robot and urdf both given: allowed: one of the two (default robot = 'panda')")
            if self.randomize or self.sensing is not None:
                raise ValueError("randomize / sensing with task = 'arm': not supported by the arm environment yet "
                                 "(docs/envs.md §9); allowed: none")
            if self.joint_limits is not None and any(not lo < hi for lo, hi in self.joint_limits):
                raise ValueError(f"joint_limits = {self.joint_limits!r}: allowed: lo < hi for every joint")
            return self
        if self.task == "current" and self.command == "inner":
            raise ValueError("command = 'inner': allowed with task = 'torque' only (the current task's agent sets "
                             "voltages: 'dq' or 'duty')")
        if self.task == "torque" and self.command == "duty":
            raise ValueError("command = 'duty': allowed with task = 'current' only; allowed here: 'dq', 'inner'")
        if self.command == "dq" and self.inverter not in ("auto", "averaged"):
            raise ValueError(f"inverter = {self.inverter!r} with command = 'dq': allowed: 'auto', 'averaged' (dq "
                             "voltages are held by the averaged inverter; exact switching takes command = 'duty')")
        if self.command == "duty" and self.inverter not in ("auto", "pwm", "pwm_averaged"):
            raise ValueError(f"inverter = {self.inverter!r} with command = 'duty': allowed: 'auto', 'pwm', "
                             "'pwm_averaged'")
        if not 1 <= self.hold[0] <= self.hold[1]:
            raise ValueError(f"hold = {self.hold!r}: allowed: 1 <= lo <= hi")
        if not (0 <= self.ou[0] <= 1 and self.ou[1] >= 0):
            raise ValueError(f"ou = {self.ou!r}: allowed: 0 <= a <= 1, b >= 0")
        if self.link[0] <= 0 or self.link[2] <= 0 or not math.isfinite(self.link[1]):
            raise ValueError(f"link = {self.link!r}: allowed: mass > 0, a finite centre, inertia > 0")
        for k, (lo, hi) in self.randomize.items():
            if k == "U0":  # the action's scale and the voltage channels' bounds are one spec for every environment
                raise ValueError("randomize['U0']: not drawn per environment (the action's scale and the voltage "
                                 "bounds follow U0 and are shared by the environments); set joint.inverter.U0; "
                                 f"allowed: {', '.join(RANDOMIZABLE)}")
            if k not in RANDOMIZABLE:
                raise ValueError(f"randomize[{k!r}]: unknown parameter; allowed: {', '.join(RANDOMIZABLE)}")
            if not lo <= hi:
                raise ValueError(f"randomize[{k!r}] = {(lo, hi)!r}: allowed: lo <= hi")
            if RANDOMIZABLE[k][0] == "sensing" and self.sensing is None:
                raise ValueError(f"randomize[{k!r}]: a sensing parameter; allowed only with sensing given "
                                 "(e.g. sensing = 'realistic')")
        Tc, Ts = self.period, self.T_s
        n = Tc / Ts
        if abs(n - round(n)) > 1e-9 * n or round(n) < 1:
            raise ValueError(f"control_period = {Tc!r} s, sample_time = {Ts!r} s: allowed: a control period that is "
                             "a whole multiple (>= 1) of the sample time")
        return self

    # ------------------------------------------------------------------ resolved values
    @property
    def inverter_kind(self) -> str:
        if self.inverter != "auto":
            return self.inverter
        if self.task == "arm":  # each joint's drive picks its own (the arm's sized inverters)
            raise ConfigError("inverter_kind of the arm task: each joint's inverter is the sized drive's; read "
                              "env.metadata['sample_time'] and the scenario (env.scenario)")
        return {"dq": "averaged", "duty": "pwm_averaged", "inner": "auto"}[self.command]

    @property
    def period(self) -> float:
        if self.task == "arm":
            return self.outer_period * self.outer_periods
        if self.control_period is not None:
            return self.control_period
        return 1e-4 if self.task == "current" else 1e-3

    @property
    def T_s(self) -> float:
        if self.sample_time is not None:
            return self.sample_time
        if self.task == "arm":  # the controller's sample time (FOC: its PWM update period), which the scenario sets
            raise ConfigError("T_s of the arm task without sample_time: the controller's own; read "
                              "env.metadata['sample_time'] (and env.metadata['samples_per_step'])")
        if self.command == "inner" or self.inverter_kind == "pwm":
            return 1e-6   # a switching inner loop, exact switching instants
        return 1e-5

    @property
    def samples(self) -> int:
        return int(round(self.period / self.T_s))


def make_config(task: str, kwargs: dict) -> EnvConfig:
    """The validated config of ``task`` with ``kwargs`` (a ConfigError naming the field otherwise)."""
    if not isinstance(kwargs, dict):  # pragma: no cover - called with **kwargs
        raise ConfigError("environment config: give keyword arguments")
    if task == "arm":  # the arm's command, and its episode: the pick and place
        from ..config.motions import DURATIONS

        try:
            step = float(kwargs.get("outer_period", 1e-3)) * int(kwargs.get("outer_periods", 1))
            steps = max(1, int(round(sum(DURATIONS) / step)))
        except (TypeError, ValueError, ZeroDivisionError, OverflowError):
            steps = 1000  # the fields' own checks then name the bad one
        kwargs = dict(dict(command="residual", max_episode_steps=steps), **kwargs)
    try:
        return validate(EnvConfig, dict(kwargs, task=task))
    except ConfigError as e:
        raise ConfigError(str(e).replace("invalid scenario:", "invalid environment config:", 1)) from None


def draw_params(cfg: EnvConfig, n: int, seed) -> List[Dict[str, float]]:
    """The per-environment parameters of ``n`` environments, uniform in ``cfg.randomize``'s ranges, drawn from
    ``numpy.random.SeedSequence(seed)`` (the same seed, the same draws)."""
    rng = np.random.Generator(np.random.PCG64(np.random.SeedSequence(seed)))
    out = []
    for _ in range(n):
        p = {k: float(rng.uniform(lo, hi)) for k, (lo, hi) in sorted(cfg.randomize.items())}
        if cfg.sensing is not None:  # each environment its own noise sequence
            p["sensing_seed"] = int(rng.integers(0, 2**63 - 1))
        out.append(p)
    return out


def scenario_of(cfg: EnvConfig, params: Optional[Dict[str, float]] = None) -> Scenario:
    """The scenario of one run: the joint (``cfg.joint`` with ``params`` applied) on the test bench, its drive the
    agent's command (an external drive) or the inner loop, its reference held at 0 (the agent's or the env's). The
    arm task: its completed scenario (:func:`flexjoint.envs.arm.arm_scenario`)."""
    if cfg.task == "arm":
        from .arm import arm_scenario

        return arm_scenario(cfg)
    try:
        joint = validate(Joint, cfg.joint).model_dump()
    except ConfigError as e:
        raise ConfigError(str(e).replace("invalid scenario:", "invalid environment config: joint:", 1)) from None
    if "k_v" not in cfg.joint:
        joint["k_v"] = cfg.brake
    sensing = None
    if cfg.sensing is not None:
        sensing = (sensing_preset(cfg.sensing).model_dump() if isinstance(cfg.sensing, str)
                   else validate(Sensing, cfg.sensing).model_dump())
    for k, v in (params or {}).items():
        if k == "sensing_seed":
            if sensing is not None:
                sensing["seed"] = int(v)
            continue
        where = RANDOMIZABLE[k]
        tgt = sensing if where[0] == "sensing" else joint
        if tgt is None:
            raise ConfigError(f"params[{k!r}]: a sensing parameter; allowed only with sensing given")
        for w in where[1:-1] if where[0] == "sensing" else where[:-1]:
            tgt = tgt[w]
        tgt[where[-1]] = v
    inv = cfg.inverter_kind
    joint["inverter"]["kind"] = inv
    if inv in ("pwm", "pwm_averaged") and cfg.command == "duty":
        joint["inverter"]["f_pwm"] = 1.0 / cfg.period   # one duty load per step
        joint["inverter"]["updates"] = 1
    mass, cx, izz = cfg.link
    arm = dict(kind="serial", name="test-bench", joint_names=["joint"], link_names=["link"],
               R0=[[1.0, 0, 0, 0, 1.0, 0, 0, 0, 1.0]], p0=[[0.0, 0.0, 0.0]], axis=[[0.0, 0.0, 1.0]], mass=[mass],
               com=[[cx, 0.0, 0.0]], inertia=[[izz, 0.0, 0.0, izz, 0.0, izz]], lower=[-math.inf], upper=[math.inf],
               velocity=[math.inf], effort=[math.inf], continuous=[True], gravity=[0.0, 0.0, -9.81])
    if cfg.command == "inner":
        drive = dict(cfg.inner)
    else:
        drive = dict(type="external", output=cfg.command, name="agent")
    data = dict(name=f"env-{cfg.task}-{cfg.command}", plant=dict(arm=arm, joints=[joint]), controllers=[drive],
                references=[dict(type="step", amplitude=0.0, t_step=0.0)],
                settings=dict(duration=cfg.period * cfg.max_episode_steps, sample_time=cfg.T_s, t_steady=0.0))
    if sensing is not None:
        data["sensing"] = [sensing]
    try:
        return Scenario.build(data)
    except ConfigError as e:
        raise ConfigError(str(e).replace("invalid scenario:", "invalid environment config (its scenario):", 1)) \
            from None


def spec_of(cfg: EnvConfig, sc: Scenario) -> Tuple[dict, List[str], List[str], list]:
    """The C spec of ``cfg`` on scenario ``sc``, with the observation's channel names, the action's element names
    and the tracked pairs (name, channel, reference channel)."""
    if cfg.task == "arm":
        from .arm import arm_spec

        return arm_spec(cfg, sc)
    n = 1
    u_max = derived_plant(sc.plant)["u_max"][0]
    i_peak = float(sc.plant.joints[0].inverter.i_peak or 0.0)
    peak = cfg.i_limit is None and i_peak > 0   # the inverter's rating is the limit, checked at every sample
    i_lim = cfg.i_limit if cfg.i_limit is not None else (i_peak if peak else 30.0)
    i_b, w_b = 2.0 * i_lim, cfg.speed_max
    chan, names = [], []

    def add(name, src, lo, hi, **kw):
        chan.append(dict(src=src, lo=lo, hi=hi, **kw))
        names.append(name)
        return len(chan) - 1

    def data(name, var, lo, hi):
        return add(name, "data", lo, hi, at=data_offset(var, 0, n))

    def meas(name, var, lo, hi):
        return add(name, "meas", lo, hi, j=0, at=meas_offset(var))

    ref, act = [], []
    hold = dict(h_lo=cfg.hold[0], h_hi=cfg.hold[1])

    def ref_col(lo, hi):
        kind = cfg.reference
        r = dict(kind=kind, lo=lo, hi=hi)
        if kind == "steps":
            r.update(hold)
        elif kind == "ou":
            r.update(a=cfg.ou[0], b=cfg.ou[1] * 0.5 * (hi - lo))
        ref.append(r)
        return len(ref) - 1

    terms, limits = [], []
    if cfg.task == "current":
        c_id = data("i_d", "i_d", -i_b, i_b)
        c_iq = data("i_q", "i_q", -i_b, i_b)
        data("theta_dot", "theta_dot", -w_b, w_b)
        if cfg.command == "dq":
            data("u_d", "u_d", -u_max, u_max)   # applied over the step (the averaged inverter's hexagon)
            data("u_q", "u_q", -u_max, u_max)
        else:
            # a PWM sample's mean voltage is its part of the carrier, not the step's: the duties as applied instead
            for k, leg in enumerate("abc"):
                add(f"duty_{leg} (action)", "act", -1.0, 1.0, at=k)
        r_d = ref_col(-0.5 * cfg.i_ref_max, 0.0)
        r_q = ref_col(-cfg.i_ref_max, cfg.i_ref_max)
        c_rd = add("i_d_ref", "ref", -0.5 * cfg.i_ref_max, 0.0, at=r_d)
        c_rq = add("i_q_ref", "ref", -cfg.i_ref_max, cfg.i_ref_max, at=r_q)
        w = -cfg.w_error / cfg.i_ref_max ** 2
        terms += [dict(kind="sq", a=c_iq, b=c_rq, w=w), dict(kind="sq", a=c_id, b=c_rd, w=w)]
        tracked = [("i_d", c_id, c_rd), ("i_q", c_iq, c_rq)]
    else:
        c_tau = meas("tau", "tau", -4.0 * cfg.tau_max, 4.0 * cfg.tau_max)
        meas("tau_dot", "tau_dot", -1e6, 1e6)
        c_id = data("i_d", "i_d", -i_b, i_b)
        c_iq = data("i_q", "i_q", -i_b, i_b)
        data("theta_dot", "theta_dot", -w_b, w_b)
        data("q_dot", "q_dot", -w_b, w_b)
        if cfg.command == "dq":
            data("u_d", "u_d", -u_max, u_max)
            data("u_q", "u_q", -u_max, u_max)
        r_t = ref_col(-cfg.tau_ref_max, cfg.tau_ref_max)
        c_rt = add("tau_ref", "ref", -cfg.tau_ref_max, cfg.tau_ref_max, at=r_t)
        terms.append(dict(kind="sq", a=c_tau, b=c_rt, w=-cfg.w_error / cfg.tau_ref_max ** 2))
        tracked = [("tau", c_tau, c_rt)]
    n_obs = len(chan)
    # hidden channels: the current's magnitude (the limit), the loss power (a reward term)
    # and the ends: the current (beyond the inverter's rated peak at any sample: its peak phase current so far; or
    # |i_dq| after the step beyond i_limit), the joint's range, the winding beyond T_max (a thermal network)
    why = []
    if peak:
        c_pk = add("peak_i", "data", 0.0, math.inf, at=data_offset("peak_i", 0, n))
        limits.append(dict(c=c_pk, lo=-math.inf, hi=i_peak))
        why.append("i_peak")
    else:
        c_abs = add("|i_dq|", "norm2", 0.0, math.inf, a=c_id, b=c_iq)
        limits.append(dict(c=c_abs, lo=-math.inf, hi=i_lim))
        why.append("i_limit")
    if cfg.q_limit is not None:
        c_q = data("q", "q", -math.inf, math.inf)
        limits.append(dict(c=c_q, lo=-cfg.q_limit, hi=cfg.q_limit))
        why.append("q_limit")
    th = sc.plant.joints[0].motor.thermal
    if th is not None:
        c_tw = data("T_w", "T_w", -math.inf, math.inf)
        limits.append(dict(c=c_tw, lo=-math.inf, hi=float(th.T_max)))
        why.append("T_max")
    if cfg.w_loss > 0:
        c_e = data("E_loss", "E_loss", -math.inf, math.inf)
        c_p = add("P_loss", "rate", -math.inf, math.inf, a=c_e)
        terms.append(dict(kind="abs", a=c_p, b=-1, w=-cfg.w_loss))
    if cfg.command == "dq":
        u_lim = u_max * math.sqrt(3.0) / 2.0   # the hexagon's inscribed circle: every direction reachable
        act = [dict(kind="u_d", j=0, index=0, ref_col=-1, scale=u_lim, offset=0.0),
               dict(kind="u_q", j=0, index=0, ref_col=-1, scale=u_lim, offset=0.0)]
        act_names = ["u_d / u_lim", "u_q / u_lim"]
    elif cfg.command == "duty":
        act = [dict(kind="duty", j=0, index=k, ref_col=-1, scale=0.5, offset=0.5) for k in range(3)]
        act_names = ["2 duty_a - 1", "2 duty_b - 1", "2 duty_c - 1"]
    else:
        act = [dict(kind="tau_d", j=0, index=0, ref_col=-1, scale=cfg.tau_max, offset=0.0)]
        act_names = ["tau_d / tau_max"]
    spec = dict(act=act, chan=chan, term=terms, limit=limits, ref=ref, n_obs=n_obs, samples=cfg.samples,
                max_steps=cfg.max_episode_steps, T_step=cfg.samples * cfg.T_s, r_end=cfg.r_end,
                clip=int(cfg.clip_actions), limit_names=why)
    return spec, names[:n_obs], act_names, tracked
