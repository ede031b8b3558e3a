"""The external arm (csrc/dyn/fj_external.c, config ExternalArm): the link side of another model, as the FMU's drive
mode uses it (docs/fmi.md). Its links follow q0 + q_dot0 t + (1/2) q_ddot t^2 exactly whatever torque the joints
apply, the joint torque is the spring's k (theta - q), link friction is refused with the field named, and a blocked
link (the defaults) sees the controller hold the commanded torque against it."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import flexjoint as fj
from flexjoint.core._core import ffi, lib
from flexjoint.errors import ConfigError


def external(q_ddot=None, initial=None, controller="dsmc", duration=0.01, **settings):
    d = fj.paper_scenario("a", controller, duration=duration, **settings).model_dump()
    d["plant"]["arm"] = dict(kind="external", n=2, **({"q_ddot": q_ddot} if q_ddot is not None else {}))
    for jp in d["plant"]["joints"]:
        jp["k_v"] = jp["k_c"] = 0.0
    d["settings"]["t_steady"] = 0.0
    if initial:
        d["initial"] = initial
    return fj.Scenario.build(d)


def test_links_follow_the_held_acceleration_exactly():
    sc = external(q_ddot=[3.0, -2.0], initial=dict(q=[0.1, -0.4], q_dot=[0.5, 0.0], theta=[0.1, -0.4]))
    ds = fj.simulate(sc).dataset
    t = ds.time.values
    q1 = 0.1 + 0.5 * t + 1.5 * t**2
    q2 = -0.4 - t**2
    assert np.max(np.abs(ds.q.sel(joint=1).values - q1)) < 1e-13
    assert np.max(np.abs(ds.q.sel(joint=2).values - q2)) < 1e-13
    assert np.max(np.abs(ds.q_dot.sel(joint=1).values - (0.5 + 3.0 * t))) < 1e-12
    # the spring between the prescribed link and the motor carries the recorded torque
    k = sc.plant.joints[0].k
    tau = k * (ds.theta.sel(joint=1).values - ds.q.sel(joint=1).values)
    assert np.max(np.abs(ds.tau.sel(joint=1).values - tau)) < 1e-9 * max(1.0, np.max(np.abs(tau)))


def test_a_blocked_link_gets_the_commanded_torque():
    ds = fj.simulate(external(duration=0.1)).dataset
    assert np.all(ds.q.values == ds.q.values[0])  # q_dot0 = 0, q_ddot = 0: the links do not move
    tail = ds.tau.sel(time=slice(0.08, None))
    assert float(np.max(np.abs(tail - 10.0))) < 0.1, float(np.max(np.abs(tail - 10.0)))


def test_link_friction_is_refused_in_the_config_and_in_the_core():
    d = external().model_dump()
    d["plant"]["joints"][1]["k_c"] = 0.5
    with pytest.raises(ConfigError, match=r"joints\[1\]\.k_c = 0\.5.*allowed: 0 with an external arm"):
        fj.Scenario.build(d)
    a = ffi.new("fj_arm *")
    a.kind, a.n, a.eps_c = lib.FJ_ARM_EXTERNAL, 2, 1.0
    err = ffi.new("fj_error *")
    assert lib.fj_arm_check(a, err) == lib.FJ_OK
    a.k_v[1] = 2.0
    assert lib.fj_arm_check(a, err) == lib.FJ_EARG
    assert ffi.string(err.field).decode().startswith("arm.k_v[1] (must be 0") and err.value == 2.0
    a.k_v[1] = 0.0
    a.qdd_ext[0] = float("nan")
    assert lib.fj_arm_check(a, err) == lib.FJ_EARG and ffi.string(err.field).decode().startswith("arm.qdd_ext[0]")


def test_joint_count_and_accelerations_are_checked():
    d = external().model_dump()
    d["plant"]["arm"]["q_ddot"] = [1.0]
    with pytest.raises(ConfigError, match=r"q_ddot: 1 entries; allowed: 2"):
        fj.Scenario.build(d)
    d["plant"]["arm"] = dict(kind="external", n=3)
    with pytest.raises(ConfigError, match=r"external arm has n = 3"):
        fj.Scenario.build(d)


def test_the_sme_nominal_model_needs_the_planar_arm():
    d = external(controller="sme").model_dump()
    with pytest.raises(ConfigError, match=r"planar arm only; give a_hat and b_hat explicitly for the external arm"):
        fj.simulate(fj.Scenario.build(d))


def test_the_energy_check_is_left_out_where_another_model_moves_the_links():
    """Moving links of the external arm do work on the joints that the run does not count (the other model's), so
    the plausibility net's energy balance would report a gain that is not there; it is not checked then. Blocked
    links do no work: the balance is checked and holds."""
    from flexjoint.sim.plausibility import PlausibilityWarning, findings

    moving = external(q_ddot=[3.0, -2.0], initial=dict(q=[0.1, -0.4], q_dot=[0.5, 0.0], theta=[0.1, -0.4]))
    with warnings.catch_warnings():
        warnings.simplefilter("error", PlausibilityWarning)
        res = fj.simulate(moving)
    assert res.dataset.attrs["plausibility"] == "ok"
    blocked = fj.simulate(external(duration=0.02))
    assert findings(blocked) == [] and float(blocked.dataset.energy_in.sum()) > 1e-3  # checked: energy moved
