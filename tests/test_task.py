"""The task layer (docs/task.md): the arm table's inverse dynamics, the outer loop's motion table and law, the rigid
limit, holding still in equilibrium, scenarios that point at a URDF, motions from files and their checks.

Independent references: Pinocchio's RNEA for the inverse dynamics (from the same URDF), the closed-form
minimum-jerk polynomial, finite differences for the interpolation's derivatives, and the rigid-body solution of the
computed-torque law (q = q_d for an arm that starts on the motion and sees tau = tau_d).
"""

from __future__ import annotations

import numpy as np
import pytest

import flexjoint as fj
from flexjoint import dynamics, presets
from flexjoint.config import robots
from flexjoint.config.motions import MinJerk, TableMotion, load_motion, motion_table
from flexjoint.core._core import ffi, lib

FINGERS = ["panda_finger_joint1", "panda_finger_joint2"]
READY = [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785]


def panda_urdf():
    return robots.robot_urdf("panda")


# ------------------------------------------------------------------------------------------ inverse dynamics
def test_arm_inverse_is_the_rnea_of_pinocchio():
    pin = pytest.importorskip("pinocchio")
    arm = presets.serial_arm("panda")
    full = pin.buildModelFromUrdf(str(panda_urdf()))
    lock = [full.getJointId(n) for n in FINGERS]
    model = pin.buildReducedModel(full, lock, pin.neutral(full))
    data = model.createData()
    rng = np.random.default_rng(19)
    worst = 0.0
    for _ in range(200):
        q, v, a = rng.uniform(-2, 2, 7), rng.uniform(-2, 2, 7), rng.uniform(-5, 5, 7)
        want = pin.rnea(model, data, q, v, a)
        got = dynamics.inverse(arm, q, v, a)
        worst = max(worst, np.linalg.norm(got - want) / np.linalg.norm(want))
        # without gravity: the feed-forward term M a + C v
        g = pin.computeGeneralizedGravity(model, data, q)
        np.testing.assert_allclose(dynamics.inverse(arm, q, v, a, gravity=False), want - g, rtol=1e-9,
                                   atol=1e-9 * np.abs(want).max())
    assert worst < 1e-10, worst


def test_arm_inverse_of_the_planar_arm_is_its_terms():
    arm = fj.Arm()
    rng = np.random.default_rng(3)
    for _ in range(50):
        q, v, a = rng.uniform(-3, 3, 2), rng.uniform(-5, 5, 2), rng.uniform(-9, 9, 2)
        M, Cv, G = dynamics.terms(arm, q, v)
        np.testing.assert_allclose(dynamics.inverse(arm, q, v, a), M @ a + Cv + G, rtol=1e-13, atol=1e-12)
        np.testing.assert_allclose(dynamics.gravity(arm, q), G, rtol=1e-14, atol=1e-13)


# ------------------------------------------------------------------------------------------ the motion
def test_minjerk_is_the_quintic_of_its_points():
    m = MinJerk(points=[[0.0, 1.0], [0.5, -1.0]], durations=[2.0])
    t = np.linspace(0, 2, 41)
    q, qd, qdd = m.sample(t)
    s = t / 2.0
    shape = 10 * s ** 3 - 15 * s ** 4 + 6 * s ** 5
    np.testing.assert_allclose(q[:, 0], 0.5 * shape, atol=1e-15)
    np.testing.assert_allclose(q[:, 1], 1.0 - 2.0 * shape, atol=1e-14)
    np.testing.assert_allclose(qd[:, 0], 0.5 * (30 * s ** 2 - 60 * s ** 3 + 30 * s ** 4) / 2.0, atol=1e-14)
    assert qd[0, 0] == qd[-1, 0] == 0.0 and qdd[0, 0] == 0.0
    # held at rest outside the motion
    q2, qd2, _ = m.sample([-1.0, 5.0])
    np.testing.assert_array_equal(q2, [[0.0, 1.0], [0.5, -1.0]])
    assert not qd2.any()


def _c_motion(table, dt, n):
    o = ffi.new("fj_outer *")
    o.kind, o.every, o.motion, o.n_motion, o.t0, o.dt = lib.FJ_OUTER_IMPEDANCE, 1, \
        ffi.cast("double *", ffi.from_buffer(table)), table.shape[0], 0.0, dt
    buf = [np.zeros(n) for _ in range(3)]

    def at(t):
        lib.fj_outer_motion(o, n, t, *(ffi.cast("double *", ffi.from_buffer(b)) for b in buf))
        return [b.copy() for b in buf]
    return at


