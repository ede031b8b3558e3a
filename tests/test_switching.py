"""Numerical contract of the sliding-mode phase switching law (docs/controllers.md §0, paper eq. 26-29, 31-32).

What is checked, against an independent evaluation in this file (the oracle), never against the C's own numbers:

* the identity behind the law: for the chosen switches, sigma_d u_d + sigma_q u_q = -(2/3) U0 sum_k |Omega_k|
  (u_k = s_k U0, (u_d, u_q) from the Park transform fj_park), and sign(0) = -1, i.e. s_k = +1 when Omega_k = 0;
* Lyapunov decrease on random plant states: V_dot < 0 whenever the reaching condition holds, with sigma_dot
  evaluated from the plant model fj_deriv at the chosen voltages, for
  - the SM current loop (sigma = i_dq - i_dq*, b = 1/L), V = (sigma_d^2 + sigma_q^2)/2,
  - DSMC (sigma_q = s_tau with tau_ddot from the model, sigma_d = kappa i_d), whose sigma_dot is a directional
    central finite difference of sigma(x, t) along (f(x, u), 1).
  The reaching condition is |sigma . f| < (2/3) b U0 sum |Omega_k| with f = sigma_dot at u = 0.
  For DSMC the input gains of the two surfaces are b_d = kappa / L and b_q = k gamma k_t / (J L); they are equal
  only when kappa = k gamma k_t / J (the paper's tuning at k = 10 000). In general the test uses the weighted
  function V_w = sigma_d^2 / (2 b_d) + sigma_q^2 / (2 b_q), for which the same law gives
  V_w_dot = sigma . (f / b) - (2/3) U0 sum |Omega_k| (see docs/controllers.md §3).
* A negative control: the opposite switches make V_dot > 0 under the same condition (so the test can fail).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import flexjoint as fj
from flexjoint.core._core import ffi, lib
from flexjoint.core.build import _Built

N_STATES = 1000
R3 = 0.86602540378443864676  # sqrt(3)/2


def _law(sigma_d, sigma_q, theta_e):
    """Switch states chosen by the C law at electrical angle theta_e [rad]."""
    s = ffi.new("int8_t[3]")
    lib.fjc_switching_law(sigma_d, sigma_q, math.cos(theta_e), math.sin(theta_e), s)
    return np.array([s[0], s[1], s[2]], dtype=float)


def _omegas(sigma_d, sigma_q, theta_e):
    """Oracle: Omega_k = sigma_d cos theta_k - sigma_q sin theta_k, theta_k = theta_e, theta_e -/+ 2 pi/3."""
    th = theta_e + np.array([0.0, -2.0 * math.pi / 3.0, 2.0 * math.pi / 3.0])
    return sigma_d * np.cos(th) - sigma_q * np.sin(th)


def _park(theta_e, u):
    ud, uq = ffi.new("double *"), ffi.new("double *")
    lib.fj_park(theta_e, u[0], u[1], u[2], ud, uq)
    return ud[0], uq[0]


# ----------------------------------------------------------------------------------------------------- identity
def test_law_matches_oracle_and_identity_holds():
    """s_k = -sign(Omega_k) and sigma . u_dq = -(2/3) U0 sum |Omega_k| (to rounding) for random sigma, theta_e."""
    rng = np.random.default_rng(1)
    U0 = 120.0
    for _ in range(5000):
        sd, sq = rng.normal(size=2) * 10.0 ** rng.uniform(-6, 6)
        th = rng.uniform(-50.0, 50.0)
        s = _law(sd, sq, th)
        om = _omegas(sd, sq, th)
        clear = np.abs(om) > 1e-12 * math.hypot(sd, sq)
        assert np.array_equal(s[clear], np.where(om[clear] > 0, -1.0, 1.0))
        ud, uq = _park(th, U0 * s)
        lhs = sd * ud + sq * uq
        rhs = -(2.0 / 3.0) * U0 * np.abs(om).sum()
        assert lhs == pytest.approx(rhs, rel=1e-12, abs=1e-12 * U0 * math.hypot(sd, sq))


@pytest.mark.parametrize(
    "sd, sq, expected",
    [
        (0.0, 0.0, (1, 1, 1)),        # all Omega_k = 0
        (0.0, 1.0, (1, -1, 1)),       # Omega_1 = 0, Omega_2 = +sqrt3/2, Omega_3 = -sqrt3/2
        (0.0, -1.0, (1, 1, -1)),
        (R3, 0.5, (-1, 1, 1)),        # Omega_2 = 0 exactly: (sqrt3/2)(-1/2) - (1/2)(-sqrt3/2)
        (R3, -0.5, (-1, 1, 1)),       # Omega_3 = 0 exactly
    ],
)
def test_zero_omega_gives_plus_one(sd, sq, expected):
    """sign(0) = -1 in the law, so s_k = +1 when Omega_k = 0 (theta_e = 0: cos = 1, sin = 0 exactly)."""
    assert tuple(int(v) for v in _law(sd, sq, 0.0)) == expected


# ----------------------------------------------------------------------------------------------------- plant
class _Plant:
    """fj_deriv of the paper's robot at stiffness k, with random states."""

    def __init__(self, k: float, controller: str = "dsmc"):
        self.b = _Built(fj.paper_scenario("a", controller, k, duration=1e-5), record=False)
        self.m = self.b.m
        self.n = self.m.n
        self.nx = self.m.nx
        jp = self.m.plant.joint[0]
        self.k, self.J, self.gamma, self.L = jp.k, jp.J, jp.gamma, jp.L
        self.U0 = self.m.plant.inverter[0].U0
        self.P, self.lambda0, self.theta_e0 = jp.P, jp.lambda0, jp.theta_e0
        self.k_t = 1.5 * jp.P * jp.lambda0  # oracle: k_t = (3/2) P lambda0
        self._x = np.zeros(self.nx)
        self._dx = np.zeros(self.nx)
        self._ud = np.zeros(self.n)
        self._uq = np.zeros(self.n)

    def deriv(self, x, j=None, ud=0.0, uq=0.0):
        self._x[:] = x
        self._ud[:] = 0.0
        self._uq[:] = 0.0
        if j is not None:
            self._ud[j], self._uq[j] = ud, uq
        lib.fj_deriv(ffi.addressof(self.m.plant), ffi.cast("double *", ffi.from_buffer(self._x)),
                     ffi.cast("double *", ffi.from_buffer(self._ud)), ffi.cast("double *", ffi.from_buffer(self._uq)),
                     ffi.cast("double *", ffi.from_buffer(self._dx)))
        return self._dx.copy()

    def random_state(self, rng, fast: bool):
        """q, rates, tau = k (theta - q) up to 100 N m, tau_dot up to 3e3 N m/s, currents up to 20 / 60 A.
        ``fast``: joint rates up to 6 rad/s (back-EMF beyond the inverter's 160 V, reaching condition may fail)."""
        n = self.n
        x = np.zeros(self.nx)
        wmax = 6.0 if fast else 1.0
        q = rng.uniform(-math.pi, math.pi, n)
        qd = rng.uniform(-wmax, wmax, n)
        tau = rng.uniform(-100.0, 100.0, n)
        tau_dot = rng.uniform(-3e3, 3e3, n)
        x[0:n] = q
        x[n:2 * n] = qd
        x[2 * n:3 * n] = q + tau / self.k
        x[3 * n:4 * n] = qd + tau_dot / self.k
        x[4 * n:5 * n] = rng.uniform(-20.0, 20.0, n)
        x[5 * n:6 * n] = rng.uniform(-60.0, 60.0, n)
        return x

    def theta_e(self, x, j):
        """Oracle: theta_e = P gamma theta + theta_e0 (model.md §1)."""
        return self.P * self.gamma * x[2 * self.n + j] + self.theta_e0


