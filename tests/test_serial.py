"""The serial arm kind (csrc/dyn/fj_serial.c, docs/serial.md) against Pinocchio, the planar fast path, energy.

1. mass_matrix, bias and forward (ABA and CRBA + Cholesky) agree with Pinocchio built from the same URDF
   (buildReducedModel for the Panda's locked fingers) at 1000 random states, to 1e-9 in ||a - b|| / ||b||.
2. The paper's planar two-link arm written as a URDF, run through `serial` (the n-joint path), gives the planar2 fast
   path's trajectories: open loop to 1e-9, and closed loop (case a, DSMC) to 1e-9 over 0.1 s.
3. The 7-joint Panda with drives: lossless energy drift <= 1e-6 over 1 s; with losses (joint damping included) the
   energy balance closes to 1e-6.
4. Bad URDFs are refused with a message naming the element.
5. Joint frames turned by multiples of 90 deg (the ABA's index shuffles, literal and run-time) against Pinocchio.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import flexjoint as fj
from conftest import built, energy, final_state, record_states
from flexjoint import dynamics as dyn
from flexjoint import presets

pin = pytest.importorskip("pinocchio")
pytest.importorskip("yourdfpy")

N_STATES = 1000
TOL = 1e-9


def rel(a, b):
    return float(np.linalg.norm(np.asarray(a) - np.asarray(b)) / np.linalg.norm(b))


def pin_model(name):
    path = str(presets.robot_urdf(name))
    model = pin.buildModelFromUrdf(path)
    lock = presets.ROBOTS[name][1]
    if lock:
        model = pin.buildReducedModel(model, [model.getJointId(j) for j in lock], pin.neutral(model))
    return model, model.createData()


@pytest.mark.parametrize("robot, align", [("panda", True), ("ur5", True), ("ur5", False)],
                         ids=["panda", "ur5", "ur5-unaligned"])
def test_dynamics_match_pinocchio(robot, align):
    """align: body frames turned so that every axis is +z (the fast ABA); unaligned: the UR5's y axes through
    Rodrigues' rotation and the general ABA."""
    model, data = pin_model(robot)
    arm_aba = presets.serial_arm(robot, align_axes=align)
    assert model.nq == arm_aba.n == {"panda": 7, "ur5": 6}[robot]
    assert [model.names[i] for i in range(1, model.njoints)] == arm_aba.joint_names
    c_aba = dyn.prepared(arm_aba)
    assert c_aba.a.allz_ == (1 if align else 0)
    c_crba = dyn.prepared(presets.serial_arm(robot, algo="crba", align_axes=align))
    rng = np.random.default_rng(7)
    worst = dict(M=0.0, b=0.0, aba=0.0, crba=0.0)
    for _ in range(N_STATES):
        q = rng.uniform(-math.pi, math.pi, model.nq)
        v = rng.uniform(-3.0, 3.0, model.nq)
        tau = rng.uniform(-50.0, 50.0, model.nq)
        M_ref = pin.crba(model, data, q)
        M_ref = np.triu(M_ref) + np.triu(M_ref, 1).T
        b_ref = pin.rnea(model, data, q, v, np.zeros(model.nq))
        a_ref = pin.aba(model, data, q, v, tau)
        worst["M"] = max(worst["M"], rel(dyn.mass_matrix(c_aba, q), M_ref))
        worst["b"] = max(worst["b"], rel(dyn.bias(c_aba, q, v), b_ref))
        worst["aba"] = max(worst["aba"], rel(dyn.forward(c_aba, q, v, tau), a_ref))
        worst["crba"] = max(worst["crba"], rel(dyn.forward(c_crba, q, v, tau), a_ref))
    assert max(worst.values()) < TOL, worst