def test_c_interpolation_hits_the_rows_and_its_derivatives_are_consistent():
    """The outer loop's quintic Hermite interpolation (csrc/task/fj_task.c) of a motion sampled at 10 ms: the rows
    exactly, its q_dot the derivative of its q and q_ddot that of q_dot (central differences), within 0.5 % of the
    analytic minimum-jerk motion between the rows."""
    m = MinJerk(points=[[0.0, 0.3], [0.4, -0.2], [0.1, 0.0]], durations=[0.4, 0.5], via="smooth")
    dt = 0.01
    tab, _ = motion_table(m, 2, dt)
    at = _c_motion(tab, dt, 2)
    for i in (0, 7, 40, 90):
        q, qd, qdd = at(i * dt)
        np.testing.assert_allclose(np.concatenate([q, qd, qdd]), tab[i], rtol=1e-14, atol=1e-15)
    h = 1e-6
    for t in np.linspace(0.003, 0.897, 37):
        q, qd, qdd = at(t)
        qp, qdp, _ = at(t + h)
        qm, qdm, _ = at(t - h)
        np.testing.assert_allclose((qp - qm) / (2 * h), qd, atol=1e-7)
        np.testing.assert_allclose((qdp - qdm) / (2 * h), qdd, atol=2e-5)
        qa, qda, _ = m.sample([t])
        np.testing.assert_allclose(q, qa[0], atol=5e-3 * 0.5)


