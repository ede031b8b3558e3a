"""The sensing layer (csrc/sense/fj_sensor.c, flexjoint.config.sensing): statistics of every sensor against its parameters
(many readings through the C sensor functions), determinism per seed, the engine pipeline against independent
oracles (encoder torque, delay), and bit-identity of ideal sensing with no sensing at all."""

import math

import numpy as np
import pytest

import flexjoint as fj
from flexjoint.core._core import ffi, lib
from flexjoint.config.sensing import Sensing, preset

N = 40000  # readings per statistic: relative std error of a std estimate ~ 1/sqrt(2N) = 0.35 %


def sensing_struct(**kw):
    p = ffi.new("fj_sensing *")
    p.kind = 1
    for k, v in kw.items():
        if k in ("i_offset", "i_gain"):
            for i in range(3):
                getattr(p, k)[i] = v[i]
        else:
            setattr(p, k, v)
    return p


def state(seed=1):
    s = ffi.new("fj_sensor_state *")
    lib.fj_rng_seed(s, seed)
    return s


def test_normal_generator_moments():
    s = state(7)
    x = np.array([lib.fj_rng_normal(s) for _ in range(N)])
    assert abs(x.mean()) < 4 / math.sqrt(N)
    assert abs(x.std() - 1.0) < 0.02
    kurt = np.mean(((x - x.mean()) / x.std()) ** 4)
    assert abs(kurt - 3.0) < 0.15
    u = np.array([lib.fj_rng_uniform(s) for _ in range(N)])
    assert u.min() > 0.0 and u.max() < 1.0 and abs(u.mean() - 0.5) < 0.01


@pytest.mark.parametrize("bits", [10, 19])
def test_encoder_quantization(bits):
    """Q(x) = floor(x / s) s, s = 2 pi / 2^bits: error in (-s, 0], uniform (mean -s/2, std s/sqrt(12))."""
    step = 2 * math.pi / 2**bits
    rng = np.random.default_rng(3)
    x = rng.uniform(-4.0, 4.0, N)
    q = np.array([lib.fj_encoder_read(bits, float(v)) for v in x])
    e = q - x
    assert np.all(e <= 0) and np.all(e > -step * (1 + 1e-9))
    np.testing.assert_allclose(q / step, np.round(q / step), atol=1e-6)
    assert abs(e.mean() + step / 2) < 0.02 * step
    assert abs(e.std() - step / math.sqrt(12)) < 0.02 * step


def test_torque_sensor_noise_bias_resolution():
    std, bias, res = 0.3, 0.7, 0.05
    p = sensing_struct(torque=1, tau_std=std, tau_bias=bias, tau_res=res)
    s = state(11)
    tau = 12.345
    r = np.array([lib.fj_torque_sensor_read(p, s, tau) for _ in range(N)])
    np.testing.assert_allclose(r / res, np.round(r / res), atol=1e-6)  # on the resolution grid
    assert abs(r.mean() - (tau + bias)) < 4 * std / math.sqrt(N) + res / 10
    # quantization adds res^2/12 to the variance
    assert abs(r.std() - math.sqrt(std**2 + res**2 / 12)) < 0.02 * std
    # no noise, no resolution: exact
    p0 = sensing_struct(torque=1, tau_std=0.0, tau_bias=0.0, tau_res=0.0)
    assert lib.fj_torque_sensor_read(p0, s, tau) == tau


def test_phase_current_adc_grid_noise_offset_gain_clip():
    R, bits, std = 60.0, 12, 0.06
    D = 2 * R / 2**bits
    # offsets and gains large enough that (1 + g) i + o and (1 + g)(i + o) differ by far more than the tolerance
    p = sensing_struct(current=1, i_std=std, i_range=R, i_bits=bits, i_offset=[2.0, -1.5, 0.0],
                       i_gain=[0.05, 0.0, -0.08])
    s = state(5)
    for k, i in [(0, 10.0), (1, -25.0), (2, 3.3)]:
        r = np.array([lib.fj_phase_current_read(p, s, k, i) for _ in range(N)])
        codes = (r + R) / D - 0.5
        np.testing.assert_allclose(codes, np.round(codes), atol=1e-6)  # bin centres
        expect = (1 + p.i_gain[k]) * i + p.i_offset[k]
        assert abs(r.mean() - expect) < 4 * std / math.sqrt(N) + D / 20
        assert abs(r.std() - math.sqrt(std**2 + D**2 / 12)) < 0.03 * std
    # clipping at the range: readings never leave [-R, R]
    p1 = sensing_struct(current=1, i_std=0.0, i_range=R, i_bits=bits)
    assert lib.fj_phase_current_read(p1, s, 0, 500.0) == pytest.approx(R - D / 2)
    assert lib.fj_phase_current_read(p1, s, 0, -500.0) == pytest.approx(-R + D / 2)


