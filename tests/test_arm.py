"""Rigid arm of model.md §2 (csrc/dyn/fj_planar2.c) against an independent rigid-body library (Pinocchio).

The planar two-link arm is built in Pinocchio from first principles: two revolute joints about z, link 1 of
length L1 from joint 1 to joint 2, point masses M1, M2 (zero rotational inertia) at the distal link ends, gravity
along -y in the plane of motion. With angles from the horizontal the gravity potential is
V = g ((M1 + M2) L1 sin q1 + M2 L2 sin(q1 + q2)), the C model's. Then, at >= 1000 random states,

    M(q)          = crba(q)
    C(q, q_dot) q_dot = rnea(q, q_dot, 0) - G(q)
    G(q)          = computeGeneralizedGravity(q)

must agree with fj_arm_terms to 1e-9 in a norm-based relative error ||a - b|| / ||b||.
"""

from __future__ import annotations

import numpy as np
import pytest

from conftest import built, deriv, dptr, scenario
from flexjoint.core._core import ffi, lib

pin = pytest.importorskip("pinocchio")

N_STATES = 1000
TOL = 1e-9


def pinocchio_arm(M1, M2, L1, L2, g):
    model = pin.Model()
    j1 = model.addJoint(0, pin.JointModelRZ(), pin.SE3.Identity(), "joint1")
    model.appendBodyToJoint(j1, pin.Inertia(M1, np.array([L1, 0.0, 0.0]), np.zeros((3, 3))), pin.SE3.Identity())
    j2 = model.addJoint(j1, pin.JointModelRZ(), pin.SE3(np.eye(3), np.array([L1, 0.0, 0.0])), "joint2")
    model.appendBodyToJoint(j2, pin.Inertia(M2, np.array([L2, 0.0, 0.0]), np.zeros((3, 3))), pin.SE3.Identity())
    model.gravity = pin.Motion(np.array([0.0, -g, 0.0]), np.zeros(3))
    return model, model.createData()


class CArm:
    """fj_arm_terms of the C core for one arm (the arm struct of a built scenario)."""

    def __init__(self, **arm):
        self.b = built(scenario(arm=arm))
        self.bufs = {k: np.zeros(s) for k, s in dict(q=2, qd=2, M=4, Cqd=2, G=2, F=2).items()}

    def terms(self, q, qd):
        b = self.bufs
        b["q"][:] = q
        b["qd"][:] = qd
        st = lib.fj_arm_terms(ffi.addressof(self.b.m.plant.arm), *(dptr(b[k]) for k in ("q", "qd", "M", "Cqd", "G", "F")))
        assert st == 0
        return b["M"].reshape(2, 2).copy(), b["Cqd"].copy(), b["G"].copy(), b["F"].copy()


def rel(a, b):
    return float(np.linalg.norm(np.asarray(a) - np.asarray(b)) / np.linalg.norm(b))


@pytest.mark.parametrize("arm", [dict(), dict(M1=1.3, M2=3.7, L1=0.8, L2=0.35, g=9.81)], ids=["paper", "other"])
def test_arm_terms_match_pinocchio(arm):
    c = CArm(**arm)
    a = c.b.sc.plant.arm
    model, data = pinocchio_arm(a.M1, a.M2, a.L1, a.L2, a.g)
    rng = np.random.default_rng(20190101)
    worst = dict(M=0.0, Cqd=0.0, G=0.0)
    for _ in range(N_STATES):
        q = rng.uniform(-np.pi, np.pi, 2)
        qd = rng.uniform(-10.0, 10.0, 2)
        M, Cqd, G, _F = c.terms(q, qd)
        Mp = pin.crba(model, data, q)
        Mp = np.triu(Mp) + np.triu(Mp, 1).T  # crba fills the upper triangle
        Gp = pin.computeGeneralizedGravity(model, data, q)
        Cp = pin.rnea(model, data, q, qd, np.zeros(2)) - Gp
        worst["M"] = max(worst["M"], rel(M, Mp))
        worst["Cqd"] = max(worst["Cqd"], rel(Cqd, Cp))
        worst["G"] = max(worst["G"], rel(G, Gp))
        assert np.allclose(M, M.T, rtol=0, atol=0)
    assert max(worst.values()) < TOL, worst


def test_gravity_potential_is_gravity_torque():
    """G(q) = dV/dq, with V the potential fj_energy uses (central differences, step 1e-6 rad)."""
    b = built(scenario())
    c = CArm()
    rng = np.random.default_rng(3)
    for _ in range(50):
        q = rng.uniform(-np.pi, np.pi, 2)
        x = np.zeros(12)
        x[:2] = q
        x[4:6] = q
        from conftest import energy

        dV = []
        for i in range(2):
            e = np.zeros(12)
            e[i] = e[4 + i] = 1e-6  # theta moves with q: the spring energy stays zero
            dV.append((energy(b, x + e)[2] - energy(b, x - e)[2]) / 2e-6)
        _M, _C, G, _F = c.terms(q, np.zeros(2))
        assert rel(dV, G) < 1e-8


def test_forward_dynamics_match_pinocchio_aba():
    """q_ddot of the full plant derivative (fj_deriv) is Pinocchio's aba with the joint torque minus friction:
    M q_ddot + C q_dot + G = tau - F(q_dot), tau = k (theta - q), F = k_v q_dot + k_c tanh(q_dot / eps_c)."""
    sc = scenario()
    b = built(sc)
    a = sc.plant.arm
    model, data = pinocchio_arm(a.M1, a.M2, a.L1, a.L2, a.g)
    jp = sc.plant.joints
    k = np.array([j.k for j in jp])
    k_v = np.array([j.k_v for j in jp])
    k_c = np.array([j.k_c for j in jp])
    rng = np.random.default_rng(11)
    worst = 0.0
    for _ in range(N_STATES):
        q = rng.uniform(-np.pi, np.pi, 2)
        qd = rng.uniform(-5.0, 5.0, 2)
        th = q + rng.uniform(-0.01, 0.01, 2)
        x = np.concatenate([q, qd, th, rng.uniform(-5, 5, 2), rng.uniform(-20, 20, 4)])
        dx = deriv(b, x, [0.0, 0.0], [0.0, 0.0])
        F = k_v * qd + k_c * np.tanh(qd / a.eps_c)
        qdd = pin.aba(model, data, q, qd, k * (th - q) - F)
        np.testing.assert_array_equal(dx[:2], qd)
        worst = max(worst, rel(dx[2:4], qdd))
    assert worst < TOL


def test_friction_is_the_smooth_coulomb_law():
    c = CArm()
    a = c.b.sc.plant.arm
    j = c.b.sc.plant.joints[0]
    for qd in [(-3.0, 0.002), (0.0, -0.0005), (1e-4, 7.0)]:
        _M, _C, _G, F = c.terms(np.zeros(2), np.array(qd))
        want = j.k_v * np.array(qd) + j.k_c * np.tanh(np.array(qd) / a.eps_c)
        np.testing.assert_allclose(F, want, rtol=1e-14, atol=1e-15)
