"""The motors' thermal network (docs/thermal.md): its closed forms, the plant's thermal stage against the same C step
fed with the plant's own currents, R(T_w) and k_t(T_m) acting on the electrical model, nothing changed without a
network, and the refusals of bad thermal data."""

import math

import numpy as np
import pytest

import flexjoint as fj
from flexjoint.config.plant import Thermal
from flexjoint.core._core import ffi, lib
from flexjoint.core.feasibility import CThermal
from flexjoint.errors import ConfigError

#: the EC 45 flat's thermal data (docs/task.md §2), copper's alpha off unless a test turns it on
EC45 = dict(R_th1=6.64, R_th2=2.55, tau_w=43.1, tau_m=127.0, T_max=125.0)


def two_node_response(t, P, R1, R2, tau_w, tau_m):
    """The two-node network's rises (winding, housing) from ambient under a constant loss P, by its eigenvectors
    (an independent oracle: numpy's eig, not the C step's projectors)."""
    A = np.array([[-1 / tau_w, 1 / tau_w], [R2 / (R1 * tau_m), -(R1 + R2) / (R1 * tau_m)]])
    b = np.array([R1 / tau_w, 0.0])
    lam, V = np.linalg.eig(A)
    x_inf = -np.linalg.solve(A, b * P)
    c = np.linalg.solve(V, -x_inf)
    return (V @ (c[:, None] * np.exp(np.outer(lam, t)))).T + x_inf


# ---------------------------------------------------------------------------------------------- closed forms
def test_constant_loss_gives_the_two_node_analytic_response_within_1e_9():
    th = Thermal(**EC45, alpha_R=0.0)
    R, I, dt = 1.2, 2.0, 1e-3
    net = CThermal(th, R, dt)
    N = 600_000  # 600 s, four times the slower eigenvalue's time constant (150 s)
    T_w, T_h, s = net.run(np.full(N, I * I))
    x = two_node_response(np.arange(N) * dt, 1.5 * R * I * I, 6.64, 2.55, 43.1, 127.0)
    err_w = np.max(np.abs((T_w - 25.0) - x[:, 0])) / np.max(x[:, 0])
    err_h = np.max(np.abs((T_h - 25.0) - x[:, 1])) / np.max(x[:, 1])
    assert err_w < 1e-9 and err_h < 1e-9, (err_w, err_h)
    # the steady state (3000 s more, in steps of 1 s) is (R_th1 + R_th2) P over ambient
    s = CThermal(th, R, 1.0).run(np.full(3000, I * I), state=s)[2]
    assert s["T_w"] - 25.0 == pytest.approx((6.64 + 2.55) * 1.5 * R * I * I, rel=1e-6)


def test_the_step_is_exact_whatever_its_length():
    """A held loss is integrated exactly: 1000 steps of 1 ms end where one step of 1 s does (to rounding)."""
    th = Thermal(**EC45, alpha_R=0.0)
    a = CThermal(th, 1.0, 1e-3).run(np.full(1000, 4.0))[2]
    b = CThermal(th, 1.0, 1.0).run(np.full(1, 4.0))[2]
    assert a["T_w"] == pytest.approx(b["T_w"], rel=1e-13) and a["T_h"] == pytest.approx(b["T_h"], rel=1e-13)


def test_continuous_current_with_R_of_T_holds_the_winding_at_T_max_within_0_1_percent():
    """I_c^2 = dT / [(R_th1 + R_th2) R_0 (1 + alpha dT)] with R_0 = (3/2) R (the dq loss (3/2) R i^2), dT = T_max -
    T_a, T_ref = T_a = 25 C: held for ever, the winding settles at T_max."""
    th = Thermal(**EC45)  # alpha_R = 0.0039, copper
    R = 1.535  # the EC 45 flat 48 V winding per phase [ohm]
    dT = 125.0 - 25.0
    I_c = math.sqrt(dT / ((6.64 + 2.55) * 1.5 * R * (1 + 0.0039 * dT)))
    assert th.continuous_current(R) == pytest.approx(I_c, rel=1e-12)
    net = CThermal(th, R, 0.5)
    T_w, _, s = net.run(np.full(8000, I_c ** 2))  # 4000 s, 20 slow time constants
    assert abs(s["T_w"] - 125.0) / dT < 1e-3, s["T_w"]
    # the periodic steady state of the held current is that point (its fixed point, solved directly)
    T_w0, T_h0 = net.periodic(np.full(1, I_c ** 2))
    assert T_w0 == pytest.approx(125.0, abs=1e-9)
    # and 10 % more current overheats it: no longer feasible
    assert net.periodic(np.full(1, 1.21 * I_c ** 2))[0] > 125.0 + 20.0