def test_current_measure_clarke_park():
    """i_d, i_q back from three ideal-ish ADC readings (24 bits, no noise) with the true angle; with an angle
    error delta the measured vector is the true one rotated by -delta."""
    p = sensing_struct(current=1, i_std=0.0, i_range=100.0, i_bits=24)
    s = state(1)
    idm, iqm = ffi.new("double *"), ffi.new("double *")
    rng = np.random.default_rng(9)
    for _ in range(50):
        i_d, i_q, th, dlt = rng.uniform(-40, 40), rng.uniform(-40, 40), rng.uniform(-10, 10), rng.uniform(-0.3, 0.3)
        lib.fj_current_measure(p, s, i_d, i_q, math.cos(th), math.sin(th), math.cos(th), math.sin(th), idm, iqm)
        assert idm[0] == pytest.approx(i_d, abs=1e-4) and iqm[0] == pytest.approx(i_q, abs=1e-4)
        thm = th + dlt
        lib.fj_current_measure(p, s, i_d, i_q, math.cos(th), math.sin(th), math.cos(thm), math.sin(thm), idm, iqm)
        c, sn = math.cos(dlt), math.sin(dlt)
        assert idm[0] == pytest.approx(c * i_d + sn * i_q, abs=1e-4)
        assert iqm[0] == pytest.approx(-sn * i_d + c * i_q, abs=1e-4)


# ------------------------------------------------------------------------------------------- engine pipeline
def short(controller="dsmc", duration=0.004, **settings):
    return fj.paper_scenario("a", controller, duration=duration, **settings)


def with_sensing(sc, sensing):
    return sc.with_updates(sensing=[s.model_dump() if hasattr(s, "model_dump") else s for s in sensing])


def test_ideal_sensing_is_bit_identical_to_no_sensing():
    for ctrl in ("pd", "dsmc", "sme"):
        sc = short(ctrl)
        a = fj.simulate(sc).dataset
        b = fj.simulate(with_sensing(sc, [preset("ideal"), preset("ideal", seed=99)])).dataset
        for v in a.data_vars:
            np.testing.assert_array_equal(a[v].values, b[v].values, err_msg=f"{ctrl}: {v}")


def test_seed_determinism():
    sc = short("dsmc")
    r1 = fj.simulate(with_sensing(sc, [preset("realistic", seed=1)] * 2)).dataset
    r2 = fj.simulate(with_sensing(sc, [preset("realistic", seed=1)] * 2)).dataset
    r3 = fj.simulate(with_sensing(sc, [preset("realistic", seed=2)] * 2)).dataset
    for v in ("tau", "i_d", "i_q", "tau_ddot", "q"):
        np.testing.assert_array_equal(r1[v].values, r2[v].values)
    assert not np.array_equal(r1["i_d"].values, r3["i_d"].values)
    assert not np.array_equal(r1["theta"].values, r3["theta"].values)


def open_loop(sensing, duration=0.002):
    """Open-loop dq drive (the measurements do not act on the plant), recorded every sample."""
    sc = fj.Scenario.build(dict(
        controllers=[dict(type="open_dq", u_q=80.0, u_d=10.0), dict(type="open_dq", u_q=-60.0)],
        references=[dict(type="step", amplitude=0.0)] * 2,
        settings=dict(duration=duration, record_rate=1e6),
        sensing=[s.model_dump() for s in sensing],
    ))
    return fj.simulate(sc).dataset


def test_encoder_torque_matches_oracle():
    """tau_m = k (Q(theta) - Q(q)) with Q = floor to 2 pi / 2^bits, bits 18 (link) and 20 (motor)."""
    s = Sensing(torque=dict(source="encoders"), encoders=dict(link_bits=18, motor_bits=20))
    ds = open_loop([s, s], duration=0.01)
    k = 10000.0
    Q = lambda x, b: np.floor(x / (2 * np.pi / 2**b)) * (2 * np.pi / 2**b)  # noqa: E731
    expect = k * (Q(ds.theta.values, 20) - Q(ds.q.values, 18))
    np.testing.assert_allclose(ds.tau_meas.values, expect, rtol=0, atol=1e-9)
    assert np.unique(np.round(ds.tau_meas.values[:, 0], 9)).size > 3  # the torque moves through several counts
    # the recorded tau is the plant's true torque, whatever the sensors
    np.testing.assert_allclose(ds.tau.values, k * (ds.theta.values - ds.q.values), rtol=1e-12, atol=1e-9)


