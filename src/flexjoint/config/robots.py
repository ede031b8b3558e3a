"""Robot presets: serial arms from the URDFs the ``example-robot-data`` package installs (loaded from the installed
package, never copied), with elastic joints and PMSM drives sized from the URDF's limits (docs/task.md §2,
docs/serial.md §2).

The sizing rule is :func:`flexjoint.config.drives.size_drive`: a real motor family (maxon's EC 45 flat 70 W) scaled
in stack length to the joint's torque (effort limit = 3 x the continuous torque) and rewound so that a standard
48 V bus reaches the velocity limit at the effort limit with 15 % of the modulator's linear range to spare, behind a
strain-wave gear of ratio 100; the stiffness and losses by :func:`flexjoint.config.drives.joint_mechanics`; the
sized data sheet is kept on each joint (``sheet``). :func:`size_joint` gives one joint, :func:`drive_sheets` the
sheets of a preset or URDF.

Per-joint parameters may be overridden from a TOML file (``[joints.<joint name>]`` tables of
:class:`~flexjoint.config.plant.Joint` fields, a ``sheet`` table among them) or a dict of the same shape.
:func:`shipped_urdfs` lists the URDFs the robots extra installs.
"""

from __future__ import annotations

import math
from importlib import metadata
from pathlib import Path
from typing import Dict, Mapping, Optional, Sequence, Union

from ..errors import ConfigError
from ._toml import read_toml
from .drives import BUS, THERMAL_LINES, DriveSheet, sized_joint
from .plant import Arm, Joint, Plant, SerialArm

#: preset name -> (URDF path inside the example-robot-data package's data folder, joints to lock)
ROBOTS = {
    "panda": ("panda_description/urdf/panda.urdf", ("panda_finger_joint1", "panda_finger_joint2")),
    "ur5": ("ur_description/urdf/ur5_robot.urdf", ()),
}

#: the URDFs of the robots extra (example-robot-data), under this folder of the installed package
_ERD_ROBOTS = "cmeel.prefix/share/example-robot-data/robots"


def robot_urdf(name: str) -> Path:
    """The installed URDF of preset ``name`` (from the example-robot-data package)."""
    if name not in ROBOTS:
        raise ConfigError(f"robot = {name!r}: unknown; allowed: {sorted(ROBOTS)}")
    try:
        dist = metadata.distribution("example-robot-data")
    except metadata.PackageNotFoundError as e:
        raise ConfigError("the robot presets need the 'robots' extra: pip install 'flexjoint[robots]' "
                          "(example-robot-data is missing)") from e
    p = Path(dist.locate_file(f"{_ERD_ROBOTS}/{ROBOTS[name][0]}"))
    if not p.is_file():  # pragma: no cover - a broken installation
        raise ConfigError(f"robot {name!r}: {p} is not installed")
    return p


def size_joint(effort: Optional[float], velocity: Optional[float], name: str = "joint", bus: float = BUS) -> Joint:
    """A :class:`Joint` sized from the joint's effort [N m] and velocity [rad/s] limits
    (:func:`~flexjoint.config.drives.sized_joint`: the rule of docs/task.md §2), its data sheet in ``sheet``."""
    for what, v in (("effort", effort), ("velocity", velocity)):
        if v is None or not (math.isfinite(v) and v > 0):
            raise ConfigError(f"joint {name!r}: URDF {what} limit = {v!r}; sizing its drive needs a finite limit > 0 "
                              "(give the joint's parameters explicitly)")
    return Joint(**sized_joint(effort, velocity, name, bus=bus))


def drive_sheets(plant: Plant) -> Dict[str, DriveSheet]:
    """The data sheet of every joint of ``plant`` that has one (a sized or sheet-given joint), by joint name."""
    names = plant.arm.joint_names if isinstance(plant.arm, SerialArm) else [f"joint{j + 1}" for j in range(plant.n)]
    return {nm: jp.sheet for nm, jp in zip(names, plant.joints) if jp.sheet is not None}


