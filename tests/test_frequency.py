"""Frequency response estimation (flexjoint.analysis.frequency, .linear; docs/bandwidth.md).

Oracles: the analytic 1/(R + sL) of a locked rotor's q axis; the linear model of the PD with an ideal current loop
(python-control, built from the core's Jacobian) for the small-signal PD; finite differences of the fade-in; the
crest factor of random phases."""

import math

import numpy as np
import pytest

import flexjoint as fj
from flexjoint.analysis.frequency import (_excitation, bandwidth_metrics, fade_in, frequency_response,
                                          multisine_phases)
from flexjoint.analysis.linear import NoLinearModel, linear_model, linear_prediction
from flexjoint.sim.operating import plant_derivative, static_equilibrium

R, L = 0.68, 44.5e-3


def locked_rotor():
    """open_dq drives; the rotor is held by a motor inertia of 1e12 kg m^2: under the test's currents (< 40 A,
    57.6 N m/A) theta_dot stays below 1e-8 rad/s over the run, so the back-EMF (38.4 V s/rad) and the dq coupling
    L omega_e i_d are < 1e-6 V: the q axis is the RL circuit L di_q/dt = u_q - R i_q."""
    return fj.Scenario.build(dict(plant=dict(joints=[dict(J=1e12), dict(J=1e12)]),
                                  controllers=[dict(type="open_dq"), dict(type="open_dq")],
                                  references=[dict(type="step", amplitude=0.0)] * 2, settings=dict(duration=0.1)))


def test_locked_rotor_matches_rl_circuit():
    fr = frequency_response(locked_rotor(), joint=1, amplitude=20.0, frequencies=np.geomspace(10, 1000, 15),
                            excite="u_q", periods=3, settle=0.8)
    ds = fr.dataset.sel(pair="i_q/u_q", amplitude=20.0, joint=1)
    f = ds.frequency.values
    assert f[0] == pytest.approx(10.0) and f[-1] == pytest.approx(1000.0)  # two decades
    h = ds.response.values
    ha = 1.0 / (R + 2j * np.pi * f * L)
    coh = ds.coherence.values
    assert np.all(coh > 0.99)
    assert np.max(np.abs(np.abs(h) / np.abs(ha) - 1)) < 0.005
    assert np.max(np.abs(np.degrees(np.angle(h / ha)))) < 0.5
    # the rotor did stay locked: the linear model of the same scenario (core Jacobian) is the RL circuit too
    hp = linear_prediction(locked_rotor(), f, joint=1, output="i_q", input="u_q")
    assert np.max(np.abs(hp / ha - 1)) < 1e-6


def test_pd_small_amplitude_matches_linear_model():
    sc = fj.paper_scenario("a", "pd")
    fr = frequency_response(sc, amplitude=0.5, frequencies=np.geomspace(2, 100, 10), periods=3)
    pred = fr.prediction()
    m = fr.metrics()
    for j in (1, 2):
        h = fr.dataset.response.sel(pair="tau/tau_ref", amplitude=0.5, joint=j).values
        hp = pred.sel(joint=j).values
        bw = m[m.joint == j].bandwidth.iloc[0]
        below = fr.dataset.frequency.values <= (bw if math.isfinite(bw) else np.inf)
        assert below.sum() >= 5
        assert np.max(np.abs(np.abs(h[below]) / np.abs(hp[below]) - 1)) < 0.10
    # the prediction is not trivially 1: the DC gain is k_p / (k_p + 1/(gamma k_t)) < 1 by 0.4 %
    assert abs(pred.values[0, 0]) < 0.999


def test_pd_about_a_bias_at_low_stiffness_matches_linear_model():
    """k = 1 000, operating point tau = (10, 3) N m (the arm held off its hanging pose by the static equilibrium):
    the measured small-signal response has the model's resonance rise (+2..3 % near 40 Hz) to within 1 %."""
    sc = fj.paper_scenario("a", "pd", stiffness=1000)
    fr = frequency_response(sc, amplitude=0.5, bias=[10.0, 3.0], frequencies=np.geomspace(2, 60, 8), periods=3)
    pred = fr.prediction()
    for j in (1, 2):
        h = fr.dataset.response.sel(pair="tau/tau_ref", amplitude=0.5, joint=j).values
        hp = pred.sel(joint=j).values
        assert np.max(np.abs(hp)) > 1.015  # the model is not flat here: the comparison can fail
        assert np.max(np.abs(np.abs(h) / np.abs(hp) - 1)) < 0.01
        assert np.max(np.abs(np.angle(h / hp, deg=True))) < 1.0


