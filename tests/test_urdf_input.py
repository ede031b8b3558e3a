"""Hostile and unusual URDFs (config/urdf.py, Arm.from_urdf, the presets): every one is either read correctly or
refused with a ConfigError naming the element; none leaks a pydantic, recursion, linear-algebra or overflow error,
and none is half-read by a recovering XML parser."""

from __future__ import annotations

import math

import numpy as np
import pytest

import flexjoint as fj
from flexjoint.config import robots

pytest.importorskip("yourdfpy")


def _presets():
    from importlib import metadata

    try:
        metadata.distribution("example-robot-data")
    except metadata.PackageNotFoundError:
        pytest.skip("the robot presets need example-robot-data")

INERTIA = 'ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"'
LIMIT = '<limit lower="-1" upper="1" effort="10" velocity="2"/>'


def link(name, mass="1", inertia=INERTIA):
    return f'<link name="{name}"><inertial><mass value="{mass}"/><inertia {inertia}/></inertial></link>'


def joint(name, parent, child, typ="revolute", axis="0 0 1", limit=LIMIT, origin='xyz="0 0 0.1" rpy="0 0 0"'):
    return (f'<joint name="{name}" type="{typ}"><parent link="{parent}"/><child link="{child}"/>'
            f'<origin {origin}/><axis xyz="{axis}"/>{limit}</joint>')


def robot(body):
    return f'<?xml version="1.0"?>\n<robot name="r">\n{body}\n</robot>\n'


def two(**kw):
    return robot('<link name="base"/>' + link("l1") + link("l2") + joint("j1", "base", "l1", **kw) +
                 joint("j2", "l1", "l2", **kw))


def write(tmp_path, text, name="r.urdf"):
    p = tmp_path / name
    p.write_text(text)
    return p


def run_arm(arm, tmp_path):
    """A plant of the arm with the default joints: saved to TOML, read back, simulated, written to netCDF."""
    plant = fj.Plant(arm=arm, joints=[fj.Joint() for _ in range(arm.n)])
    sc = fj.Scenario(plant=plant, controllers=[fj.DSMC() for _ in range(arm.n)],
                     references=[fj.Step(amplitude=1.0) for _ in range(arm.n)],
                     settings=fj.Settings(duration=2e-4, t_steady=0.0))
    sc.save(tmp_path / "s.toml")
    back = fj.Scenario.load(tmp_path / "s.toml")
    assert back == sc
    res = fj.simulate(back)
    res.to_netcdf(tmp_path / "r.nc")
    assert np.all(np.isfinite(fj.Result.from_netcdf(tmp_path / "r.nc").dataset.tau.values))
    return res


@pytest.mark.parametrize("kw", [dict(typ="continuous", limit='<limit effort="10" velocity="2"/>'),
                                dict(limit='<limit effort="10" velocity="2"/>'),
                                dict(typ="continuous", limit="")])
def test_continuous_joints_and_missing_limits_run_and_save(tmp_path, kw):
    """A continuous joint or a joint without position limits: 'NoneType is not TOML serializable', raised after
    the whole run. A missing limit is now an infinite one, which TOML and netCDF hold."""
    arm = fj.Arm.from_urdf(write(tmp_path, two(**kw)))
    assert arm.lower == [-math.inf] * 2 and arm.upper == [math.inf] * 2
    run_arm(arm, tmp_path)
    if kw["limit"]:
        robots.plant_from_urdf(tmp_path / "r.urdf")  # effort and velocity given: the drives are sized


def test_the_arm_study_takes_infinite_limits(tmp_path):
    """The task study's motion, start pose and metrics on joints without limits (inf in the arm)."""
    from flexjoint.analysis.metrics import task_metrics
    from flexjoint.config.motions import default_pose
    from flexjoint.studies.arm import pick_and_place

    arm = fj.Arm.from_urdf(write(tmp_path, two(typ="continuous", limit="")))
    res = run_arm(arm, tmp_path)
    assert np.isfinite(task_metrics(res)[["rms_error", "peak_tau_d", "voltage_margin"]].values).all()
    home = default_pose(arm.lower, arm.upper)
    assert home == [0.0, 0.0]
    m = pick_and_place(fj.Plant(arm=arm, joints=[fj.Joint() for _ in range(arm.n)]), home)
    assert np.isfinite(np.array(m["points"])).all()