def shipped_urdfs() -> Dict[str, Path]:
    """Every URDF the robots extra installs (example-robot-data), by its path inside the package's robots folder
    (e.g. ``xarm_description/urdf/xarm7.urdf``); the presets of :data:`ROBOTS` are among them."""
    try:
        dist = metadata.distribution("example-robot-data")
    except metadata.PackageNotFoundError as e:
        raise ConfigError("the robot URDFs need the 'robots' extra: pip install 'flexjoint[robots]' "
                          "(example-robot-data is missing)") from e
    root = Path(dist.locate_file(_ERD_ROBOTS))
    return {str(p.relative_to(root)): p for p in sorted(root.rglob("*.urdf"))}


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
    name -> fields) laid over them. An override of a field the sized data sheet sets (J, gamma, the motor, the
    inverter's U0 or i_peak) replaces the sheet: the joint then has the fields given and no ``sheet``; an override
    with a ``sheet`` gives the joint that sheet."""
    arm = Arm.from_urdf(path, lock=lock, **arm_fields)
    over = _overrides(joints)
    unknown = set(over) - set(arm.joint_names)
    if unknown:
        raise ConfigError(f"joint parameters for {sorted(unknown)}: no such movable joint; joints: {arm.joint_names}")
    from .scenario import validate

    js = []
    for i, name in enumerate(arm.joint_names):
        fields = dict(over.get(name, {}))
        # a joint given in full (its sizing fields all overridden) needs no URDF limits
        if {"k", "J", "gamma", "k_omega", "k_v", "k_c", "motor", "inverter"} <= set(fields):
            base = Joint().model_dump(exclude_none=True)
        else:
            base = size_joint(arm.effort[i], arm.velocity[i], name).model_dump(exclude_none=True)
        if "sheet" in fields:  # a drive set: the sheet replaces the sized one and what it sets
            base.pop("sheet", None)
            for key in ("J", "gamma", "motor"):
                base.pop(key, None)
            base["inverter"] = {k: v for k, v in base["inverter"].items() if k not in ("U0", "i_peak")}
        elif any(k in fields for k in _SHEET_SETS) or any(k in fields.get(g, {}) for g, ks in _SHEET_SETS_IN.items()
                                                        for k in ks) or \
                set((fields.get("motor", {}) or {}).get("thermal", {}) or {}) & set(THERMAL_LINES):
            base.pop("sheet", None)
        base = _lay(base, fields)
        try:
            js.append(validate(Joint, base))
        except ConfigError as e:
            raise ConfigError(str(e).replace("invalid scenario:", f"joint parameters of {name!r}:", 1)) from None
    return validate(Plant, dict(arm=arm, joints=js))


def _lay(base: dict, over: Mapping) -> dict:
    """``over`` laid over ``base``: tables merged key by key (the motor's thermal table inside the motor's too), other
    values replaced."""
    out = dict(base)
    for k, v in over.items():
        out[k] = _lay(out[k], v) if isinstance(v, Mapping) and isinstance(out.get(k), dict) else v
    return out


#: the Joint fields a data sheet sets (DriveSheet.joint_fields), at the top and inside motor and inverter
_SHEET_SETS = ("J", "gamma")
_SHEET_SETS_IN = {"motor": ("R", "L", "lambda0", "P"), "inverter": ("U0", "i_peak")}


def arm(name: str, joints: Union[None, str, Path, Mapping] = None, **arm_fields) -> Plant:
    """Preset robot ``name`` ("panda": 7 joints, fingers locked; "ur5": 6 joints) as a plant with elastic joints
    and PMSM drives (docs/serial.md §2)."""
    return plant_from_urdf(robot_urdf(name), lock=list(ROBOTS[name][1]), joints=joints, **arm_fields)


def serial_arm(name: str, **arm_fields) -> SerialArm:
    """The rigid arm of preset ``name`` alone."""
    return Arm.from_urdf(robot_urdf(name), lock=list(ROBOTS[name][1]), **arm_fields)