def test_delay_shifts_the_measurement_by_one_sample():
    s0 = Sensing(torque=dict(source="sensor", noise_std=0.0, resolution=0.0), currents=dict(source="phase"),
                 seed=4)
    s1 = s0.model_copy(update=dict(delay=1))
    a, b = open_loop([s0, s0]), open_loop([s1, s1])
    np.testing.assert_array_equal(a.q.values, b.q.values)  # open loop: same plant
    np.testing.assert_array_equal(b.tau_meas.values[1:], a.tau_meas.values[:-1])
    np.testing.assert_array_equal(b.tau_meas.values[0], a.tau_meas.values[0])
    np.testing.assert_array_equal(b.tau_dot_meas.values[1:], a.tau_dot_meas.values[:-1])


def test_levant_in_the_loop_estimates_tau_dot():
    """Realistic sensing on a DSMC step: the estimated tau_dot (recorded) follows the true k (theta_dot - q_dot)
    after the transient within a fraction of its range."""
    sc = short("dsmc", duration=0.03)
    ds = fj.simulate(with_sensing(sc, [preset("realistic")] * 2)).dataset
    k = 10000.0
    true = k * (ds.theta_dot - ds.q_dot)
    win = ds.time > 0.01
    err = float(np.sqrt(((ds.tau_dot_meas - true).where(win, drop=True) ** 2).mean()))
    span = float(np.abs(true).max())
    assert np.all(np.isfinite(ds.tau_ddot_meas.values))
    assert err < 0.2 * span, (err, span)


@pytest.mark.parametrize("data,field", [
    (dict(sensing=[{}]), "sensing"),
    (dict(sensing=[{"encoders": {"link_bits": 0}}, {}]), "link_bits"),
    (dict(sensing=[{"currents": {"offset": [0.0, 1.0]}}, {}]), "offset"),
    (dict(sensing=[{"derivatives": {"source": "levant", "order": 1}}, {}]), "order"),
    (dict(sensing=[{"delay": 2}, {}]), "delay"),
    (dict(sensing=[{"derivatives": {"source": "kalman"}}, {}]), "source"),
])
def test_bad_sensing_config(data, field):
    base = short("dsmc").to_dict()
    base.update(data)
    with pytest.raises(fj.ConfigError, match=field):
        fj.Scenario.build(base)


def test_sensing_study_writes_outputs(tmp_path):
    """`flexjoint study sensing` on a 3 ms run of case (a): the CSV has one row per run and joint (3 controllers x
    2 sensings x 2 joints), errors are of the true torque, and the figure and the summary are written."""
    from flexjoint.cli import main

    assert main(["study", "sensing", "--out", str(tmp_path), "--duration", "0.003", "--cases", "a", "--jobs", "2",
                 "--no-progress"]) == 0
    import pandas as pd

    df = pd.read_csv(tmp_path / "sensing_metrics.csv")
    assert len(df) == 12 and set(df.sensing) == {"ideal", "realistic"} and (df.status == "ok").all()
    assert (df[df.sensing == "ideal"].tau_meas_rms == 0).all()  # ideal: measured = true torque
    assert (df[df.sensing == "realistic"].tau_meas_rms > 0).all()
    assert (tmp_path / "sensing_a_k10000.png").stat().st_size > 10000
    assert "How each controller degrades" in (tmp_path / "sensing_summary.md").read_text()
    assert not list(tmp_path.glob(".*.tmp"))


def test_plant_is_driven_by_the_true_angle_whatever_the_sensors():
    """The phase switch states act on the plant through the TRUE rotor angle: an open-loop switched drive gives the
    same plant trajectory with ideal and with realistic (encoder-angle) sensing, while what the controller would see
    (tau_meas) differs."""
    table = [[0.0, 1, -1, -1], [0.002, 1, 1, -1], [0.004, -1, 1, -1], [0.006, -1, 1, 1]]
    base = dict(controllers=[dict(type="open_switch", table=table)] * 2,
                references=[dict(type="step", amplitude=0.0)] * 2, settings=dict(duration=0.008))
    ideal = fj.simulate(fj.Scenario.build(base)).dataset
    real = fj.simulate(fj.Scenario.build(dict(base, sensing=[preset("realistic").model_dump()] * 2))).dataset
    assert float(np.abs(ideal.theta_dot).max()) > 0.5  # the rotor turns, so the encoder angle is off the true one
    for v in ("q", "theta", "i_d", "i_q", "u_d", "u_q", "tau"):
        np.testing.assert_array_equal(real[v].values, ideal[v].values, err_msg=v)
    assert not np.array_equal(real.tau_meas.values, ideal.tau_meas.values)
