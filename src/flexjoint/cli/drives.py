"""``flexjoint drives (--robot NAME | --urdf PATH) [--bus V] [--out FILE.toml]``: the drive of every joint sized
from the URDF's limits (docs/task.md §2), printed as data sheets per joint, optionally written as a drive set
(``[joints.<name>.sheet]`` tables, the per-joint override file of :func:`flexjoint.presets.plant_from_urdf`)."""

from __future__ import annotations

import sys


def add_arguments(p):
    from ..config.drives import STANDARD_BUSES
    from ..config.robots import ROBOTS

    which = p.add_mutually_exclusive_group(required=True)
    which.add_argument("--robot", choices=sorted(ROBOTS), help="preset robot")
    which.add_argument("--urdf", help="a serial arm's URDF file")
    p.add_argument("--lock", nargs="+", default=[], help="joints of --urdf to freeze at 0")
    p.add_argument("--bus", type=float, default=48.0, choices=STANDARD_BUSES, help="DC bus voltage [V] (default 48)")
    p.add_argument("--out", default=None, help="write the sheets as a drive-set TOML file (atomically)")


def main(args) -> int:
    import tomli_w

    from .._atomic import atomic_write_text
    from ..config import robots
    from ..config.drives import sheet_table, size_drive
    from ..config.plant import Arm

    arm = robots.serial_arm(args.robot) if args.robot else Arm.from_urdf(args.urdf, lock=list(args.lock))
    sheets = [size_drive(arm.effort[i], arm.velocity[i], nm, bus=args.bus) for i, nm in enumerate(arm.joint_names)]
    print(f"drives of {arm.name} sized from its URDF limits (docs/task.md §2); source: {sheets[0].source}")
    print(sheet_table(list(arm.joint_names), sheets))
    if args.out:
        data = {"joints": {nm: {"sheet": s.model_dump()} for nm, s in zip(arm.joint_names, sheets)}}
        atomic_write_text(args.out, tomli_w.dumps(data))
        print(f"wrote {args.out}", file=sys.stderr)
    return 0
