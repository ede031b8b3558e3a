"""Error of the engine's dq-voltage hold (model.md §8) against a phase-voltage hold, with its bound.

What the engine does (csrc/engine/fj_step.c): at t_k it turns the phase switch states s_k into
u_dq = Park(theta_e(t_k); s U0) once and holds u_dq over [t_k, t_k + T_s). What a real inverter does: it holds
the PHASE voltages u_k = s_k U0, so u_dq(t) = Park(theta_e(t); s U0) turns with the rotor inside the sample.

Bound. In the stationary (alpha-beta) frame the true applied vector is constant over the sample, u_ab; the
engine's is u_ab rotated by theta_e(t) - theta_e(t_k), whose size is at most omega_e,max (t - t_k), where
omega_e,max = max |P gamma theta_dot|. Their difference has size |u| 2 |sin(.../2)| <= |u| omega_e,max (t - t_k),
|u| = (4/3) U0 for an active vector; its integral over a sample is <= |u| omega_e,max T_s^2 / 2. The current error
obeys L d(delta i)/dt = delta u - R delta i - delta e, where the resistive term only shrinks |delta i| and the
back-EMF difference delta e comes from the speed difference, itself the integral of the current error (second
order in t, negligible over a horizon t << 1 / omega_em, omega_em = gamma sqrt(k_t lambda0 P / (J L)) = 182 rad/s
for the paper's motor, i.e. t << 5.5 ms). Hence, to first order,

    |delta i_dq(t)| <= (4/3) U0 omega_e,max T_s (t + T_s) / (2 L)                                    [A]

(the rotation of the dq frame itself is the same in both and preserves |delta i|). It is first order in T_s: at
the paper's T_s = 1 us, U0 = 120 V, L = 44.5 mH and a joint speed of 3 rad/s (omega_e = 480 rad/s), the current
error grows at most at 0.86 A/s, i.e. < 1 mA per ms (and saturates at (4/3) U0 omega_e T_s / (2 R) = 56 mA for
t >> L / R). The mechanical states follow: |delta theta_dot| <= (gamma k_t / J) int |delta i_q| dt.

Test: an open-loop switched run (open_switch table, rotor and links turning at 3 rad/s) against an independent
Python oracle of the full plant (tests/conftest.py oracle_rhs) with the phase voltages held, integrated with
scipy solve_ivp (DOP853, rtol = atol = 1e-12) over 2 ms. The measured current difference must lie within the bound
at every sample, be a sizeable part of it (so the bound is tight and the oracle really resolves the effect), and
shrink like T_s.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from conftest import OracleParams, built, oracle_park, oracle_rhs, record_states, scenario

T_END = 2e-3
SPEED = 3.0  # rad/s at the joint (link side)
# phase switch states: one active vector, then the next one 60 degrees on
VECTORS = [(0.0, (1, -1, -1)), (1e-3, (1, 1, -1))]


def table(T_s):
    # rows sit half a sample before the instant they take effect, so no rounding decides which sample picks them
    return [[max(t - 0.5 * T_s, 0.0), *s] for t, s in VECTORS]


def hold_case(T_s):
    sc = scenario(controllers=[dict(type="open_switch", table=table(T_s))] * 2,
                  initial=dict(q_dot=[SPEED, SPEED], theta_dot=[SPEED, SPEED]),
                  settings=dict(duration=T_END, sample_time=T_s, record_rate=1.0 / T_s))
    return sc


def engine(sc):
    b = built(sc)
    b.run()
    return record_states(b)  # state at t_k, k = 0 .. N-1


def oracle(sc, times):
    """Full plant with the phase voltages held (u_dq evaluated at theta_e(t) at every instant)."""
    p = OracleParams(sc)
    x = np.array(sc.initial.vector(2), dtype=float)
    out = np.empty((len(times), 12))
    edges = [t for t, _ in VECTORS] + [times[-1] + 1.0]
    for seg, (t0, s) in enumerate(VECTORS):
        t1 = min(edges[seg + 1], times[-1])
        u = np.array(s, dtype=float)

        def f(t, y):
            th_e = p.P * p.gamma * y[4:6] + p.theta_e0
            ud, uq = oracle_park(th_e, *(u[:, None] * p.U0[None, :]))
            return oracle_rhs(p, y, ud, uq)

        sel = (times >= t0 - 1e-15) & (times <= t1 + 1e-15)
        sol = solve_ivp(f, (t0, t1), x, method="DOP853", rtol=1e-12, atol=1e-12, t_eval=times[sel], dense_output=True)
        assert sol.success
        out[sel] = sol.y.T
        x = sol.sol(t1)
        if t1 >= times[-1]:
            break
    return out, p


def bound(p, T_s, t, omega_e_max):
    return (4.0 / 3.0) * p.U0[0] * omega_e_max * T_s * (t + T_s) / (2.0 * p.L[0])


def measure(T_s):
    sc = hold_case(T_s)
    X = engine(sc)
    t = np.arange(len(X)) * T_s
    Y, p = oracle(sc, t)
    omega_e_max = float(np.max(np.abs(p.P * p.gamma * np.concatenate([X[:, 6:8], Y[:, 6:8]]))))
    di = np.hypot(X[:, 8:10] - Y[:, 8:10], X[:, 10:12] - Y[:, 10:12])  # |delta i_dq| per joint
    return t, di, bound(p, T_s, t, omega_e_max)[:, None], X, Y, p, omega_e_max


@pytest.mark.parametrize("T_s", [1e-5, 1e-6])
def test_dq_hold_error_is_within_its_bound(T_s):
    t, di, B, X, Y, p, we = measure(T_s)
    assert 300.0 < we < 700.0  # the rotor really turns: omega_e around P gamma 3 rad/s = 480 rad/s
    assert np.all(di <= B), float(np.max(di / np.maximum(B, 1e-300)))
    # tight: at the end of the single-vector stretch (1 ms) the error is more than half the bound
    k = int(round(1e-3 / T_s)) - 1
    assert np.all(di[k] > 0.5 * B[k, 0]), (di[k], B[k, 0])
    # the currents themselves are large against the error (the held vector drives amperes)
    assert np.max(np.hypot(Y[:, 8:10], Y[:, 10:12])) > 100 * np.max(di)
    # mechanical consequence: |delta theta_dot| <= (gamma k_t / J) int |delta i_q| dt <= (gamma k_t / J) int B dt
    dthd = np.abs(X[:, 6:8] - Y[:, 6:8])
    intB = np.cumsum(B[:, 0]) * T_s
    assert np.all(dthd <= (p.gamma * p.k_t / p.J)[None, :] * intB[:, None] * 1.01 + 1e-12)


def test_dq_hold_error_is_first_order_in_the_sample_time():
    e = []
    for T_s in (1e-5, 1e-6):
        t, di, *_ = measure(T_s)
        e.append(float(di[np.argmin(np.abs(t - 1e-3 + T_s))].max()))
    assert 8.0 < e[0] / e[1] < 12.0, e