# ------------------------------------------------------------------------------------------ the law
def test_outer_loop_output_is_its_law():
    """tau_d at every update equals g(q) + K (q_d - q) + D (q_dot_d - q_dot) + M(q_d) q_ddot_d + C q_dot_d, with g and
    the feed-forward from Pinocchio's RNEA and q, q_dot, q_d from the records at the update instants."""
    pin = pytest.importorskip("pinocchio")
    full = pin.buildModelFromUrdf(str(panda_urdf()))
    model = pin.buildReducedModel(full, [full.getJointId(n) for n in FINGERS], pin.neutral(full))
    data = model.createData()
    plant = presets.arm("panda")
    K, D = [300.0, 200, 150, 100, 20, 10, 5], [20.0, 15, 10, 8, 2, 1, 0.5]
    motion = dict(type="minjerk", points=[READY, [v + 0.2 for v in READY]], durations=[0.2])
    sc = fj.Scenario.build(dict(name="law", plant=plant.model_dump(), controllers=[dict(type="short")] * 7,
                                outer=dict(type="impedance", K=K, D=D), motion=motion,
                                initial=dict(q=READY, equilibrium=False),
                                settings=dict(duration=0.1, sample_time=1e-4, record_rate=1e3, t_steady=0.0)))
    ds = fj.simulate(sc).dataset
    mt = MinJerk(**motion)
    for i in range(1, ds.sizes["time"]):
        t = float(ds.time[i])
        q, v = ds.q.values[i], ds.q_dot.values[i]
        qd, vd, ad = (x[0] for x in mt.sample([t]))
        g = pin.computeGeneralizedGravity(model, data, q)
        ff = pin.rnea(model, data, qd, vd, ad) - pin.computeGeneralizedGravity(model, data, qd)
        want = g + np.array(K) * (qd - q) + np.array(D) * (vd - v) + ff
        np.testing.assert_allclose(ds.tau_ref.values[i], want, rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(ds.q_ref.values[i], qd, atol=1e-12)


# ------------------------------------------------------------------------------------------ the rigid limit
def test_rigid_limit_follows_the_motion_within_1e6_rad():
    """Very stiff joints (k = 1e6 N m/rad), ideal torque tracking (drive 'ideal': tau = tau_d), the feed-forward on and
    the outer loop at every sample: the arm, started on the motion, follows it (the rigid-body solution of the
    computed-torque law, q = q_d) within 1e-6 rad over a 0.5 rad, 1 s motion of the Panda. What is left is the hold of
    tau_d over each sample (first order in T_s: 1.4e-6 rad at 10 us, 7.2e-7 at 5 us)."""
    plant = presets.arm("panda").model_dump()
    for j in plant["joints"]:
        j.update(k=1e6, k_v=0.0, k_c=0.0)
    motion = dict(type="minjerk", points=[READY, [v + 0.25 for v in READY], [v - 0.25 for v in READY]],
                  durations=[0.5, 0.5], via="smooth")
    Ts = 5e-6
    sc = fj.Scenario.build(dict(name="rigid", plant=plant, controllers=[dict(type="ideal")] * 7,
                                outer=dict(type="impedance", K=[2000.0, 2000, 1000, 1000, 100, 100, 50],
                                           D=[100.0, 100, 50, 50, 5, 5, 2], rate=1 / Ts),
                                motion=motion, settings=dict(duration=1.0, sample_time=Ts, record_rate=1e4,
                                                             t_steady=0.0)))
    ds = fj.simulate(sc).dataset
    err = np.abs(ds.q_ref.values - ds.q.values).max()
    assert np.ptp(ds.q.values, axis=0).min() > 0.45  # every joint really moves
    assert err < 1e-6, err
    # and it is the tracking that does it: without the feed-forward the same arm lags by far more
    sc2 = sc.with_updates(outer=dict(feedforward=False), settings=dict(duration=0.3))
    ds2 = fj.simulate(sc2).dataset
    assert np.abs(ds2.q_ref.values - ds2.q.values).max() > 1e3 * max(err, 1e-9)


# ------------------------------------------------------------------------------------------ holding still
def test_a_toml_with_only_a_urdf_holds_still_in_equilibrium(tmp_path):
    """[plant.arm] urdf = ... (relative to the TOML file), lock = [...] and a duration: sized drives, tuned FOC,
    an impedance with gravity compensation, started at rest in static equilibrium: the arm stays within 1e-9 rad
    for 1 s."""
    import shutil

    shutil.copy(panda_urdf(), tmp_path / "robot.urdf")
    (tmp_path / "hold.toml").write_text('[plant.arm]\nurdf = "robot.urdf"\nlock = ["panda_finger_joint1", '
                                        '"panda_finger_joint2"]\n[settings]\nduration = 1.0\nsample_time = 2.5e-5\n')
    sc = fj.Scenario.load(tmp_path / "hold.toml")
    res = fj.simulate(sc)
    ds = res.dataset
    drift = np.abs(ds.q.values - ds.q.values[0]).max()
    assert drift < 1e-9, drift
    full = res.scenario
    assert [c.type for c in full.controllers] == ["foc"] * 7 and full.outer.gravity
    g = dynamics.gravity(full.plant.arm, ds.q.values[0])
    assert np.abs(g).max() > 10.0  # it holds real torques
    np.testing.assert_allclose(ds.tau.values[-1], g, rtol=1e-6, atol=1e-6)
    assert full.plant.joints[0].sheet.U_bus == 48.0 and full.plant.joints[0].inverter.i_peak > 0
    # the completed scenario reloads and runs to the same result
    again = fj.simulate(fj.Scenario.from_toml(full.to_toml())).dataset
    np.testing.assert_array_equal(again.q.values, ds.q.values)


def test_a_serial_arm_starts_in_static_equilibrium_at_the_motions_first_point():
    plant = presets.arm("ur5")
    home = [0.0, -1.571, 1.571, 0.0, 0.0, 0.0]
    sc = fj.Scenario.build(dict(name="s", plant=plant.model_dump(), outer=dict(type="impedance"),
                                motion=dict(type="minjerk", points=[home, [v + 0.1 for v in home]],
                                            durations=[1.0]), settings=dict(duration=1e-3, sample_time=1e-5)))
    full = fj.complete(sc)
    q, th, iq = (np.array(getattr(full.initial, f)) for f in ("q", "theta", "i_q"))
    np.testing.assert_allclose(q, home)
    g = dynamics.gravity(plant.arm, q)
    k = np.array([j.k for j in plant.joints])
    np.testing.assert_allclose(k * (th - q), g, rtol=1e-9, atol=1e-9)
    kt = np.array([1.5 * j.motor.P * j.motor.lambda0 for j in plant.joints])
    np.testing.assert_allclose(iq * kt * np.array([j.gamma for j in plant.joints]), g, rtol=1e-12, atol=1e-12)
    assert not any(full.initial.q_dot) and not any(full.initial.theta_dot)


# ------------------------------------------------------------------------------------------ bad input
def _panda_sc(**kw):
    data = dict(name="bad", plant=presets.arm("panda").model_dump(), outer=dict(type="impedance"),
                settings=dict(duration=1e-3, sample_time=1e-5))
    data.update(kw)
    return fj.Scenario.build(data)


def test_a_motion_beyond_the_joint_limits_is_refused():
    far = list(READY)
    far[3] = 0.5  # joint 4's URDF range is [-3.0718, -0.0698] rad
    with pytest.raises(fj.ConfigError, match=r"joint 4 \('panda_joint4'\) reaches q = 0\.5 rad .*above its upper "
                                             r"limit -0\.0698"):
        _panda_sc(motion=dict(type="minjerk", points=[READY, far], durations=[2.0]))
    fast = [v + 1.0 for v in READY]
    fast[3] = READY[3] - 1.0
    with pytest.raises(fj.ConfigError, match=r"joint 1 \('panda_joint1'\) reaches \|q_dot\| = .* above its velocity "
                                             r"limit 2\.175"):
        _panda_sc(motion=dict(type="minjerk", points=[READY, fast], durations=[0.3]))


def test_a_motion_csv_with_nan_or_unsorted_times_is_refused(tmp_path):
    head = "t," + ",".join(f"panda_joint{j}" for j in range(1, 8))
    row = lambda t, d=0.0: f"{t}," + ",".join(str(v + d) for v in READY)  # noqa: E731
    p = tmp_path / "nan.csv"
    bad = "0.5," + ",".join("nan" if j == 2 else str(v) for j, v in enumerate(READY))
    p.write_text("\n".join([head, row(0.0), bad, row(1.0)]) + "\n")
    with pytest.raises(fj.ConfigError, match=r"nan\.csv.*row 1 \(line 3\), column 'panda_joint3': 'nan'; allowed: "
                                             r"finite numbers"):
        load_motion(p)
    p = tmp_path / "unsorted.csv"
    p.write_text("\n".join([head, row(0.0), row(0.6, 0.01), row(0.4, 0.02)]) + "\n")
    with pytest.raises(fj.ConfigError, match=r"row 2: t = 0\.4 s is not after row 1's t = 0\.6 s; allowed: strictly "
                                             "increasing times"):
        load_motion(p)
    p = tmp_path / "ok.csv"
    cols = [f"panda_joint{j}" for j in (7, 1, 2, 3, 4, 5, 6)]  # columns in another order, named by the joints
    p.write_text("\n".join(["t," + ",".join(cols), *(f"{t}," + ",".join(str(READY[int(c[-1]) - 1] + 0.1 * t)
                                                                           for c in cols) for t in (0, 0.5, 1.0))]))
    sc = _panda_sc(motion=dict(type="table", file=str(p)))
    assert isinstance(sc.motion, TableMotion)
    q, qd, qdd = sc.motion.sample([0.25])
    np.testing.assert_allclose(q[0], np.array(READY) + 0.025, atol=1e-12)  # back in the arm's joint order
    np.testing.assert_allclose(qd[0], 0.1, atol=1e-12)


def test_a_scenario_file_naming_a_missing_urdf_is_refused(tmp_path):
    p = tmp_path / "s.toml"
    p.write_text('[plant.arm]\nurdf = "nowhere/robot.urdf"\n[settings]\nduration = 0.01\n')
    with pytest.raises(fj.ConfigError, match=r"plant.arm.urdf = 'nowhere/robot.urdf': no such file .*nowhere/robot"
                                             r"\.urdf.*relative paths are taken from the scenario file's folder"):
        fj.Scenario.load(p)


def test_impedance_gains_of_the_wrong_length_or_negative_are_refused():
    with pytest.raises(fj.ConfigError, match=r"outer\.K has 3 entries; the plant has 7 joints"):
        _panda_sc(outer=dict(type="impedance", K=[1.0, 2.0, 3.0]))
    with pytest.raises(fj.ConfigError, match=r"outer\.D\.2 = -1\.0: out of range; allowed: >= 0"):
        _panda_sc(outer=dict(type="impedance", D=[1.0, 1.0, -1.0, 1, 1, 1, 1]))
    with pytest.raises(fj.ConfigError, match=r"outer\.rate = 3000\.0 Hz: 1 / \(rate sample_time\) = 33\.3333 "
                                             "samples"):
        _panda_sc(outer=dict(type="impedance", rate=3000.0))
    with pytest.raises(fj.ConfigError, match="references: not used under an outer loop"):
        _panda_sc(references=[dict(type="step", amplitude=0.0)] * 7)


@pytest.mark.parametrize("name", ["hold", "pick_and_place", "from_csv"])
def test_the_task_examples_run(name):
    """examples/task/*.toml load (their URDF and CSV relative to the file) and run (shortened here)."""
    from pathlib import Path

    root = Path(__file__).resolve().parents[1] / "examples"
    sc = fj.Scenario.load(root / "task" / f"{name}.toml")
    res = fj.simulate(sc.with_updates(settings=dict(duration=0.05)))
    assert res.dataset.sizes["joint"] == 3 and not res.dataset.fault.values.any()
    plant = presets.plant_from_urdf(root / "task" / "three_link.urdf",
                                    joints=root / "drives" / "three_link_ec45flat.toml")
    assert [j.gamma for j in plant.joints] == [160.0, 160.0, 100.0]
    assert plant.joints[2].sheet.source.startswith("maxon catalogue")