def test_gravity_and_base_pose_are_applied():
    """Gravity along +x instead of -z, and the same arm mounted upside down (base roll pi): the bias at rest is
    Pinocchio's with the same gravity (pinocchio's model.gravity), resp. with gravity flipped in the base frame."""
    model, data = pin_model("ur5")
    q = np.array([0.3, -1.1, 0.7, 0.2, -0.4, 0.9])
    g = np.array([9.81, 0.0, 0.0])
    model.gravity = pin.Motion(g, np.zeros(3))
    ref = pin.computeGeneralizedGravity(model, data, q)
    assert rel(dyn.bias(presets.serial_arm("ur5", gravity=g.tolist()), q, np.zeros(6)), ref) < TOL
    model.gravity = pin.Motion(np.array([0.0, 0.0, 9.81]), np.zeros(3))
    ref = pin.computeGeneralizedGravity(model, data, q)
    flipped = presets.serial_arm("ur5", base_rpy=[math.pi, 0.0, 0.0], base_xyz=[0.1, 0.2, 1.5])
    assert rel(dyn.bias(flipped, q, np.zeros(6)), ref) < 1e-12 * 1e3


def test_potential_is_the_work_of_gravity():
    """dV/dq = g(q) (central differences) for the serial arm's potential."""
    arm = presets.serial_arm("panda")
    q = np.array([0.1, -0.5, 0.3, -2.0, 0.2, 1.5, -0.3])
    G = dyn.bias(arm, q, np.zeros(7))
    h = 1e-6
    grad = [(dyn.potential(arm, q + h * e) - dyn.potential(arm, q - h * e)) / (2 * h) for e in np.eye(7)]
    assert rel(grad, G) < 1e-7


# ------------------------------------------------------------------ the planar arm as a URDF
def planar_urdf(tmp_path, M1=4.0, M2=2.0, L1=0.5, L2=0.5, eps=1e-12):
    """The paper's arm: joints about z, link i from its joint along x, a point mass (inertia eps, PD) at its end;
    gravity along -y (the plane of motion is x-y, angles from the horizontal)."""
    def inertial(m, L):
        return (f'<inertial><origin xyz="{L} 0 0"/><mass value="{m}"/>'
                f'<inertia ixx="{eps}" ixy="0" ixz="0" iyy="{eps}" iyz="0" izz="{eps}"/></inertial>')
    text = f"""<robot name="planar2">
  <link name="base"/>
  <link name="link1">{inertial(M1, L1)}</link>
  <link name="link2">{inertial(M2, L2)}</link>
  <joint name="j1" type="continuous"><parent link="base"/><child link="link1"/><axis xyz="0 0 1"/></joint>
  <joint name="j2" type="continuous"><parent link="link1"/><child link="link2"/>
    <origin xyz="{L1} 0 0"/><axis xyz="0 0 1"/></joint>
</robot>"""
    p = tmp_path / "planar2.urdf"
    p.write_text(text)
    return p


def as_serial(sc: fj.Scenario, urdf) -> fj.Scenario:
    arm = fj.Arm.from_urdf(urdf, gravity=[0.0, -sc.plant.arm.g, 0.0], eps_c=sc.plant.arm.eps_c)
    data = sc.to_dict()
    data["plant"]["arm"] = arm.model_dump()
    # the planar arm's start (its defaults), not a serial arm's static equilibrium at a pose inside its limits
    data["initial"] = dict(data.get("initial", {}), equilibrium=False)
    return fj.Scenario.build(data)


def states(sc):
    b = built(sc)
    b.run()
    return record_states(b), b


def test_planar_urdf_matches_planar2_terms(tmp_path):
    arm2 = fj.paper_plant().arm
    serial = fj.Arm.from_urdf(planar_urdf(tmp_path), gravity=[0.0, -arm2.g, 0.0])
    rng = np.random.default_rng(3)
    for _ in range(200):
        q, v = rng.uniform(-3, 3, 2), rng.uniform(-5, 5, 2)
        M2, C2, G2 = dyn.terms(arm2, q, v)
        Ms, Cs, Gs = dyn.terms(serial, q, v)
        assert rel(Ms, M2) < TOL and rel(Gs, G2) < TOL
        assert np.linalg.norm(Cs - C2) <= TOL * (np.linalg.norm(C2) + np.linalg.norm(M2) * v @ v)


def test_planar_urdf_open_loop_matches_planar2(tmp_path):
    sc = fj.paper_scenario("a", "dsmc").with_updates(
        controllers=[dict(type="open_dq", u_d=-10.0, u_q=60.0), dict(type="open_dq", u_d=5.0, u_q=-40.0)],
        settings=dict(duration=0.1))
    X2, _ = states(sc)
    Xs, _ = states(as_serial(sc, planar_urdf(tmp_path)))
    assert np.max(np.abs(X2[-1, :2] - X2[0, :2])) > 0.01  # the arm moves
    scale = np.max(np.abs(X2), axis=0)
    assert np.max(np.abs(Xs - X2) / scale) < TOL