def test_stepped_sine_bandwidth_of_pd_is_limited_by_the_current_loop():
    """At 10 N m the measured PD loop stops following well below the ideal-current-loop prediction (~3 kHz)."""
    sc = fj.paper_scenario("a", "pd")
    fr = frequency_response(sc, joint=1, amplitude=10.0, frequencies=[20.0, 60.0, 150.0, 300.0], method="stepped",
                            periods=3)
    m = fr.metrics()
    bw = m.bandwidth.iloc[0]
    assert 20.0 <= bw < 300.0
    fine = np.geomspace(10, 1e4, 200)
    h = np.abs(linear_prediction(sc, fine, joint=1))
    assert fine[np.argmax(h < 1 / math.sqrt(2))] > 1000.0


def test_bad_input_is_refused():
    sc = fj.paper_scenario("a", "dsmc")
    with pytest.raises(fj.ConfigError, match="Nyquist"):
        frequency_response(sc, amplitude=1.0, frequencies=[10.0, 6000.0], record_rate=10000.0)
    with pytest.raises(fj.ConfigError, match="Nyquist"):
        frequency_response(sc, amplitude=1.0, frequencies=[10.0, 6e5])  # above 1/(2 T_s)
    with pytest.raises(fj.ConfigError, match="at least 2 whole periods"):
        frequency_response(sc, amplitude=1.0, frequencies=[10.0], periods=1)
    with pytest.raises(fj.ConfigError, match="beyond the drive's limit"):
        frequency_response(fj.paper_scenario("a", "pd"), amplitude=5000.0, frequencies=[10.0])
    with pytest.raises(fj.ConfigError, match="beyond the drive's limit"):
        frequency_response(locked_rotor(), amplitude=150.0, frequencies=[10.0], excite="u_q")
    with pytest.raises(fj.ConfigError, match="amplitude"):
        frequency_response(sc, amplitude=-1.0, frequencies=[10.0])
    with pytest.raises(fj.ConfigError, match="no static equilibrium"):
        frequency_response(sc, amplitude=1.0, bias=[0.0, 30.0], frequencies=[10.0])
    with pytest.raises(NoLinearModel, match="dsmc"):
        linear_model(sc)


@pytest.mark.parametrize("drive", [dict(type="open_pwm", u_q=5.0), dict(type="open_dq", u_q=5.0),
                                   dict(type="open_switch"), dict(type="short")])
def test_a_torque_reference_excitation_of_a_drive_that_ignores_it_is_refused(drive):
    """The drive table says which drives track tau_d (not a list kept here): a drive that ignores the torque
    reference has no response to tau_ref to measure, and the refusal names the drive."""
    sc = fj.paper_scenario("a", "dsmc").with_updates(controllers=[drive, drive])
    with pytest.raises(fj.ConfigError, match=rf"controllers\[0\]\.type = '{drive['type']}'.*does not track tau_d"):
        frequency_response(sc, amplitude=1.0, frequencies=[10.0], excite="tau_ref")


def test_fade_in_derivatives():
    T = 0.03
    t = np.linspace(-0.01, 0.04, 5001)
    w = fade_in(t, T)
    dt = t[1] - t[0]
    for k in range(3):
        fd = np.gradient(w[k], dt)
        assert np.max(np.abs(fd - w[k + 1])[5:-5]) < 2e-3 * np.max(np.abs(w[k + 1]))
    assert w[0][0] == 0 and w[0][-1] == 1
    v, d1, d2, d3 = _excitation(t, [50.0, 120.0], [1.0, 0.5], [0.3, 1.0], 2.0, T)
    for a, b in ((v, d1), (d1, d2), (d2, d3)):
        assert np.max(np.abs(np.gradient(a, dt) - b)[5:-5]) < 5e-3 * np.max(np.abs(b))


