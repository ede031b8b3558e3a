"""Observed convergence order of the engine's fixed-step RK4 (csrc/engine/fj_step.c, model.md §8).

A smooth open-loop case: constant dq voltages (open_dq, well inside the voltage hexagon, so the averaged inverter
never clips and the held input does not depend on the sample instants), Coulomb friction off (its tanh(q_dot /
eps_c) has a 10 ms-scale kink when a link reverses), and an initial state with link and motor motion, spring
deflection and current. The final states after T = 50 ms at steps h, h/2, h/4, h/8, h/16 (h = 2 ms, h omega_max
about 0.4 for the fastest spring/current mode) are compared with a run at h/256; the order estimate
log2(e(h) / e(h/2)) must lie in [3.7, 4.3] for every halving. The step is refined both ways the engine allows:
through the sample time T_s (n_sub = 1) and through the substeps n_sub at fixed T_s.

The error norm is the max over the 6 n states of |x - x_ref| scaled per quantity (q, q_dot, theta, ... ) by the
largest |x_ref| of that quantity, so that angles, rates and currents weigh alike.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from conftest import built, final_state, scenario

INIT = dict(q=[-math.pi / 2 + 0.3, 0.4], q_dot=[0.5, -0.7], theta=[-math.pi / 2 + 0.302, 0.399],
            theta_dot=[0.3, -0.2], i_d=[2.0, -1.0], i_q=[-3.0, 4.0])
CTRL = [dict(type="open_dq", u_d=5.0, u_q=20.0), dict(type="open_dq", u_d=-3.0, u_q=-10.0)]
H = 2e-3
T = 0.05


def run(T_s, n_sub):
    sc = scenario(joint=dict(k_c=0.0), initial=INIT, controllers=CTRL,
                  settings=dict(duration=T, sample_time=T_s, n_sub=n_sub, record_rate=1.0 / T_s))
    b = built(sc, record=False)
    b.run()
    assert b.d.k == round(T / T_s)
    for j in range(2):
        assert b.d.acc[j].n_dq_clipped == 0
    return final_state(b)[:12]


def scaled_error(x, ref):
    groups = ref.reshape(6, 2)
    scale = np.repeat(np.max(np.abs(groups), axis=1), 2)
    return float(np.max(np.abs(x - ref) / scale))


@pytest.mark.parametrize("refine", ["sample_time", "n_sub"])
def test_rk4_converges_with_order_four(refine):
    ref = run(H, 256) if refine == "n_sub" else run(H / 256, 1)
    factors = [1, 2, 4, 8, 16]
    errs = [scaled_error(run(H, f) if refine == "n_sub" else run(H / f, 1), ref) for f in factors]
    orders = [math.log2(errs[i] / errs[i + 1]) for i in range(len(errs) - 1)]
    # well above round-off at the finest step, so the estimate is meaningful
    assert errs[-1] > 1e-11, errs
    assert all(3.7 <= p <= 4.3 for p in orders), (errs, orders)


def test_substeps_and_sample_time_are_the_same_integrator():
    """With the input held constant, n_sub substeps per sample equal a sample time n_sub times smaller."""
    a = run(H, 4)
    b = run(H / 4, 1)
    assert scaled_error(a, b) < 1e-12
