"""What a scenario may leave out, filled in from the plant through the C core (docs/task.md §1, §3):

* the start of a serial arm: at rest in static equilibrium at ``initial.q`` (default: the motion's first point, else
  a pose inside the joint limits): theta = q + g(q)/k, i_q = g(q)/(gamma k_t), g(q) from the arm's inverse dynamics;
* the outer loop: a serial arm without references gets an impedance (gravity compensation, feed-forward) that holds
  it, or follows the scenario's motion;
* the impedance's K and D, by the rule of :func:`flexjoint.config.tuning.impedance` on the link inertias at the
  start (the mass matrix's diagonal);
* the drives: a serial arm without controllers gets the FOC of :func:`flexjoint.config.tuning.foc` on every joint,
  on the averaged PWM carrier.

:func:`complete` returns the completed scenario (the one a run's result carries); :func:`tune` replaces every
joint's controller by the rule of its kind. The rules themselves are arithmetic in :mod:`flexjoint.config.tuning`;
what they need from the plant (k_t, the mass matrix, g(q)) comes from the C core here.
"""

from __future__ import annotations

import math
from typing import List, Optional, Sequence

import numpy as np

from ..config import tuning
from ..config.drives import PEAK_HEADROOM
from ..config.motions import default_pose
from ..config.plant import Plant, SerialArm
from ..config.scenario import Scenario
from ..errors import ConfigError
from . import dynamics
from .build import derived_plant

__all__ = ["complete", "tune", "joint_data", "start_pose", "equilibrium"]


def start_pose(sc: Scenario) -> List[float]:
    """The pose the run starts at: ``initial.q``, else the motion's first point, else (serial arm) a pose inside the
    joint limits (:func:`~flexjoint.config.motions.default_pose`), else the initial state's default."""
    n = sc.plant.n
    if sc.initial.q is not None:
        return list(sc.initial.q)
    if sc.motion is not None:
        return [float(v) for v in sc.motion.sample([0.0])[0][0]]
    if isinstance(sc.plant.arm, SerialArm):
        return default_pose(sc.plant.arm.lower, sc.plant.arm.upper)
    return sc.initial.vector(n)[:n]


def equilibrium(plant: Plant, q0: Sequence[float]) -> dict:
    """The state at rest at ``q0`` in which every joint holds the arm against gravity: theta = q + g/k,
    i_q = g/(gamma k_t), rates and i_d zero (the fields of InitialState)."""
    n = plant.n
    q0 = np.asarray(q0, float)
    g = dynamics.gravity(plant.arm, q0)
    k_t = np.asarray(derived_plant(plant)["k_t"])
    k = np.array([jp.k for jp in plant.joints])
    gk = np.array([jp.gamma for jp in plant.joints]) * k_t
    if np.any(gk == 0) and np.any(g[gk == 0] != 0):
        raise ConfigError("initial: a joint with k_t = 0 cannot hold the arm against gravity (give the initial "
                          "state, or initial.equilibrium = false)")
    with np.errstate(divide="ignore", invalid="ignore"):
        iq = np.where(gk != 0, g / gk, 0.0)
    z = [0.0] * n
    return dict(q=q0.tolist(), q_dot=z, theta=(q0 + g / k).tolist(), theta_dot=z, i_d=z, i_q=iq.tolist())


def joint_data(plant: Plant, q0: Sequence[float]) -> List[tuning.JointData]:
    """The numbers the tuning rules use, per joint (:class:`~flexjoint.config.tuning.JointData`): k_t as the core
    derives it, the link inertia joint j sees with the other joints free, 1 / (M(q0)^-1)_jj, from the core's mass
    matrix (at most M_jj: the coupling to the other links makes it lighter), the current at the effort limit (the
    URDF's effort / (gamma k_t); without an effort limit: the inverter's i_peak / 1.25, else the PD's default 60 A)."""
    k_t = derived_plant(plant)["k_t"]
    M = np.linalg.inv(dynamics.mass_matrix(plant.arm, np.asarray(q0, float)))
    M = np.diag(1.0 / np.diag(M))
    out = []
    for j, jp in enumerate(plant.joints):
        effort = plant.arm.effort[j] if isinstance(plant.arm, SerialArm) else None
        gk = jp.gamma * k_t[j]
        if effort is not None and math.isfinite(effort) and effort > 0:
            i_max = effort / gk
        elif jp.inverter.i_peak > 0:
            i_max = jp.inverter.i_peak / PEAK_HEADROOM
        else:
            i_max = 60.0
        out.append(tuning.JointData(k=jp.k, J=jp.J, gamma=jp.gamma, k_t=k_t[j], R=jp.motor.R, L=jp.motor.L,
                                    U0=jp.inverter.U0, i_max=i_max, m_link=float(M[j, j]),
                                    effort=effort if effort is not None and math.isfinite(effort) and effort > 0
                                    else i_max * gk))
    return out


