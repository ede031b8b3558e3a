"""Benchmark of the serial arm kind (docs/serial.md §4), every number measured side by side in one run:

1. forward dynamics per call for the Panda (7 joints) and the UR5 (6 joints): this core's ABA and CRBA + Cholesky
   (a C loop over 1000 random states, one call from Python for 200 000 evaluations, so the call overhead is
   amortised) against Pinocchio's ``aba`` through its Python binding, with the binding's call overhead measured
   and subtracted: the overhead is estimated by timing ``pin.difference(model, q, q)`` (numpy vectors in and out
   through the same binding, almost no work). This is the secondary comparison: the C++-to-C++ one is
   bench/pin_aba.cpp (``make pin-bench``, run by ``make bench`` after this script);
2. ns per closed-loop step (T_s = 1 us, RK4, DSMC on every joint, switched inverter) for 2 (the paper's arm: the
   planar2 fast path and the same arm as a serial URDF), 6 (UR5) and 7 (Panda) joints.

Wall times on a shared machine are noisy: each number is the best of 5 repetitions.

    usage: python bench/bench_serial.py
"""

from __future__ import annotations

import math
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

import flexjoint as fj
from flexjoint import presets
from flexjoint.core._core import ffi, lib
from flexjoint.core.build import _Built
from flexjoint.core.dynamics import prepared

ffi.cdef("void fj_serial_bench(const fj_arm *a, int algo, const double *qs, int64_t n_states, int64_t n_calls, "
         "double *sink);")
REPS = 5


def best(f, reps=REPS):
    out = []
    for _ in range(reps):
        t = time.perf_counter()
        f()
        out.append(time.perf_counter() - t)
    return min(out)


def forward_ns(robot: str) -> dict:
    import pinocchio as pin

    arm = presets.serial_arm(robot)
    c = prepared(arm)
    n = arm.n
    rng = np.random.default_rng(1)
    states = np.ascontiguousarray(np.concatenate([rng.uniform(-math.pi, math.pi, (1000, n)),
                                                  rng.uniform(-2, 2, (1000, n)), rng.uniform(-20, 20, (1000, n))],
                                                 axis=1))
    sink = ffi.new("double *")
    N = 200_000
    res = {}
    for name, algo in (("aba", lib.FJ_SERIAL_ABA), ("crba", lib.FJ_SERIAL_CRBA)):
        t = best(lambda: lib.fj_serial_bench(c.a, algo, ffi.cast("double *", ffi.from_buffer(states)), 1000, N, sink))
        res[name] = t / N * 1e9
    model = pin.buildModelFromUrdf(str(presets.robot_urdf(robot)))
    lock = presets.ROBOTS[robot][1]
    if lock:
        model = pin.buildReducedModel(model, [model.getJointId(j) for j in lock], pin.neutral(model))
    data = model.createData()
    qs, vs, ts = states[:, :n].copy(), states[:, n:2 * n].copy(), states[:, 2 * n:].copy()
    M = 20_000

    def run_aba():
        for i in range(M):
            k = i % 1000
            pin.aba(model, data, qs[k], vs[k], ts[k])

    def run_overhead():  # a call of the same binding with numpy vectors in and out but almost no work
        for i in range(M):
            k = i % 1000
            pin.difference(model, qs[k], qs[k])

    t_aba = best(run_aba) / M * 1e9
    t_ovh = best(run_overhead) / M * 1e9
    res["pin_aba_python"] = t_aba
    res["pin_overhead"] = t_ovh
    res["pin_aba"] = t_aba - t_ovh
    return res


def dsmc_scenario(plant: dict, n: int, duration: float) -> fj.Scenario:
    return fj.Scenario.build(dict(name="bench", plant=plant, controllers=[dict(type="dsmc")] * n,
                                  references=[dict(type="sine", amplitude=2.0, frequency=4.0)] * n,
                                  settings=dict(duration=duration, sample_time=1e-6, record_rate=1e3)))


def step_ns(sc: fj.Scenario, n_samples: int = 50_000) -> float:
    b = _Built(sc, record=False)

    def run():
        b.reset()
        b.advance(n_samples)

    return best(run) / n_samples * 1e9


def planar_urdf(path: Path) -> Path:
    def inertial(m, L):
        return (f'<inertial><origin xyz="{L} 0 0"/><mass value="{m}"/>'
                f'<inertia ixx="1e-12" ixy="0" ixz="0" iyy="1e-12" iyz="0" izz="1e-12"/></inertial>')
    path.write_text(f"""<robot name="planar2"><link name="base"/><link name="l1">{inertial(4.0, 0.5)}</link>
<link name="l2">{inertial(2.0, 0.5)}</link>
<joint name="j1" type="continuous"><parent link="base"/><child link="l1"/><axis xyz="0 0 1"/></joint>
<joint name="j2" type="continuous"><parent link="l1"/><child link="l2"/><origin xyz="0.5 0 0"/>
<axis xyz="0 0 1"/></joint></robot>""")
    return path


def main() -> int:
    print("forward dynamics per call [ns] (best of 5; Pinocchio through Python, its call overhead subtracted)")
    for robot in ("panda", "ur5"):
        r = forward_ns(robot)
        print(f"  {robot}: flexjoint ABA {r['aba']:.0f}, CRBA+Cholesky {r['crba']:.0f}; Pinocchio aba "
              f"{r['pin_aba']:.0f} (= {r['pin_aba_python']:.0f} per Python call - {r['pin_overhead']:.0f} overhead); "
              f"ratio ABA/Pinocchio {r['aba'] / r['pin_aba']:.2f}")
    print("closed loop, DSMC on every joint, T_s = 1 us, RK4 [ns per step] (best of 5)")
    paper = fj.paper_plant().model_dump()
    print(f"  2 joints, planar2 fast path: {step_ns(dsmc_scenario(paper, 2, 0.05)):.0f}")
    with tempfile.TemporaryDirectory() as d:
        arm = fj.Arm.from_urdf(planar_urdf(Path(d) / "p.urdf"), gravity=[0.0, -9.81, 0.0])
        pl = dict(paper, arm=arm.model_dump())
        print(f"  2 joints, serial (planar arm as URDF): {step_ns(dsmc_scenario(pl, 2, 0.05)):.0f}")
    for robot, n in (("ur5", 6), ("panda", 7)):
        print(f"  {n} joints, {robot}: {step_ns(dsmc_scenario(presets.arm(robot).model_dump(), n, 0.05)):.0f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