def test_one_node_time_to_T_max_under_overload_within_0_1_percent():
    """One node (no housing): T_w = T_a + dT_end (1 - e^(-t/tau_w)), so T_max is reached at
    t = -tau_w ln(1 - dT_max / dT_end)."""
    th = Thermal(R_th1=6.64, tau_w=43.1, T_max=125.0, alpha_R=0.0)
    R, I = 1.535, 3.0  # dT_end = 6.64 * 1.5 * 1.535 * 9 = 137.6 K > 100 K
    dT_end = 6.64 * 1.5 * R * I * I
    t_ref = -43.1 * math.log(1 - 100.0 / dT_end)
    _, _, s = CThermal(th, R, 0.01).run(np.full(20_000, I * I))
    assert s["over"] and abs(s["t_over"] - t_ref) / t_ref < 1e-3, (s["t_over"], t_ref)
    assert abs(s["t_over"] - t_ref) / t_ref < 1e-6  # the crossing is interpolated inside its step


def test_periodic_steady_state_is_the_fixed_point_of_a_period_and_the_limit_of_many():
    th = Thermal(**EC45)
    net = CThermal(th, 1.535, 1e-2)
    t = np.arange(250) * 1e-2  # a 2.5 s duty cycle: 1 s at 3 A, the rest at 0.5 A
    i2 = np.where(t < 1.0, 9.0, 0.25)
    T_w0, T_h0 = net.periodic(i2)
    _, _, s = net.run(i2, state=net.start(T_w0, T_h0))
    assert s["T_w"] == pytest.approx(T_w0, abs=1e-9) and s["T_h"] == pytest.approx(T_h0, abs=1e-9)
    s = net.start()
    for _ in range(2000):  # 5000 s from cold
        _, _, s = net.run(i2, state=s)
    assert s["T_w"] == pytest.approx(T_w0, abs=1e-6)


def test_a_thermal_runaway_has_no_periodic_steady_state():
    th = Thermal(R_th1=50.0, tau_w=10.0, T_max=200.0, alpha_R=0.01)
    # loss slope dP/dT = 1.5 R alpha i^2 = 1.5 * 10 * 0.01 * 9 = 1.35 W/K > 1 / R_th1 = 0.02 W/K: runaway
    with pytest.raises(ConfigError, match="thermal runaway"):
        CThermal(th, 10.0, 0.1).periodic(np.full(10, 9.0))


# ---------------------------------------------------------------------------------------------- in the plant
def _held_d_current(u_d=6.8, thermal=None, duration=0.02, T_s=1e-5, record_rate=None, **settings):
    """The paper's plant with an open-loop d voltage on both joints, started at the steady current u_d / R (the
    rotor at rest, no torque): a constant copper loss (3/2) u_d^2 / R while R does not change."""
    R = 0.68
    joints = [dict(motor=dict(thermal=thermal)) if thermal else {} for _ in range(2)]
    return fj.Scenario.build(dict(
        plant=dict(joints=joints), controllers=[dict(type="open_dq", u_d=u_d)] * 2,
        references=[dict(type="step", amplitude=0.0)] * 2,
        initial=dict(i_d=[u_d / R, u_d / R]),
        settings=dict(duration=duration, sample_time=T_s, t_steady=0.0, record_rate=record_rate or 1 / T_s,
                      **settings)))


