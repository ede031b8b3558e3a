"""Robot presets: serial arms from the URDFs the ``example-robot-data`` package installs (loaded from the installed
package, never copied), with elastic joints and PMSM drives sized from the URDF's limits (docs/serial.md §2).

Sizing rule of one joint from its URDF effort limit tau_max [N m] and velocity limit w_max [rad/s], starting from
the paper's drive (k_t = 1.44 N m/A, R = 0.68 ohm, L = 44.5 mH, J = 1.5 kg m^2 at gamma = 40, P = 4):

* gear ratio gamma = 100 (a harmonic drive), current at the effort limit I_max = 10 A, so the motor's torque
  constant k_t = tau_max / (gamma I_max) and lambda0 = k_t / (1.5 P);
* the paper's motor rewound for that k_t (turns in proportion to k_t): R and L scale with (k_t / 1.44)^2;
* rotor inertia in proportion to the motor's torque rating, J_r = (1.5 / 40^2) (k_t / 1.44) kg m^2, reflected to the
  link side J = gamma^2 J_r;
* stiffness k = tau_max / 0.01 rad (1 % of a radian of deflection at the effort limit), no joint damping;
* losses: k_omega = k_v = 0.01 tau_max / w_max, k_c = 0.005 tau_max;
* bus voltage from the speed limit: at w_max and I_max the motor needs |u_dq| = |(R I_max + lambda0 w_e,
  -L w_e I_max)| with w_e = P gamma w_max; U0 gives 20 % margin over it on the hexagon's inscribed circle,
  (4/3) U0 cos(30 deg) = 1.2 |u_dq|.

Per-joint parameters may be overridden from a TOML file (``[joints.<joint name>]`` tables of
:class:`~flexjoint.config.plant.Joint` fields) or a dict of the same shape.
"""

from __future__ import annotations

import math
from importlib import metadata
from pathlib import Path
from typing import Mapping, Optional, Sequence, Union

from ..errors import ConfigError
from . import paper
from ._toml import read_toml
from .plant import Arm, Joint, Plant, SerialArm

#: preset name -> (URDF path inside the example-robot-data package's data folder, joints to lock)
ROBOTS = {
    "panda": ("panda_description/urdf/panda.urdf", ("panda_finger_joint1", "panda_finger_joint2")),
    "ur5": ("ur_description/urdf/ur5_robot.urdf", ()),
}

GAMMA = 100.0
I_MAX = 10.0
POLES = 4.0
#: the paper's drive, the reference of the sizing rule: its k_t = (3/2) P lambda0 = 1.44 N m/A, R [ohm], L [H] and
#: rotor inertia J / gamma^2 [kg m^2]
KT_REF, R_REF, L_REF, JR_REF = 1.5 * paper.P * paper.LAMBDA0, paper.R, paper.L, paper.J / paper.GAMMA ** 2


def robot_urdf(name: str) -> Path:
    """The installed URDF of preset ``name`` (from the example-robot-data package)."""
    if name not in ROBOTS:
        raise ConfigError(f"robot = {name!r}: unknown; allowed: {sorted(ROBOTS)}")
    try:
        dist = metadata.distribution("example-robot-data")
    except metadata.PackageNotFoundError as e:
        raise ConfigError("the robot presets need the 'robots' extra: pip install 'flexjoint[robots]' "
                          "(example-robot-data is missing)") from e
    p = Path(dist.locate_file(f"cmeel.prefix/share/example-robot-data/robots/{ROBOTS[name][0]}"))
    if not p.is_file():  # pragma: no cover - a broken installation
        raise ConfigError(f"robot {name!r}: {p} is not installed")
    return p