def _states(plant, rng):
    for i in range(N_STATES):
        yield plant.random_state(rng, fast=(i % 4 == 0))


def test_current_loop_lyapunov_decrease():
    """SM current loop: V = |i_dq - i_dq*|^2 / 2 decreases whenever the reaching condition holds (b = 1/L)."""
    pl = _Plant(10000.0, "pd")
    rng = np.random.default_rng(2)
    n, b = pl.n, 1.0 / pl.L
    n_reach = n_fail = 0
    for x in _states(pl, rng):
        j = int(rng.integers(n))
        iq_ref = rng.uniform(-60.0, 60.0)
        sig = np.array([x[4 * n + j] - 0.0, x[5 * n + j] - iq_ref])  # i_d* = 0, constant i_q* over the instant
        th = pl.theta_e(x, j)
        s = _law(sig[0], sig[1], th)
        om_sum = np.abs(_omegas(sig[0], sig[1], th)).sum()
        f0 = pl.deriv(x)[[4 * n + j, 5 * n + j]]
        ud, uq = _park(th, pl.U0 * s)
        sdot = pl.deriv(x, j, ud, uq)[[4 * n + j, 5 * n + j]]
        vdot = sig @ sdot
        decrease = (2.0 / 3.0) * b * pl.U0 * om_sum
        # sigma_dot is affine in u_dq with gain b: V_dot = sigma . f - (2/3) b U0 sum |Omega| (eq. 29)
        assert vdot == pytest.approx(sig @ f0 - decrease, rel=1e-9, abs=1e-9 * decrease)
        if abs(sig @ f0) < decrease:
            n_reach += 1
            assert vdot < 0.0
            # the opposite switches would increase V: the check is not vacuous
            ud_w, uq_w = _park(th, -pl.U0 * s)
            assert sig @ pl.deriv(x, j, ud_w, uq_w)[[4 * n + j, 5 * n + j]] > 0.0
        else:
            n_fail += 1
    assert n_reach >= 0.5 * N_STATES
    assert n_fail >= 1  # the sampled states include some where the supply is too weak