def tune(sc: Scenario, controller: str = "foc", joints: Optional[Sequence[int]] = None,
         q0: Optional[Sequence[float]] = None) -> Scenario:
    """``sc`` with the controller of every joint (or of the 1-based ``joints``) set by the tuning rule of
    ``controller`` ("foc", "pd", "dsmc", "sme"; docs/task.md §3), for the joint's numbers at the pose ``q0``
    (default: the start pose). FOC takes its update period from its inverter's carrier, the others the scenario's
    sample time."""
    if controller not in tuning.RULES:
        raise ConfigError(f"controller = {controller!r}: no tuning rule; allowed: {sorted(tuning.RULES)}")
    n = sc.plant.n
    sel = list(range(n)) if joints is None else [int(j) - 1 for j in joints]
    for j in sel:
        if not 0 <= j < n:
            raise ConfigError(f"tune: joint {j + 1}: allowed 1 .. {n}")
    jd = joint_data(sc.plant, start_pose(sc) if q0 is None else q0)
    ctrls = [c.model_dump() for c in sc.controllers] if sc.controllers is not None else \
        [dict(type="short") for _ in range(n)]
    for j in sel:
        inv = sc.plant.joints[j].inverter
        arg = 1.0 / (inv.updates * inv.f_pwm) if controller == "foc" else sc.settings.sample_time
        ctrls[j] = tuning.RULES[controller](jd[j], arg)
    return sc.with_updates(controllers=ctrls)


def complete(sc: Scenario) -> Scenario:
    """``sc`` with what it left out filled in (module docstring); a complete scenario comes back unchanged."""
    plant = sc.plant
    n = plant.n
    serial = isinstance(plant.arm, SerialArm)
    changes = {}
    q0 = start_pose(sc)
    init = sc.initial
    eq = init.equilibrium if init.equilibrium is not None else (serial and init.theta is None and init.i_q is None)
    if eq:
        for name in ("q_dot", "theta_dot"):
            v = getattr(init, name)
            if v is not None and any(x != 0.0 for x in v):
                raise ConfigError(f"initial.{name} = {v}: a start in static equilibrium is at rest; give all zeros, "
                                  "or initial.equilibrium = false")
        changes["initial"] = dict(equilibrium(plant, q0), equilibrium=init.equilibrium)
    outer = sc.outer
    if outer is None and sc.references is None:
        outer_d = dict(type="impedance")
    else:
        outer_d = outer.model_dump() if outer is not None else None
    if outer_d is not None and (outer_d.get("K") is None or outer_d.get("D") is None):
        m_link = [j.m_link for j in joint_data(plant, q0)]
        rule = tuning.impedance(m_link, [jp.k_c for jp in plant.joints])
        for name in ("K", "D"):
            if outer_d.get(name) is None:
                outer_d[name] = rule[name]
    if outer_d is not None and (outer is None or outer_d != outer.model_dump()):
        changes["outer"] = outer_d
    if sc.controllers is None:
        jd = joint_data(plant, q0)
        joints = [jp.model_dump(exclude_none=True) for jp in plant.joints]
        for jj in joints:
            if jj["inverter"].get("kind", "auto") == "auto":
                jj["inverter"]["kind"] = "pwm_averaged"
        ctrls = []
        for j, jp in enumerate(plant.joints):
            inv = jp.inverter
            ctrls.append(tuning.foc(jd[j], 1.0 / (inv.updates * inv.f_pwm)))
        changes["controllers"] = ctrls
        changes["plant"] = dict(plant.model_dump(exclude_none=True), joints=joints)
    if not changes:
        return sc
    data = sc.to_dict()
    data.update(changes)
    if "plant" in changes:
        data["plant"] = changes["plant"]
    return Scenario.build(data)