@pytest.mark.parametrize("text, words", [
    (two()[:-30], r"not well-formed XML at line \d+, column \d+"),
    (two().replace("</robot>", "<link name='x'></robot>"), r"not well-formed XML at line 4, column \d+: Opening "
                                                           r"and ending tag mismatch"),
    ("\x00\x01garbage", r"not well-formed XML at line 1"),
    ("", r"not well-formed XML at line 1, column 1: Document is empty"),
    ("<foo/>", r"the root element is <foo>; allowed: <robot"),
    ('<?xml version="1.0"?><!DOCTYPE r [<!ENTITY x SYSTEM "file:///etc/passwd">]><robot name="&x;"></robot>',
     r"not well-formed XML|DOCTYPE"),
])
def test_malformed_xml_is_reported_as_such(tmp_path, text, words):
    """yourdfpy fell back to a recovering parser: a truncated file was read as far as it went and reported as
    'no movable joint left' or 'velocity limit = None'; an entity was expanded."""
    with pytest.raises(fj.ConfigError, match=words) as e:
        fj.Arm.from_urdf(write(tmp_path, text))
    assert "movable" not in str(e.value) and "limit" not in str(e.value)


def _deep(n):
    return robot('<link name="base"/>' + "".join(link(f"f{i}") for i in range(n)) + joint("j0", "base", "f0") +
                 "".join(joint(f"x{i}", f"f{i}", f"f{i + 1}", typ="fixed") for i in range(n - 1)))


def test_a_long_chain_of_fixed_joints_is_folded_without_recursion(tmp_path):
    """3000 fixed joints after one revolute: RecursionError before (the folding recursed once per joint)."""
    arm = fj.Arm.from_urdf(write(tmp_path, _deep(3000)))
    assert arm.n == 1 and arm.mass[0] == pytest.approx(3000.0)


#: URDFs that leaked pydantic, overflow or other raw errors before, with what the message says now
LEAKS = {
    "mass_overflow": (robot('<link name="base"/>' + link("l1", mass="1e308") + link("l1b", mass="1e308") +
                            joint("j1", "base", "l1") + joint("fx", "l1", "l1b", typ="fixed")),
                      r"link 'l1' with the links fixed to it has mass inf kg.*not all finite"),
    "origin_inf": (two(origin='xyz="1e400 0 0" rpy="0 0 0"'), r"joint 'j1': <origin> .*allowed: finite numbers"),
    "axis_inf": (two(axis="inf 0 0"), r"joint 'j1' has <axis xyz=\"inf 0 0\">; allowed: three finite numbers"),
    "axis_short": (two(axis="1 0"), r"joint 'j1' has <axis xyz=\"1 0\">; allowed: three finite numbers"),
    "axis_nan": (two(axis="nan 0 0"), r"joint 'j1' has <axis xyz=\"nan 0 0\">"),
    "effort_nan": (two(limit='<limit lower="-1" upper="1" effort="nan" velocity="2"/>'),
                   r"joint 'j1' has <limit effort=\"nan\">; allowed: a number >= 0"),
    "lower_nan": (two(limit='<limit lower="nan" upper="1" effort="10" velocity="2"/>'),
                  r"joint 'j1' has <limit lower=\"nan\">"),
    "inertia_nan": (two().replace('ixx="0.1"', 'ixx="nan"', 1), r"link 'l1': <inertia> = .*allowed: finite"),
    "not_a_number": (two().replace('<mass value="1"/>', '<mass value="heavy"/>', 1),
                     r"could not be parsed: ValueError: could not convert string to float: 'heavy'"),
    # accepted before, with a silently wrong arm
    "lower_above_upper": (two(limit='<limit lower="1" upper="-1" effort="10" velocity="2"/>'),
                          r"joint 'j1' has <limit lower=\"1\" upper=\"-1\">; allowed: lower <= upper"),
    "duplicate_link": (robot('<link name="base"/>' + link("l1") + link("l1") + joint("j1", "base", "l1")),
                       r"two <link> elements are named 'l1' \(the second at line 3\)"),
    "duplicate_joint": (robot('<link name="base"/>' + link("l1") + link("l2") + joint("j", "base", "l1") +
                              joint("j", "l1", "l2")), r"two <joint> elements are named 'j'"),
}