def _dsmc_sigma(pl, x, j, t, ref, c0, c1, kappa):
    """Oracle of the DSMC surfaces at (x, t): sigma_d = kappa i_d, sigma_q = s_tau with tau_ddot from the model
    and the reference tau_d(t) = r0 + r1 t + r2 t^2 / 2 (so tau_d_dot = r1 + r2 t, tau_d_ddot = r2)."""
    n = pl.n
    dx = pl.deriv(x)  # mechanics do not depend on the voltages
    tau = pl.k * (x[2 * n + j] - x[j])
    tau_dot = pl.k * (x[3 * n + j] - x[n + j])
    tau_ddot = pl.k * (dx[3 * n + j] - dx[n + j])
    r0, r1, r2 = ref
    s_tau = (tau_ddot - r2) + c1 * (tau_dot - (r1 + r2 * t)) + c0 * (tau - (r0 + r1 * t + 0.5 * r2 * t * t))
    return np.array([kappa * x[4 * n + j], s_tau])


def _dsmc_sigma_dot(pl, x, j, ud, uq, ref, gains, h=1e-8):
    """Central difference of sigma along the flow: (sigma(x + h f, h) - sigma(x - h f, -h)) / (2 h), f = fj_deriv."""
    f = pl.deriv(x, j, ud, uq)
    return (_dsmc_sigma(pl, x + h * f, j, h, ref, *gains) - _dsmc_sigma(pl, x - h * f, j, -h, ref, *gains)) / (2 * h)


@pytest.mark.parametrize("k", [10000.0, 1000.0])
def test_dsmc_lyapunov_decrease(k):
    """DSMC: V_w = sigma_d^2/(2 b_d) + sigma_q^2/(2 b_q) decreases whenever |sigma . f/b| < (2/3) U0 sum|Omega|;
    at k = 10 000 b_d = b_q (kappa = k gamma k_t / J) and V = |sigma|^2 / 2 is checked as well."""
    pl = _Plant(k, "dsmc")
    ctrl = fj.config.controllers.DSMC()
    gains = (ctrl.c0, ctrl.c1, ctrl.kappa)
    n = pl.n
    b = np.array([ctrl.kappa / pl.L, pl.k * pl.gamma * pl.k_t / (pl.J * pl.L)])  # oracle: b_d, b_q = A^-1
    equal_b = abs(b[0] / b[1] - 1.0) < 1e-12
    assert equal_b == (k == 10000.0)
    rng = np.random.default_rng(3)
    n_reach = n_fail = 0
    for x in _states(pl, rng):
        j = int(rng.integers(n))
        ref = (rng.uniform(-100, 100), rng.uniform(-1e3, 1e3), rng.uniform(-1e5, 1e5))
        sig = _dsmc_sigma(pl, x, j, 0.0, ref, *gains)
        th = pl.theta_e(x, j)
        s = _law(sig[0], sig[1], th)
        om_sum = np.abs(_omegas(sig[0], sig[1], th)).sum()
        f0 = _dsmc_sigma_dot(pl, x, j, 0.0, 0.0, ref, gains)
        ud, uq = _park(th, pl.U0 * s)
        sdot = _dsmc_sigma_dot(pl, x, j, ud, uq, ref, gains)
        # the model has the structure of paper eq. 18-19: sigma_dot = f + diag(b_d, b_q) u_dq
        scale = np.abs(b) * (4.0 / 3.0) * pl.U0
        assert np.all(np.abs(sdot - f0 - b * np.array([ud, uq])) <= 1e-5 * scale)
        vw_dot = sig @ (sdot / b)
        decrease = (2.0 / 3.0) * pl.U0 * om_sum
        assert vw_dot == pytest.approx(sig @ (f0 / b) - decrease, rel=1e-5, abs=1e-5 * decrease)
        if abs(sig @ (f0 / b)) < decrease:
            n_reach += 1
            assert vw_dot < 0.0
            ud_w, uq_w = _park(th, -pl.U0 * s)
            assert sig @ (_dsmc_sigma_dot(pl, x, j, ud_w, uq_w, ref, gains) / b) > 0.0
        else:
            n_fail += 1
        if equal_b and abs(sig @ f0) < b[1] * decrease:
            assert sig @ sdot < 0.0  # the paper's V = |sigma|^2 / 2 (eq. 23, 29)
    assert n_reach >= 0.25 * N_STATES
    assert n_fail >= 1
