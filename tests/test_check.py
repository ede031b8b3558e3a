"""flexjoint check (docs/check.md): the static margins against an independent evaluation of the motor's equations
and against the closed loop, infeasible motions named by joint, limit and time, the exit statuses, bad input,
the sizing rule's thermal and gear lines, the life equation, time-scaled motions and the margins in sweeps."""

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import flexjoint as fj
from flexjoint.analysis import feasibility as F
from flexjoint.config import drives, robots
from flexjoint.config.motions import MinJerk, TableMotion
from flexjoint.errors import ConfigError
from flexjoint.studies.check import check, load_check_motion



ROOT = Path(__file__).resolve().parents[1]
EX = ROOT / "examples" / "check"
HOME = [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785]


def cli(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "flexjoint.cli", "check", *map(str, args)], capture_output=True,
                          text=True, cwd=cwd)


@pytest.fixture(scope="module")
def panda():
    return robots.arm("panda")


# ---------------------------------------------------------------------------------------------- the static physics
def test_static_motion_is_the_motor_equations_along_the_motion(panda):
    """An independent evaluation (numpy, Pinocchio-checked rigid-body torques from flexjoint.dynamics) of
    tau = M q_ddot + C q_dot + g + F, theta = q + tau / k, i_q = (J theta_ddot + k_omega theta_dot + tau) /
    (gamma k_t), u_q = R i_q + L di_q/dt + lambda0 omega_e, u_d = -L omega_e i_q: the C static check agrees."""
    m = MinJerk(points=[HOME, [0.3, -0.6, 0.3, -2.1, 0.3, 1.8, 1.1]], durations=[1.0])
    t, q, qd, qdd = F.sample_motion(m, 1e-3)
    st = fj.sim.feasibility.static_motion(panda, 1e-3, q, qd, qdd)
    arm = panda.arm
    tau = np.array([fj.dynamics.inverse(arm, q[k], qd[k], qdd[k]) for k in range(t.size)])
    for j, jp in enumerate(panda.joints):
        tau[:, j] += jp.k_v * qd[:, j] + jp.k_c * np.tanh(qd[:, j] / arm.eps_c)
    assert np.max(np.abs(st["tau"] - tau)) < 1e-9 * np.max(np.abs(tau))
    tau_dot = np.gradient(tau, 1e-3, axis=0, edge_order=2)
    k = np.array([jp.k for jp in panda.joints])
    thd = qd + tau_dot / k
    thdd = np.gradient(thd, 1e-3, axis=0, edge_order=2)
    J = np.array([jp.J for jp in panda.joints])
    gam = np.array([jp.gamma for jp in panda.joints])
    kt = np.array([1.5 * jp.motor.P * jp.motor.lambda0 for jp in panda.joints])
    i_q = (J * thdd + np.array([jp.k_omega for jp in panda.joints]) * thd + tau) / (gam * kt)
    assert np.max(np.abs(st["i_q"] - i_q)) < 1e-9 * np.max(np.abs(i_q))
    R = np.array([jp.motor.R for jp in panda.joints])
    L = np.array([jp.motor.L for jp in panda.joints])
    we = np.array([jp.motor.P for jp in panda.joints]) * gam * thd
    u_q = R * i_q + L * np.gradient(i_q, 1e-3, axis=0, edge_order=2) + np.array(
        [jp.motor.lambda0 for jp in panda.joints]) * we
    assert np.max(np.abs(st["u_q"] - u_q)) < 1e-9 * np.max(np.abs(u_q))
    assert np.max(np.abs(st["u_d"] + L * we * i_q)) < 1e-12 * np.max(np.abs(u_q))


