"""Benchmark of the flexjoint engine against a plain-Python baseline, measured in the same run (issue 4).

    PYTHONPATH=src .venv/bin/python bench/bench_engine.py [--quick]

Measures, on the paper's robot (2 joints, RK4, switched inverter, closed loop, T_s = 1 us):

1. the engine through the Python API: ``flexjoint.simulate`` of case (c) at k = 10 000 N m/rad with DSMC and with SME,
   0.2 s (200 000 samples), recording at 10 kHz, building the xarray dataset included; best of 3;
2. the paper's full 18-run study (3 cases x 2 stiffnesses x 3 controllers, 0.5 s each, 9e6 samples in all) through
   ``flexjoint.simulate_many(..., jobs=2)``, no plotting; wall time, best of 2;
3. a baseline written the way a Python user would write it: the same plant equations in numpy (below, an independent
   re-implementation of model.md, used only here), the DSMC law and switching law in Python, and
   ``scipy.integrate.solve_ivp`` (RK45, rtol 1e-6, atol 1e-9) over each sample interval with the voltages held,
   on a 2 ms horizon (2 000 samples), extrapolated per sample. Its torque at 2 ms is compared with the engine's as a
   check that it computes the same thing.

Prints every figure and the ratios. Issue 4 set targets for these figures (<= 250 ns per closed-loop step, the
study in <= 2 s wall on 2 cores, >= 1000x faster than the baseline); they were met then and are history now
(docs/performance.md): the engine has since gained the wider finite checks, the sensing layer and the PWM drives,
so the numbers are reported as measured, next to those old figures, without a verdict. The script fails only on
a real error (an exception, a failed run of the study, or an engine and a baseline that disagree). No number here
is asserted by the tests.
"""

from __future__ import annotations

import argparse
import math
import os
import platform
import time

import numpy as np
from scipy.integrate import solve_ivp

import flexjoint as fj
from flexjoint.config import presets

#: issue 4's figures, printed for comparison only (see the docstring)
ISSUE4_NS = 250.0
ISSUE4_STUDY_S = 2.0
ISSUE4_RATIO = 1000.0


# ----------------------------------------------------------------------------------------------- baseline (numpy)
class Baseline:
    """The paper's plant (model.md §2-5, Tables 1-3) and the DSMC controller (controllers.md §0, §3), in numpy.

    State (16): q(2), q_dot(2), theta(2), theta_dot(2), i_d(2), i_q(2), E_in(2), E_loss(2), as in the C core."""

    M1, M2, L1, L2, g = 4.0, 2.0, 0.5, 0.5, 9.81
    k_v, k_c, eps_c = 1.0, 0.5, 0.01
    k, J, gamma, k_omega = 10000.0, 1.5, 40.0, 1.0
    R, L, lambda0, P, U0 = 0.68, 44.5e-3, 0.24, 4.0, 120.0
    c0, c1, kappa = 20000.0, 200.0, 3.84e5
    amp, freq = 100.0, 4.0  # case (c): tau_d = 100 sin(2 pi 4 t)

    def __init__(self):
        self.k_t = 1.5 * self.P * self.lambda0

    def mech(self, x):
        """q_ddot, theta_ddot, friction torques F, from M q_ddot + C q_dot + G + F = tau, J theta_ddot = ..."""
        q, qd, th, thd, iq = x[0:2], x[2:4], x[4:6], x[6:8], x[10:12]
        tau = self.k * (th - q)
        h = self.L1 * self.L2 * self.M2
        m22 = self.L2 ** 2 * self.M2
        m12 = m22 + h * np.cos(q[1])
        m11 = self.L1 ** 2 * (self.M1 + self.M2) + 2 * m12 - m22
        Mm = np.array([[m11, m12], [m12, m22]])
        Cqd = np.array([-h * (2 * qd[0] * qd[1] + qd[1] ** 2) * np.sin(q[1]), h * qd[0] ** 2 * np.sin(q[1])])
        g2 = self.L2 * self.M2 * self.g * np.cos(q[0] + q[1])
        G = np.array([self.L1 * (self.M1 + self.M2) * self.g * np.cos(q[0]) + g2, g2])
        F = self.k_v * qd + self.k_c * np.tanh(qd / self.eps_c)
        qdd = np.linalg.solve(Mm, tau - Cqd - G - F)
        thdd = (self.gamma * self.k_t * iq - self.k_omega * thd - tau) / self.J
        return qdd, thdd, F

    def deriv(self, t, x, ud, uq):
        qd, thd, id_, iq = x[2:4], x[6:8], x[8:10], x[10:12]
        qdd, thdd, F = self.mech(x)
        we = self.P * self.gamma * thd
        did = (ud - self.R * id_) / self.L + we * iq
        diq = (uq - self.R * iq - self.lambda0 * we) / self.L - we * id_
        e_in = 1.5 * (ud * id_ + uq * iq)
        e_loss = F * qd + self.k_omega * thd ** 2 + 1.5 * self.R * (id_ ** 2 + iq ** 2)
        return np.concatenate([qd, qdd, thd, thdd, did, diq, e_in, e_loss])

    def control(self, t, x):
        """DSMC on both joints at t: measurement, reference, surfaces, switching law, Park transform -> u_d, u_q."""
        q, qd, th, thd, id_ = x[0:2], x[2:4], x[4:6], x[6:8], x[8:10]
        qdd, thdd, _ = self.mech(x)
        tau, tau_dot, tau_ddot = self.k * (th - q), self.k * (thd - qd), self.k * (thdd - qdd)
        w = 2 * math.pi * self.freq
        ref, ref_dot, ref_ddot = (self.amp * math.sin(w * t), self.amp * w * math.cos(w * t),
                                  -self.amp * w * w * math.sin(w * t))
        ud, uq = np.zeros(2), np.zeros(2)
        for j in range(2):
            s_q = (tau_ddot[j] - ref_ddot) + self.c1 * (tau_dot[j] - ref_dot) + self.c0 * (tau[j] - ref)
            s_d = self.kappa * id_[j]
            th_e = self.P * self.gamma * th[j]
            angles = th_e + np.array([0.0, -2 * math.pi / 3, 2 * math.pi / 3])
            omega = s_d * np.cos(angles) - s_q * np.sin(angles)
            u = np.where(omega > 0, -self.U0, self.U0)
            ud[j] = 2 / 3 * np.sum(u * np.cos(angles))
            uq[j] = -2 / 3 * np.sum(u * np.sin(angles))
        return ud, uq

    def run(self, n_samples, T_s=1e-6):
        x = np.zeros(16)
        x[0] = x[4] = -math.pi / 2
        for k in range(n_samples):
            t = k * T_s
            ud, uq = self.control(t, x)
            sol = solve_ivp(self.deriv, (t, t + T_s), x, method="RK45", rtol=1e-6, atol=1e-9, args=(ud, uq))
            x = sol.y[:, -1]
        return x