def test_planar_urdf_closed_loop_matches_planar2(tmp_path):
    """Paper case a, DSMC, 0.1 s: the switch states are decided from the same measured signals; the serial arm's
    rounding differs from planar2's in the last bits (and by the 1e-12 kg m^2 point inertia), which is far
    below every switching margin over this run."""
    sc = fj.paper_scenario("a", "dsmc").with_updates(settings=dict(duration=0.1))
    X2, b2 = states(sc)
    Xs, bs = states(as_serial(sc, planar_urdf(tmp_path)))
    scale = np.max(np.abs(X2), axis=0)
    err = np.max(np.abs(Xs - X2) / scale)
    assert err < TOL, err
    assert [bs.d.acc[j].n_transitions for j in range(2)] == [b2.d.acc[j].n_transitions for j in range(2)]


# ------------------------------------------------------------------ energy of the 7-joint arm with drives
MOVING7 = dict(q=[0.1, -0.5, 0.3, -2.0, 0.2, 1.5, -0.3], q_dot=[0.5, -0.4, 0.3, 0.6, -0.8, 1.0, -1.2],
               theta=[0.1005, -0.501, 0.3, -1.999, 0.201, 1.5, -0.301],
               theta_dot=[0.4, -0.3, 0.35, 0.5, -0.7, 1.1, -1.0], i_d=[1.0] * 7, i_q=[-2.0, 1.0, 0.5, -1, 2, -0.5, 1])


def panda_scenario(joint=None, controllers=None, duration=1.0, sample_time=1e-5):
    plant = presets.arm("panda").model_dump()
    if joint:
        for j in plant["joints"]:
            j.pop("sheet")  # the sized data sheet no longer describes a joint changed by hand
            for k, v in joint.items():
                j[k] = dict(j[k], **v) if isinstance(v, dict) else v
    return fj.Scenario.build(dict(
        name="panda", plant=plant, controllers=controllers or [dict(type="open_dq")] * 7,
        references=[dict(type="step", amplitude=0.0)] * 7,
        settings=dict(duration=duration, sample_time=sample_time, record_rate=1e3), initial=MOVING7))


def total(b, x):
    return sum(energy(b, x))


def test_panda_lossless_energy_drift():
    sc = panda_scenario(joint=dict(k_v=0.0, k_c=0.0, k_omega=0.0, motor=dict(R=0.0)))
    b = built(sc)
    x0 = final_state(b)
    E0 = total(b, x0)
    # gravity's zero is arbitrary: measure against the energy above the lowest possible potential (all masses
    # at the ends of the fully stretched arm hanging down is below any reachable V; its bound: -sum m g r_max)
    V_floor = -sum(sc.plant.arm.mass) * 9.81 * 1.5
    b.run()
    E = np.array([total(b, x) for x in record_states(b)])
    drift = np.max(np.abs(E - E0)) / (E0 - V_floor)
    assert drift < 1e-6, drift
    parts = np.array([energy(b, x) for x in record_states(b)])
    assert np.ptp(parts[:, 2]) > 1e-3 * (E0 - V_floor)  # the arm really moves under gravity (1000x the tolerance)
    assert np.ptp(parts[:, 1]) > 1e-3 * (E0 - V_floor)  # and energy swings through the springs


def test_panda_energy_balance_with_losses_and_damping():
    # T_s = 5 us: the balance closes to 1.7e-8 (RK4's truncation error: 5.7e-7 at 10 us, 32x more)
    sc = panda_scenario(joint=dict(d=2.0), controllers=[dict(type="open_dq", u_d=-0.5, u_q=2.0)] * 7,
                        duration=0.2, sample_time=5e-6)
    res = fj.simulate(sc)
    b = built(sc)
    E0 = total(b, final_state(b))
    ds = res.dataset
    xT = np.concatenate([ds[f"final_{v}"].values for v in ("q", "q_dot", "theta", "theta_dot", "i_d", "i_q")])
    E_T = total(b, xT)
    E_in, E_loss = float(ds.energy_in.sum()), float(ds.energy_loss.sum())
    scale = max(abs(E0), abs(E_T), abs(E_in), E_loss)
    assert abs((E_T - E0) - (E_in - E_loss)) < 1e-6 * scale, (E_T - E0, E_in - E_loss)
    assert E_loss > 0.01 * scale


