"""Bad input is rejected with flexjoint.ConfigError naming the field (dotted path), the value and what is allowed;
a run whose state goes non-finite raises flexjoint.SimulationDiverged carrying the time and the state."""

from __future__ import annotations

import math

import numpy as np
import pytest

import flexjoint as fj
from conftest import scenario

NAN = float("nan")


def rejected(**kw) -> str:
    with pytest.raises(fj.ConfigError) as ei:
        scenario(**kw)
    return str(ei.value)


@pytest.mark.parametrize("kw, path, allowed, unit", [
    (dict(joint=dict(J=0.0)), "plant.joints.0.J = 0.0", "> 0", "[kg m^2]"),
    (dict(joint=dict(J=-1.5)), "plant.joints.1.J = -1.5", "> 0", "[kg m^2]"),
    (dict(joint=dict(k=-10.0)), "plant.joints.0.k = -10.0", "> 0", "[N m/rad]"),
    (dict(joint=dict(motor=dict(L=0.0))), "plant.joints.0.motor.L = 0.0", "> 0", "[H]"),
    (dict(settings=dict(sample_time=0.0)), "settings.sample_time = 0.0", "> 0", "[s]"),
    (dict(settings=dict(sample_time=-1e-6)), "settings.sample_time = -1e-06", "> 0", "[s]"),
    (dict(settings=dict(n_sub=0)), "settings.n_sub = 0", ">= 1 and <= 1000", ""),
    (dict(arm=dict(M2=0.0)), "plant.arm.M2 = 0.0", "> 0", "[kg]"),
])
def test_non_positive_parameters_name_field_value_and_range(kw, path, allowed, unit):
    msg = rejected(**kw)
    assert path in msg, msg
    assert f"allowed: {allowed}" in msg, msg
    assert unit in msg, msg


@pytest.mark.parametrize("kw, path", [
    (dict(joint=dict(k=NAN)), "plant.joints.0.k = nan"),
    (dict(joint=dict(motor=dict(R=math.inf))), "plant.joints.0.motor.R = inf"),
    (dict(arm=dict(g=NAN)), "plant.arm.g = nan"),
    (dict(initial=dict(q=[NAN, 0.0])), "initial.q.0 = nan"),
    (dict(settings=dict(duration=NAN)), "settings.duration = nan"),
])
def test_nan_and_inf_are_rejected(kw, path):
    msg = rejected(**kw)
    assert path in msg and "NaN and Inf are not allowed" in msg, msg
    assert "allowed: a finite number" in msg


def test_nan_message_also_gives_the_range():
    assert "allowed: a finite number > 0 (joint stiffness [N m/rad])" in rejected(joint=dict(k=NAN))


def test_unknown_field_is_named_and_the_known_ones_listed():
    msg = rejected(joint=dict(stiffness=1e4))
    assert "plant.joints.0.stiffness: unknown field" in msg
    assert "allowed fields here: k, J, gamma" in msg
    msg = rejected(settings=dict(sampletime=1e-6))
    assert "settings.sampletime: unknown field" in msg and "sample_time" in msg
    msg = rejected(controllers=[dict(type="dsmc", kapa=1.0), dict(type="dsmc")])
    assert "controllers.0.kapa: unknown field" in msg and "kappa" in msg


def test_unknown_controller_and_reference_types():
    msg = rejected(controllers=[dict(type="pid"), dict(type="pd")])
    assert "controllers.0.type = 'pid': unknown controller type" in msg
    assert "'pd', 'dsmc', 'sme', 'open_switch', 'open_dq'" in msg
    msg = rejected(controllers=[dict(type="pd"), dict(k_p=3.0)])
    assert "controllers.1.type: missing" in msg and "'dsmc'" in msg
    msg = rejected(references=[dict(type="step"), dict(type="ramp")])
    assert "references.1.type = 'ramp': unknown reference type" in msg
    assert "'step', 'sine', 'samples'" in msg


def test_bad_controller_gain_is_named():
    msg = rejected(controllers=[dict(type="dsmc", c1=-200.0), dict(type="dsmc")])
    assert "controllers.0.c1 = -200.0" in msg and "allowed: > 0" in msg


