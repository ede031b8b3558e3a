"""Drives from data (docs/task.md §2) and the tuning rules (docs/task.md §3): the data sheets' fields into the
model's, the sizing rule by hand, realistic buses and windings on the presets, drive-set files, the rules' closed
forms and the helper that applies them."""

from __future__ import annotations

import math

import numpy as np
import pytest

import flexjoint as fj
from flexjoint import presets
from flexjoint.config import drives, robots, tuning


def test_the_ec45_flat_data_are_consistent():
    """The catalogue values of each winding agree with each other: the no-load speed is U_n / k_t within the no-load
    losses (5 %), and the terminal resistance limits the stall current to about U_n / R (stall torque / k_t)."""
    for w, d in drives.EC45_FLAT.items():
        n0 = d["U_n"] / d["k_t"] * 60 / (2 * math.pi)
        assert abs(n0 - d["n_0"]) / d["n_0"] < 0.05, (w, n0)
        assert abs(d["T_stall"] / d["k_t"] - d["U_n"] / d["R_terminal"]) / (d["U_n"] / d["R_terminal"]) < 0.05


def test_a_sheet_sets_the_models_fields():
    s = drives.ec45_flat_sheet(48, gear_ratio=80.0)
    j = fj.Joint(sheet=s.model_dump())
    assert j.motor.R == pytest.approx(3.07 / 2) and j.motor.L == pytest.approx(1.21e-3 / 2)
    assert 1.5 * j.motor.P * j.motor.lambda0 == pytest.approx(80.8e-3) and j.motor.P == 8
    assert j.J == pytest.approx(80.0 ** 2 * 181e-7) and j.gamma == 80.0
    assert j.inverter.U0 == 24.0 and j.inverter.i_peak == pytest.approx(3 * 1.41)
    # the same field given twice, differently: refused, naming it
    with pytest.raises(ValueError, match=r"motor\.R = 2\.0 and the joint's sheet gives 1\.535"):
        fj.Joint(sheet=s.model_dump(), motor=dict(R=2.0))
    with pytest.raises(ValueError, match="I_peak = 1.0 A is below I_rated"):
        fj.Joint(sheet=dict(s.model_dump(), I_peak=1.0))


def test_the_sizing_rule_by_hand_for_panda_joint_1():
    """Effort 87 N m, 2.175 rad/s: T_pk = 0.87 N m, T_c = 0.29 N m, the EC 45 flat stack x T_c / 0.112, rewound so
    that at 217.5 rad/s and the effort limit's current the dq voltage is 0.85 x 48 / sqrt 3 V."""
    s = drives.size_drive(87.0, 2.175)
    ref = drives.EC45_FLAT[48]
    stack = 0.29 / ref["T_n"]
    assert s.J_rotor == pytest.approx(stack * 181e-7)
    assert s.U_bus == 48.0 and s.gear_ratio == 100.0 and s.pole_pairs == 8
    R, L, kt = s.R_terminal / 2, s.L_terminal / 2, s.k_t
    I = 0.87 / kt
    w_m = 100 * 2.175
    u = math.hypot(R * I + kt / 1.5 * w_m, 8 * w_m * L * I)
    assert u == pytest.approx(0.85 * 48 / math.sqrt(3), rel=1e-12)
    turns = kt / (stack * ref["k_t"])
    assert R == pytest.approx(turns ** 2 * stack * ref["R_terminal"] / 2) and \
        L == pytest.approx(turns ** 2 * stack * ref["L_terminal"] / 2)
    assert s.I_rated == pytest.approx(0.29 / kt) and s.I_peak == pytest.approx(1.25 * I)
    j1 = presets.arm("panda").joints[0]
    assert j1.k == pytest.approx(8700.0) and j1.sheet == s and j1.inverter.protection == "trip"


@pytest.mark.parametrize("robot", ["panda", "ur5"])
def test_sized_drives_are_realistic(robot):
    """A standard 48 V bus (not the 4.4-10.9 V of the earlier rule), windings of ohms and millihenries (not
    milliohms), currents of amperes to tens of amperes, electrical time constants of a fraction of a millisecond."""
    for name, s in robots.drive_sheets(presets.arm(robot)).items():
        assert s.U_bus == 48.0, name
        assert 0.1 < s.R_terminal < 100.0 and 0.05e-3 < s.L_terminal < 20e-3, (name, s)
        assert 0.5 < s.I_peak < 50.0 and 0.05e-3 < s.L_terminal / s.R_terminal < 2e-3, (name, s)


def test_the_drive_set_of_the_command_line_is_the_sized_one(tmp_path):
    from flexjoint.cli import main

    out = tmp_path / "panda.toml"
    assert main(["drives", "--robot", "panda", "--out", str(out)]) == 0
    plant = presets.plant_from_urdf(robots.robot_urdf("panda"), lock=list(robots.ROBOTS["panda"][1]), joints=out)
    sized = presets.arm("panda")
    for a, b in zip(plant.joints, sized.joints):
        assert a.sheet == b.sheet and a.motor == b.motor and a.J == b.J
    with pytest.raises(SystemExit):
        main(["drives", "--robot", "panda", "--bus", "12"])


def test_the_pd_rule_gives_its_bandwidth_and_damping():
    """e_ddot + (k/J) gamma k_t k_d e_dot + (k/J)(1 + gamma k_t k_p) e = 0 has omega_t and zeta."""
    j = tuning.JointData(k=8700.0, J=0.47, gamma=100.0, k_t=0.1, R=0.95, L=0.37e-3, U0=24.0, i_max=8.5, m_link=1.2,
                         effort=87.0)
    g = tuning.pd_gains(j, 2000.0, 0.7)
    a = j.k / j.J
    assert math.sqrt(a * (1 + j.gamma * j.k_t * g["k_p"])) == pytest.approx(2000.0)
    assert a * j.gamma * j.k_t * g["k_d"] == pytest.approx(2 * 0.7 * 2000.0)
    assert tuning.pd_gains(j, 10.0)["k_p"] == 0.0  # slower than the passive joint: no proportional gain
    d = tuning.dsmc(j, 1e-6)
    assert d["c0"] == pytest.approx(tuning.SLIDING_BANDWIDTH ** 2) and d["kappa"] == pytest.approx(
        j.k * j.gamma * j.k_t / j.J)
    s = tuning.sme(j, 1e-6)
    assert s["b_hat"] == pytest.approx(j.k * j.gamma / (1.3 * j.J))
    # the paper's own numbers give the paper's observer gain
    paper = tuning.JointData(k=1e4, J=1.5, gamma=40.0, k_t=1.44, R=0.68, L=44.5e-3, U0=120.0, i_max=60.0, m_link=3.0,
                             effort=100.0)
    assert tuning.sme(paper, 1e-6)["M_s"] == pytest.approx(2e6)


def test_tune_applies_the_rule_of_each_kind_to_every_joint():
    sc = fj.Scenario.build(dict(name="t", plant=presets.arm("ur5").model_dump(), outer=dict(type="impedance"),
                                settings=dict(duration=1e-3, sample_time=1e-6)))
    for kind in ("foc", "pd", "dsmc", "sme"):
        t = fj.tune(sc, kind)
        assert [c.type for c in t.controllers] == [kind] * 6
    foc = fj.tune(sc, "foc").controllers[0]
    assert foc.torque_ff and foc.pd.i_max == pytest.approx(150.0 / (100 * foc_kt(sc)))
    with pytest.raises(fj.ConfigError, match="no tuning rule"):
        fj.tune(sc, "lqr")


def foc_kt(sc):
    m = sc.plant.joints[0].motor
    return 1.5 * m.P * m.lambda0
