"""Each metric on a synthetic signal whose value is known in closed form, and run_metrics on fake Results."""

import math

import numpy as np
import pytest
import xarray as xr

import flexjoint as fj
from flexjoint.analysis import metrics as M
from flexjoint.sim.runner import Result

H = 1e-4  # 10 kHz, the default record rate
T = np.arange(0.0, 0.5, H)


def first_order(A=10.0, tc=0.01, t=T):
    return A * (1.0 - np.exp(-t / tc))


def second_order(zeta, wn, A=1.0, t=T):
    wd = wn * math.sqrt(1 - zeta**2)
    return A * (1 - np.exp(-zeta * wn * t) * (np.cos(wd * t) + zeta / math.sqrt(1 - zeta**2) * np.sin(wd * t)))


# ------------------------------------------------------------------------------------------- step metrics
def test_first_order_step_rise_settling_overshoot():
    tc = 0.01
    y = first_order(10.0, tc)
    # 10-90 %: t = tc ln(1/0.9) .. tc ln(1/0.1)  ->  tc ln 9; 2 % band: tc ln 50
    assert M.rise_time(T, y, 0.0, 10.0) == pytest.approx(tc * math.log(9), abs=2e-6)
    assert M.settling_time(T, y, 0.0, 10.0) == pytest.approx(tc * math.log(50), abs=2e-6)
    assert M.overshoot(T, y, 0.0, 10.0) == 0.0
    # slope falls monotonically from the start: roughness = 1 - exp(-t90/tc) = 0.9
    assert M.rise_roughness(T, y, 0.0, 10.0) == pytest.approx(0.9, abs=0.01)


def test_step_metrics_with_delayed_step_and_negative_direction():
    tc, t0 = 0.005, 0.1
    y = np.where(T >= t0, -4.0 * (1 - np.exp(-(T - t0) / tc)), 0.0)
    assert M.rise_time(T, y, 0.0, -4.0, t_step=t0) == pytest.approx(tc * math.log(9), abs=2e-6)
    assert M.settling_time(T, y, 0.0, -4.0, t_step=t0) == pytest.approx(tc * math.log(50), abs=2e-6)
    assert M.overshoot(T, y, 0.0, -4.0, t_step=t0) == 0.0


@pytest.mark.parametrize("zeta", [0.3, 0.5, 0.707])
def test_second_order_overshoot(zeta):
    y = second_order(zeta, wn=200.0)
    expected = 100 * math.exp(-math.pi * zeta / math.sqrt(1 - zeta**2))
    assert M.overshoot(T, y, 0.0, 1.0) == pytest.approx(expected, abs=0.02)


def test_second_order_settling_time_against_envelope_bound():
    # the last exit from the 2 % band happens where the response crosses the band edge; it lies below the envelope
    # bound ln(50 / sqrt(1 - zeta^2)) / (zeta wn) and above the time the envelope itself enters a 2 % band scaled by
    # the largest peak after that time. Check against a brute-force scan at 100x the resolution instead.
    zeta, wn = 0.4, 150.0
    y = second_order(zeta, wn)
    tf = np.arange(0.0, 0.5, H / 100)
    yf = second_order(zeta, wn, t=tf)
    out = np.flatnonzero(np.abs(yf - 1.0) > 0.02)
    brute = tf[out[-1]]
    assert M.settling_time(T, y, 0.0, 1.0) == pytest.approx(brute, abs=2 * H / 100 + 1e-6)
    assert M.settling_time(T, y, 0.0, 1.0) < math.log(50 / math.sqrt(1 - zeta**2)) / (zeta * wn)


def test_not_settled_and_never_rising_give_nan():
    ramp = np.linspace(0.0, 0.5, T.size)  # ends at 5 % of a step of 10
    assert math.isnan(M.settling_time(T, ramp, 0.0, 10.0))
    assert math.isnan(M.rise_time(T, ramp, 0.0, 10.0))
    assert math.isnan(M.rise_roughness(T, ramp, 0.0, 10.0))


