"""No wrong result with exit 0 (issue 13): values whose arithmetic under- or overflows in the C core are refused
with a ConfigError naming the field, the value and the sane range; a reference far before the run is held at its
last row; and a run whose reference, measurement or controller output becomes non-finite stops there with the
time and the state, like a diverging state."""

from __future__ import annotations

import re

import numpy as np
import pytest

import flexjoint as fj
from flexjoint.errors import ConfigError, SimulationDiverged


def _scenario(**changes) -> fj.Scenario:
    sc = fj.paper_scenario("a", "dsmc", duration=0.002, t_steady=0.001)
    return sc.with_updates(**changes) if changes else sc


@pytest.mark.parametrize("t0", [-1e300, -1e13, -1e19])
def test_samples_long_before_the_run_hold_their_last_row(t0):
    """(t - t0) / dt is far beyond int64 there: the core must clamp the row index before converting it (the cast
    of an out-of-range double is undefined behaviour) and hold the last row, 3 N m, on every sample."""
    ref = dict(type="samples", t0=t0, dt=1e-6, values=[1.0, 2.0, 3.0])
    r = fj.simulate(_scenario(references=[ref, ref]))
    np.testing.assert_array_equal(r.dataset["tau_ref"].values, 3.0)


def test_samples_after_the_run_hold_their_first_row():
    ref = dict(type="samples", t0=1e300, dt=1e-6, values=[1.0, 2.0, 3.0])
    r = fj.simulate(_scenario(references=[ref, ref]))
    np.testing.assert_array_equal(r.dataset["tau_ref"].values, 1.0)


def _sensing(**kw):
    return [kw, kw]


@pytest.mark.parametrize("sensing, field, value", [
    (dict(derivatives=dict(source="levant", L=1e-300)), "derivatives.L", "1e-300"),
    (dict(derivatives=dict(source="levant", L=1e300)), "derivatives.L", "1e+300"),
    (dict(derivatives=dict(source="levant", L_factor=1e-300)), "derivatives.L_factor", "1e-300"),
    (dict(currents=dict(source="phase", range=1e-300)), "currents.range", "1e-300"),
    (dict(currents=dict(source="phase", range=1e-320, bits=32)), "currents.range", "1e-320"),
    (dict(currents=dict(source="phase", range=1e300)), "currents.range", "1e+300"),
    (dict(currents=dict(source="phase", noise_std=1e300)), "currents.noise_std", "1e+300"),
    (dict(torque=dict(source="sensor", resolution=1e-320)), "torque.resolution", "1e-320"),
    (dict(torque=dict(source="sensor", noise_std=1e300)), "torque.noise_std", "1e+300"),
])
def test_sensing_values_that_break_the_arithmetic_are_refused(sensing, field, value):
    """Each of these ran to the end before: a zero ADC step (2 range / 2^bits underflows) reads +/- range, a
    torque step of 1e-320 reads Inf, a Levant L of 1e+-300 gives derivative estimates of 1e288 or 1e-202."""
    with pytest.raises(ConfigError, match=rf"sensing\.\d\.{field}.*{re.escape(value)}.*allowed") as e:
        _scenario(sensing=_sensing(**sensing))
    assert "1e" in str(e.value).split("allowed")[1]  # the sane range is given


def test_the_bounds_themselves_run():
    sc = _scenario(sensing=_sensing(currents=dict(source="phase", range=1e-6, bits=32),
                                    derivatives=dict(source="levant", L=1e-6)))
    r = fj.simulate(sc)
    assert np.all(np.isfinite(r.dataset["tau_dot_meas"].values))


@pytest.mark.parametrize("ref, field", [
    (dict(type="sine", amplitude=1e300), "amplitude"),
    (dict(type="sine", frequency=1e300), "frequency"),
    (dict(type="sine", offset=-1e300), "offset"),
    (dict(type="sine", phase=1e300), "phase"),
    (dict(type="step", amplitude=1e300), "amplitude"),
    (dict(type="samples", dt=1e-3, values=[0.0, 1e300]), "values"),
])
def test_reference_magnitudes_beyond_1e6_are_refused(ref, field):
    """A sine of amplitude or frequency 1e300 ran and gave rms_error = inf with exit 0."""
    with pytest.raises(ConfigError, match=rf"references\.\d.*{field}.*1e\+?0?6"):
        _scenario(references=[ref, ref])


def test_reference_at_the_bound_runs_with_finite_metrics():
    ref = dict(type="sine", amplitude=1e6, frequency=10.0)
    m = fj.simulate(_scenario(references=[ref, ref])).metrics()
    assert np.all(np.isfinite(m["rms_error"]))


def test_a_non_finite_reference_stops_the_run_at_its_sample():
    """The engine's finite check covers the references: an infinite tau_d''' given to the core (past the Python
    check of Simulator.set_reference) stops the run at the first sample that uses it, with the state there."""
    sim = fj.Simulator(_scenario())
    sim.step(9)
    x9 = sim.state
    sim._b.set_external(0, 1.0, 0.0, 0.0, float("inf"))
    with pytest.raises(SimulationDiverged, match="reference became non-finite") as e:
        sim.step(10)
    assert e.value.source == "reference"
    assert e.value.t == pytest.approx(9e-6, abs=1e-15)
    for k, v in x9.items():
        np.testing.assert_array_equal(e.value.state[k], v)


def test_a_non_finite_measurement_stops_the_run():
    """A torque reading that overflows to Inf from a finite state (k (theta - q) with theta at 1e306): the state
    stays finite at t_k, so before the check covered measurements the run ended with exit 0. (A sensor parameter
    set to NaN in the C model after init is now refused before the run: the next test.)"""
    sc = _scenario(sensing=_sensing(torque=dict(source="sensor")))
    sim = fj.Simulator(sc)
    sim.step(4)
    sim._b.d.x[2 * 2 + 1] = 1e306
    with pytest.raises(SimulationDiverged, match="measurement") as e:
        sim.step(10)
    assert e.value.source == "measurement" and e.value.t == pytest.approx(4e-6, abs=1e-15)
    assert all(np.all(np.isfinite(v)) for v in e.value.state.values())


def test_a_sensor_parameter_set_to_nan_after_init_is_refused_by_name():
    sc = _scenario(sensing=_sensing(torque=dict(source="sensor")))
    sim = fj.Simulator(sc)
    sim.step(4)
    sim._b.m.sensing[1].tau_bias = float("nan")
    with pytest.raises(fj.FlexjointError, match=r"sensing\[1\]\.tau_bias"):
        sim.step(10)


def test_a_diverging_state_is_still_reported_as_the_state():
    sim = fj.Simulator(_scenario())
    sim.step(3)
    sim._b.d.x[1] = float("nan")
    with pytest.raises(SimulationDiverged, match="the state became non-finite") as e:
        sim.step(3)
    assert e.value.source == "state"
