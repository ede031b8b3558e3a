"""PWM drives (docs/drives.md): open-loop PWM on a locked rotor (exact volt-seconds, steady current, independence of
the integration step), dead time and its compensation, the inverter loss model against a hand calculation, the FOC
current loop against the discrete-time closed loop of python-control, and bad input."""

from __future__ import annotations

import math

import numpy as np
import pytest

import flexjoint as fj

T_S = 1e-6
F_PWM = 20000.0
N_C = int(round(1 / (F_PWM * T_S)))  # samples per carrier period


def locked(controller: dict, duration: float, L: float = 1e-3, R: float = 0.68, theta_e0: float = 0.7,
           i_d=0.0, i_q=0.0, n_sub: int = 1, sample_time: float = T_S, **inverter):
    """Both joints on a locked rotor (J = 1e15 kg m^2, no gravity), a motor with the given R, L, theta_e0."""
    motor = dict(R=R, L=L, theta_e0=theta_e0)
    joint = dict(J=1e15, motor=motor, inverter=dict(U0=120.0, **inverter))
    return fj.paper_scenario("a", "pd", duration=duration, sample_time=sample_time).with_updates(
        controllers=[controller, controller], plant={"arm": {"g": 0.0}, "joints": [joint, joint]},
        initial={"i_d": [i_d, i_d], "i_q": [i_q, i_q]},
        settings={"record_rate": 1.0 / sample_time, "n_sub": n_sub})


def open_pwm(**kw):
    return dict(dict(type="open_pwm", u_d=0.0, u_q=10.0, modulation="svpwm"), **kw)


def with_inverter(sc, **fields):
    """The scenario with these fields set on every joint's inverter (the carrier is the inverter's)."""
    joints = [dict(jp.model_dump(), inverter=dict(jp.inverter.model_dump(), **fields)) for jp in sc.plant.joints]
    return sc.with_updates(plant=dict(joints=joints))


