"""Drives that protect themselves (docs/task.md §4): an inverter with a rated peak current trips at the first sample
whose true phase current passes it, exactly (checked against the phase currents recorded at every sample), applies
the zero vector from then on in every inverter kind, and a run past its rating is never silent."""

from __future__ import annotations

import numpy as np
import pytest

import flexjoint as fj

I_PEAK = 0.4  # A: the paper's DSMC step of 10 N m reaches about 1 A


def stepped(protection="trip", controller="dsmc", i_peak=I_PEAK, duration=0.01, sample_time=1e-6, **inv):
    sc = fj.paper_scenario("a", controller, duration=duration, sample_time=sample_time, record_rate=1 / sample_time,
                           t_steady=0.0)
    return sc.with_updates(plant=dict(joints=[dict(j.model_dump(), inverter=dict(j.inverter.model_dump(), **inv,
                                                                                  i_peak=i_peak,
                                                                                  protection=protection))
                                              for j in sc.plant.joints]))


def first_over(ds, j):
    i = np.abs(ds.i_phase.isel(joint=j).values).max(axis=1)
    over = np.flatnonzero(i > I_PEAK)
    return int(over[0]) if over.size else None


def test_trip_at_the_first_sample_over_the_rating_then_the_zero_vector():
    sc = stepped()
    with pytest.warns(fj.RatingWarning, match=r"joint 1: phase current .* above its rated peak 0\.4 A .*the "
                                              r"inverter tripped at t = "):
        res = fj.simulate(sc)
    ds = res.dataset
    T_s = sc.settings.sample_time
    for j in range(2):
        k = first_over(ds, j)
        assert k is not None and k > 10
        assert ds.fault.values[j] == 1
        assert ds.fault_time.values[j] == pytest.approx(k * T_s, rel=1e-12, abs=0)
        assert ds.fault_current.values[j] > I_PEAK
        u = np.hypot(ds.u_d.isel(joint=j).values, ds.u_q.isel(joint=j).values)
        assert u[k - 1] > 1.0 and np.all(u[k:] < 1e-9 * sc.plant.joints[j].inverter.U0)
        assert np.all(ds.switch.isel(joint=j).values[k:] == -1)  # all three lower switches on
        assert ds.blocked_samples.values[j] == sc.settings.n_samples - k
    # the tripped joints lose their torque: the error grows instead of settling
    assert abs(float(ds.tau_ref.values[-1, 0] - ds.tau.values[-1, 0])) > 1.0


def test_clamp_blocks_exactly_the_samples_over_the_rating_and_runs_on():
    sc = stepped("clamp", duration=0.02)
    with pytest.warns(fj.RatingWarning, match="clamped to the zero vector in"):
        ds = fj.simulate(sc).dataset
    for j in range(2):
        i = np.abs(ds.i_phase.isel(joint=j).values).max(axis=1)
        n_over = int(np.sum(i > I_PEAK))
        assert n_over > 0 and ds.fault.values[j] == 0
        assert ds.over_rating_samples.values[j] == ds.blocked_samples.values[j] == n_over
        u = np.hypot(ds.u_d.isel(joint=j).values, ds.u_q.isel(joint=j).values)
        assert np.all(u[i > I_PEAK] < 1e-9 * 120) and np.all(u[i <= I_PEAK] > 1.0)
        # the current stays near the rating: about one sample's rise above it
        assert ds.peak_i_phase.values[j] < 1.2 * I_PEAK


def test_a_run_past_its_rating_is_never_silent():
    sc = stepped("off")
    with pytest.warns(fj.RatingWarning, match="its protection is off"):
        ds = fj.simulate(sc).dataset
    assert (ds.over_rating_samples.values > 0).all() and (ds.blocked_samples.values == 0).all()
    assert np.isnan(ds.fault_time.values).all()

def test_the_command_line_says_so(tmp_path):
    import subprocess
    import sys

    sc = stepped("off", duration=0.002)
    d = tmp_path
    sc.save(d / "s.toml")
    p = subprocess.run([sys.executable, "-m", "flexjoint.cli", "run", str(d / "s.toml"), "--out", str(d / "s.nc"),
                        "--no-progress"], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    assert "flexjoint run: warning: joint 1: phase current" in p.stderr and "protection is off" in p.stderr


def test_without_a_rating_nothing_is_checked():
    ds = fj.simulate(fj.paper_scenario("a", "dsmc", duration=0.002, t_steady=0.0)).dataset
    assert np.isnan(ds.rated_peak_current.values).all() and (ds.over_rating_samples.values == 0).all()


def test_a_pwm_drive_trips_to_the_zero_vector_too():
    """FOC on the exact PWM bridge: from the trip sample on, every duty register is 0 (all legs low)."""
    sc = stepped(controller="foc", i_peak=I_PEAK, duration=0.01, sample_time=2.5e-6)
    with pytest.warns(fj.RatingWarning):
        ds = fj.simulate(sc).dataset
    for j in range(2):
        k = first_over(ds, j)
        assert k is not None and ds.fault.values[j] == 1
        assert ds.fault_time.values[j] == pytest.approx(k * 2.5e-6, rel=1e-12)
        v = ds.v_phase.isel(joint=j).values
        assert np.all(np.abs(v[k:] + 120.0) < 1e-9) and not np.all(np.abs(v[k - 1] + 120.0) < 1e-9)
        assert np.all(np.abs(ds.u_q.isel(joint=j).values[k:]) < 1e-9)