@pytest.mark.parametrize("name", sorted(LEAKS))
def test_bad_values_are_config_errors_naming_the_element(tmp_path, name):
    text, words = LEAKS[name]
    with pytest.raises(fj.ConfigError, match=words):
        fj.Arm.from_urdf(write(tmp_path, text))


def test_an_axis_scaled_far_from_one_keeps_its_direction(tmp_path):
    """(1e-300, 0, 0) was taken for a zero axis; its direction is x."""
    arm = fj.Arm.from_urdf(write(tmp_path, two(axis="1e-300 0 0")))
    assert arm.axis[0] == [1.0, 0.0, 0.0]


@pytest.mark.parametrize("kw, words", [
    (dict(gravity="x"), r"(?s)invalid serial arm from URDF .*gravity = 'x'"),
    (dict(algo="fast"), r"algo = 'fast'"),
    (dict(mass=[1.0, 1.0]), r"mass come from the URDF"),
    (dict(lock={"j1": "x"}), r"lock\['j1'\] = 'x'; allowed: a finite position"),
    (dict(lock={"j1": math.nan}), r"lock\['j1'\] = nan"),
    (dict(lock=5), r"lock = 5; allowed: a list of joint names"),
])
def test_from_urdf_arguments_are_checked(tmp_path, kw, words):
    """Raw pydantic ValidationError, TypeError or ValueError before."""
    with pytest.raises(fj.ConfigError, match=words):
        fj.Arm.from_urdf(write(tmp_path, two()), **kw)


@pytest.mark.parametrize("joints, words", [
    ({"panda_joint1": {"k": -1.0}}, r"joint parameters of 'panda_joint1':\n  k = -1.0: out of range; allowed: > 0"),
    ({"panda_joint1": {"motor": {"R": "x"}}}, r"(?s)joint parameters of 'panda_joint1'.*motor.R = 'x'"),
    ({"panda_joint1": 3}, r"joints.panda_joint1 = 3; allowed: a table of Joint fields"),
    (5, r"joints = 5; allowed: a table of \[joints.<joint name>\] tables"),
])
def test_preset_overrides_are_checked(joints, words):
    """Raw pydantic ValidationError or AttributeError before."""
    _presets()
    with pytest.raises(fj.ConfigError, match=words):
        fj.presets.arm("panda", joints=joints)


def test_a_joint_parameter_file_with_a_wrong_shape(tmp_path):
    _presets()
    p = tmp_path / "j.toml"
    p.write_text("joints = 3\n")
    with pytest.raises(fj.ConfigError, match=r"joint parameter file .*joints = 3"):
        fj.presets.arm("panda", joints=p)
    p.write_text("[joint.panda_joint1]\nk = 1.0\n")
    with pytest.raises(fj.ConfigError, match=r"unknown top-level key\(s\) \['joint'\]"):
        fj.presets.arm("panda", joints=p)


def test_a_non_ascii_attribute_name_is_not_read_by_a_recovering_parser(tmp_path, caplog):
    """Found by fuzzing: `<limit uppeЍ="2" .../>` is well-formed, but the tree written back as ASCII was not, so
    yourdfpy fell back to its recovering parser and the arm was half-read ('link l2 has no <inertial>')."""
    import logging

    text = two().replace('upper="1"', 'uppe\u040d="1"', 1)
    with caplog.at_level(logging.INFO):
        arm = fj.Arm.from_urdf(write(tmp_path, text))
    assert "different parsing approach" not in caplog.text
    assert arm.n == 2 and arm.upper[0] == math.inf and arm.upper[1] == 1.0  # the unknown attribute is ignored