# ----------------------------------------------------------------------------------------------------- helpers
def best_of(fn, reps):
    best = math.inf
    out = None
    for _ in range(reps):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def machine():
    model = "?"
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    model = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    return f"{platform.node()}: {os.cpu_count()} cores, {model}, load average {load:.2f}"


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="shorter runs (0.05 s engine runs, 0.5 ms baseline, no study)")
    args = ap.parse_args()
    dur = 0.05 if args.quick else 0.2
    print(f"machine: {machine()}")
    print(f"flexjoint {fj.__version__}, numpy {np.__version__}")

    # 1. engine through the Python API
    api_ns = {}
    for ctrl in ("dsmc", "sme"):
        # the steady window inside each run (the default t_steady = 0.1 s is past the end of the short ones)
        sc = fj.paper_scenario("c", ctrl, stiffness=10000.0, duration=dur, t_steady=dur / 2)
        n = sc.settings.n_samples
        fj.simulate(sc.with_updates(settings=dict(sc.settings.model_dump(), duration=0.01, t_steady=0.005)))
        t, res = best_of(lambda: fj.simulate(sc), 3)
        api_ns[ctrl] = t / n * 1e9
        print(f"engine via flexjoint.simulate, case (c) {ctrl}: {api_ns[ctrl]:.1f} ns/step, "
              f"{n / t:.3g} steps/s ({n} samples in {t:.3f} s, {res.dataset.sizes['time']} records)")

    # 2. the 18-run study
    study_s = None
    if not args.quick:
        scs = [fj.paper_scenario(case, ctrl, stiffness=k) for case in presets.CASES for k in presets.PAPER_STIFFNESSES
               for ctrl in presets.CONTROLLERS]
        n_all = sum(s.settings.n_samples for s in scs)
        study_s, out = best_of(lambda: fj.simulate_many(scs, jobs=2, return_exceptions=True), 2)
        failed = [s.name for s, r in zip(scs, out) if isinstance(r, Exception)]
        print(f"18-run study via simulate_many(jobs=2): {study_s:.2f} s wall for {n_all:.3g} samples "
              f"({study_s / n_all * 2e9:.1f} ns/step per core)" + (f"; diverged: {failed}" if failed else ""))
        if failed:
            raise SystemExit(f"bench_engine: {len(failed)} run(s) of the study failed: {failed}")

    # 3. baseline
    n_base = 500 if args.quick else 2000
    base = Baseline()
    t_base, xb = best_of(lambda: base.run(n_base), 1)
    base_ns = t_base / n_base * 1e9
    print(f"baseline numpy + solve_ivp per sample, DSMC case (c): {base_ns / 1e3:.1f} us/step "
          f"({n_base} samples in {t_base:.2f} s)")
    chk = fj.simulate(fj.paper_scenario("c", "dsmc", duration=n_base * 1e-6, record_rate=1e6, t_steady=0.0))
    tau_engine = chk.dataset.final_theta.values - chk.dataset.final_q.values
    tau_base = xb[4:6] - xb[0:2]
    print(f"  check: tau at {n_base * 1e-3:g} ms, engine {np.round(1e4 * tau_engine, 4)} N m, "
          f"baseline {np.round(1e4 * tau_base, 4)} N m")
    if not np.allclose(1e4 * tau_engine, 1e4 * tau_base, rtol=1e-3, atol=1e-3):
        raise SystemExit("bench_engine: the engine and the baseline disagree: they do not compute the same thing")

    # ratios, with issue 4's figures beside them (no verdict: see the docstring)
    print("ratios (issue 4's figures, history, in brackets):")
    for ctrl, ns in api_ns.items():
        print(f"  {ctrl}: {ns:.1f} ns/step [{ISSUE4_NS:g}]; baseline / engine = {base_ns / ns:.0f}x "
              f"[{ISSUE4_RATIO:g}x]")
    if study_s is not None:
        print(f"  study: {study_s:.2f} s wall [{ISSUE4_STUDY_S:g} s]")


if __name__ == "__main__":
    main()