def test_every_problem_is_reported_at_once():
    msg = rejected(joint=dict(J=0.0, motor=dict(L=-1.0)), settings=dict(sample_time=0.0))
    for path in ("plant.joints.0.J", "plant.joints.1.motor.L", "settings.sample_time"):
        assert path in msg


def test_toml_file_with_errors(tmp_path):
    good = scenario().to_toml()
    assert fj.Scenario.from_toml(good) == scenario()
    bad = good.replace("J = 1.5", "J = -1.5", 1).replace("[settings]", "[settings]\nsampel_time = 1e-6", 1)
    p = tmp_path / "bad.toml"
    p.write_text(bad)
    with pytest.raises(fj.ConfigError) as ei:
        fj.Scenario.load(p)
    msg = str(ei.value)
    assert str(p) in msg
    assert "plant.joints.0.J = -1.5" in msg and "allowed: > 0" in msg and "[kg m^2]" in msg
    assert "settings.sampel_time: unknown field" in msg
    # not TOML at all, and a missing file
    p.write_text("plant = [[[")
    with pytest.raises(fj.ConfigError, match="not valid TOML"):
        fj.Scenario.load(p)
    with pytest.raises(fj.ConfigError, match="not found"):
        fj.Scenario.load(tmp_path / "nope.toml")


def test_config_error_is_a_value_error():
    with pytest.raises(ValueError):
        scenario(joint=dict(J=0.0))


def diverging():
    """A tiny inductance (1 uH) with a huge sample time (1 ms): h R / L = 680, far outside RK4's stability region,
    so the currents grow by orders of magnitude per sample until they overflow."""
    return scenario(joint=dict(motor=dict(L=1e-6)), controllers=[dict(type="open_dq", u_q=20.0)] * 2,
                    settings=dict(duration=1.0, sample_time=1e-3))


def test_divergence_raises_with_time_and_state():
    sc = diverging()
    with pytest.raises(fj.SimulationDiverged) as ei:
        fj.simulate(sc)
    e = ei.value
    T_s = sc.settings.sample_time
    assert 0.0 < e.t < sc.settings.duration
    assert abs(e.t / T_s - round(e.t / T_s)) < 1e-9  # at a sample instant
    names = ["q", "q_dot", "theta", "theta_dot", "i_d", "i_q"]
    assert list(e.state) == names and list(e.last_finite_state) == names
    bad = np.concatenate([e.state[k] for k in names])
    prev = np.concatenate([e.last_finite_state[k] for k in names])
    assert not np.all(np.isfinite(bad))
    assert np.all(np.isfinite(prev))
    assert f"t = {e.t:.9g} s" in str(e)
    assert isinstance(e, fj.FlexjointError) and isinstance(e, RuntimeError)


def test_divergence_time_is_the_first_non_finite_sample():
    """Re-run in the C engine: the state is finite at the sample before e.t (and equals last_finite_state), and
    one more sample makes fj_run stop with FJ_ENONFINITE (2) at e.t."""
    from conftest import built
    from flexjoint.core._core import lib

    sc = diverging()
    with pytest.raises(fj.SimulationDiverged) as ei:
        fj.simulate(sc)
    b = built(sc, record=False)
    T_s = sc.settings.sample_time
    k_fail = int(round(ei.value.t / T_s))
    assert lib.fj_step(b.m, b.d, k_fail - 1) == 0
    x = np.array([b.d.x[i] for i in range(12)])
    assert np.all(np.isfinite(x))
    np.testing.assert_array_equal(x[10:12], ei.value.last_finite_state["i_q"])
    assert lib.fj_step(b.m, b.d, 1) == 2
    assert b.d.fail_t == ei.value.t


def test_stable_runs_do_not_raise():
    """The same plant at a sample time inside RK4's stability region runs fine (so divergence is not spurious)."""
    sc = scenario(joint=dict(motor=dict(L=1e-6)), controllers=[dict(type="open_dq", u_q=20.0)] * 2,
                  settings=dict(duration=1e-4, sample_time=1e-7))
    res = fj.simulate(sc)
    assert np.all(np.isfinite(res.dataset.i_q.values))