def test_rise_roughness_smooth_s_curve_and_staircase():
    s_curve = second_order(1.0 - 1e-9, wn=300.0, A=10.0)  # critically damped: slope rises then falls
    r = M.rise_roughness(T, s_curve, 0.0, 10.0)
    assert 1.0 < r <= 2.0
    tc, t1 = 0.003, 0.02
    stairs = 5 * (1 - np.exp(-T / tc)) + np.where(T >= t1, 5 * (1 - np.exp(-(T - t1) / tc)), 0.0)
    # slope: falls from 5/tc to ~0, jumps back up to 5/tc at t1, falls to 5/tc * 0.2 at t90 -> about 2.8
    assert M.rise_roughness(T, stairs, 0.0, 10.0) > 2.5


# ------------------------------------------------------------------------------------------- errors, delay
def test_rms_and_max_error_closed_form():
    ref = 10 * np.sin(2 * np.pi * 4 * T)
    tau = ref - 0.3 * np.sin(2 * np.pi * 40 * T)  # error 0.3 sin(80 pi t): RMS 0.3/sqrt(2) over whole periods
    assert M.rms_error(T, tau, ref) == pytest.approx(0.3 / math.sqrt(2), rel=1e-3)
    assert M.rms_error(T, tau, ref, t_from=0.1) == pytest.approx(0.3 / math.sqrt(2), rel=1e-3)
    assert M.max_error(T, tau, ref, t_from=0.1) == pytest.approx(0.3, rel=1e-4)
    const = np.where(T >= 0.2, ref - 0.5, ref - 2.0)
    assert M.rms_error(T, const, ref, t_from=0.2) == pytest.approx(0.5)
    assert M.max_error(T, const, ref, t_from=0.2) == pytest.approx(0.5)
    assert math.isnan(M.rms_error(T, tau, ref, t_from=1.0))


@pytest.mark.parametrize("D", [1.234e-3, -0.37e-3, 0.0, 4.05e-4])
def test_delay_of_delayed_sine(D):
    ref = 100 * np.sin(2 * np.pi * 4 * T)
    tau = 100 * np.sin(2 * np.pi * 4 * (T - D))
    # sub-sample accuracy: the record interval is 1e-4 s
    assert M.delay(T, tau, ref, t_from=0.1, max_lag=0.125) == pytest.approx(D, abs=1e-6)


def test_delay_ignores_amplitude_and_offset_error():
    ref = 10 * np.sin(2 * np.pi * 4 * T)
    tau = 7 * np.sin(2 * np.pi * 4 * (T - 2e-3)) + 0.4
    assert M.delay(T, tau, ref, t_from=0.1) == pytest.approx(2e-3, abs=1e-6)


# ------------------------------------------------------------------------------------------- run_metrics
def fake_result(scenario, tau, tau_ref, accumulators=True, U0=120.0):
    n = 2
    t = T
    ds = xr.Dataset(
        dict(tau=(("time", "joint"), np.stack([tau, tau], -1)),
             tau_ref=(("time", "joint"), np.stack([tau_ref, tau_ref], -1)),
             i_q=(("time", "joint"), np.stack([np.full_like(t, 3.0), -5.0 * np.ones_like(t)], -1)),
             emf=(("time", "joint"), np.stack([np.linspace(0, 80, t.size), np.linspace(0, -200, t.size)], -1))),
        coords=dict(time=t, joint=np.arange(1, n + 1)))
    if accumulators:
        ds["rms_error_full"] = ("joint", [0.11, 0.22])
        ds["rms_error_steady_full"] = ("joint", [0.01, 0.02])
        ds["max_error_steady_full"] = ("joint", [0.03, 0.04])
        ds["peak_abs_iq"] = ("joint", [7.0, 9.0])
        ds["peak_abs_emf"] = ("joint", [80.0, 200.0])
        ds["emf_over_fraction"] = ("joint", [0.0, 0.2])
        ds["sliding_lost_fraction"] = ("joint", [0.1, 0.3])
        ds["switching_rate"] = ("joint", [1e5, 2e5])
    return Result(ds, scenario)


