"""Writes a robot's two models for the C++ benchmark bench/pin_aba.cpp (docs/serial.md §4) to a text file:

* ``fj``: flexjoint's serial arm as the C struct ``fj_arm`` takes it (``SerialArm.chain()``, the arrays that
  ``core/build.py: fill_serial_arm`` writes), from ``flexjoint.presets.serial_arm(robot)``;
* ``pin``: Pinocchio's model built by its Python binding from the same URDF (``buildReducedModel`` for the locked
  joints, the Panda's fingers): per joint its type, axis, parent, placement and body inertia.

The two are built independently (yourdfpy + flexjoint's chain folding against Pinocchio's URDF parser), so the
C++ program's check that both give the same q_ddot is a real check. The pin wheel ships no urdfdom headers for its
C++ URDF parser, so the URDF is parsed here and the C++ side rebuilds the model with ``Model::addJoint``.

    usage: python bench/export_arm.py ROBOT OUT.txt
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from flexjoint import presets


def f(x) -> str:
    return " ".join(repr(float(v)) for v in np.ravel(x))


def export(robot: str) -> str:
    import pinocchio as pin

    arm = presets.serial_arm(robot)
    c = arm.chain()
    n = arm.n
    lines = [f"robot {robot}", f"n {n}", f"eps_c {f(arm.eps_c)}",
             f"gravity {f(c['gravity'])}", "fj R0[9] p0[3] axis[3] mass com[3] "
             "inertia[xx xy xz yy yz zz]"]
    for i in range(n):
        lines.append(f"{f(c['R0'][i])} {f(c['p0'][i])} {f(c['axis'][i])} {f(c['mass'][i])} {f(c['com'][i])} "
                     f"{f(c['inertia'][i])}")
    model = pin.buildModelFromUrdf(str(presets.robot_urdf(robot)))
    lock = presets.ROBOTS[robot][1]
    if lock:
        model = pin.buildReducedModel(model, [model.getJointId(j) for j in lock], pin.neutral(model))
    if model.nv != n or model.njoints != n + 1:
        raise SystemExit(f"{robot}: Pinocchio's model has nv = {model.nv}, flexjoint's arm n = {n}")
    lines.append(f"gravity {f(model.gravity.linear)}")
    lines.append("pin type axis[3] parent R[9] p[3] mass lever[3] I_com[xx xy xz yy yz zz]")
    for j in range(1, model.njoints):
        jm = model.joints[j]
        short = jm.shortname()
        if short in ("JointModelRX", "JointModelRY", "JointModelRZ"):
            kind, axis = short[-2:], np.eye(3)["XYZ".index(short[-1])]
        elif short == "JointModelRevoluteUnaligned":
            kind, axis = "RU", jm.extract().axis
        else:
            raise SystemExit(f"{robot}: joint {model.names[j]} is a {short}; the benchmark takes revolute joints only")
        M = model.jointPlacements[j]
        Y = model.inertias[j]
        I = Y.inertia
        lines.append(f"{kind} {f(axis)} {model.parents[j]} {f(M.rotation)} {f(M.translation)} {f(Y.mass)} "
                     f"{f(Y.lever)} {f([I[0, 0], I[0, 1], I[0, 2], I[1, 1], I[1, 2], I[2, 2]])}")
    return "\n".join(lines) + "\n"


def main() -> int:
    if len(sys.argv) != 3:
        print(__doc__.split("usage: ")[1].strip(), file=sys.stderr)
        return 2
    out = Path(sys.argv[2])
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(export(sys.argv[1]))
    return 0


if __name__ == "__main__":
    sys.exit(main())