def test_the_plant_advances_each_network_by_the_same_step_fed_with_its_own_currents():
    th = dict(R_th1=0.5, R_th2=0.8, tau_w=0.05, tau_m=0.4, T_max=300.0)  # fast, to see the feedback in 0.02 s
    sc = fj.paper_scenario("a", "dsmc", duration=0.02, t_steady=0.0, record_rate=1e6)
    sc = sc.with_updates(plant=dict(joints=[dict(motor=dict(thermal=th))] * 2))
    ds = fj.simulate(sc).dataset
    for j in range(2):
        jj = j + 1
        i2 = ds.i_d.sel(joint=jj).values ** 2 + ds.i_q.sel(joint=jj).values ** 2
        i2_end = np.append(i2[1:], ds.final_i_d.values[j] ** 2 + ds.final_i_q.values[j] ** 2)
        net = CThermal(sc.plant.joints[j].motor.thermal, sc.plant.joints[j].motor.R, sc.settings.sample_time)
        T_w, T_h, s = net.run(0.5 * (i2 + i2_end))
        assert np.array_equal(T_w, ds.T_w.sel(joint=jj).values)  # bit for bit: the same C step
        assert np.array_equal(T_h, ds.T_h.sel(joint=jj).values)
        assert s["T_w"] == float(ds.final_T_w.values[j]) and s["T_w_peak"] == float(ds.peak_T_w.values[j])
    assert float(ds.peak_T_w.max()) > 25.05  # the currents of the step heat the windings


def test_without_alpha_the_network_leaves_the_electrics_bit_for_bit_and_without_it_no_thermal_variables():
    sc = fj.paper_scenario("a", "dsmc", duration=0.01, t_steady=0.0)
    a = fj.simulate(sc).dataset
    th = dict(EC45, alpha_R=0.0)
    b = fj.simulate(sc.with_updates(plant=dict(joints=[dict(motor=dict(thermal=th))] * 2))).dataset
    for v in ("tau", "i_d", "i_q", "u_d", "u_q", "switch", "final_theta", "energy_loss", "rms_error_full"):
        assert np.array_equal(a[v].values, b[v].values), v
    assert "T_w" not in a and "peak_T_w" not in a and "T_w" in b
    c = fj.simulate(sc.with_updates(plant=dict(joints=[dict(motor=dict(thermal=dict(EC45)))] * 2))).dataset
    assert not np.array_equal(a.i_q.values, c.i_q.values)  # with copper's alpha, R rises and the currents change


def test_a_joint_without_a_network_has_nan_temperatures():
    sc = _held_d_current(thermal=None).with_updates(
        plant=dict(joints=[dict(motor=dict(thermal=dict(R_th1=1.0, tau_w=1.0, T_max=200.0))), {}]))
    ds = fj.simulate(sc).dataset
    assert np.all(np.isfinite(ds.T_w.sel(joint=1).values)) and np.all(np.isnan(ds.T_w.sel(joint=2).values))
    assert math.isnan(float(ds.peak_T_w.sel(joint=2))) and math.isfinite(float(ds.peak_T_w.sel(joint=1)))


def test_the_plant_reaches_T_max_at_the_one_node_closed_form_time():
    """A constant loss in the plant (a held d current, R constant with alpha_R = 0) heats a one-node winding; it
    reaches T_max at -tau_w ln(1 - dT_max / dT_end), dT_end = R_th1 (3/2) u_d^2 / R, within 0.1 %."""
    u_d, R = 6.8, 0.68
    th = dict(R_th1=1.0, tau_w=0.1, T_max=85.0, alpha_R=0.0)
    ds = fj.simulate(_held_d_current(u_d, th, duration=0.2, T_s=2e-5, record_rate=1000.0)).dataset
    dT_end = 1.0 * 1.5 * u_d ** 2 / R
    t_ref = -0.1 * math.log(1 - 60.0 / dT_end)
    for j in range(2):
        t = float(ds.time_to_T_max.values[j])
        assert abs(t - t_ref) / t_ref < 1e-3, (t, t_ref)
    # the response is the closed form throughout (constant loss, exact step)
    t = ds.time.values
    T_ref = 25.0 + dT_end * (1 - np.exp(-t / 0.1))
    assert np.max(np.abs(ds.T_w.sel(joint=1).values - T_ref)) / dT_end < 1e-9


def test_the_resistance_follows_the_winding_temperature():
    """A voltage-driven winding with copper's alpha: as it warms its current falls to u_d / R(T_w)."""
    u_d, R = 6.8, 0.68
    th = dict(R_th1=1.0, tau_w=0.3, T_max=300.0)  # alpha_R = 0.0039
    ds = fj.simulate(_held_d_current(u_d, th, duration=3.0, T_s=1e-4, record_rate=100.0)).dataset
    T_w = float(ds.final_T_w.values[0])
    assert T_w > 80.0
    i_expected = u_d / (R * (1 + 0.0039 * (T_w - 25.0)))
    # settled (10 thermal time constants): the current is u_d / R(T_w) of the final temperature
    assert float(ds.final_i_d.values[0]) == pytest.approx(i_expected, rel=1e-6)
    assert float(ds.final_i_d.values[0]) < 0.9 * u_d / R