def test_hot_windings_need_more_voltage_and_derated_magnets_more_current(panda):
    m = MinJerk(points=[HOME, [0.3, -0.6, 0.3, -2.1, 0.3, 1.8, 1.1]], durations=[1.0])
    t, q, qd, qdd = F.sample_motion(m, 1e-3)
    cold = fj.sim.feasibility.static_motion(panda, 1e-3, q, qd, qdd)
    T = np.full(q.shape, 125.0)
    hot = fj.sim.feasibility.static_motion(panda, 1e-3, q, qd, qdd, T, T)
    # no derating: the same current; R(125 C) = R (1 + 0.0039 * 100)
    assert np.array_equal(hot["i_q"], cold["i_q"])
    assert hot["p_cu"][:, 1] == pytest.approx(1.39 * cold["p_cu"][:, 1], rel=1e-12)
    p = robots.arm("panda", joints={"panda_joint2": {"motor": {"thermal": {"alpha_k": -0.001}}}})
    der = fj.sim.feasibility.static_motion(p, 1e-3, q, qd, qdd, T, T)
    assert der["i_q"][:, 1] == pytest.approx(cold["i_q"][:, 1] / 0.9, rel=1e-12)


def test_gear_life_equation():
    """L10 = L_n (T_r / T_av)^3 (N_r / N_av): at rated torque and speed the rated life, half the torque 8 times it,
    a gear that does not turn for ever."""
    n = np.full(100, 200.0)
    assert F.gear_life_hours(np.full(100, 30.0), n, 30.0, 200.0, 10000.0) == pytest.approx(10000.0)
    assert F.gear_life_hours(np.full(100, 15.0), n, 30.0, 200.0, 10000.0) == pytest.approx(80000.0)
    assert F.gear_life_hours(np.full(100, 30.0), n / 2, 30.0, 200.0, 10000.0) == pytest.approx(20000.0)
    assert F.gear_life_hours(np.full(100, 30.0), np.zeros(100), 30.0, 200.0, 10000.0) == math.inf


# ---------------------------------------------------------------------------------------------- static vs closed loop
#: the margins the closed loop and the static check agree on within 5 % where the torque loops track
AGREE = ["torque", "speed", "voltage", "rms_current", "i2t", "thermal", "gear_life", "gear_peak"]


def test_panda_pick_and_place_static_and_simulated_margins_agree_within_5_percent():
    """FOC tuned by its rule, the outer loop at the drive's update rate (40 kHz: no 1 kHz staircase), the motors
    from cold: the margins of AGREE within 5 % on every joint (measured: 1.93 % at most); the peak current and the
    torque rate are reported but differ where the motion asks for a step (docs/check.md §6)."""
    r = check(EX / "panda_pick_and_place.toml", robot="panda", simulate="foc", outer_rate=40000.0, progress=False)
    c = r.comparison
    assert set(c["margin"]) == set(F.MARGINS)
    sel = c[c["margin"].isin(AGREE)]
    assert len(sel) == 7 * len(AGREE) and np.all(np.isfinite(sel["rel_diff"]))
    worst = sel.loc[sel["rel_diff"].idxmax()]
    assert worst["rel_diff"] < 0.05, worst.to_dict()
    assert r.feasible and r.exit_status == 0
    assert float(r.tracking["rms_error_pct"].max()) < 2.0
    peak = c[c["margin"] == "peak_current"].set_index("joint")
    assert peak.loc[1, "simulated"] < 0.8 * peak.loc[1, "static"]  # the closed loop's transient at the 0.5 s knot


def test_the_1_khz_staircase_heats_the_windings_more_than_the_motion_needs():
    """At the robot bus's 1 kHz the torque loops follow a staircase: more current than the motion needs (a
    finding of docs/check.md §6, not a defect of the static model). In the periodic steady state the simulated
    run starts at the static check's temperatures."""
    r = check(EX / "panda_pick_and_place.toml", robot="panda", periodic=True, simulate="foc", progress=False)
    c = r.comparison.set_index(["joint", "margin"])
    assert c.loc[(1, "rms_current"), "simulated"] < 0.9 * c.loc[(1, "rms_current"), "static"]
    assert r.feasible
    T_w0 = r.static.thermal["T_w0"]
    assert np.allclose([r.result.scenario.plant.joints[j].motor.thermal.T_w0 for j in range(7)], T_w0)
    assert np.all(T_w0 > 25.0) and T_w0[3] > 45.0


