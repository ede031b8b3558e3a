"""The tutorial's PI torque controller in Python (docs/your-controller.md §6): the law of pi_torque.c, operation for
operation, as a flexjoint.PyController, run next to the C file at the same period. Same results, at Python speed.

    python examples/controllers/pi_torque.py
"""

import math
import time
from pathlib import Path

import numpy as np

import flexjoint as fj

HERE = Path(__file__).resolve().parent
GAINS = dict(k_p=1.0, k_i=300.0, k_d=0.005, i_max=60.0, w_b=2000.0 * math.pi)
PERIOD = 50e-6


class PITorque:
    """pi_torque.c in Python: init derives the coefficients from the joint's data, reset zeroes the integrators,
    step is one update (it returns u_d, u_q and the diagnostics sigma_d, sigma_q, i_q_ref, aux)."""

    def __init__(self, k_p, k_i, k_d, i_max, w_b):
        self.k_p, self.k_i, self.k_d, self.i_max, self.w_b = k_p, k_i, k_d, i_max, w_b

    def init(self, env: fj.ControllerEnv):
        self.k_iT = self.k_i * env.T_s
        self.k_c = env.L * self.w_b
        self.k_cT = self.k_c * (env.R / env.L) * env.T_s
        self.u_lim = 0.86602540378443864676 * env.u_max

    def reset(self, m: fj.Measurement):
        self.x_tau = self.x_d = self.x_q = 0.0

    def step(self, m: fj.Measurement):
        e = m.tau_d - m.tau
        e_dot = m.tau_d_dot - m.tau_dot
        iq_ref = self.k_p * e + self.k_d * e_dot + self.x_tau
        if iq_ref > self.i_max:
            iq_ref = self.i_max
        elif iq_ref < -self.i_max:
            iq_ref = -self.i_max
        else:
            self.x_tau += self.k_iT * e
        ed, eq = -m.i_d, iq_ref - m.i_q
        ud, uq = self.k_c * ed + self.x_d, self.k_c * eq + self.x_q
        u2 = ud * ud + uq * uq
        if u2 > self.u_lim * self.u_lim:
            k = self.u_lim / math.sqrt(u2)
            ud *= k
            uq *= k
        else:
            self.x_d += self.k_cT * ed
            self.x_q += self.k_cT * eq
        return ud, uq, ed, -eq, iq_ref, self.x_tau


def controller(**gains) -> fj.PyController:
    c = PITorque(**gains)
    return fj.PyController(c.step, output="dq", period=PERIOD, reset=c.reset, init=c.init, name="pi_python")


def main():
    sc = fj.Scenario.load(HERE / "pi_torque.toml").with_updates(settings=dict(duration=0.05, t_steady=0.0))
    fj.simulate(sc, record=False)  # compiles pi_torque.c once (or finds it in the cache)
    t0 = time.perf_counter()
    res_c = fj.simulate(sc)
    t_c = time.perf_counter() - t0
    sim = fj.Simulator(sc, controllers={1: controller(**GAINS), 2: controller(**GAINS)})
    t0 = time.perf_counter()
    sim.step(sc.settings.n_samples)
    t_py = time.perf_counter() - t0
    res_py = sim.result()
    diff = max(float(np.max(np.abs(res_c.dataset[v].values - res_py.dataset[v].values)))
               for v in ("tau", "i_d", "i_q", "u_d", "u_q", "q", "theta"))
    calls = 2 * sc.settings.n_samples * sc.settings.sample_time / PERIOD
    print(f"C: {t_c:.3f} s, Python: {t_py:.3f} s ({(t_py - t_c) / calls * 1e6:.1f} us more per call), "
          f"largest difference {diff:g}")


if __name__ == "__main__":
    main()