def test_the_torque_constant_falls_with_the_housing_temperature():
    """alpha_k: a blocked link, a held q voltage: at rest the joint torque is gamma k_t kappa(T_h) u_q / R(T_w)."""
    th = dict(R_th1=0.5, R_th2=0.5, tau_w=0.02, tau_m=0.05, T_max=400.0, T_ambient=120.0, alpha_R=0.0,
              alpha_k=-0.002)
    u_q = 3.4
    sc = fj.Scenario.build(dict(
        plant=dict(arm=dict(kind="external", n=1), joints=[dict(k_v=0.0, k_c=0.0, k_omega=50.0,
                                                                motor=dict(thermal=th))]),
        controllers=[dict(type="open_dq", u_q=u_q)], references=[dict(type="step", amplitude=0.0)],
        settings=dict(duration=3.0, sample_time=5e-5, t_steady=0.0, record_rate=100.0)))
    ds = fj.simulate(sc).dataset  # the back-EMF damps the motor side: it settles in about 1 s
    jp = sc.plant.joints[0]
    k_t = 1.5 * jp.motor.P * jp.motor.lambda0
    kappa = 1 - 0.002 * (float(ds.final_T_h.values[0]) - 25.0)
    assert kappa < 0.9
    tau_expected = jp.gamma * k_t * kappa * u_q / jp.motor.R
    assert float(ds.tau.values[-1, 0]) == pytest.approx(tau_expected, rel=1e-4)


# ---------------------------------------------------------------------------------------------- bad data
@pytest.mark.parametrize("change, words", [
    (dict(R_th1=None), ["R_th1", "missing"]),
    (dict(tau_w=-1.0), ["tau_w = -1.0", "out of range", "> 0"]),
    (dict(R_th1=float("nan")), ["R_th1", "nan"]),
    (dict(tau_m=None), ["R_th2 = 2.55 without thermal.tau_m", "both, or neither"]),
    (dict(T_max=20.0), ["T_max = 20.0", "> T_ambient = 25.0"]),
    (dict(alpha_R=0.02), ["alpha_R = 0.02", "<= 0.01"]),
    (dict(alpha_k=0.001), ["alpha_k = 0.001", "<= 0"]),
    (dict(R_th3=1.0), ["R_th3", "unknown"]),
])
def test_bad_thermal_data_is_refused_naming_the_field_the_value_and_the_range(change, words):
    th = dict(EC45)
    for k, v in change.items():
        if v is None:
            th.pop(k)
        else:
            th[k] = v
    sc = fj.paper_scenario("a", "dsmc", duration=0.001)
    with pytest.raises(ConfigError) as e:
        sc.with_updates(plant=dict(joints=[dict(motor=dict(thermal=th)), {}]))
    msg = str(e.value)
    assert "plant.joints.0.motor.thermal" in msg, msg
    for w in words:
        assert w.lower() in msg.lower(), (w, msg)


def test_the_core_refuses_bad_thermal_data_naming_the_field():
    p = ffi.new("fj_thermal *")
    p.kind = lib.FJ_THERMAL_TWO
    p.R_th1, p.R_th2, p.tau_w, p.tau_m, p.T_max, p.T_ambient, p.T_ref, p.T_w0, p.T_h0 = \
        1.0, 1.0, 1.0, -3.0, 100.0, 25.0, 25.0, 25.0, 25.0
    err = ffi.new("fj_error *")
    assert lib.fj_thermal_check(p, 3, err) == lib.FJ_EARG
    assert ffi.string(err.field).decode() == "joint[3].thermal.tau_m (must be a finite number > 0)"
    assert err.value == -3.0
    p.tau_m, p.T_max = 1.0, 20.0
    assert lib.fj_thermal_check(p, 0, err) == lib.FJ_EARG
    assert "T_max" in ffi.string(err.field).decode()
    p.kind = 7
    assert lib.fj_thermal_check(p, 0, err) == lib.FJ_EKIND