def test_damping_zero_keeps_the_planar_fast_path_and_damping_changes_the_run():
    sc = fj.paper_scenario("a", "dsmc").with_updates(settings=dict(duration=0.01))
    X0, _ = states(sc)
    X0b, _ = states(sc.with_updates(plant=dict(joints=[dict(d=0.0), dict(d=0.0)])))
    assert np.array_equal(X0, X0b)
    Xd, _ = states(sc.with_updates(plant=dict(joints=[dict(d=5.0), dict(d=5.0)])))
    assert np.max(np.abs(Xd - X0)) > 1e-6


# ------------------------------------------------------------------ bad URDFs
GOOD_LINK = ('<inertial><mass value="1"/><inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/>'
             '</inertial>')


def urdf(tmp_path, links: dict, joints: list):
    body = "".join(f'<link name="{n}">{v}</link>' for n, v in links.items())
    for name, typ, parent, child in joints:
        body += (f'<joint name="{name}" type="{typ}"><parent link="{parent}"/><child link="{child}"/>'
                 '<axis xyz="0 0 1"/><limit effort="10" velocity="1" lower="-1" upper="1"/></joint>')
    p = tmp_path / "bad.urdf"
    p.write_text(f'<robot name="bad">{body}</robot>')
    return p


@pytest.mark.parametrize("case, needle", [
    ("missing_inertial", "link 'l1' has no <inertial>"),
    ("zero_mass", "link 'l1' has mass 0.0"),
    ("prismatic", "joint 'j1' has type 'prismatic'"),
    ("floating", "joint 'j1' has type 'floating'"),
    ("tree", "carries joints ['j1', 'j2']"),
    ("unknown_link", "joint 'j1' names unknown child link 'nowhere'"),
    ("not_pd", "link 'l1' has an inertia that is not positive definite"),
])
def test_bad_urdf_is_refused_naming_the_element(tmp_path, case, needle):
    links = dict(base="", l1=GOOD_LINK, l2=GOOD_LINK)
    joints = [("j1", "revolute", "base", "l1"), ("j2", "revolute", "l1", "l2")]
    if case == "missing_inertial":
        links["l1"] = ""
    elif case == "zero_mass":
        links["l1"] = GOOD_LINK.replace('mass value="1"', 'mass value="0"')
    elif case in ("prismatic", "floating"):
        joints[0] = ("j1", case, "base", "l1")
    elif case == "tree":
        joints[1] = ("j2", "revolute", "base", "l2")
    elif case == "unknown_link":
        joints[0] = ("j1", "revolute", "base", "nowhere")
    elif case == "not_pd":
        links["l1"] = GOOD_LINK.replace('ixx="0.1"', 'ixx="-0.1"')
    with pytest.raises(fj.ConfigError, match=None) as e:
        fj.Arm.from_urdf(urdf(tmp_path, links, joints))
    assert needle in str(e.value), str(e.value)


def test_the_good_urdf_of_the_bad_cases_loads(tmp_path):
    links = dict(base="", l1=GOOD_LINK, l2=GOOD_LINK)
    arm = fj.Arm.from_urdf(urdf(tmp_path, links, [("j1", "revolute", "base", "l1"), ("j2", "revolute", "l1", "l2")]))
    assert arm.n == 2 and arm.mass == [1.0, 1.0]


def test_locking_folds_the_joint_and_unknown_locks_are_refused(tmp_path):
    links = dict(base="", l1=GOOD_LINK, l2=GOOD_LINK)
    p = urdf(tmp_path, links, [("j1", "revolute", "base", "l1"), ("j2", "prismatic", "l1", "l2")])
    arm = fj.Arm.from_urdf(p, lock={"j2": 0.2})
    assert arm.n == 1 and arm.mass == [2.0]
    # l2 sits 0.2 m along z of l1: the merged com is halfway
    assert arm.com[0] == pytest.approx([0.0, 0.0, 0.1])
    with pytest.raises(fj.ConfigError, match="lock names joint 'j9'"):
        fj.Arm.from_urdf(p, lock=["j9"])