def period_means(v: np.ndarray, n_c: int = N_C) -> np.ndarray:
    """Means over whole carrier periods of a per-sample series (time first)."""
    k = (v.shape[0] // n_c) * n_c
    return v[:k].reshape(k // n_c, n_c, *v.shape[1:]).mean(axis=1)


@pytest.mark.parametrize("modulation, updates", [("svpwm", 2), ("sine", 2), ("svpwm", 1)])
def test_open_pwm_locked_rotor_volt_seconds_and_steady_current(modulation, updates):
    """u_d = 0, u_q = 10 V: the voltage over every carrier period equals the command to 1e-9 relative, the mean
    current in the steady state is u_q / R to 1e-4 (L = 1 mH: tau = L/R = 1.5 ms, 20 ms = 13 tau)."""
    sc = locked(open_pwm(modulation=modulation), 0.02, updates=updates)
    ds = fj.simulate(sc).dataset
    ud, uq = period_means(ds.u_d.values), period_means(ds.u_q.values)
    assert np.max(np.abs(uq - 10.0)) <= 1e-9 * 10.0, np.max(np.abs(uq - 10.0))
    assert np.max(np.abs(ud)) <= 1e-9 * 10.0
    # the legs really switch: within a period the sample voltages vary, and 2 transitions per leg per period
    assert ds.u_q.values[:N_C, 0].std() > 1.0
    assert np.allclose(ds.switching_rate.values, 2 * F_PWM, rtol=1e-3)
    iq = period_means(ds.i_q.values)[-20:]  # the last 1 ms
    assert np.max(np.abs(iq / (10.0 / 0.68) - 1.0)) < 1e-4, iq
    assert np.max(np.abs(period_means(ds.i_d.values)[-20:])) < 1e-4 * 10.0 / 0.68


def test_open_pwm_halving_the_engine_sample_time_keeps_the_currents():
    """The switching instants do not depend on the sample grid: at T_s = 0.5 us (100 samples per carrier period)
    the currents at the common instants equal those at T_s = 1 us to 1e-9 relative (the plant is linear on a locked
    rotor, so what is left is RK4's error on smooth pieces)."""
    a = fj.simulate(locked(open_pwm(), 0.005)).dataset
    b = fj.simulate(locked(open_pwm(), 0.005, sample_time=0.5e-6)).dataset
    ia = np.stack([a.i_d.values, a.i_q.values])
    ib = np.stack([b.i_d.values[::2], b.i_q.values[::2]])
    assert ia.shape == ib.shape
    assert np.max(np.abs(ia - ib)) / np.max(np.abs(ia)) < 1e-9


@pytest.mark.parametrize("modulation", ["svpwm", "sine"])
def test_over_modulation_scales_the_command_radially_onto_the_range(modulation):
    """u_q = 200 V is outside both linear ranges at U0 = 120 V: the mean voltage keeps the command's angle, and its
    phase voltages touch the range's boundary (svpwm: max - min = 2 U0, the hexagon; sine: max |u_k| = U0)."""
    ds = fj.simulate(locked(open_pwm(u_q=200.0, modulation=modulation), 0.002)).dataset
    ud, uq = period_means(ds.u_d.values)[-5:, 0], period_means(ds.u_q.values)[-5:, 0]
    assert np.allclose(ud, 0.0, atol=1e-9 * 200) and np.all(uq < 200.0)
    th = 0.7 - np.array([0.0, 2 * np.pi / 3, -2 * np.pi / 3])
    u_k = -uq[-1] * np.sin(th)  # phase voltages of (0, u_q) at theta_e = 0.7
    if modulation == "svpwm":
        assert abs((u_k.max() - u_k.min()) / 240.0 - 1) < 1e-9
    else:
        assert abs(np.abs(u_k).max() / 120.0 - 1) < 1e-9


def test_open_pwm_halving_the_integration_step_changes_the_currents_by_less_than_1e_6():
    """Exact switching instants: each piece between two switching instants is integrated by RK4, so halving the
    step (n_sub = 2) changes the currents by < 1e-6 relative (measured: 3e-15)."""
    runs = [fj.simulate(locked(open_pwm(), 0.005, n_sub=k)).dataset for k in (1, 2)]
    a, b = (np.stack([r.i_d.values, r.i_q.values]) for r in runs)
    scale = np.max(np.abs(a))
    assert scale > 1.0
    assert np.max(np.abs(a - b)) / scale < 1e-6, np.max(np.abs(a - b)) / scale


def _phase_currents(i_d, i_q, theta_e):
    th = theta_e - np.array([0.0, 2 * np.pi / 3, -2 * np.pi / 3])
    return i_d * np.cos(th) - i_q * np.sin(th)


def _park(v, theta_e):
    th = theta_e - np.array([0.0, 2 * np.pi / 3, -2 * np.pi / 3])
    return (2 / 3) * np.sum(v * np.cos(th)), -(2 / 3) * np.sum(v * np.sin(th))


# constant-current case: L = 1e4 H holds the initial currents (their change over the run is < 1e-7 relative)
I_D0, I_Q0, THETA0 = 3.0, 12.0, 0.7
DUTY = [0.3, 0.55, 0.8]


@pytest.mark.parametrize("averaged", [False, True])
def test_dead_time_mean_voltage_error_and_its_compensation(averaged):
    """Mean leg voltage error -sign(i_k) t_d f_pwm U_dc (U_dc = 2 U0), seen by the machine as its dq part: within
    1 % without compensation and 0.1 % of that error with compensation on."""
    t_d = 1e-6
    base = dict(type="open_pwm", duty=DUTY)
    kind = "pwm_averaged" if averaged else "pwm"
    ip = _phase_currents(I_D0, I_Q0, THETA0)
    assert np.all(np.abs(ip) > 1.0)
    e_leg = -np.sign(ip) * t_d * F_PWM * 2 * 120.0
    e_dq = np.array(_park(e_leg, THETA0))

    def means(dead_time, **kw):
        """(mean dq voltage, mean terminal voltage of each leg) over the run (whole carrier periods)"""
        ds = fj.simulate(locked(dict(base, **kw), 0.002, L=1e4, i_d=I_D0, i_q=I_Q0, theta_e0=THETA0,
                                dead_time=dead_time, kind=kind)).dataset
        dq = np.array([ds.u_d.values[:, 0].mean(), ds.u_q.values[:, 0].mean()])
        return dq, ds.v_phase.values[:, 0, :].mean(axis=0)

    v_ideal = (2 * np.array(DUTY) - 1) * 120.0
    dq0, legs0 = means(dead_time=0.0)
    assert np.allclose(legs0, v_ideal, rtol=1e-9)
    assert np.allclose(dq0, _park(v_ideal, THETA0), rtol=1e-9)
    dq1, legs1 = means(dead_time=t_d)
    # per leg, and as the machine sees it (dq)
    assert np.all(np.abs((legs1 - legs0) / e_leg - 1.0) < 0.01), (legs1 - legs0, e_leg)
    assert np.all(np.abs((dq1 - dq0) / e_dq - 1.0) < 0.01), (dq1 - dq0, e_dq)
    # the compensation adds sign(i) t_d f_pwm to the duties: what is left is < 0.1 % of the error
    # (the compensated duties apply from t = 0: open_pwm takes them at the reset)
    dq2, legs2 = means(dead_time=t_d, dt_comp=True)
    assert np.all(np.abs(legs2 - legs0) < 1e-3 * np.abs(e_leg)), (legs2 - legs0, e_leg)
    assert np.all(np.abs(dq2 - dq0) < 1e-3 * np.abs(e_dq)), (dq2 - dq0, e_dq)


def test_dead_time_compensation_needs_currents_in_the_open_loop_drive_with_voltages():
    """dt_comp also works with a voltage command (the duties then come from the modulator)."""
    c = open_pwm(u_d=5.0, u_q=20.0, dt_comp=True)
    ds = fj.simulate(locked(c, 0.002, L=1e4, i_d=I_D0, i_q=I_Q0, theta_e0=THETA0, dead_time=1e-6)).dataset
    assert abs(ds.u_d.values[:, 0].mean() - 5.0) < 1e-3 * 5.0
    assert abs(ds.u_q.values[:, 0].mean() - 20.0) < 1e-3 * 20.0


def test_losses_match_a_hand_calculation():
    """Constant phase currents, constant duties: conduction sum_k (V0 + r |i_k|) |i_k|, switching 2 f_pwm events per
    leg per second of E_sw (U_dc/U_ref)(|i_k|/I_ref); inverter_loss equals their sum to 1e-6."""
    inv = dict(V0=1.2, r_on=0.015, E_sw=2e-3, U_ref=300.0, I_ref=50.0)
    sc = locked(dict(type="open_pwm", duty=DUTY), 0.002, L=1e4, i_d=I_D0, i_q=I_Q0,
                theta_e0=THETA0, **inv)
    ds = fj.simulate(sc).dataset
    a = np.abs(_phase_currents(I_D0, I_Q0, THETA0))
    p_cond = np.sum((inv["V0"] + inv["r_on"] * a) * a)
    p_sw = np.sum(2 * F_PWM * inv["E_sw"] * (240.0 / inv["U_ref"]) * (a / inv["I_ref"]))
    assert abs(ds.inverter_loss_switching.values[0] / p_sw - 1) < 1e-6, (ds.inverter_loss_switching.values, p_sw)
    assert abs(ds.inverter_loss.values[0] / (p_cond + p_sw) - 1) < 1e-6, (ds.inverter_loss.values, p_cond + p_sw)
    # the recorded loss power averages to the same
    assert abs(ds.p_inv.values[:, 0].mean() / (p_cond + p_sw) - 1) < 1e-6


def test_losses_of_a_paper_controller_count_its_transitions():
    """The switching controllers' losses: switching energy per recorded transition, conduction every sample."""
    sc = fj.paper_scenario("a", "dsmc", duration=0.01)
    ds = fj.simulate(sc).dataset
    assert np.all(ds.inverter_loss.values > ds.inverter_loss_switching.values)
    assert np.all(ds.inverter_loss_switching.values > 0)
    assert np.all(np.isfinite(ds.switching_rate.values))


# ---------------------------------------------------------------------------------------------- FOC current loop
def _foc(bandwidth: float, **kw):
    return dict(dict(type="foc", outer="ff", bandwidth=bandwidth), **kw)


def _design(R, L, T, w_c):
    """docs/drives.md §4.2 by hand: ZOH pole a, gain b, loop gain g for |T(e^{j w_c T})| = 1/sqrt2."""
    a = math.exp(-R * T / L)
    b = (1 - a) / R
    th = w_c * T
    wr, wi = math.cos(2 * th) - math.cos(th), math.sin(2 * th) - math.sin(th)
    g = wr + math.sqrt(2 * wr * wr + wi * wi)
    k_p = g / b
    return k_p, k_p * (1 - a) / T


def test_foc_current_step_matches_python_control():
    """Locked rotor, i_q* step: the current sampled at the update instants against the closed loop python-control
    builds from the plant 1/(L s + R) discretised with a ZOH, one period of delay and the PI: rise time and overshoot
    within 2 %."""
    ctl = pytest.importorskip("control")
    R, L, w_c = 0.68, 0.0445, 3000.0
    T_u = 1 / (2 * F_PWM)
    k_p, k_i = _design(R, L, T_u, w_c)
    G = ctl.c2d(ctl.tf([1.0], [L, R]), T_u, method="zoh")
    z = ctl.tf([1.0, 0.0], [1.0], T_u)
    C = k_p + k_i * T_u / (z - 1)
    cl = ctl.feedback(C * G / z, 1)
    info = ctl.step_info(cl, SettlingTimeThreshold=0.02)
    # the simulation: tau_d step at t = 0 -> i_q* = tau_d / (gamma k_t)
    k_t = 1.5 * 4 * 0.24
    i_ref = 0.5  # k_p i_ref = 60 V: inside the voltage limit (a linear response)
    sc = locked(_foc(w_c), 0.01, R=R, L=L).with_updates(
        references=[{"type": "step", "amplitude": i_ref * 40 * k_t, "t_step": 0.0}] * 2)
    ds = fj.simulate(sc).dataset
    n_u = N_C // 2
    iq = ds.i_q.values[::n_u, 0] / i_ref  # at the update instants, the response to a unit step
    t = np.arange(iq.size) * T_u
    y = np.asarray(ctl.step_response(cl, T=t).outputs).ravel()
    # both start at the first update (k = 0), on the same time base; step_info's definitions on the simulation:
    sim = ctl.step_info(iq, t, SettlingTimeThreshold=0.02)
    assert abs(sim["RiseTime"] / info["RiseTime"] - 1) < 0.02, (sim["RiseTime"], info["RiseTime"])
    assert abs(sim["Overshoot"] - info["Overshoot"]) <= 0.02 * max(info["Overshoot"], 1.0), (sim, info)
    assert np.max(np.abs(iq - y)) < 0.02
    # python-control's frequency response of the designed loop is -3 dB at the requested bandwidth
    mag = np.asarray(ctl.frequency_response(cl, [w_c]).magnitude).ravel()[0]
    assert abs(mag * math.sqrt(2) - 1) < 1e-6, mag


def test_foc_measured_bandwidth_is_the_designed_one():
    """Sinusoidal i_q* at 0.95 and 1.05 times the designed bandwidth: the gain of i_q (sampled at the updates,
    least-squares sine fit) is above 1/sqrt2 at the first and below at the second, so the -3 dB point lies within
    +/-5 % of the design."""
    w_c = 3000.0
    k_t = 1.5 * 4 * 0.24
    T_u = 1 / (2 * F_PWM)
    gains = []
    for f in (0.95, 1.05):
        w = f * w_c
        sc = locked(_foc(w_c), 0.03).with_updates(
            references=[{"type": "sine", "amplitude": 0.3 * 40 * k_t, "frequency": w / (2 * np.pi)}] * 2,
            plant={"joints": [{"motor": {"L": 0.0445}}, {"motor": {"L": 0.0445}}]})
        ds = fj.simulate(sc).dataset
        iq = ds.i_q.values[:: N_C // 2, 0]
        t = np.arange(iq.size) * T_u
        keep = t > 0.01
        A = np.stack([np.sin(w * t[keep]), np.cos(w * t[keep]), np.ones(keep.sum())], 1)
        c = np.linalg.lstsq(A, iq[keep], rcond=None)[0]
        gains.append(math.hypot(c[0], c[1]) / 0.3)
    assert gains[0] > 1 / math.sqrt(2) > gains[1], gains


# ---------------------------------------------------------------------------------------------- bad input
@pytest.mark.parametrize("controller, inverter, field, allowed", [
    (open_pwm(), dict(f_pwm=30000.0), "f_pwm", "1/(2 k T_s)"),
    (open_pwm(), dict(f_pwm=20000.0, dead_time=25e-6), "dead_time", "1/(2 f_pwm)"),
    (dict(type="dsmc"), dict(kind="pwm"), "inverter[0].kind", "the drive sets switch states"),
    (open_pwm(), dict(kind="switched"), "inverter[0].kind", "the drive sets leg duties"),
    (dict(type="dsmc"), dict(dead_time=1e-6), "inverter[0].dead_time", "no dead time"),
    (_foc(20000.0), {}, "bandwidth", "0.4591/T_u"),
    (dict(type="open_pwm", duty=[0.2, 1.2, 0.5]), {}, "duty[1] = 1.2", "0 <= duty <= 1"),
    (open_pwm(f_pwm=20000.0), {}, "f_pwm = 20000.0", "plant.joints[j].inverter"),
])
def test_bad_pwm_input_is_refused_with_field_and_range(controller, inverter, field, allowed):
    with pytest.raises(fj.ConfigError) as ei:
        fj.simulate(locked(controller, 0.001, **inverter))
    msg = str(ei.value)
    assert field in msg and allowed in msg, msg


# ---------------------------------------------------------------------------------------------- FOC closed loop
def test_averaged_foc_agrees_with_exact_switching_instants():
    """The averaged mode (mean leg voltages; also with the engine at T_s = T_c/2 = 25 us) tracks like the exact
    one on the paper's case b: steady RMS torque errors within 5 %, and the same switching rate 2 f_pwm."""
    from flexjoint.config import presets

    def run(averaged, ts):
        sc = presets.paper_scenario("b", "foc", duration=0.2, sample_time=ts)
        return fj.simulate(with_inverter(sc, kind="pwm_averaged" if averaged else "pwm")).dataset

    exact = run(False, 1e-6)
    for ds in (run(True, 1e-6), run(True, 25e-6)):
        assert np.allclose(ds.rms_error_steady_full.values, exact.rms_error_steady_full.values, rtol=0.05), (
            ds.rms_error_steady_full.values, exact.rms_error_steady_full.values)
        assert np.allclose(ds.switching_rate.values, 2 * F_PWM, rtol=1e-3)
    assert np.all(exact.rms_error_steady_full.values < 1.0)  # it tracks (10 N m amplitude)


@pytest.mark.parametrize("outer", ["pd", "sme"])
def test_foc_outer_loops_track_the_small_sine(outer):
    """Both outer loops behind the PI current loops track case b (10 N m sine) to < 10 % of its amplitude, with
    i_d held near 0 (i_d* = 0)."""
    from flexjoint.config import presets

    sc = presets.paper_scenario("b", "foc", duration=0.2, sample_time=25e-6)
    c = dict(sc.controllers[0].model_dump(), outer=outer)
    ds = fj.simulate(with_inverter(sc.with_updates(controllers=[c, c]), kind="pwm_averaged")).dataset
    assert np.all(ds.rms_error_steady_full.values < 1.0), ds.rms_error_steady_full.values
    assert np.max(np.abs(ds.i_d.values)) < 0.1 * np.max(np.abs(ds.i_q.values))
    assert np.isnan(ds.sliding_lost_fraction.values).all()  # no sliding surfaces


def test_voltage_limit_and_anti_windup():
    """A current step far beyond what the voltage allows: the command stays on the limit (|u_dq| <= u_lim), the
    current rises at the slew rate u_lim / L, and once the current arrives it settles without the overshoot a
    wound-up integrator would cause (< 5 %)."""
    R, L = 0.68, 0.0445
    k_t = 1.5 * 4 * 0.24
    i_ref = 20.0
    sc = locked(_foc(6000.0), 0.03, R=R, L=L).with_updates(
        references=[{"type": "step", "amplitude": i_ref * 40 * k_t, "t_step": 0.0}] * 2)
    ds = fj.simulate(sc).dataset
    u_lim = 120.0 / (math.sqrt(3) / 2)
    assert np.max(np.abs(ds.aux.values)) <= u_lim * (1 + 1e-12)
    iq = ds.i_q.values[:, 0]
    t = ds.time.values
    early = (t > 1e-4) & (t < 2e-3)
    slope = np.polyfit(t[early], iq[early], 1)[0]
    assert abs(slope / ((u_lim - R * iq[early].mean()) / L) - 1) < 0.05, slope
    # (the last 0.2 % come with the time constant L/R: the PI zero cancels the plant pole, docs/drives.md §4.2)
    assert iq.max() < 1.05 * i_ref and abs(iq[-1] / i_ref - 1) < 1e-2


@pytest.mark.parametrize("field, value, expect", [
    ("duty_b", 1.5, "ctrl[0].open_pwm.duty_b (must be 0 <= duty <= 1)"),
    ("duty_a", -0.1, "ctrl[0].open_pwm.duty_a (must be 0 <= duty <= 1)"),
])
def test_the_core_itself_refuses_bad_duties(field, value, expect):
    """The C core checks what the config layer checks (a model filled without it, e.g. from C)."""
    from flexjoint.core._core import ffi, lib
    from flexjoint.core.build import _Built

    from flexjoint.core.build import drive_params

    b = _Built(locked(dict(type="open_pwm", duty=[0.2, 0.5, 0.7]), 1e-4))
    setattr(drive_params(b.m.drive[0], "open_pwm"), field, value)
    assert lib.fj_model_init(b.m, b.d) == lib.FJ_EARG
    assert ffi.string(b.d.err.field).decode() == expect and b.d.err.value == value


def test_the_core_itself_refuses_dead_time_and_updates():
    from flexjoint.core._core import ffi, lib
    from flexjoint.core.build import _Built

    b = _Built(locked(open_pwm(), 1e-4))
    b.m.plant.inverter[0].dead_time = 25e-6
    assert lib.fj_model_init(b.m, b.d) == lib.FJ_EARG
    assert ffi.string(b.d.err.field).decode() == "inverter[0].dead_time (must be 0 <= t_d < T_c/2 = 2.5e-05 s)"
    b.m.plant.inverter[0].dead_time = 0.0
    b.m.plant.inverter[0].updates = 3
    assert lib.fj_model_init(b.m, b.d) == lib.FJ_EARG
    assert ffi.string(b.d.err.field).decode() == "inverter[0].updates (must be 1 or 2)"


@pytest.mark.parametrize("controller", [dict(type="dsmc"), dict(type="open_dq", u_d=5.0, u_q=50.0),
                                        dict(type="foc")])
def test_recorded_terminal_voltages_park_to_the_recorded_dq_voltages(controller):
    """v_phase (switched: s_k U0; averaged inverter: its command; PWM: the sample means) gives the recorded u_d, u_q
    through the Park transform at the recorded rotor angle."""
    from flexjoint.config import presets

    sc = presets.paper_scenario("b", "pd", duration=0.005).with_updates(controllers=[controller, controller])
    ds = fj.simulate(sc).dataset
    th = 4 * 40 * ds.theta.values[..., None] - np.array([0.0, 2 * np.pi / 3, -2 * np.pi / 3])
    v = ds.v_phase.values
    ud = (2 / 3) * np.sum(v * np.cos(th), axis=-1)
    uq = -(2 / 3) * np.sum(v * np.sin(th), axis=-1)
    assert np.allclose(ud, ds.u_d.values, atol=1e-9 * 160) and np.allclose(uq, ds.u_q.values, atol=1e-9 * 160)
    if controller["type"] == "dsmc":
        assert np.array_equal(v, 120.0 * ds.switch.values)


def _run_raw(sc, chunks, generic=False):
    """The final state of a scenario run by fj_step in the given chunk sizes (optionally on the n-joint path)."""
    from flexjoint.core._core import lib
    from flexjoint.core.build import _Built

    b = _Built(sc, record=False)
    if generic:
        b.m.path = lib.FJ_PATH_GENERIC
    for n in chunks:
        assert lib.fj_step(b.m, b.d, n) == lib.FJ_OK
    nx = 8 * sc.plant.n
    return np.array([b.d.x[i] for i in range(nx)]), b.d.acc[0].n_transitions, b.d.acc[0].e_inv


@pytest.mark.parametrize("dead_time", [0.0, 1e-6])
def test_pwm_chunked_stepping_and_the_n_joint_path_are_bit_identical(dead_time):
    """The PWM state lives in fj_data: chunks of 1, 7 and the rest end bit-identical to one call; the n-joint path
    (FJ_PATH_GENERIC) gives the planar fast path's result to rounding (the planar path shares trig between stages)."""
    from flexjoint.config import presets

    sc = presets.paper_scenario("b", "foc", duration=0.002)
    sc = with_inverter(sc, dead_time=dead_time)
    n = sc.settings.n_samples
    one = _run_raw(sc, [n])
    chunked = _run_raw(sc, [1, 7, 25, n - 33])
    assert np.array_equal(one[0], chunked[0]) and one[1:] == chunked[1:]
    gen = _run_raw(sc, [n], generic=True)
    assert np.allclose(gen[0], one[0], rtol=1e-9, atol=1e-12) and gen[1] == one[1]


def test_the_configuration_example_of_docs_drives_md_is_valid():
    import re
    import tomllib
    from pathlib import Path

    from flexjoint.config import presets

    text = (Path(__file__).resolve().parents[1] / "docs" / "drives.md").read_text()
    block = tomllib.loads(re.findall(r"```toml\n(.*?)```", text, flags=re.S)[0])
    ctrl, inv = block["controllers"][0], block["plant"]["joints"][0]["inverter"]
    sc = presets.paper_scenario("b", "pd", duration=0.001).with_updates(controllers=[ctrl, ctrl])
    sc = with_inverter(sc, **inv)
    assert sc.controllers[0].type == "foc" and sc.controllers[0].pd.k_p == 1.0
    assert sc.plant.joints[1].inverter.kind == "pwm" and sc.plant.joints[1].inverter.f_pwm == 20000.0
    fj.simulate(sc)


def test_back_emf_feed_forward_and_decoupling_cut_the_current_error_on_a_moving_rotor():
    """Paper case b with i_q* = tau_d / (gamma k_t) (outer = ff): with the feed-forward (design lambda0 = the
    motor's) the RMS of i_q - i_q* is several times smaller than without it (lambda0 = 0 in the design)."""
    from flexjoint.config import presets

    def err(lam):
        sc = presets.paper_scenario("b", "foc", duration=0.1, record_rate=4e4)
        c = dict(sc.controllers[0].model_dump(), outer="ff", lambda0=lam)
        ds = fj.simulate(sc.with_updates(controllers=[c, c])).dataset
        keep = ds.time.values > 0.02
        assert np.max(np.abs(ds.emf.values[keep])) > 1.0  # the rotor moves: a back-EMF of volts
        return np.sqrt(((ds.i_q - ds.i_q_ref).values[keep] ** 2).mean(axis=0))

    with_ff, without = err(None), err(0.0)
    assert np.all(with_ff < 0.3 * without), (with_ff, without)


@pytest.mark.parametrize("kind", ["pwm_averaged", "pwm"])
def test_dead_time_leaves_a_leg_held_on_a_rail_at_the_rail(kind):
    """A leg with duty 0 or 1 has no edge, so no dead time: its terminal voltage stays -U0 or +U0 in both PWM
    models, never beyond the bus (the averaged model used to apply the dead-time error to it: 129.6 V on a 120 V
    bus); the switching leg keeps its error."""
    duty = [1.0, 0.5, 0.0]
    sc = locked(dict(type="open_pwm", duty=duty), 0.002, L=1e4, i_d=I_D0, i_q=I_Q0, theta_e0=THETA0,
                dead_time=2e-6, kind=kind)
    v = fj.simulate(sc).dataset.v_phase.values[:, 0, :]
    assert np.all(np.abs(v) <= 120.0 * (1 + 1e-12)), np.abs(v).max()
    assert np.allclose(v[:, 0].mean(), 120.0, rtol=1e-9) and np.allclose(v[:, 2].mean(), -120.0, rtol=1e-9)
    e_mid = -np.sign(_phase_currents(I_D0, I_Q0, THETA0)[1]) * 2e-6 * F_PWM * 2 * 120.0
    assert abs(v[:, 1].mean() / e_mid - 1.0) < 0.01, (v[:, 1].mean(), e_mid)


def test_a_pwm_drive_reports_the_updates_its_modulator_clipped():
    """dq_clipped_fraction of a PWM drive is the fraction of its updates whose command the modulator clipped: 1 for a
    command far outside the voltage hexagon at every update, 0 for one inside (it was 0 for PWM drives in every
    case before)."""
    big = fj.simulate(locked(open_pwm(u_q=400.0), 0.001)).dataset.dq_clipped_fraction.values
    small = fj.simulate(locked(open_pwm(u_q=10.0), 0.001)).dataset.dq_clipped_fraction.values
    assert np.all(big == 1.0) and np.all(small == 0.0), (big, small)
