"""References: step and sine evaluated analytically in C, samples interpolated in C, callables sampled before the
run. Checked against the closed forms, and in closed loop against the analytic reference."""

import math

import numpy as np
import pytest

import flexjoint as fj
from flexjoint.core._core import ffi, lib
from flexjoint.core.build import _Built


def ref_eval(sc, t, j=0):
    b = _Built(sc, record=False)
    out = ffi.new("fjc_ref *")
    lib.fj_ref_eval(ffi.addressof(b.m.ref[j]), t, out)
    return np.array([out.tau_d, out.tau_d_dot, out.tau_d_ddot, out.tau_d_dddot])


def scenario(ref, duration=0.01):
    return fj.Scenario.build(dict(controllers=[dict(type="dsmc")] * 2, references=[ref, ref],
                                  settings=dict(duration=duration)))


@pytest.mark.parametrize("t", [0.0, 0.013, 0.2, 0.4771])
def test_sine_and_its_derivatives(t):
    a, f, ph, off = 7.0, 3.5, 0.3, -1.25
    w = 2 * math.pi * f
    got = ref_eval(scenario(dict(type="sine", amplitude=a, frequency=f, phase=ph, offset=off)), t)
    x = w * t + ph
    expect = [a * math.sin(x) + off, a * w * math.cos(x), -a * w**2 * math.sin(x), -a * w**3 * math.cos(x)]
    np.testing.assert_allclose(got, expect, rtol=1e-12, atol=1e-9)


def test_step_holds_from_its_time_with_zero_derivatives():
    sc = scenario(dict(type="step", amplitude=-3.0, t_step=0.002))
    np.testing.assert_array_equal(ref_eval(sc, 0.0019), [0, 0, 0, 0])
    np.testing.assert_array_equal(ref_eval(sc, 0.002), [-3.0, 0, 0, 0])
    np.testing.assert_array_equal(ref_eval(sc, 1.0), [-3.0, 0, 0, 0])


def test_samples_are_interpolated_linearly_and_held_outside():
    vals = [0.0, 2.0, -1.0, 5.0]
    sc = scenario(dict(type="samples", t0=0.01, dt=0.1, values=vals, d1=[1.0, 1.0, 1.0, 1.0],
                       d2=[0.0, 4.0, 0.0, 0.0], d3=[0.0, 0.0, 0.0, 0.0]))
    np.testing.assert_allclose(ref_eval(sc, 0.01 + 0.15), [0.5, 1.0, 2.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(ref_eval(sc, 0.0)[0], 0.0)          # before t0: the first sample
    np.testing.assert_allclose(ref_eval(sc, 5.0)[0], 5.0)          # after the table: the last sample
    np.testing.assert_allclose(ref_eval(sc, 0.01 + 0.2)[0], -1.0)  # on a sample: the sample


def test_from_callable_vectorised_scalar_and_with_derivatives():
    f = lambda t: 10 * np.sin(2 * np.pi * 4 * t)  # noqa: E731
    dt = 1e-4
    s = fj.from_callable(f, duration=0.05, dt=dt)
    assert len(s.values) == 501
    t = np.arange(501) * dt
    tab = s.table()
    np.testing.assert_allclose(tab[:, 0], f(t), atol=1e-12)
    w = 2 * np.pi * 4
    # finite-difference derivatives (numpy.gradient, second order inside): close to the analytic ones
    inner = slice(5, -5)
    np.testing.assert_allclose(tab[inner, 1], 10 * w * np.cos(w * t[inner]), rtol=0, atol=10 * w * (w * dt) ** 2)
    np.testing.assert_allclose(tab[inner, 2], -10 * w**2 * np.sin(w * t[inner]), rtol=0,
                               atol=10 * w**2 * 3 * (w * dt) ** 2)
    # a callable that only takes scalars gives the same samples
    s2 = fj.from_callable(lambda x: 10 * math.sin(2 * math.pi * 4 * x), duration=0.05, dt=dt)
    np.testing.assert_allclose(s2.values, s.values, atol=1e-12)
    # given derivatives are used as they are
    s3 = fj.from_callable(f, 0.05, dt, derivatives=lambda t: (10 * w * np.cos(w * t), -10 * w**2 * np.sin(w * t),
                                                                 -10 * w**3 * np.cos(w * t)))
    np.testing.assert_allclose(s3.table()[:, 3], -10 * w**3 * np.cos(w * t), atol=1e-9)


@pytest.mark.parametrize("bad,match", [
    (dict(f=lambda t: np.where(t > 0.01, np.nan, 0.0), duration=0.02, dt=1e-3), "finite"),
    (dict(f=np.sin, duration=0.02, dt=0.0), "dt"),
    (dict(f=np.sin, duration=float("nan"), dt=1e-3), "duration"),
])
def test_from_callable_rejects_bad_input(bad, match):
    with pytest.raises(fj.ConfigError, match=match):
        fj.from_callable(**bad)


@pytest.mark.parametrize("ref,match", [
    (dict(type="samples", dt=1e-3, values=[1.0]), "at least 2"),
    (dict(type="samples", dt=1e-3, values=[1.0, 2.0], d1=[0.0]), "d1"),
    (dict(type="samples", dt=-1e-3, values=[1.0, 2.0]), "dt"),
    (dict(type="ramp", slope=1.0), "type"),
])
def test_bad_sample_references_are_rejected(ref, match):
    with pytest.raises(fj.ConfigError, match=match):
        scenario(ref)


def test_closed_loop_with_a_sampled_sine_matches_the_analytic_sine():
    """DSMC tracking 10 sin(8 pi t): the reference given as samples of a callable (at the controller rate, with its
    exact derivatives) drives the same closed loop as the analytic sine, to rounding of the interpolation."""
    dur, dt = 0.02, 1e-6
    w = 2 * np.pi * 4
    samples = fj.from_callable(lambda t: 10 * np.sin(w * t), dur, dt,
                               derivatives=lambda t: (10 * w * np.cos(w * t), -10 * w**2 * np.sin(w * t),
                                                      -10 * w**3 * np.cos(w * t)))
    a = fj.simulate(scenario(dict(type="sine", amplitude=10.0, frequency=4.0), dur)).dataset
    b = fj.simulate(scenario(samples.model_dump(), dur)).dataset
    np.testing.assert_allclose(b.tau_ref.values, a.tau_ref.values, atol=1e-9)
    # the reference enters only the switching decisions: unless one flips on a last-bit difference, tau is identical
    assert float(np.abs(b.tau - a.tau).max()) < 1e-3 * float(np.abs(a.tau).max())