def test_multisine_crest_factor_is_minimized():
    lines = np.arange(1, 41)
    rng = np.random.default_rng(1)
    N = 4096
    n = np.arange(N)

    def crest(phi):
        x = np.sum(np.sin(2 * np.pi * np.outer(n, lines) / N + phi), axis=1)
        return np.max(np.abs(x)) / np.sqrt(np.mean(x ** 2))

    random_cf = np.median([crest(rng.uniform(0, 2 * np.pi, len(lines))) for _ in range(20)])
    cf = crest(multisine_phases(lines, seed=0))
    assert cf < 1.7 < random_cf  # a sine has sqrt 2 = 1.41; random phases ~ 2.5-3.5


def test_static_equilibrium_balances_gravity():
    sc = fj.paper_scenario("a", "pd")
    eq = static_equilibrium(sc, [10.0, 3.0])
    n = 2
    x = np.concatenate([eq[k] for k in ("q", "q_dot", "theta", "theta_dot", "i_d", "i_q")])
    # the mechanics are at rest (the currents would decay without voltage: only the first 4 n rates are checked)
    dx = plant_derivative(sc.plant, x, [0, 0], [0, 0])
    assert np.max(np.abs(dx[: 4 * n])) < 1e-8
    # gravity torque by hand (docs/model.md §2): g2 = L2 M2 g cos(q1 + q2), g1 = L1 (M1 + M2) g cos q1 + g2
    q1, q2 = eq["q"]
    assert 0.5 * 2 * 9.81 * math.cos(q1 + q2) == pytest.approx(3.0, abs=1e-9)
    assert 0.5 * 6 * 9.81 * math.cos(q1) + 3.0 == pytest.approx(10.0, abs=1e-9)
    assert 10000 * (eq["theta"][0] - eq["q"][0]) == pytest.approx(10.0, rel=1e-9)
    assert n == 2


def test_metrics_on_a_known_first_order_lag():
    """bandwidth_metrics on a synthetic dataset H = 1/(1 + s/w_c) e^(-s T): bandwidth f_c, delay 1/w_c + T."""
    import xarray as xr

    f = np.geomspace(1, 1000, 61)
    fc, T = 50.0, 1e-3
    s = 2j * np.pi * f
    h = 1 / (1 + s / (2 * np.pi * fc)) * np.exp(-s * T)
    dims = ("pair", "amplitude", "frequency", "joint")
    H = h.reshape(1, 1, -1, 1)
    ds = xr.Dataset(dict(response=(dims, H), coherence=(dims, np.ones(H.shape)), distortion=(dims, np.zeros(H.shape))),
                    coords=dict(pair=["tau/tau_ref"], amplitude=[1.0], frequency=f, joint=[1]))
    m = bandwidth_metrics(ds).iloc[0]
    assert m.bandwidth == pytest.approx(fc, rel=0.01)
    assert m.phase_at_bandwidth == pytest.approx(-45 - 360 * fc * T, abs=1.0)
    # the phase-slope fit up to f_c sees the lag's phase bend: between T and T + 1/w_c
    assert T < m.delay < T + 1 / (2 * np.pi * fc)
    assert m.delay_at_fmin == pytest.approx(1 / (2 * np.pi * fc) + T, rel=0.01)
    # a pure delay (with a far lag): bandwidth above the grid, the slope is the delay
    ds2 = ds.copy()
    ds2["response"] = (dims, (np.exp(-s * T) / (1 + s / (2 * np.pi * 1e5))).reshape(H.shape))
    m2 = bandwidth_metrics(ds2).iloc[0]
    assert math.isnan(m2.bandwidth) and m2.bandwidth_note.startswith("above")
    assert m2.delay == pytest.approx(T + 1 / (2 * np.pi * 1e5), rel=1e-3)


def test_public_entry_point():
    import flexjoint.analysis as fa

    assert fa.frequency_response is frequency_response
    assert callable(fa.linear_model) and callable(fa.bandwidth_metrics)


def test_plot_and_netcdf_roundtrip(tmp_path):
    sc = fj.paper_scenario("a", "pd")
    fr = frequency_response(sc, joint=2, amplitude=[0.5, 1.0], frequencies=[5.0, 20.0, 50.0], periods=2)
    fig = fr.plot()
    assert len(fig.axes) == 3
    p = fr.to_netcdf(tmp_path / "fr.nc")
    back = type(fr).from_netcdf(p)
    np.testing.assert_array_equal(back.dataset.response.values, fr.dataset.response.values)
    assert back.scenario == fr.scenario


