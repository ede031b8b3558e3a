"""Default gains of every torque controller and of the impedance, per joint, from the joint's own numbers
(docs/task.md §3). Pure arithmetic on the numbers of :class:`JointData`; :func:`flexjoint.tune` gathers them
(the link inertia from the C core's mass matrix) and applies these rules to a scenario.

The design model of a joint's torque loop is its spring between the motor and the link (docs/model.md §3):

    J theta_ddot = gamma k_t i_q - k_omega theta_dot - tau,   tau = k (theta - q),   m q_ddot = tau - ...

With the link held (the design case), a current i_q* = tau_d / (gamma k_t) + k_p e + k_d e_dot (e = tau_d - tau)
gives e_ddot + (k/J) gamma k_t k_d e_dot + (k/J)(1 + gamma k_t k_p) e = 0: natural frequency omega_t and damping
zeta are set by

    k_p = (J omega_t^2 / k - 1) / (gamma k_t)    (>= 0),     k_d = 2 zeta omega_t J / (k gamma k_t).

A moving link disturbs the loop by about k q_ddot / omega_t^2 [N m]: a light link on a stiff spring needs a fast
torque loop. The sliding-mode laws take an omega_t and zeta as their error dynamics, c0 = omega_t^2,
c1 = 2 zeta omega_t.
"""

from __future__ import annotations

import math
from typing import List, NamedTuple, Optional

#: the FOC current loop's bandwidth: 2 kHz, at most half the largest one its update period allows
FOC_CURRENT_BANDWIDTH = 2.0 * math.pi * 2000.0
#: the FOC torque loop's bandwidth: a quarter of its current loop's
FOC_TORQUE_SHARE = 0.25
#: the torque loop of the PD cascade [rad/s]: 500 Hz, at most 1/(100 T_s)
SWITCHED_TORQUE_BANDWIDTH = 2.0 * math.pi * 500.0
#: the error dynamics of DSMC and SME [rad/s]: 150 Hz, at most 1/(100 T_s). Their surfaces switch the bridge at
#: full voltage until the error dynamics hold, and the current this takes grows with omega_t^2: with the PD's
#: 500 Hz, DSMC's current on the UR5's shoulder reached its rated peak in the study (a trip at 1.60 s), at 150 Hz
#: it stays at a quarter of it (docs/task.md §6)
SLIDING_BANDWIDTH = 2.0 * math.pi * 150.0
#: damping ratio of every torque loop
ZETA = 0.7
#: the impedance: position bandwidth [rad/s] and damping ratio of the link on K, D
IMPEDANCE_BANDWIDTH = 2.0 * math.pi * 5.0
IMPEDANCE_ZETA = 1.0
#: the largest offset Coulomb friction may hold a joint at [rad], and the fastest impedance [rad/s]
FRICTION_ERROR = 0.01
IMPEDANCE_MAX = 2.0 * math.pi * 50.0


class JointData(NamedTuple):
    """The numbers of one joint the rules use (SI units): stiffness ``k`` [N m/rad], reflected motor inertia ``J``
    [kg m^2], gear ``gamma``, torque constant ``k_t`` [N m/A] (motor side), phase resistance ``R`` [ohm] and
    inductance ``L`` [H], bus ``U0`` [V], the current at the joint's effort limit ``i_max`` [A], the link inertia
    about the joint ``m_link`` [kg m^2] (the mass matrix's diagonal entry at the start pose), the effort limit
    ``effort`` [N m]. ``m_link`` is the inertia joint j moves with the other joints free, 1 / (M^-1)_jj (the
    coupled value of the SME's design model, docs/controllers.md §4)."""

    k: float
    J: float
    gamma: float
    k_t: float
    R: float
    L: float
    U0: float
    i_max: float
    m_link: float
    effort: float


def pd_gains(j: JointData, omega_t: float, zeta: float = ZETA) -> dict:
    """k_p [A/(N m)], k_d [A s/(N m)] of a torque loop with bandwidth ``omega_t`` [rad/s] (module docstring)."""
    gk = j.gamma * j.k_t
    return dict(k_p=max(0.0, (j.J * omega_t ** 2 / j.k - 1.0) / gk), k_d=2.0 * zeta * omega_t * j.J / (j.k * gk))


def switched_bandwidth(sample_time: float, omega: float = SWITCHED_TORQUE_BANDWIDTH) -> float:
    """The torque bandwidth of a switched controller at ``sample_time`` [s]: ``omega`` (the PD's 500 Hz), at most
    1 / (100 T_s)."""
    return min(omega, 0.01 / sample_time)


