"""flexjoint.Simulator (sim/stepper.py) and the C stepping API fj_step: a run stepped in pieces is the run.

Chunked stepping must give the state of one simulate() call bit for bit (the sample loop keeps nothing between
calls that fj_data does not hold), and a reference set between steps must act like the equivalent sampled
reference."""

from __future__ import annotations

import numpy as np
import pytest

import flexjoint as fj


@pytest.fixture(scope="module")
def whole():
    sc = fj.paper_scenario("b", "sme", duration=0.5)  # 500 000 samples, sine reference, SME's internal state
    return sc, fj.simulate(sc)


@pytest.mark.parametrize("chunk", [1, 7, 1000])
def test_chunked_stepping_is_bit_identical_to_one_run(whole, chunk):
    sc, res = whole
    sim = fj.Simulator(sc)
    n = sc.settings.n_samples
    if chunk == 1:  # 500 000 calls: through the core object directly, the Python wrapper's checks are the same
        for _ in range(n):
            sim._b.advance(1)
    else:
        done = 0
        while done < n:
            k = min(chunk, n - done)
            sim.step(k)
            done += k
    assert sim.samples == n and sim.time == pytest.approx(sc.settings.duration, rel=1e-12)
    got = sim.result().dataset
    ds = res.dataset
    for name in ("q", "q_dot", "theta", "theta_dot", "i_d", "i_q"):
        np.testing.assert_array_equal(got[f"final_{name}"].values, ds[f"final_{name}"].values)
        np.testing.assert_array_equal(sim.state[name], ds[f"final_{name}"].values)
    for v in ("tau", "i_q", "u_q", "sigma_q", "peak_abs_iq", "rms_error_full", "n_transitions", "energy_in"):
        np.testing.assert_array_equal(got[v].values, ds[v].values, err_msg=v)
    assert got.sizes["time"] == ds.sizes["time"]


def test_reference_set_between_steps_equals_the_sampled_reference():
    """Setting tau_d (with its derivatives) at every sample from a callable gives the run of a `samples`
    reference holding the same values at the same sample instants."""
    dt = 1e-6
    n = 20_000
    t = np.arange(n + 1) * dt
    f = 10.0 * np.sin(2 * np.pi * 40.0 * t)
    d1 = 10.0 * 2 * np.pi * 40.0 * np.cos(2 * np.pi * 40.0 * t)
    d2 = -(2 * np.pi * 40.0) ** 2 * f
    d3 = -(2 * np.pi * 40.0) ** 2 * d1
    base = fj.paper_scenario("a", "dsmc", duration=n * dt)
    ref = fj.Samples(t0=0.0, dt=dt, values=f.tolist(), d1=d1.tolist(), d2=d2.tolist(), d3=d3.tolist())
    sampled = fj.simulate(base.with_updates(references=[ref, ref])).dataset
    sim = fj.Simulator(base)
    for k in range(n):
        for j in (1, 2):
            sim.set_reference(j, f[k], d1[k], d2[k], d3[k])
        sim.step(1)
    got = sim.result().dataset
    assert float(np.max(np.abs(got.tau_ref.values - sampled.tau_ref.values))) <= 1e-12 * 10.0
    np.testing.assert_allclose(got.final_q.values, sampled.final_q.values, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(got.tau.values, sampled.tau.values, rtol=0, atol=1e-6)


def test_reset_starts_over_and_stepping_past_the_duration_records_on():
    sc = fj.paper_scenario("a", "pd", duration=0.002)
    sim = fj.Simulator(sc)
    sim.step(1500)
    sim.set_reference(2, -3.0)
    sim.step(1500)  # beyond the scenario's 2000 samples: the record buffer grows
    r = sim.result().dataset
    assert r.sizes["time"] == 30 and float(r.tau_ref.sel(joint=2).values[-1]) == -3.0
    sim.reset()
    assert sim.samples == 0 and sim.time == 0.0
    sim.step(2000)
    np.testing.assert_array_equal(sim.result().dataset.tau.values, fj.simulate(sc).dataset.tau.values)


@pytest.mark.parametrize("bad", [-1, 1.5, True, "3"])
def test_bad_step_counts_are_refused(bad):
    sim = fj.Simulator(fj.paper_scenario("a", "pd", duration=1e-4))
    with pytest.raises(fj.ConfigError, match="integer >= 0"):
        sim.step(bad)


@pytest.mark.parametrize("joint, value", [(0, 1.0), (3, 1.0), (1, float("nan")), (2, float("inf"))])
def test_bad_references_are_refused(joint, value):
    sim = fj.Simulator(fj.paper_scenario("a", "pd", duration=1e-4))
    with pytest.raises(fj.ConfigError, match="joint|finite"):
        sim.set_reference(joint, value)


def test_divergence_reports_time_and_state():
    sc = fj.paper_scenario("a", "dsmc", duration=1e-3)
    sim = fj.Simulator(sc)
    sim.step(10)
    sim._b.d.x[5] = float("nan")
    with pytest.raises(fj.SimulationDiverged) as e:
        sim.step(10)
    assert e.value.t == pytest.approx(10e-6)  # the state was already non-finite at t_10
    assert np.isnan(e.value.state["theta"][1])  # x[5] of two joints is theta_2


def test_a_result_taken_is_a_snapshot():
    """Simulator.result() copies the records: resetting and stepping on with another reference rewrites the record
    buffer from row 0, and a result taken before must not change with it."""
    sc = fj.paper_scenario("a", "dsmc", duration=0.002, t_steady=0.001)
    sim = fj.Simulator(sc)
    sim.step(1000)
    first = sim.result()
    tau = first.dataset.tau.values.copy()
    sim.reset()
    sim.set_reference(1, -10.0)
    sim.set_reference(2, -10.0)
    sim.step(1000)
    assert not np.array_equal(sim.result().dataset.tau.values, tau)  # the new run differs ...
    np.testing.assert_array_equal(first.dataset.tau.values, tau)     # ... and the old result kept its records