# ---------------------------------------------------------------------------------------------- verdicts
def test_too_fast_for_one_joints_voltage_is_named_with_its_limit_and_time():
    r = check(EX / "panda_elbow_swing.csv", robot="panda", drives=EX / "panda_elbow_24v.toml")
    assert not r.feasible and r.exit_status == 1
    assert len(r.failures) == 1, r.failures
    f = r.failures[0]
    assert "joint 4 (panda_joint4): voltage margin" in f and "13.86 V" in f and "first passed at t = 0.38" in f
    bad = r.static.table[r.static.table["value"] < 1]
    assert list(bad["margin"]) == ["voltage"] and list(bad["joint"]) == [4]
    # the crossing: the needed |u_dq| reaches U_bus / sqrt 3 there
    t_c = float(bad["t_cross"].iloc[0])
    u = r.static.signals["u_abs"][:, 3]
    k = int(np.searchsorted(r.static.t, t_c))
    assert u[k - 1] <= 24.0 / math.sqrt(3) < u[k]
    # the same motion on the sized 48 V drive passes
    ok = check(EX / "panda_elbow_swing.csv", robot="panda")
    assert ok.feasible and ok.exit_status == 0 and not ok.failures


def test_too_long_at_peak_for_one_joints_winding_is_named_with_the_time_it_reaches_T_max(panda):
    r = check(EX / "panda_reach_hold.csv", robot="panda")
    assert not r.feasible
    bad = r.static.table[r.static.table["value"] < 1]
    assert set(bad["joint"]) == {2} and set(bad["margin"]) == {"rms_current", "i2t", "thermal"}
    th = bad[bad["margin"] == "thermal"].iloc[0]
    assert 30.0 < th["t_cross"] < 120.0
    assert any("thermal margin" in f and f"first passed at t = {th['t_cross']:.4g} s" in f for f in r.failures)
    # the time is where the winding's temperature of the static run passes T_max
    T_w = r.static.signals["T_w"][:, 1]
    k = int(np.searchsorted(r.static.t, th["t_cross"]))
    assert T_w[k - 1] < 125.0 <= T_w[k + 1]


def test_repetitions_and_the_periodic_steady_state_heat_more_than_one_motion():
    one = check(EX / "panda_pick_and_place.toml", robot="panda")
    ten = check(EX / "panda_pick_and_place.toml", robot="panda", repeat=10)
    per = check(EX / "panda_pick_and_place.toml", robot="panda", periodic=True)
    get = (lambda r: r.static.table.set_index(["joint", "margin"]).loc[(4, "thermal"), "demand"])  # noqa: E731
    assert get(one) < get(ten) < get(per)
    assert ten.static.thermal["T_w_all"].shape[0] == 10 * one.static.t.size


# ---------------------------------------------------------------------------------------------- command line
def test_exit_status_0_feasible_1_infeasible_2_bad_input_and_the_files(tmp_path):
    p = cli(EX / "panda_pick_and_place.toml", "--robot", "panda", "--out", tmp_path / "ok")
    assert p.returncode == 0, p.stderr
    assert "verdict: feasible" in p.stdout
    for f in ("margins.csv", "fig_speed_torque.png", "fig_temperature.png", "report.md"):
        assert (tmp_path / "ok" / f).is_file()
    assert not list((tmp_path / "ok").glob("*.tmp*"))
    p = cli(EX / "panda_elbow_swing.csv", "--robot", "panda", "--drives", EX / "panda_elbow_24v.toml", "--no-figures")
    assert p.returncode == 1 and "infeasible: static: joint 4 (panda_joint4): voltage margin" in p.stdout
    p = cli(tmp_path / "missing.csv", "--robot", "panda")
    assert p.returncode == 2 and "no such file" in p.stderr


