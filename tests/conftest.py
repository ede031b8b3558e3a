"""Shared helpers of the numerical-contract tests (tests/test_arm.py ... test_hold.py).

* ``scenario(...)``: a validated open-loop :class:`flexjoint.Scenario` built from the paper's plant with nested
  overrides, so each test states only what it changes.
* ``built(sc)``: the C model/data of a scenario (``flexjoint.core.build._Built``).
* ``deriv(b, x, u_d, u_q)``: the C derivative ``fj_deriv`` of the 8 n state as a numpy array.
* ``oracle_rhs``: an independent Python implementation of model.md §2-5 (test oracle, the one allowed exception to
  "physics exists once, in C"), used to check the C core against.

SI units throughout (rad, rad/s, A, V, s).
"""

from __future__ import annotations

import math

import numpy as np

import flexjoint as fj
from flexjoint.core._core import ffi, lib
from flexjoint.config.scenario import _merge  # nested dicts merged, other values replaced (Scenario.with_updates)
from flexjoint.core.build import _Built


def part_run_ids(out) -> list:
    """run_ids in a sweep folder's Parquet parts, read directly (repeats kept), to check the sweep against."""
    import pyarrow.parquet as pq

    ids = []
    for p in sorted((out / "runs").glob("part-*.parquet")):
        ids.extend(pq.read_table(p, columns=["run_id"]).column("run_id").to_pylist())
    return ids


def scenario(joint: dict | None = None, arm: dict | None = None, settings: dict | None = None,
             initial: dict | None = None, controllers: list | None = None, **top) -> fj.Scenario:
    """The paper's plant driven open loop (open_dq, u = 0) with ``joint`` overrides applied to both joints."""
    plant = fj.paper_plant().model_dump()
    if arm:
        plant["arm"] = _merge(plant["arm"], arm)
    if joint:
        plant["joints"] = [_merge(j, joint) for j in plant["joints"]]
    data = dict(
        name="test",
        plant=plant,
        controllers=controllers or [dict(type="open_dq"), dict(type="open_dq")],
        references=[dict(type="step", amplitude=0.0), dict(type="step", amplitude=0.0)],
        settings=_merge(dict(duration=1e-3, sample_time=1e-5, record_rate=1e5), settings or {}),
        initial=initial or {},
    )
    data.update(top)
    return fj.Scenario.build(data)


def built(sc: fj.Scenario, record: bool = True) -> _Built:
    return _Built(sc, record=record)


def dptr(a: np.ndarray):
    """A ``double *`` into a contiguous float64 numpy array (the caller keeps the array alive)."""
    assert a.dtype == np.float64 and a.flags.c_contiguous
    return ffi.cast("double *", ffi.from_buffer(a))


def deriv(b: _Built, x, u_d, u_q) -> np.ndarray:
    """fj_deriv: dx of the full 8 n state x (6 n physical + 2 n energy accumulators) with dq voltages held."""
    n = b.n
    xx = np.zeros(8 * n)
    xx[: len(x)] = x
    ud = np.ascontiguousarray(u_d, dtype=float)
    uq = np.ascontiguousarray(u_q, dtype=float)
    dx = np.zeros(8 * n)
    lib.fj_deriv(ffi.addressof(b.m.plant), dptr(xx), dptr(ud), dptr(uq), dptr(dx))
    return dx


def energy(b: _Built, x) -> tuple:
    """fj_energy: (kinetic, spring, gravity, magnetic) [J] of a state (6 n or 8 n entries)."""
    xx = np.zeros(8 * b.n)
    xx[: len(x)] = x
    out = [ffi.new("double *") for _ in range(4)]
    lib.fj_energy(ffi.addressof(b.m.plant), dptr(xx), *out)
    return tuple(o[0] for o in out)


def final_state(b: _Built) -> np.ndarray:
    return np.array([b.d.x[i] for i in range(8 * b.n)])


