"""Golden traces: the engine's results must not change beyond a stated tolerance while its hot path is optimized.

The golden file (tests/data/golden.npz, written by tests/data/make_golden.py from the unoptimized engine) holds, for
each run of make_golden.SCENARIOS (0.02 s at T_s = 1 us, recorded at 10 kHz), a few recorded traces and the
full-rate accumulators. This test reruns every scenario and compares.

Why a tolerance and not bit-identity
------------------------------------
Optimizing the hot path changes the order of floating-point operations (precomputed 1/J and 1/L instead of divisions,
a shared sincos, fused expressions), so the state differs from the reference in its last bits from the first sample
on. In the *closed-loop* runs that difference does not stay small in every variable: a sliding-mode controller
switches on the sign of sigma, sigma crosses zero every few samples, and a last-bit difference near a crossing
flips a phase switch for one sample (160 V over 1 us on a 44.5 mH winding: a 3.6 mA step in i_dq). From then on
the two runs take different switch sequences: the switching is chaotic in detail. What the controller guarantees
is that the *smooth* quantities stay on the same trajectory to within the quasi-sliding ripple.

So the tolerances below are set from the measured chaotic floor, not guessed. ``tests/data/make_golden.py --floor``
forces one different early switch decision in each closed-loop run (i_d(0) = +/-1e-15 .. 5e-12 A or
theta_e0 = 1e-15 .. 1e-11 rad, seven runs per scenario) and reports the largest deviation from the unperturbed run;
measured on the reference engine (worst over the six closed-loop runs; SME on the step is the most sensitive):

    quantity              floor          tolerance       ratio
    tau                   2.7e-4 N m     2e-3 N m         7
    tau_dot               0.35 N m/s     2 N m/s          6
    theta_dot             3.5e-5 rad/s   2e-4 rad/s       6
    q, theta              3.4e-8 rad     2e-7 rad         6
    i_q                   9.5e-3 A       0.05 A           5   (ripple of the current: chattering)
    i_d                   3.6e-3 A       0.02 A           5
    rms error (full)      2.5e-6 rel     1.5e-5 rel       6
    peak |i_q|            8.2e-7 rel     1e-5 rel        12
    peak |emf|            3.5e-6 rel     2e-5 rel         6
    switch transitions    6.4e-4 rel     3e-3 rel + 2     5
    out-of-band fraction  2e-4 abs       2e-3 abs        10
    E_in                  4.8e-5 J       3e-4 J + 1e-3 rel  6
    E_loss                4.7e-5 rel     3e-4 rel + 1e-7 J  6

Each tolerance is five to ten times its floor, and small against the signal (tau: 2e-3 N m against a 10 .. 100 N m
reference). The test can fail for real errors: test_golden_detects_model_change checks that a 2 % change of R
(through the loss accumulator) or a 0.2 % change of J (through tau, the rates, the energies) is caught. Parameter
errors move tau little in a sliding-mode loop (that is its robustness), which is why the energies, rates, angles and
peaks are compared too.

The short horizon (0.02 s) keeps the comparison meaningful: the smooth quantities stay within the ripple of each
other there, while the detailed switch pattern (u_d, u_q, s_k at the record instants) does not, and is not compared.
The *open-loop* runs (six-step switch table, u_q ramp through the averaged inverter) have no feedback and are not
chaotic: there a reordering of the arithmetic moves the results by rounding only, and they are compared at a
relative tolerance of 1e-9, which guards the plant equations tightly. tau_ref depends on the time grid only and is
compared at 1e-12.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest

DATA = Path(__file__).resolve().parent / "data"
_spec = importlib.util.spec_from_file_location("make_golden", DATA / "make_golden.py")
make_golden = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(make_golden)

#: closed-loop traces: absolute tolerance on max over time |run - golden|, in the variable's SI unit
TRACE_ATOL = {"tau": 2e-3, "tau_dot": 2.0, "theta_dot": 2e-4, "q": 2e-7, "theta": 2e-7, "i_q": 0.05, "i_d": 0.02,
              "tau_ref": 1e-12}
#: closed-loop accumulators: (rtol, atol) as in numpy.isclose, |run - golden| <= atol + rtol |golden|
ACC_TOL = {"rms_error_full": (1.5e-5, 0.0), "peak_abs_iq": (1e-5, 0.0), "peak_abs_emf": (2e-5, 0.0),
           "n_transitions": (3e-3, 2.0), "sliding_lost_fraction": (0.0, 2e-3), "energy_in": (1e-3, 3e-4),
           "energy_loss": (3e-4, 1e-7), "dq_clipped_fraction": (0.0, 0.0)}
#: open-loop runs: rounding only
OPEN_RTOL = 1e-9

SCENARIOS = make_golden.scenarios()


@pytest.fixture(scope="module")
def golden():
    with np.load(DATA / "golden.npz") as g:
        return {k: g[k] for k in g.files}


def compare(name: str, res: dict, golden: dict) -> list:
    """Human-readable list of every quantity of run ``name`` outside its tolerance (empty if all pass)."""
    bad = []
    open_loop = name.startswith("open_")
    for v in make_golden.TRACES:
        ref = golden[f"{name}/{v}"]
        got = res[v]
        if got.shape != ref.shape:
            bad.append(f"{name}/{v}: shape {got.shape}, golden {ref.shape}")
            continue
        err = np.abs(got - ref)
        if open_loop:
            tol = OPEN_RTOL * (np.abs(ref) + np.max(np.abs(ref)) * 1e-3) + 1e-300
        else:
            tol = TRACE_ATOL[v]
        if not np.all(err <= tol):
            bad.append(f"{name}/{v}: max |diff| = {np.nanmax(err):.3g} (tolerance {np.min(tol):.3g})")
    for a in make_golden.ACCUMULATORS:
        ref = golden[f"{name}/{a}"]
        got = res[a]
        if open_loop:
            rtol, atol = OPEN_RTOL, 0.0
        else:
            rtol, atol = ACC_TOL[a]
        same_nan = np.isnan(ref) & np.isnan(got)
        ok = same_nan | (np.abs(got - ref) <= atol + rtol * np.abs(ref))
        if not np.all(ok):
            bad.append(f"{name}/{a}: {got} vs golden {ref} (rtol {rtol:g}, atol {atol:g})")
    return bad


@pytest.mark.parametrize("name", list(SCENARIOS))
def test_golden(name, golden):
    res = make_golden.run_one(SCENARIOS[name])
    bad = compare(name, res, golden)
    assert not bad, "results moved beyond the golden tolerance:\n  " + "\n  ".join(bad)


def _scaled(sc, field, factor):
    import flexjoint as fj

    d = sc.to_dict()
    for j in d["plant"]["joints"]:
        if field == "R":
            j["motor"]["R"] *= factor
        else:
            j[field] *= factor
    return fj.Scenario.build(d)


@pytest.mark.parametrize("name,field,factor", [("c_dsmc", "R", 1.02), ("a_sme", "J", 1.002), ("c_pd", "J", 1.002),
                                               ("open_dq", "k_v", 1.0 + 1e-6)])
def test_golden_detects_model_change(name, field, factor, golden):
    """The comparison is not vacuous: a small change of the plant is outside the tolerance."""
    res = make_golden.run_one(_scaled(SCENARIOS[name], field, factor))
    assert compare(name, res, golden), f"{field} x {factor} in {name} went unnoticed by the golden comparison"


def test_hot_path_sincos_accuracy():
    """The engine's own sin/cos (fj_sincos_rr, Cody-Waite reduction + Taylor polynomials) against an independent
    reference: numpy's long-double sin/cos where long double is wider than double (x87: 64-bit mantissa), else
    numpy's double sin/cos. Bound: 2 ulp of the result up to |x| = 2000 rad (arm angles, electrical angles
    P gamma theta ~ 160 theta), 3 ulp up to 5e5 rad, exact NaN propagation."""
    import cffi

    from flexjoint.core import _core

    ffi = cffi.FFI()
    ffi.cdef("void fj_test_sincos(const double *x, int64_t n, double *s, double *c);")
    lib = ffi.dlopen(str(_core.LIBRARY_PATH))
    rng = np.random.default_rng(4)
    groups = {
        2.0: np.concatenate([rng.uniform(-4.0, 4.0, 100_000), rng.uniform(-2000.0, 2000.0, 100_000),
                             np.arange(-1000, 1001) * (np.pi / 2), rng.uniform(-1e-6, 1e-6, 1000), [0.0, -0.0]]),
        3.0: rng.uniform(-5e5, 5e5, 50_000),
    }
    wide = np.finfo(np.longdouble).nmant > np.finfo(np.float64).nmant
    for bound, x in groups.items():
        x = np.ascontiguousarray(x)
        s, c = np.empty_like(x), np.empty_like(x)
        lib.fj_test_sincos(ffi.cast("double *", x.ctypes.data), len(x), ffi.cast("double *", s.ctypes.data),
                           ffi.cast("double *", c.ctypes.data))
        ref_dtype = np.longdouble if wide else np.float64
        xr = x.astype(ref_dtype)
        for got, ref in ((s, np.sin(xr)), (c, np.cos(xr))):
            ulp = np.spacing(np.abs(ref.astype(np.float64))).astype(ref_dtype)
            err = np.abs((got.astype(ref_dtype) - ref) / ulp).astype(float)
            assert err.max() <= bound, f"{err.max():.2f} ulp at x = {x[err.argmax()]!r}"
    x = np.array([np.nan, np.inf, -np.inf, 1e300])
    s, c = np.empty_like(x), np.empty_like(x)
    lib.fj_test_sincos(ffi.cast("double *", x.ctypes.data), len(x), ffi.cast("double *", s.ctypes.data),
                       ffi.cast("double *", c.ctypes.data))
    assert np.all(np.isnan(s[:3])) and np.all(np.isnan(c[:3]))
    assert abs(s[3] - np.sin(1e300)) < 1e-15 and abs(c[3] - np.cos(1e300)) < 1e-15
