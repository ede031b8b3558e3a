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


# ------------------------------------------------------------------------------------------------ round 3 (audit)
def test_two_threads_stepping_one_simulator_lose_no_sample():
    """Calls from two threads take turns: every sample stepped is counted and recorded once (before: samples lost
    and record rows duplicated by the unserialised record accounting)."""
    import threading

    sc = fj.paper_scenario("a", "sme", duration=0.01)
    sim = fj.Simulator(sc)
    per_thread, calls = 997, 150
    errors = []

    def work():
        try:
            for _ in range(calls):
                sim.step(per_thread)
        except Exception as e:  # noqa: BLE001
            errors.append(e)

    threads = [threading.Thread(target=work) for _ in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    n = 2 * calls * per_thread
    assert not errors and sim.samples == n
    ds = sim.result().dataset
    assert ds.sizes["time"] == -(-n // sc.settings.record_every)
    # the records are the run's: equal to one simulate() of the same length
    ref = fj.simulate(sc.with_updates(settings={"duration": n * sc.settings.sample_time})).dataset
    np.testing.assert_array_equal(ds.tau.values, ref.tau.values)


def test_a_result_owns_its_arrays():
    """A Result taken from a Simulator is not changed by a reset and more steps (before: its arrays were views
    into the record buffer the next steps rewrite)."""
    sim = fj.Simulator(fj.paper_scenario("a", "sme", duration=0.002))
    sim.step(1000)
    res = sim.result()
    before = res.dataset.tau.values.copy()
    sim.reset()
    sim.set_reference(1, 50.0)
    sim.step(1000)
    np.testing.assert_array_equal(res.dataset.tau.values, before)
    assert not np.shares_memory(res.dataset.tau.values, sim._b.rec)


@pytest.mark.parametrize("how", ["copy", "deepcopy", "pickle"])
def test_a_simulator_refuses_to_be_copied(how):
    """A shallow copy shared the C state (a step of one moved both); deepcopy and pickle failed with cffi's
    'cannot pickle _cffi_backend.__CDataOwn'. Now each is a TypeError saying what to do instead."""
    import copy
    import pickle

    sim = fj.Simulator(fj.paper_scenario("a", "pd", duration=1e-4))
    f = {"copy": copy.copy, "deepcopy": copy.deepcopy, "pickle": pickle.dumps}[how]
    with pytest.raises(TypeError, match=r"cannot be copied or pickled; build another one with "
                                        r"flexjoint.Simulator\(sim.scenario\)"):
        f(sim)


@pytest.mark.parametrize("field, value", [("tau_d", 1e300), ("tau_d", -2e6), ("tau_d_dot", 1e14),
                                          ("tau_d_ddot", 1e21), ("tau_d_dddot", 1e28)])
def test_set_reference_refuses_what_a_scenario_refuses(field, value):
    """tau_d = 1e300 was accepted and made the error metrics inf; the bounds are those of the largest sine a
    scenario accepts (1e6 N m at 1e6 Hz)."""
    sim = fj.Simulator(fj.paper_scenario("a", "pd", duration=1e-4))
    kw = dict(dict(tau_d=0.0, tau_d_dot=0.0, tau_d_ddot=0.0, tau_d_dddot=0.0), **{field: value})
    with pytest.raises(fj.ConfigError, match=rf"{field} = .*out of range; allowed: within \+/- "):
        sim.set_reference(1, **kw)
    sim.set_reference(1, 1e6, 6.28e12)  # the bounds themselves are accepted and give finite metrics
    sim.step(100)
    assert np.all(np.isfinite(sim.result().dataset.rms_error_full.values))


def test_step_refuses_records_beyond_the_cap_before_allocating():
    """step(3e9) allocated 16 GiB of record rows (MemoryError or swap); the run's 4 GiB cap of simulate() holds."""
    import tracemalloc

    sim = fj.Simulator(fj.paper_scenario("a", "pd", duration=1e-4))
    tracemalloc.start()
    try:
        with pytest.raises(fj.ConfigError, match=r"n = 3000000000 samples would bring the records .* GiB.*allowed "
                                                 r"at most 4 GiB.*record=False"):
            sim.step(3_000_000_000)
        assert tracemalloc.get_traced_memory()[1] < 2**26  # nothing large was allocated
    finally:
        tracemalloc.stop()
    assert sim.samples == 0
    fj.Simulator(fj.paper_scenario("a", "pd", duration=1e-4), record=False)  # unrecorded stepping has no cap


def test_a_long_step_can_be_interrupted():
    """One step(n) was one C call: Ctrl-C took effect only after all n samples. Now it stops at the next chunk
    and keeps the samples done."""
    import signal
    import time

    from flexjoint.core.build import CHUNK

    sim = fj.Simulator(fj.paper_scenario("a", "pd", duration=1e-4), record=False)

    def interrupt(signum, frame):
        raise KeyboardInterrupt

    old = signal.signal(signal.SIGALRM, interrupt)
    signal.setitimer(signal.ITIMER_REAL, 0.3)
    t0 = time.perf_counter()
    try:
        with pytest.raises(KeyboardInterrupt):
            sim.step(50_000_000)  # about 20 s at 2.5e6 samples/s
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)
    assert 0 < sim.samples < 50_000_000 and sim.samples % CHUNK == 0  # stopped between chunks
    assert time.perf_counter() - t0 < 10


def test_result_warns_when_the_steady_window_was_not_reached():
    """The README's Simulator example (0.02 s of a scenario with t_steady = 0.1 s) gave NaN steady metrics
    silently; simulate() warns, and so does Simulator.result() now."""
    sim = fj.Simulator(fj.paper_scenario("a", "sme", duration=0.02))
    sim.step(20_000)
    with pytest.warns(UserWarning, match=r"t_steady = 0.1 s is not before the end of the run \(time stepped = "
                                         r"0.02 s\).*empty \(NaN\)"):
        ds = sim.result().dataset
    assert np.all(np.isnan(ds.rms_error_steady_full.values))
    sim.step(90_000)  # past t_steady: no warning, finite steady metrics
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        ds = sim.result().dataset
    assert np.all(np.isfinite(ds.rms_error_steady_full.values))


def test_a_result_of_no_samples_is_refused():
    """result() right after the construction or a reset was a ZeroDivisionError (found by the round-3 audit)."""
    sim = fj.Simulator(fj.paper_scenario("a", "pd", duration=1e-4))
    with pytest.raises(fj.FlexjointError, match=r"no sample has been stepped .*call step\(n\) first"):
        sim.result()
    sim.step(10)
    sim.reset()
    with pytest.raises(fj.FlexjointError, match=r"no sample has been stepped"):
        sim.result()