def test_run_metrics_step_uses_accumulators_and_step_metrics():
    sc = fj.paper_scenario("a", "dsmc", stiffness=1000, duration=0.5)
    tc = 0.01
    res = fake_result(sc, first_order(10.0, tc), np.full(T.size, 10.0))
    df = M.run_metrics(res)
    assert list(df.columns) == M.COLUMNS and len(df) == 2
    r = df.iloc[1]
    assert (r["controller"], r["stiffness"], r["joint"], r["status"]) == ("dsmc", 1000.0, 2, "ok")
    assert r["rms_error"] == 0.22 and r["rms_error_steady"] == 0.02 and r["max_error_steady"] == 0.04
    assert r["rise_time"] == pytest.approx(tc * math.log(9), abs=2e-6)
    assert r["settling_time"] == pytest.approx(tc * math.log(50), abs=2e-6)
    assert r["overshoot"] == 0.0 and math.isnan(r["delay"])
    assert r["peak_iq"] == 9.0 and r["peak_abs_emf"] == 200.0
    assert r["emf_ratio"] == pytest.approx(200.0 / 160.0)
    assert r["emf_over_fraction"] == 0.2 and r["sliding_lost_fraction"] == 0.3 and r["switching_rate"] == 2e5


def test_run_metrics_sine_without_accumulators_falls_back_to_record():
    sc = fj.paper_scenario("c", "sme", stiffness=10000, supply_voltage=600.0, duration=0.5)
    ref = 100 * np.sin(2 * np.pi * 4 * T)
    D = 2.5e-3
    tau = 100 * np.sin(2 * np.pi * 4 * (T - D))
    df = M.run_metrics(fake_result(sc, tau, ref, accumulators=False))
    r = df.iloc[0]
    assert r["supply_voltage"] == 600.0 and r["controller"] == "sme"
    assert r["delay"] == pytest.approx(D, abs=1e-6)
    assert all(math.isnan(r[c]) for c in ("rise_time", "overshoot", "settling_time", "rise_roughness"))
    assert r["rms_error_steady"] == pytest.approx(M.rms_error(T, tau, ref, 0.1))
    assert r["max_error_steady"] == pytest.approx(np.max(np.abs(ref - tau)[T >= 0.1]))
    # emf from the record: joint 2 ramps to -200 V (well, the last sample: -200 * (n-1)/(n-1))
    r2 = df.iloc[1]
    assert r2["peak_abs_emf"] == pytest.approx(200.0)
    assert r2["emf_ratio"] == pytest.approx(200.0 / 800.0)
    assert r2["peak_iq"] == 5.0
    assert math.isnan(r2["switching_rate"])


def test_the_metrics_know_no_study_case():
    """The paper's case labels are the study's (studies/): a run's metrics carry the general labels only, the same
    for a paper preset and for a scenario that is not one."""
    assert "case" not in M.COLUMNS
    sc = fj.paper_scenario("b", "pd", duration=0.5)
    df = M.run_metrics(fake_result(sc, np.zeros(T.size), np.zeros(T.size)))
    assert list(df.columns) == M.COLUMNS and list(df["reference"]) == ["sine", "sine"]


def test_failed_metrics_rows():
    sc = fj.paper_scenario("c", "pd")
    df = M.failed_metrics(sc, RuntimeError("boom"))
    assert len(df) == 2 and set(df["status"]) == {"failed"}
    assert df["message"].iloc[0] == "RuntimeError: boom"
    assert df["rms_error"].isna().all() and list(df.columns) == M.COLUMNS


def test_run_metrics_on_a_real_run_matches_the_record():
    # the full-rate accumulators and the 10 kHz record must tell the same story on a real (short) run
    sc = fj.paper_scenario("a", "dsmc", duration=0.06, t_steady=0.05)
    res = fj.simulate(sc)
    df = res.metrics()
    ds = res.dataset
    for j in (1, 2):
        r = df[df["joint"] == j].iloc[0]
        rec = M.rms_error(ds.time.values, ds.tau.sel(joint=j).values, ds.tau_ref.sel(joint=j).values)
        assert r["rms_error"] == pytest.approx(rec, rel=0.05)
        assert 0.005 < r["rise_time"] < 0.05 and r["overshoot"] < 20
        assert r["peak_iq"] >= np.max(np.abs(ds.i_q.sel(joint=j).values))


def test_docs_repeat_every_metric_definition():
    import inspect
    from pathlib import Path

    doc = (Path(__file__).resolve().parents[1] / "docs" / "metrics.md").read_text()
    for f in (M.rms_error, M.max_error, M.rise_time, M.overshoot, M.settling_time, M.rise_roughness, M.delay,
              M.peak_iq, M.peak_abs_emf, M.emf_ratio, M.emf_over_fraction, M.sliding_lost_fraction,
              M.switching_rate, M.inverter_loss):
        assert inspect.getdoc(f) in doc, f"docs/metrics.md is out of date for {f.__name__}"