def foc(j: JointData, update_period: float) -> dict:
    """FOC (``type = "foc"``, PD outer loop with the torque feed-forward): current bandwidth 2 kHz (at most half of
    0.4591 / T_u), torque bandwidth a quarter of it, zeta = 0.7, current clip at the effort limit's current."""
    w_c = min(FOC_CURRENT_BANDWIDTH, 0.5 * 0.45911145999924186 / update_period)
    w_t = FOC_TORQUE_SHARE * w_c
    return dict(type="foc", outer="pd", torque_ff=True, bandwidth=w_c,
                pd=dict(pd_gains(j, w_t), i_max=j.i_max))


def pd(j: JointData, sample_time: float) -> dict:
    """The PD cascade (``type = "pd"``: the paper's law with its sliding-mode current loop; no torque feed-forward,
    so it holds a torque with the error tau / (1 + gamma k_t k_p)): torque bandwidth
    :func:`switched_bandwidth`, zeta = 0.7, current clip at the effort limit's current."""
    return dict(type="pd", **pd_gains(j, switched_bandwidth(sample_time)), i_max=j.i_max)


def dsmc(j: JointData, sample_time: float) -> dict:
    """DSMC: error dynamics c0 = omega_t^2, c1 = 2 zeta omega_t (omega_t = :data:`SLIDING_BANDWIDTH`, at most
    1 / (100 T_s)), and the d-axis scale kappa = k gamma k_t / J (the paper's A^-1 L: the q surface's gain,
    docs/controllers.md §3)."""
    w = switched_bandwidth(sample_time, SLIDING_BANDWIDTH)
    return dict(type="dsmc", c0=w * w, c1=2.0 * ZETA * w, kappa=j.k * j.gamma * j.k_t / j.J)


def sme(j: JointData, sample_time: float) -> dict:
    """SME: error dynamics as DSMC's; the paper's nominal-model rule (docs/controllers.md §4) with this joint's
    numbers: a_hat = k (1 / (1.3 J) + 1 / (1.5 m_link)), b_hat = k gamma / (1.3 J); mu = 1 ms (the paper's), k_t the
    motor's, current clip at the effort limit's current; the observer gain bounding the lumped perturbation,
    M_s = 2 k effort (1/J + 1/m_link) (the paper's 2e6 for its arm), at most what keeps the ripple its low-pass
    passes to the current, (T_s / mu) M_s / (b_hat k_t), within 1 % of the current clip (a light link makes the
    first bound large)."""
    w = switched_bandwidth(sample_time, SLIDING_BANDWIDTH)
    mu = 1e-3
    b_hat = j.k * j.gamma / (1.3 * j.J)
    M_s = min(2.0 * j.k * j.effort * (1.0 / j.J + 1.0 / j.m_link), 0.01 * j.i_max * b_hat * j.k_t * mu / sample_time)
    return dict(type="sme", c0=w * w, c1=2.0 * ZETA * w, k_t=j.k_t, mu=mu, i_max=j.i_max,
                a_hat=j.k * (1.0 / (1.3 * j.J) + 1.0 / (1.5 * j.m_link)), b_hat=b_hat, M_s=M_s)


#: the rules by controller type
RULES = {"foc": foc, "pd": pd, "dsmc": dsmc, "sme": sme}


def impedance(m_link: List[float], k_c: Optional[List[float]] = None, omega: float = IMPEDANCE_BANDWIDTH,
              zeta: float = IMPEDANCE_ZETA) -> dict:
    """Per joint (m: the link inertia about the joint, k_c: its Coulomb link friction [N m], which the feed-forward
    does not cancel): K = m omega^2, at least k_c / 0.01 rad (:data:`FRICTION_ERROR`: friction holds the joint at most
    0.01 rad off the motion) but not beyond m (2 pi 50 Hz)^2 (:data:`IMPEDANCE_MAX`, for the 1 kHz loop); D = 2 zeta
    sqrt(K m): the link on the impedance alone has the bandwidth ``omega`` (5 Hz, higher where friction asks for it)
    and the damping ``zeta`` (1)."""
    k_c = list(k_c) if k_c is not None else [0.0] * len(m_link)
    K = [max(m * omega * omega, min(c / FRICTION_ERROR, m * IMPEDANCE_MAX ** 2)) for m, c in zip(m_link, k_c)]
    return dict(K=K, D=[2.0 * zeta * math.sqrt(k * m) for k, m in zip(K, m_link)])


def inverter_for(kind: str) -> Optional[dict]:
    """The inverter model a tuned controller runs on: FOC on the averaged PWM carrier (its update period is then
    the sample time the study uses), the others on the switched bridge (auto)."""
    return dict(kind="pwm_averaged") if kind == "foc" else None
