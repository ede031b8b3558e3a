"""PMSM electrics of model.md §4 (csrc/plant/fj_plant.c) against closed-form solutions.

    L di_d/dt = u_d - R i_d + L omega_e i_q
    L di_q/dt = u_q - R i_q - L omega_e i_d - lambda0 omega_e,      omega_e = P gamma theta_dot

1. Rotor held: the real engine (open_dq drive, constant u_q, u_d = 0) with J = 1e12 kg m^2, so that theta_dot
   stays below 1e-9 rad/s and the back-EMF below 1e-8 V: i_q(t) = (u_q / R)(1 - exp(-R t / L)), i_d = 0.
2. Constant speed: omega_e fixed, di/dt = 0 gives the linear system
       [ R        -L omega_e ] [i_d]   [ u_d                  ]
       [ L omega_e  R        ] [i_q] = [ u_q - lambda0 omega_e ]
   i.e. i_d = (R u_d + L omega_e (u_q - lambda0 omega_e)) / (R^2 + L^2 omega_e^2),
        i_q = (R (u_q - lambda0 omega_e) - L omega_e u_d) / (R^2 + L^2 omega_e^2).
   Checked with fj_deriv at that state (di/dt = 0) and with the engine at a huge J (the currents settle there).
"""

from __future__ import annotations

import numpy as np
import pytest

from conftest import OracleParams, built, deriv, final_state, oracle_rhs, record_states, scenario

HELD_J = 1e12  # kg m^2: the rotor does not move measurably


def steady_currents(u_d, u_q, R, L, lambda0, we):
    det = R * R + (L * we) ** 2
    i_d = (R * u_d + L * we * (u_q - lambda0 * we)) / det
    i_q = (R * (u_q - lambda0 * we) - L * we * u_d) / det
    return i_d, i_q


@pytest.mark.parametrize("u_q", [10.0, -35.0])
def test_rl_step_with_rotor_held(u_q):
    sc = scenario(joint=dict(J=HELD_J), controllers=[dict(type="open_dq", u_q=u_q)] * 2,
                  settings=dict(duration=0.2, sample_time=1e-5, record_rate=1e4))
    b = built(sc)
    b.run()
    X = record_states(b)
    t = np.arange(b.n_rec) * sc.settings.record_every * sc.settings.sample_time
    mo = sc.plant.joints[0].motor
    want = (u_q / mo.R) * (1.0 - np.exp(-mo.R * t / mo.L))
    # the rotor is effectively held: its back-EMF is negligible against u_q
    assert np.max(np.abs(X[:, 6:8])) * mo.lambda0 * mo.P * 40.0 < 1e-8 * abs(u_q)
    for j in range(2):
        i_q = X[1:, 10 + j]
        assert np.max(np.abs(i_q / want[1:] - 1.0)) < 1e-6
        assert np.max(np.abs(X[:, 8 + j])) < 1e-6 * abs(u_q / mo.R)
    # the run reaches a good part of the way to u_q / R, so the exponential is really tested
    assert abs(X[-1, 10]) > 0.9 * abs(u_q / mo.R)


def test_electrical_rows_match_the_equations():
    """fj_deriv's di/dt rows are the §4 equations at random states and voltages (independent oracle)."""
    sc = scenario(joint=dict(motor=dict(R=0.9, L=0.02, lambda0=0.3, P=3)))
    b = built(sc)
    p = OracleParams(sc)
    rng = np.random.default_rng(7)
    for _ in range(200):
        x = np.concatenate([rng.uniform(-2, 2, 2), rng.uniform(-3, 3, 2), rng.uniform(-2, 2, 2),
                            rng.uniform(-5, 5, 2), rng.uniform(-40, 40, 4)])
        x[4:6] = x[0:2] + rng.uniform(-1e-3, 1e-3, 2)
        ud, uq = rng.uniform(-150, 150, 2), rng.uniform(-150, 150, 2)
        dx = deriv(b, x, ud, uq)
        want = oracle_rhs(p, x, ud, uq)
        np.testing.assert_allclose(dx[8:12], want[8:12], rtol=1e-12, atol=1e-9)
        # motor-side mechanics: J theta_ddot = gamma k_t i_q - k_omega theta_dot - tau, k_t = (3/2) P lambda0
        np.testing.assert_allclose(dx[6:8], want[6:8], rtol=1e-12, atol=1e-9)


@pytest.mark.parametrize("theta_dot", [0.05, -1.0, 3.0])
def test_steady_state_at_constant_speed_has_zero_current_derivative(theta_dot):
    sc = scenario()
    b = built(sc)
    p = OracleParams(sc)
    u_d, u_q = np.array([3.0, -20.0]), np.array([10.0, 60.0])
    we = p.P * p.gamma * theta_dot
    i_d, i_q = steady_currents(u_d, u_q, p.R, p.L, p.lambda0, we)
    q = np.array([-0.3, 0.7])
    x = np.concatenate([q, [theta_dot, theta_dot], q, [theta_dot, theta_dot], i_d, i_q])
    dx = deriv(b, x, u_d, u_q)
    scale = np.max(np.abs(np.concatenate([u_d, u_q, p.lambda0 * we + 0 * u_d]))) / p.L[0]  # A/s
    assert np.max(np.abs(dx[8:12])) < 1e-12 * scale
    # the cross-coupling really matters at these speeds: the steady state differs from the uncoupled one
    i_q_uncoupled = (u_q - p.lambda0 * we) / p.R
    if abs(theta_dot) >= 1.0:
        assert np.max(np.abs(i_q - i_q_uncoupled)) > 0.1 * np.max(np.abs(i_q_uncoupled))
    # and a state off the steady state has a non-zero derivative (the check above can fail)
    x2 = x.copy()
    x2[10] += 1.0
    assert np.max(np.abs(deriv(b, x2, u_d, u_q)[8:12])) > 0.1 * p.R[0] / p.L[0]


def test_engine_settles_to_the_steady_state_at_constant_speed():
    """The engine with the rotor spinning at constant speed (J = 1e12 kg m^2, no link friction or gravity, links
    moving with the motors) settles to the closed-form steady state; 1.5 s = 23 electrical time constants L / R."""
    theta_dot = 0.05
    sc = scenario(joint=dict(J=HELD_J, k_v=0.0, k_c=0.0, k_omega=0.0), arm=dict(g=0.0),
                  controllers=[dict(type="open_dq", u_d=3.0, u_q=10.0), dict(type="open_dq", u_d=-5.0, u_q=4.0)],
                  initial=dict(q_dot=[theta_dot] * 2, theta_dot=[theta_dot] * 2),
                  settings=dict(duration=1.5, sample_time=1e-4, record_rate=1e3))
    b = built(sc)
    b.run()
    x = final_state(b)
    p = OracleParams(sc)
    # the speed stayed constant
    assert np.max(np.abs(x[6:8] - theta_dot)) < 1e-7 * theta_dot
    we = p.P * p.gamma * x[6:8]
    i_d, i_q = steady_currents(np.array([3.0, -5.0]), np.array([10.0, 4.0]), p.R, p.L, p.lambda0, we)
    np.testing.assert_allclose(x[8:10], i_d, rtol=1e-6)
    np.testing.assert_allclose(x[10:12], i_q, rtol=1e-6)