def record_states(b: _Built) -> np.ndarray:
    """The recorded physical states (rows x 6 n), in the state layout x[i n + j]."""
    from flexjoint.core.enums import REC_VARS

    names = ["q", "q_dot", "theta", "theta_dot", "i_d", "i_q"]
    rec = b.rec[: b.n_rec]
    return np.concatenate([rec[:, REC_VARS.index(v), :] for v in names], axis=1)


# ---------------------------------------------------------------------------------------------------- oracle
class OracleParams:
    """Plain-number copy of a scenario's plant for the Python oracle."""

    def __init__(self, sc: fj.Scenario):
        a = sc.plant.arm
        self.M1, self.M2, self.L1, self.L2, self.g, self.eps_c = a.M1, a.M2, a.L1, a.L2, a.g, a.eps_c
        js = sc.plant.joints
        arr = lambda f: np.array([f(j) for j in js], dtype=float)  # noqa: E731
        self.k = arr(lambda j: j.k)
        self.J = arr(lambda j: j.J)
        self.gamma = arr(lambda j: j.gamma)
        self.k_omega = arr(lambda j: j.k_omega)
        self.k_v = arr(lambda j: j.k_v)
        self.k_c = arr(lambda j: j.k_c)
        self.R = arr(lambda j: j.motor.R)
        self.L = arr(lambda j: j.motor.L)
        self.lambda0 = arr(lambda j: j.motor.lambda0)
        self.P = arr(lambda j: j.motor.P)
        self.theta_e0 = arr(lambda j: j.motor.theta_e0)
        self.U0 = arr(lambda j: j.inverter.U0)
        self.k_t = 1.5 * self.P * self.lambda0


def oracle_park(theta_e, u1, u2, u3):
    """model.md §5 written out with the three phase angles: u_d = (2/3) sum u_k cos th_k, u_q = -(2/3) sum u_k sin."""
    th = [theta_e, theta_e - 2 * math.pi / 3, theta_e + 2 * math.pi / 3]
    u = [u1, u2, u3]
    ud = 2.0 / 3.0 * sum(uk * np.cos(t) for uk, t in zip(u, th))
    uq = -2.0 / 3.0 * sum(uk * np.sin(t) for uk, t in zip(u, th))
    return ud, uq


def oracle_rhs(p: OracleParams, x, u_d, u_q):
    """dx/dt of the 6 n physical state (model.md §2-4), written independently of the C code (n = 2).

    The arm's M, C q_dot, G are those of model.md §2 (checked against Pinocchio in test_arm.py)."""
    n = 2
    q, qd, th, thd, i_d, i_q = (x[i * n:(i + 1) * n] for i in range(6))
    h = p.L1 * p.L2 * p.M2
    M = np.array([[p.L1**2 * (p.M1 + p.M2) + p.L2**2 * p.M2 + 2 * h * math.cos(q[1]),
                   p.L2**2 * p.M2 + h * math.cos(q[1])],
                  [p.L2**2 * p.M2 + h * math.cos(q[1]), p.L2**2 * p.M2]])
    Cqd = np.array([-h * (2 * qd[0] * qd[1] + qd[1] ** 2) * math.sin(q[1]), h * qd[0] ** 2 * math.sin(q[1])])
    G = np.array([p.L1 * (p.M1 + p.M2) * p.g * math.cos(q[0]) + p.L2 * p.M2 * p.g * math.cos(q[0] + q[1]),
                  p.L2 * p.M2 * p.g * math.cos(q[0] + q[1])])
    F = p.k_v * qd + p.k_c * np.tanh(qd / p.eps_c)
    tau = p.k * (th - q)
    qdd = np.linalg.solve(M, tau - Cqd - G - F)
    thdd = (p.gamma * p.k_t * i_q - p.k_omega * thd - tau) / p.J
    we = p.P * p.gamma * thd
    did = (u_d - p.R * i_d + p.L * we * i_q) / p.L
    diq = (u_q - p.R * i_q - p.L * we * i_d - p.lambda0 * we) / p.L
    return np.concatenate([qd, qdd, thd, thdd, did, diq])