def test_the_c_core_refuses_a_bad_serial_arm():
    arm = presets.serial_arm("ur5").model_dump()
    arm["mass"][2] = -1.0
    with pytest.raises(fj.ConfigError, match=r"arm.mass\[2\] \(must be a finite number > 0\)"):
        dyn.mass_matrix(fj.config.plant.SerialArm(**arm), np.zeros(6))


def test_per_joint_parameters_from_toml(tmp_path):
    p = tmp_path / "joints.toml"
    p.write_text('[joints.panda_joint2]\nk = 5000.0\nd = 1.5\n[joints.panda_joint2.motor]\nR = 0.5\n')
    plant = presets.arm("panda", joints=p)
    sized = presets.arm("panda")
    j2, j2s = plant.joints[1], sized.joints[1]
    assert (j2.k, j2.d, j2.motor.R) == (5000.0, 1.5, 0.5)
    assert j2.motor.L == j2s.motor.L and plant.joints[0] == sized.joints[0]
    # an override of a field the sized sheet sets replaces the sheet; the other joints keep theirs
    assert j2.sheet is None and j2s.sheet is not None and plant.joints[0].sheet == j2s.sheet
    with pytest.raises(fj.ConfigError, match="no such movable joint"):
        presets.arm("panda", joints={"elbow": {"k": 1.0}})


def test_sme_on_a_serial_arm_needs_its_nominal_model():
    plant = presets.arm("ur5").model_dump()
    sc = fj.Scenario.build(dict(name="s", plant=plant, controllers=[dict(type="sme")] * 6,
                                references=[dict(type="step", amplitude=1.0)] * 6,
                                settings=dict(duration=1e-4, sample_time=1e-5)))
    with pytest.raises(fj.ConfigError, match=r"controllers\[0\] \(sme\).*give a_hat and b_hat"):
        fj.simulate(sc)


def test_signed_permutation_frames_of_every_kind_match_pinocchio(tmp_path):
    """Joint frames turned by multiples of 90 deg: the rotations the ABA shuffles with literal indices (identity,
    Rx(+-90 deg): rcode_ 1-3) and others it shuffles with the permutation read at run time (rcode_ 0 with fastR_),
    against Pinocchio from the same URDF."""
    h = 1.5707963267948966
    rpys = ["0 0 0", f"{h} 0 0", f"{-h} 0 0", f"0 0 {h}", f"0 {h} 0", f"{h} 0 {h}"]
    links, joints = '<link name="base"/>', ""
    rng = np.random.default_rng(3)
    for i, rpy in enumerate(rpys):
        c = rng.uniform(-0.1, 0.1, 3)
        links += (f'<link name="l{i}"><inertial><origin xyz="{c[0]} {c[1]} {c[2]}"/><mass value="{1.0 + i}"/>'
                  f'<inertia ixx="{0.02 + 0.01 * i}" ixy="0.001" ixz="-0.002" iyy="0.03" iyz="0.0015" izz="0.025"/>'
                  '</inertial></link>')
        parent = "base" if i == 0 else f"l{i - 1}"
        joints += (f'<joint name="j{i}" type="revolute"><parent link="{parent}"/><child link="l{i}"/>'
                   f'<origin xyz="0.05 -0.02 0.2" rpy="{rpy}"/><axis xyz="0 0 1"/>'
                   '<limit effort="10" velocity="1" lower="-4" upper="4"/></joint>')
    path = tmp_path / "perm.urdf"
    path.write_text(f'<robot name="perm">{links}{joints}</robot>')
    c = dyn.prepared(fj.Arm.from_urdf(path))
    codes = [(c.a.fastR_[i], c.a.rcode_[i]) for i in range(len(rpys))]
    assert codes[:3] == [(1, 1), (1, 2), (1, 3)] and all(f == 1 and r == 0 for f, r in codes[3:]), codes
    model = pin.buildModelFromUrdf(str(path))
    data = model.createData()
    worst = 0.0
    for _ in range(200):
        q, v, tau = rng.uniform(-math.pi, math.pi, 6), rng.uniform(-3, 3, 6), rng.uniform(-5, 5, 6)
        worst = max(worst, rel(dyn.forward(c, q, v, tau), pin.aba(model, data, q, v, tau)))
    assert worst < TOL, worst
