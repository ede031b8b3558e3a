"""Numerical contract of the three joint-torque controllers (docs/controllers.md §2-5).

* PD erratum: the spec's sign tracks a 10 N m step, the sign printed in the paper (eq. 8) runs away.
* Step tracking: a 10 N m step is tracked within 2 % (max |tau - 10| <= 0.2 N m over t >= 0.1 s) by PD, DSMC and
  SME on both joints of the paper's robot at k = 10 000 and 1 000 N m/rad, with the paper's gains.
* Determinism: the same scenario gives bit-identical results twice (also when run in parallel threads).
* Init validation: every *_init rejects non-positive / NaN / Inf parameters with FJ_EARG and accepts the paper's.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import flexjoint as fj
from flexjoint.core._core import DEFINES, ffi, lib
from flexjoint.core.build import _Built, drive_params

FJ_OK, FJ_EARG = 0, 1


# ----------------------------------------------------------------------------------------------------- PD erratum
class _PDHarness:
    """The real engine and plant, with the real C PD (fjc_pd_step) called from Python once per sample.

    Why a harness: the C PD implements only the spec's law v = k_p e + k_d e_dot (e = tau_d - tau), and its
    validation rejects negative gains, so the paper's printed law i_q* = -(k_p e + k_d e_dot) (eq. 8, with the
    paper's continuous saturation) cannot be configured. But i_max tanh(.) is odd, so the paper's law is exactly the
    spec's law applied to the negated error: feeding fjc_pd_step a measurement with tau, tau_dot and the reference
    tau_d, tau_d_dot negated (e -> -e, e_dot -> -e_dot), while i_d, i_q and theta_e are untouched, makes the same C
    code compute the paper's i_q* and run its sliding-mode current loop on it. No control law is re-implemented.

    The engine runs each joint in open_switch mode with a one-row table that this harness rewrites every sample
    with the switch states fjc_pd_step chose, then advances one sample with fj_run. With ``sign = +1`` this is the
    engine's own PD closed loop, and a test checks it reproduces fj_run with the PD slot bit for bit.
    """

    def __init__(self, k: float = 10000.0):
        data = fj.paper_scenario("a", "pd", k, duration=0.05).model_dump()
        data["controllers"] = [dict(type="open_switch", table=[[0.0, 1.0, 1.0, 1.0]]) for _ in range(2)]
        self.b = _Built(fj.Scenario.build(data), record=False)
        self.m, self.d = self.b.m, self.b.d
        pd = fj.config.controllers.PD()
        self.p = ffi.new("fjc_pd_params *", dict(k_p=pd.k_p, k_d=pd.k_d, i_max=pd.i_max, T_s=self.m.T_s))
        self.c = ffi.new("fjc_pd_coeffs *")
        assert lib.fjc_pd_init(self.p, self.c) == FJ_OK
        self.st = [ffi.new("fjc_pd_state *") for _ in range(2)]
        for s in self.st:
            lib.fjc_pd_reset(s)
        self.meas = ffi.new("fjc_meas *")
        self.out = ffi.new("fjc_out *")
        self.dx = ffi.new("double[]", DEFINES["FJ_MAX_STATE"])
        self.u0 = ffi.new("double[]", DEFINES["FJ_MAX_JOINTS"])

    def run(self, n_samples: int, sign: int):
        """Advance n_samples samples; returns tau [N m] at every sample, shape (n_samples, 2)."""
        m, d, meas, out = self.m, self.d, self.meas, self.out
        tau = np.empty((n_samples, 2))
        for kk in range(n_samples):
            t = d.k * m.T_s
            lib.fj_deriv(ffi.addressof(m.plant), d.x, self.u0, self.u0, self.dx)  # mechanical part: independent of the voltages
            for j in range(2):
                lib.fj_measure_ideal(ffi.addressof(m.plant), d.x, self.dx, j, meas)
                lib.fj_ref_eval(ffi.addressof(m.ref[j]), t, ffi.addressof(meas.ref))
                tau[kk, j] = meas.tau
                if sign < 0:
                    meas.tau, meas.tau_dot = -meas.tau, -meas.tau_dot
                    meas.ref.tau_d, meas.ref.tau_d_dot = -meas.ref.tau_d, -meas.ref.tau_d_dot
                lib.fjc_pd_step(self.p, self.c, self.st[j], meas, out)
                tab = drive_params(m.drive[j], "open_switch").table
                tab[1], tab[2], tab[3] = out.s[0], out.s[1], out.s[2]
            assert lib.fj_step(m, d, 1) == FJ_OK
        return tau

    def state(self):
        return np.array([self.d.x[i] for i in range(self.m.nx)])


def test_pd_harness_is_the_engine_pd():
    """With the spec's sign the harness reproduces the engine's PD slot bit for bit (state after 3 ms)."""
    n = 3000
    h = _PDHarness()
    h.run(n, +1)
    b = _Built(fj.paper_scenario("a", "pd", 10000.0, duration=0.05), record=False)
    assert lib.fj_step(b.m, b.d, n) == FJ_OK
    x_engine = np.array([b.d.x[i] for i in range(b.m.nx)])
    assert np.array_equal(h.state(), x_engine)


def test_pd_erratum_paper_sign_runs_away():
    """Paper eq. 8 as printed (i_q* = -k_d e_dot - k_p e) is positive feedback: tau moves away from the 10 N m
    step; the spec's sign (v = k_p e + k_d e_dot) moves tau toward it (full tracking: test_step_tracking)."""
    n = 10000  # 10 ms
    spec = _PDHarness().run(n, +1)
    paper = _PDHarness().run(n, -1)
    e_spec, e_paper = np.abs(10.0 - spec), np.abs(10.0 - paper)
    for j in range(2):
        # spec: the error shrinks over the window and tau stays between 0 and the step
        assert e_spec[-1, j] < 0.75 * e_spec[n // 2, j] and e_spec[n // 2, j] < 0.8 * 10.0
        assert spec[:, j].min() >= -1e-9 and spec[:, j].max() < 10.0
        # paper: tau goes the wrong way and the error grows past 5x the step
        assert paper[-1, j] < -50.0
        assert e_paper[-1, j] > 2.0 * e_paper[n // 2, j] > 10.0


# ----------------------------------------------------------------------------------------------------- tracking
@pytest.fixture(scope="module")
def step_runs():
    """The six step runs of the study (3 controllers x 2 stiffnesses), 0.15 s each, in parallel threads."""
    keys = [(c, k) for k in (10000.0, 1000.0) for c in ("pd", "dsmc", "sme")]
    res = fj.simulate_many([fj.paper_scenario("a", c, k, duration=0.15) for c, k in keys], jobs=2)
    return dict(zip(keys, res))


@pytest.mark.parametrize("k", [10000.0, 1000.0])
@pytest.mark.parametrize("ctrl", ["pd", "dsmc", "sme"])
def test_step_tracking(step_runs, ctrl, k):
    """max |tau - 10| over t >= 0.1 s <= 0.2 N m (2 %) on both joints, from the recorded series and from the
    engine's full-rate accumulator (every sample)."""
    ds = step_runs[(ctrl, k)].dataset
    tau = ds.tau.sel(time=slice(0.1, None))
    assert tau.sizes["time"] >= 400
    err = np.abs(tau - 10.0).max("time").values
    assert np.all(err <= 0.2), f"{ctrl} k={k}: max |tau - 10| over t >= 0.1 s = {err} N m"
    full = ds.max_error_steady_full.values
    assert np.all(full <= 0.2) and np.all(full >= err - 1e-12)


# ----------------------------------------------------------------------------------------------------- determinism
@pytest.mark.parametrize("ctrl", ["pd", "dsmc", "sme"])
def test_determinism(ctrl):
    """Same scenario, same build: bit-identical tau and i_q series and accumulators, serial and threaded."""
    sc = fj.paper_scenario("b", ctrl, 10000.0, duration=0.01, record_rate=1e5)
    r1, r2 = fj.simulate(sc), fj.simulate(sc)
    r3, r4 = fj.simulate_many([sc, sc], jobs=2)
    for r in (r2, r3, r4):
        for v in ("tau", "i_q", "i_q_ref", "aux", "switch", "n_transitions", "rms_error_full", "final_q"):
            assert np.array_equal(r1.dataset[v].values, r.dataset[v].values), v


# ----------------------------------------------------------------------------------------------------- init
PAPER = {
    "pd": dict(k_p=4.0, k_d=0.05, i_max=60.0, T_s=1e-6),
    "dsmc": dict(c0=20000.0, c1=200.0, kappa=3.84e5, T_s=1e-6),
    "sme": dict(c0=20000.0, c1=200.0, M_s=2e6, mu=1e-3, i_max=60.0, k_t=1.44, a_hat=5000.0, b_hat=1e5, T_s=1e-6),
}
#: fields that may be zero (gains of the PD; a_hat of the SME: no feedback linearization)
ZERO_OK = {("pd", "k_p"), ("pd", "k_d"), ("sme", "a_hat")}


def _init(kind, params):
    p = ffi.new(f"fjc_{kind}_params *", params)
    c = ffi.new(f"fjc_{kind}_coeffs *")
    return getattr(lib, f"fjc_{kind}_init")(p, c), c


@pytest.mark.parametrize("kind", ["pd", "dsmc", "sme"])
def test_init_accepts_paper_values(kind):
    st, c = _init(kind, PAPER[kind])
    assert st == FJ_OK
    p = PAPER[kind]
    if kind == "pd":
        assert c.inv_i_max == 1.0 / p["i_max"]
    elif kind == "dsmc":
        assert (c.c0, c.c1, c.kappa) == (p["c0"], p["c1"], p["kappa"])
    else:
        assert c.inv_b_hat == 1.0 / p["b_hat"] and c.inv_k_t == 1.0 / p["k_t"]
        assert c.Ts_over_mu == p["T_s"] / p["mu"]


@pytest.mark.parametrize("kind, field", [(k, f) for k in PAPER for f in PAPER[k]])
@pytest.mark.parametrize("bad", [0.0, -1.0, -1e-300, math.nan, math.inf, -math.inf])
def test_init_rejects_bad_values(kind, field, bad):
    params = dict(PAPER[kind], **{field: bad})
    st, _ = _init(kind, params)
    if bad == 0.0 and (kind, field) in ZERO_OK:
        assert st == FJ_OK
    else:
        assert st == FJ_EARG, f"fj_{kind}_init accepted {field} = {bad}"


def test_engine_names_the_rejected_controller():
    """Through the engine, a bad controller parameter is reported with the controller's field name."""
    b = _Built(fj.paper_scenario("a", "dsmc", duration=1e-5), record=False)
    drive_params(b.m.drive[1], "dsmc").c1 = -1.0
    d = ffi.new("fj_data *")
    assert lib.fj_model_init(b.m, d) == FJ_EARG
    assert "dsmc" in ffi.string(d.err.field).decode()
