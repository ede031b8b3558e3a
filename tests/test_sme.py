"""Numerical contract of the sliding-mode estimator controller (docs/controllers.md §4, paper eq. 33-34, 39-41,
appendix 1A-1M).

Design model (controllers.md §4): tau_ddot + a tau + d = b tau_m, i.e. tau_ddot = b tau_m - a tau - d. Writing
tau_ddot = b_hat tau_m - a_hat tau + tau_p defines the lumped perturbation

    tau_p = (b - b_hat) tau_m - (a - a_hat) tau - d,

which the low-pass output w must estimate (w -> tau_p, so that tau_r = -w / b_hat cancels it).

* Oracle plant: the C controller (fjc_sme_step) is driven from Python against a synthetic plant
  tau_ddot = b tau_m - a tau - d with known a, b, d != a_hat, b_hat, integrated exactly over each sample (zero-order
  hold of tau_m = k_t i_q*, an ideal current loop). There tau_p is known exactly at every sample.
* Engine: in the closed loop of the paper's robot, the recorded w tracks tau_p estimated independently from the
  recorded plant signals, tau_p = tau_ddot - b_hat k_t i_q + a_hat tau.
* The paper's nominal model (eq. 39-40 with the b_hat erratum) against an oracle.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import flexjoint as fj
from flexjoint.config.presets import sme_nominal_planar2
from flexjoint.core._core import ffi, lib
from flexjoint.core.build import sme_params

T_S = 1e-6
MU = 1e-3
M_S = 2e6
K_T = 1.44


def _nominal(j, k_n=5000.0, J=1.5, gamma=40.0, L1=0.5, L2=0.5, M1=4.0, M2=2.0):
    return sme_nominal_planar2(k_n, J, gamma, L1, L2, M1, M2, j)


def test_paper_nominal_model():
    """a_hat = k_n/(gamma^2 J_m,n) + k_n/J_l,n, b_hat = k_n gamma/(gamma^2 J_m,n), gamma^2 J_m,n = 1.3 J,
    J_l1,n = 1.5 (L1^2 M1 + (L1+L2)^2 M2), J_l2,n = 1.5 L2^2 M2 (paper eq. 39-40; b_hat carries gamma, erratum)."""
    k_n, J, gamma = 5000.0, 1.5, 40.0
    jl = [1.5 * (0.25 * 4.0 + 1.0 * 2.0), 1.5 * 0.25 * 2.0]
    for j in range(2):
        a_hat, b_hat = _nominal(j)
        assert a_hat == pytest.approx(k_n / (1.3 * J) + k_n / jl[j], rel=1e-14)
        assert b_hat == pytest.approx(k_n * gamma / (1.3 * J), rel=1e-14)
    # the values of docs/controllers.md §4 for the paper's robot
    assert [round(v, 2) for v in _nominal(0)] == [3675.21, 102564.1] and round(_nominal(1)[0], 2) == 9230.77
    # the erratum matters: the printed eq. 40 (b_hat = k_n / (gamma^2 J_m,n)) is smaller by gamma
    assert _nominal(0)[1] / (k_n / (1.3 * J)) == pytest.approx(gamma)
    for bad, field in ((dict(j=2), "joint = 2"), (dict(j=0, k_n=0.0), "k_n = 0.0"), (dict(j=1, J=-1.0), "J = -1.0")):
        with pytest.raises(fj.ConfigError, match=field):
            _nominal(**bad)


def test_resolved_parameters_use_the_nominal_model():
    sc = fj.paper_scenario("a", "sme")
    for j in range(2):
        r = sme_params(sc.controllers[j], sc.plant, j)
        assert (r["a_hat"], r["b_hat"]) == _nominal(j)
        assert r["k_t"] == pytest.approx(1.5 * 4 * 0.24)


class _OraclePlant:
    """tau_ddot + a tau + d(t) = b tau_m with tau_m held over each sample; exact ZOH step (a > 0)."""

    def __init__(self, a, b, d, tau0=0.0, tau_dot0=0.0):
        self.a, self.b, self.d = a, b, d
        self.tau, self.tau_dot = tau0, tau_dot0
        w = math.sqrt(a)
        self.w, self.c, self.s = w, math.cos(w * T_S), math.sin(w * T_S)

    def step(self, tau_m, t):
        """Advance one sample T_s with tau_m [N m] and d evaluated at the sample start t [s]."""
        f = (self.b * tau_m - self.d(t)) / self.a  # equilibrium for the held input
        x, v = self.tau - f, self.tau_dot
        self.tau = f + x * self.c + v / self.w * self.s
        self.tau_dot = -x * self.w * self.s + v * self.c


def _run_oracle(c0, c1, a, b, d, tau_d, n, tau0):
    """Drive fjc_sme_step against the oracle plant; returns per-sample w, tau_p, tau, z - tau_dot."""
    a_hat, b_hat = _nominal(1)
    p = ffi.new("fjc_sme_params *", dict(c0=c0, c1=c1, M_s=M_S, mu=MU, i_max=60.0, k_t=K_T, a_hat=a_hat,
                                        b_hat=b_hat, T_s=T_S))
    c = ffi.new("fjc_sme_coeffs *")
    assert lib.fjc_sme_init(p, c) == 0
    plant = _OraclePlant(a, b, d, tau0=tau0)
    meas, out, s = ffi.new("fjc_meas *"), ffi.new("fjc_out *"), ffi.new("fjc_sme_state *")
    meas.cos_e = 1.0
    meas.tau, meas.tau_dot = plant.tau, plant.tau_dot
    lib.fjc_sme_reset(s, meas)
    w, tp, tau, zerr = (np.empty(n) for _ in range(4))
    for k in range(n):
        t = k * T_S
        meas.tau, meas.tau_dot = plant.tau, plant.tau_dot
        meas.ref.tau_d = tau_d
        zerr[k] = s.z - plant.tau_dot
        lib.fjc_sme_step(p, c, s, meas, out)
        tau_m = K_T * out.i_q_ref  # the applied (possibly clipped) motor torque: tau_p is defined with it
        w[k], tau[k] = out.aux, plant.tau
        tp[k] = (b - b_hat) * tau_m - (a - a_hat) * plant.tau - d(t)  # the exact lumped perturbation
        plant.step(tau_m, t)
    return dict(w=w, tp=tp, tau=tau, zerr=zerr, a_hat=a_hat, b_hat=b_hat)


def _lowpass(x):
    """The same first-order filter as w (mu y_dot = x - y, forward Euler, y(0) = 0), applied to the oracle."""
    y = np.empty_like(x)
    acc = 0.0
    for k, v in enumerate(x):
        y[k] = acc
        acc += (T_S / MU) * (v - acc)
    return y


def _movavg(x, n=200):
    return np.convolve(x, np.ones(n) / n, mode="valid")


def test_w_estimates_tau_p_on_oracle_plant():
    """Paper gains, a = 1.8 a_hat, b = 2.6 b_hat, d(t) = -4e4 + 2e4 sin(2 pi 50 t) N m/s^2, tau(0) = tau_d = 10.

    In sliding |z - tau_dot| <= T_s (M_s + |tau_p|) at every sample (one step of z_dot - tau_ddot = v - tau_p), so the
    average of v is tau_p and w = low-pass(v) equals low-pass(tau_p) up to the switching ripple (T_s/mu) M_s per
    sample; tau_r then cancels tau_p and tau stays at tau_d (without it the error would reach tau_p / c0 ~ 2 N m)."""
    n = 10000  # 10 mu
    a_hat, b_hat = _nominal(1)
    d = lambda t: -4e4 + 2e4 * math.sin(2 * math.pi * 50 * t)  # noqa: E731
    r = _run_oracle(2e4, 200.0, 1.8 * a_hat, 2.6 * b_hat, d, 10.0, n, tau0=10.0)
    w, tp = r["w"], r["tp"]
    assert np.all(np.abs(r["zerr"]) <= 1.001 * T_S * (M_S + np.abs(tp).max()))
    lp = _lowpass(tp)
    k0 = 3000  # after 3 mu
    ripple = (T_S / MU) * M_S
    assert np.abs(w[k0:] - lp[k0:]).max() <= 1.2 * ripple
    assert np.abs(_movavg(w)[k0:] - _movavg(lp)[k0:]).max() <= 0.005 * np.abs(tp).mean()
    # w follows tau_p itself up to the filter lag mu d(tau_p)/dt
    lag = MU * np.abs(np.diff(tp[k0:])).max() / T_S
    assert np.abs(_movavg(w)[k0:] - _movavg(tp)[k0:]).max() <= ripple + lag
    assert np.abs(tp).min() > 10 * ripple  # tau_p is far from 0: w = 0 would fail the checks above
    # without rejection the static error would be about tau_p / c0; with it, far less
    assert np.abs(r["tau"][k0:] - 10.0).max() < 0.1 * np.abs(tp).min() / 2e4


def test_w_converges_to_constant_tau_p():
    """Constant d: the closed loop settles at tau = tau_d, tau_m* = (a tau_d + d)/b, and the time average of w equals
    tau_p* = (b - b_hat) tau_m* - (a - a_hat) tau_d - d within 0.1 % after 10 mu, starting at rest at tau_d with
    w(0) = 0 (fast pole placement c0 = 2e6, c1 = 2e3, so that tau itself settles within the run; the estimator's
    M_s and mu are the paper's)."""
    n = 12000
    a_hat, b_hat = _nominal(1)
    a, b, d0, tau_d = 1.8 * a_hat, 2.6 * b_hat, -4e4, 10.0
    r = _run_oracle(2e6, 2000.0, a, b, lambda t: d0, tau_d, n, tau0=tau_d)
    tm_star = (a * tau_d + d0) / b
    tp_star = (b - b_hat) * tm_star - (a - a_hat) * tau_d - d0
    assert tp_star == pytest.approx(np.mean(r["tp"][-2000:]), rel=1e-3)
    assert np.mean(r["w"][-2000:]) == pytest.approx(tp_star, rel=1e-3)
    assert np.abs(r["tau"][-2000:] - tau_d).max() < 1e-3


@pytest.mark.parametrize("k", [10000.0, 1000.0])
def test_engine_w_tracks_tau_p(k):
    """Closed loop on the paper's robot (case a, 0.15 s): on 25 ms windows after the first 50 ms, the mean of the
    recorded w (aux) equals the mean of tau_p = tau_ddot - b_hat k_t i_q + a_hat tau (recorded plant signals)
    within 3000 N m/s^2. tau_p is not constant here (the constant torque swings the links, so gravity and coupling
    change); it varies by more than 1e4 N m/s^2 over the windows, so w = 0 or a w of the wrong sign would fail."""
    sc = fj.paper_scenario("a", "sme", k, duration=0.15)
    ds = fj.simulate(sc).dataset
    for j in range(2):
        r = sme_params(sc.controllers[j], sc.plant, j)
        x = ds.isel(joint=j)
        tp = x.tau_ddot - r["b_hat"] * r["k_t"] * x.i_q + r["a_hat"] * x.tau
        wm, tm = [], []
        for lo in (0.05, 0.075, 0.1, 0.125):
            win = slice(lo, lo + 0.025)
            wm.append(float(x.aux.sel(time=win).mean()))
            tm.append(float(tp.sel(time=win).mean()))
        wm, tm = np.array(wm), np.array(tm)
        assert np.all(np.abs(wm - tm) <= 3000.0), (j, wm, tm)
        assert np.abs(tm).max() > 8000.0
        assert np.ptp(tm) > 1e4