# ------------------------------------------------------------------------------------------------ round 3 (audit)
@pytest.mark.parametrize("kw, words", [
    (dict(frequencies=[1e-6, 1.0]), r"frequencies = \[1e-06, 1\]: the multisine's highest frequency is 1000000 "
                                    r"times its lowest .*allowed at most 10000 times"),
    (dict(frequencies=[1e-6], method="stepped"), r"frequencies down to 1e-06 Hz .* 5e\+12 samples .*allowed at "
                                                 r"most 1e\+11 samples per run"),
    (dict(frequencies=[10.0, 20.0], periods=10**9), r"periods = 1000000000,.*allowed at most 1e\+11 samples"),
    (dict(frequencies=[10.0, 20.0], settle=1e9), r"settle = 1e\+09 s: runs of .*allowed at most 1e\+11 samples"),
    (dict(frequencies=[0.01, 100.0], periods=50), r"periods = 50,.*excitation tables of .* points in all .*GiB\); "
                                                  r"allowed at most 8e\+06 points"),
])
def test_work_is_estimated_and_refused_before_anything_is_allocated(kw, words):
    """frequencies=[1e-6, 1] ran for minutes and took 9 GB before a MemoryError; periods or settle of 1e9 were
    MemoryError tracebacks. The size is estimated from the arguments first: a ConfigError naming them, with
    nothing large allocated."""
    import tracemalloc

    sc = fj.paper_scenario("a", "pd", duration=0.01)
    tracemalloc.start()
    try:
        with pytest.raises(fj.ConfigError, match=words):
            frequency_response(sc, joint=1, **kw)
        assert tracemalloc.get_traced_memory()[1] < 2**26
    finally:
        tracemalloc.stop()


def _diverging(sc):
    d = sc.to_dict()
    for j in d["plant"]["joints"]:
        j["motor"]["L"] = 1e-9  # L/R = 1.5 ns: RK4 at T_s = 1 us diverges in a few samples
    return fj.Scenario.build(d)


def test_every_run_failing_is_an_error_not_a_nan_response():
    """All runs diverging gave an all-NaN response, exit 0 and no warning (the reason only in attrs)."""
    sc = _diverging(fj.paper_scenario("a", "dsmc", duration=0.01))
    with pytest.raises(fj.FlexjointError, match=r"every one of the 2 runs failed, nothing was measured \(first: "
                                                r".*SimulationDiverged"):
        frequency_response(sc, frequencies=[10.0, 20.0])


def test_some_runs_failing_is_a_warning(monkeypatch):
    import flexjoint.analysis.frequency as F

    real = F.simulate_many

    def second_fails(scs, **kw):
        out = real(scs, **kw)
        out[1] = fj.SimulationDiverged(1e-3, {}, {})
        return out

    monkeypatch.setattr(F, "simulate_many", second_fails)
    sc = fj.paper_scenario("a", "pd", duration=0.01)
    with pytest.warns(UserWarning, match=r"1 of 2 runs failed; their points are NaN"):
        fr = frequency_response(sc, frequencies=[10.0, 20.0])
    m = fr.dataset.magnitude_db.sel(pair="tau/tau_ref")
    assert np.all(np.isfinite(m.sel(joint=1).values)) and np.all(np.isnan(m.sel(joint=2).values))


def test_an_amplitude_lost_in_rounding_is_an_error_not_a_nan_response():
    """amplitude = 1e-300 ran and returned an all-NaN response without a word (found by the round-3 audit)."""
    sc = fj.paper_scenario("a", "pd", duration=0.01)
    with pytest.raises(fj.FlexjointError, match=r"2 of the 2 points .* have no estimate \(NaN\).*nothing was "
                                                r"measured; raise the amplitude"):
        frequency_response(sc, joint=1, frequencies=[10.0, 20.0], amplitude=1e-300)


@pytest.mark.parametrize("seed", [-1, 1.5, True, 2**64])
def test_bad_seeds_are_refused(seed):
    """seed = -1 was numpy's 'ValueError: expected non-negative integer' traceback."""
    with pytest.raises(fj.ConfigError, match=r"seed = .*allowed: an integer from 0 to 2\^63 - 1"):
        frequency_response(fj.paper_scenario("a", "pd", duration=0.01), joint=1, frequencies=[10.0], seed=seed)