def _csv(path, rows, head="t,panda_joint1,panda_joint2,panda_joint3,panda_joint4,panda_joint5,panda_joint6,"
                          "panda_joint7"):
    path.write_text(head + "\n" + "\n".join(",".join(str(v) for v in r) for r in rows) + "\n")
    return path


@pytest.mark.parametrize("rows, words", [
    ([[0.0] + HOME, [1.0] + HOME[:3] + [0.5] + HOME[4:]], ["joint 4 ('panda_joint4') reaches q = 0.5 rad",
                                                          "above its upper limit -0.0698 rad"]),
    ([[0.0] + HOME, [1.0] + HOME[:2] + ["nan"] + HOME[3:]], ["row 1 (line 3), column 'panda_joint3': 'nan'",
                                                            "finite numbers"]),
    ([[0.0] + HOME, [0.6] + HOME, [0.4] + HOME], ["row 2: t = 0.4 s is not after row 1's t = 0.6 s",
                                                  "strictly increasing"]),
])
def test_bad_motions_are_refused_with_exit_status_2_and_a_clear_message(tmp_path, rows, words):
    p = cli(_csv(tmp_path / "m.csv", rows), "--robot", "panda")
    assert p.returncode == 2, p.stdout
    assert "Traceback" not in p.stderr
    for w in words:
        assert w in p.stderr, (w, p.stderr)


def _sheet_without(field):
    s = robots.arm("panda").joints[1].sheet.model_dump(exclude_none=True)
    s.pop(field)
    return {"sheet": s}


@pytest.mark.parametrize("joint, words", [
    ({"motor": {"thermal": {"tau_w": -1.0}}}, ["panda_joint2", "tau_w = -1.0", "out of range", "> 0"]),
    ({"motor": {"thermal": {"T_max": 10.0}}}, ["panda_joint2", "T_max = 10.0", "> T_ambient = 25.0"]),
    (_sheet_without("tau_w"), ["panda_joint2", "thermal lines", "without ['tau_w']"]),
])
def test_bad_thermal_data_in_a_drive_set_is_refused_with_exit_status_2(tmp_path, joint, words):
    import tomli_w

    (tmp_path / "d.toml").write_text(tomli_w.dumps({"joints": {"panda_joint2": joint}}))
    p = cli(EX / "panda_pick_and_place.toml", "--robot", "panda", "--drives", tmp_path / "d.toml")
    assert p.returncode == 2, p.stdout
    for w in words:
        assert w in p.stderr, (w, p.stderr)


def test_thermal_lines_missing_from_a_sheet_are_named():
    s = drives.ec45_flat_sheet().model_dump()
    s.pop("tau_w")
    with pytest.raises(Exception, match=r"thermal lines .* without \['tau_w'\]"):
        drives.DriveSheet.model_validate(s)


def test_bad_arguments_are_refused_before_anything_runs(tmp_path):
    for kw, words in ((dict(repeat=0), "repeat = 0"), (dict(repeat=2, periodic=True), "--periodic and --repeat"),
                      (dict(simulate="pid"), "unknown controller"), (dict(dt=-1.0), "dt")):
        with pytest.raises(ConfigError, match=words):
            check(EX / "panda_pick_and_place.toml", robot="panda", out_dir=tmp_path / "x", **kw)
    assert not (tmp_path / "x").exists()


# ---------------------------------------------------------------------------------------------- data, motions, sweeps
def test_the_sized_sheets_carry_the_frames_thermal_lines_scaled_with_the_stack(panda):
    for jp in panda.joints:
        s = jp.sheet
        stack = s.J_rotor / drives.EC45_FLAT_J_ROTOR
        assert s.R_th1 == pytest.approx(6.64 / stack) and s.R_th2 == pytest.approx(2.55 / stack)
        assert (s.tau_w, s.tau_m, s.T_max) == (43.1, 127.0, 125.0)
        assert jp.motor.thermal.R_th1 == s.R_th1 and jp.motor.thermal.two_nodes
        assert s.gear_peak == 87.0 or s.gear_peak == 12.0
    # the thermal continuous current of a sized winding is 1.31 times its rated current (maxon's rating includes the
    # iron losses at nominal speed; the network has none)
    jp = panda.joints[0]
    assert jp.motor.thermal.continuous_current(jp.motor.R) / jp.sheet.I_rated == pytest.approx(1.33, abs=0.02)
    # the frame's own sheet: the catalogue's thermal lines
    assert drives.ec45_flat_sheet().thermal == dict(drives.EC45_FLAT_THERMAL)