def size_joint(effort: Optional[float], velocity: Optional[float], name: str = "joint") -> Joint:
    """A :class:`Joint` sized from the joint's effort [N m] and velocity [rad/s] limits (the rule above)."""
    for what, v in (("effort", effort), ("velocity", velocity)):
        if v is None or not (math.isfinite(v) and v > 0):
            raise ConfigError(f"joint {name!r}: URDF {what} limit = {v!r}; sizing its drive needs a finite limit > 0 "
                              "(give the joint's parameters explicitly)")
    k_t = effort / (GAMMA * I_MAX)
    s = (k_t / KT_REF) ** 2
    R, L = R_REF * s, L_REF * s
    lam = k_t / (1.5 * POLES)
    w_e = POLES * GAMMA * velocity
    u = math.hypot(R * I_MAX + lam * w_e, L * w_e * I_MAX)
    U0 = 1.2 * u / ((4.0 / 3.0) * math.cos(math.pi / 6))
    loss = 0.01 * effort / velocity
    return Joint(k=effort / 0.01, J=GAMMA ** 2 * JR_REF * k_t / KT_REF, gamma=GAMMA, k_omega=loss, k_v=loss,
                 k_c=0.005 * effort, motor=dict(R=R, L=L, lambda0=lam, P=POLES), inverter=dict(U0=U0))


def _overrides(joints: Union[None, str, Path, Mapping]) -> dict:
    """The per-joint overrides as a dict joint name -> dict of Joint fields, checked for shape."""
    if joints is None:
        return {}
    where = "joints"
    if isinstance(joints, (str, Path)):
        data, _ = read_toml(joints, "joint parameter file")
        unknown = sorted(set(data) - {"joints"})
        if unknown:
            raise ConfigError(f"joint parameter file {str(joints)!r}: unknown top-level key(s) {unknown}; allowed: "
                              "[joints.<joint name>] tables")
        where = f"joint parameter file {str(joints)!r}: joints"
        joints = data.get("joints", {})
    if not isinstance(joints, Mapping):
        raise ConfigError(f"{where} = {joints!r}; allowed: a table of [joints.<joint name>] tables (a dict joint "
                          "name -> fields)")
    for name, fields in joints.items():
        if not isinstance(fields, Mapping):
            raise ConfigError(f"{where}.{name} = {fields!r}; allowed: a table of Joint fields (k, J, gamma, motor, "
                              "inverter, ...)")
    return {str(k): dict(v) for k, v in joints.items()}


def plant_from_urdf(path, lock: Union[None, Sequence[str], Mapping[str, float]] = None,
                    joints: Union[None, str, Path, Mapping] = None, **arm_fields) -> Plant:
    """A plant of the URDF's serial arm with one elastic joint and PMSM drive per joint: sized from the URDF
    (:func:`size_joint`), then the fields of ``joints`` (a TOML file with ``[joints.<name>]`` tables, or a dict
    name -> fields) laid over them."""
    arm = Arm.from_urdf(path, lock=lock, **arm_fields)
    over = _overrides(joints)
    unknown = set(over) - set(arm.joint_names)
    if unknown:
        raise ConfigError(f"joint parameters for {sorted(unknown)}: no such movable joint; joints: {arm.joint_names}")
    from .scenario import validate

    js = []
    for i, name in enumerate(arm.joint_names):
        fields = over.get(name, {})
        # a joint given in full (its sizing fields all overridden) needs no URDF limits
        if {"k", "J", "gamma", "k_omega", "k_v", "k_c", "motor", "inverter"} <= set(fields):
            base = Joint().model_dump()
        else:
            base = size_joint(arm.effort[i], arm.velocity[i], name).model_dump()
        for k, v in fields.items():
            base[k] = dict(base[k], **v) if isinstance(v, Mapping) and isinstance(base.get(k), dict) else v
        try:
            js.append(validate(Joint, base))
        except ConfigError as e:
            raise ConfigError(str(e).replace("invalid scenario:", f"joint parameters of {name!r}:", 1)) from None
    return validate(Plant, dict(arm=arm, joints=js))


def arm(name: str, joints: Union[None, str, Path, Mapping] = None, **arm_fields) -> Plant:
    """Preset robot ``name`` ("panda": 7 joints, fingers locked; "ur5": 6 joints) as a plant with elastic joints
    and PMSM drives (docs/serial.md §2)."""
    return plant_from_urdf(robot_urdf(name), lock=list(ROBOTS[name][1]), joints=joints, **arm_fields)


def serial_arm(name: str, **arm_fields) -> SerialArm:
    """The rigid arm of preset ``name`` alone."""
    return Arm.from_urdf(robot_urdf(name), lock=list(ROBOTS[name][1]), **arm_fields)
