"""The C differentiators (csrc/ctrl/fjc_diff.c), driven sample by sample through cffi.

- Levant (implicit scheme) of order n is exact, to rounding, on polynomials of degree <= n once converged;
- on a noisy sine its error of the i-th derivative scales as eps^((n+1-i)/(n+1)) (Levant 2003, Theorem 5);
- no scheme produces NaN/Inf on a step, and the explicit schemes stay within their discretization accuracy.
"""

import math

import numpy as np
import pytest

from flexjoint.core._core import ffi, lib

EPS = np.finfo(float).eps


def make(order, L=1.0, T_s=1e-3, kind=1, scheme=0, T_f=0.0):
    p = ffi.new("fjc_diff_params *")
    p.kind, p.order, p.scheme, p.L, p.T_f, p.T_s = kind, order, scheme, L, T_f, T_s
    c = ffi.new("fjc_diff_coeffs *")
    assert lib.fjc_diff_init(p, c) == 0
    s = ffi.new("fjc_diff_state *")
    lib.fjc_diff_reset(s)
    return c, s


def drive(c, s, f, order):
    y = ffi.new("double[6]")
    out = np.empty((len(f), order + 1))
    for k, fk in enumerate(f):
        lib.fjc_diff_step(c, s, float(fk), y)
        for i in range(order + 1):
            out[k, i] = y[i]
    return out


@pytest.mark.parametrize("order", [1, 2, 3, 4, 5])
@pytest.mark.parametrize("degree_offset", [0, 1])
def test_levant_exact_on_polynomials(order, degree_offset):
    """Degree order - degree_offset (<= order): after convergence (measured: < 1.8 s at L = 100, T_s = 10 ms)
    every output's error is at the rounding level 100 eps max|f| 2^i / T_s^i of an i-th backward difference,
    while the explicit Taylor scheme on the same input keeps an O(lambda_0 L T_s) error in f^(n)."""
    degree = order - degree_offset
    T_s, L = 1e-2, 100.0
    t = np.arange(300) * T_s
    P = np.polynomial.Polynomial(np.array([0.3, -1.2, 0.7, 0.25, -0.1, 0.01])[: degree + 1])
    f = P(t)
    tail = slice(-50, None)
    fmax = np.max(np.abs(f))
    c, s = make(order, L=L, T_s=T_s)
    out = drive(c, s, f, order)
    for i in range(order + 1):
        err = np.max(np.abs(out[tail, i] - P.deriv(i)(t[tail])))
        rounding = 100 * EPS * fmax * 2**i / T_s**i
        assert err <= rounding, (i, err, rounding)
    if degree == order:
        c2, s2 = make(order, L=L, T_s=T_s, scheme=2)
        err_taylor = np.max(np.abs(drive(c2, s2, f, order)[tail, order] - P.deriv(order)(t[tail])))
        assert 100 * EPS * fmax * 2**order / T_s**order < 0.05 * err_taylor, "cannot tell exact from accurate"


def test_levant_noise_scaling():
    """Bounded uniform noise of amplitude eps on sin(t): the RMS error of the i-th derivative estimate scales as
    eps^((n+1-i)/(n+1)); the log-log slope over eps = 1e-6 .. 1e-3 is within 0.08 of theory."""
    rng = np.random.default_rng(12345)
    T_s = 1e-3
    t = np.arange(15000) * T_s
    win = t > 8.0
    n = 2
    eps_list = [1e-6, 1e-5, 1e-4, 1e-3]
    errs = []
    for eps in eps_list:
        c, s = make(n, L=1.0, T_s=T_s)
        out = drive(c, s, np.sin(t) + eps * rng.uniform(-1, 1, t.size), n)
        errs.append([math.sqrt(np.mean((out[win, i] - np.sin(t[win] + i * np.pi / 2)) ** 2)) for i in range(n + 1)])
    errs = np.array(errs)
    for i in (1, 2):
        slope = np.polyfit(np.log(eps_list), np.log(errs[:, i]), 1)[0]
        assert abs(slope - (n + 1 - i) / (n + 1)) < 0.08, (i, slope, errs[:, i])


@pytest.mark.parametrize("scheme", [0, 1, 2])
@pytest.mark.parametrize("order", [1, 2, 3, 5])
def test_levant_step_no_nan(scheme, order):
    """A 10-unit step at L = 1e9, T_s = 1 us (the engine's rate): every output stays finite; orders 1 and 2
    (the ones the controllers use) of the implicit scheme are back on the signal within 20 ms (the explicit ones
    chatter there by about lambda_0 L T_s in f^(n), see docs/sensing.md)."""
    f = np.where(np.arange(20000) >= 100, 10.0, 0.0)
    c, s = make(order, L=1e9, T_s=1e-6, scheme=scheme)
    out = drive(c, s, f, order)
    assert np.all(np.isfinite(out))
    if order <= 2 and scheme == 0:
        assert abs(out[-1, 0] - 10.0) < 1e-3
        assert abs(out[-1, 1]) < 1.0


def test_explicit_schemes_accuracy_on_parabola():
    """Explicit Euler and the Taylor scheme are accurate but not exact on f = t^2 (order 2): their error in f''
    is bounded by a few lambda_0 L T_s, while the implicit scheme's is at the rounding level."""
    T_s, L = 1e-3, 10.0
    t = np.arange(6000) * T_s
    f = t**2
    errs = {}
    for scheme in (0, 1, 2):
        c, s = make(2, L=L, T_s=T_s, scheme=scheme)
        out = drive(c, s, f, 2)
        errs[scheme] = np.max(np.abs(out[-500:, 2] - 2.0))
    assert errs[0] < 1e-6
    for scheme in (1, 2):
        assert 1e-6 < errs[scheme] < 10 * 1.1 * L * T_s, errs


def test_linear_ramp_and_filter():
    """Linear baseline: on a ramp the filtered backward differences converge to the slope (and 0 for f'');
    with T_f = 0 it is the plain backward difference."""
    T_s = 1e-4
    t = np.arange(4000) * T_s
    c, s = make(2, kind=2, T_f=2e-3, T_s=T_s)
    out = drive(c, s, 3.0 * t + 1.0, 2)
    assert abs(out[-1, 1] - 3.0) < 1e-6
    assert abs(out[-1, 2]) < 1e-3
    c, s = make(1, kind=2, T_f=0.0, T_s=T_s)
    f = np.sin(50 * t)
    out = drive(c, s, f, 1)
    np.testing.assert_allclose(out[1:, 1], np.diff(f) / T_s, rtol=0, atol=1e-9)


@pytest.mark.parametrize("field,value", [("order", 0), ("order", 6), ("L", 0.0), ("L", math.inf), ("T_s", 0.0),
                                         ("scheme", 7)])
def test_init_rejects(field, value):
    p = ffi.new("fjc_diff_params *")
    p.kind, p.order, p.scheme, p.L, p.T_f, p.T_s = 1, 2, 0, 1.0, 0.0, 1e-3
    setattr(p, field, value)
    c = ffi.new("fjc_diff_coeffs *")
    assert lib.fjc_diff_init(p, c) == 1