def test_time_scale_plays_the_same_path_slower():
    pts = [[0.0, 0.0], [1.0, -0.5], [0.2, 0.3]]
    a = MinJerk(points=pts, durations=[0.4, 0.6], via="smooth")
    b = MinJerk(points=pts, durations=[0.8, 1.2], via="smooth")
    c = MinJerk(points=pts, durations=[0.4, 0.6], via="smooth", time_scale=2.0)
    t = np.linspace(0, 2.2, 301)
    assert c.end == b.end == 2.0
    for x, y in zip(b.sample(t), c.sample(t)):
        assert np.allclose(x, y, rtol=1e-12, atol=1e-12)
    tm = TableMotion(t=[0.0, 0.5, 1.0, 1.5], q=[[0.0], [0.2], [0.1], [0.4]])
    ts = tm.model_copy(update=dict(time_scale=2.0))
    q1, v1, a1 = tm.sample([0.3])
    q2, v2, a2 = ts.sample([0.6])
    assert ts.end == 3.0 and q1 == pytest.approx(q2) and v1 == pytest.approx(2 * v2) and a1 == pytest.approx(4 * a2)
    assert a.sample(t)[0].tolist() == MinJerk(points=pts, durations=[0.4, 0.6], via="smooth",
                                              time_scale=1.0).sample(t)[0].tolist()


def test_a_sweep_finds_where_the_smallest_margin_crosses_1(tmp_path):
    pytest.importorskip("pyarrow")
    from flexjoint.sweep import run_sweep
    from flexjoint.sweep.plan import load_spec
    from flexjoint.sweep.summary import threshold_crossings

    spec_file = tmp_path / "s.toml"
    text = (ROOT / "examples" / "sweeps" / "fastest_motion.toml").read_text().replace(
        '"../task/twitch.toml"', repr(str(ROOT / "examples" / "task" / "twitch.toml")).replace("'", '"')).replace(
        "values = [1.0, 1.2, 1.4, 1.6, 2.0, 2.5]", "values = [1.4, 2.0, 2.5]")
    spec_file.write_text(text)
    spec = load_spec(spec_file)
    assert spec.success_at_least and spec.record and spec.success_column == "at_least_1"
    df = run_sweep(spec, tmp_path / "out", jobs=2, progress=False)
    assert (df["status"] == "ok").all()
    worst = df[[f"min_margin.j{j}" for j in (1, 2, 3)]].min(axis=1).to_numpy()
    assert worst[0] < 1.0 < worst[-1]
    cr = threshold_crossings(df, spec, "motion.time_scale")
    assert len(cr) == 1 and cr[0]["direction"] == "below" and 1.4 < cr[0]["x"] < 2.5
    assert "misses min_margin >= 1 below motion.time_scale" in cr[0]["sentence"]


def test_at_least_and_an_upper_bound_together_are_refused(tmp_path):
    from flexjoint.sweep.plan import parse_spec

    with pytest.raises(ConfigError, match="at_least"):
        parse_spec({"base": {"preset": "paper", "case": "a", "controller": "dsmc"},
                    "success": {"metric": "min_margin", "at_least": 1.0, "tracks_within": 1.0},
                    "axis": [{"path": "plant.joints.*.k", "values": [1000.0, 2000.0]}]})


def test_load_check_motion_reads_a_toml_motion_table(panda):
    m = load_check_motion(EX / "panda_pick_and_place.toml", panda)
    assert isinstance(m, MinJerk) and m.end == 2.5
