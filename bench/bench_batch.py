"""Benchmark of the batched lanes against the scalar engine from Python (docs/batch.md §7), every number measured
side by side in one process:

1. the Panda (7 joints, serial arm, DSMC on every joint, T_s = 1 us, RK4, switched inverter; a 2 N m, 4 Hz sine on
   every joint; the sized drives without their sheets and without the over-current protection, once without and once
   with their motors' thermal networks): 16 runs whose joint stiffness and motor constants are drawn +-10 % about the
   preset's, stepped scalar
   (fj_step, one run after the other) and batched (fj_batch_step), interleaved: `REPS` rounds of scalar then batched
   from the same initial states, the best thread CPU time of each giving the ratio (the paper robot's numbers are
   bench/fj_bench_batch.c's, the C benchmark); and the same Panda doing a task: the robot-level outer loop (joint
   impedance with gravity compensation and feed-forward at 1 kHz, its gains drawn +-20 % about the tuning rule's)
   around a minimum-jerk motion of its own per run (its first 10 ms timed), the inverters' over-current protection
   checking every sample at the sized drives' ratings;
2. a Monte Carlo sweep of the paper robot (case c, PD, DSMC and SME, stiffness, R and lambda0 drawn, 0.25 s at
   T_s = 2 us each): the same spec run with the batched lanes and with every run scalar (`run_sweep(lanes=False)`),
   one after the other in this process, wall and process CPU time, and the two Parquet outputs compared.

    usage: python bench/bench_batch.py [--mc-runs N]   (default 480; the 10 000-run figure of docs/batch.md: 10002;
                                                       0: no sweep)

Every lane's final state and accumulators are checked against its scalar run (bit for bit); the script exits with
status 1 if one differs.
"""

from __future__ import annotations

import argparse
import shutil
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

import flexjoint as fj
from flexjoint import presets
from flexjoint.core._core import ffi, lib
from flexjoint.core.batch import Batch, best_isa, lanes_per_vector
from flexjoint.core.build import _Built

REPS = 3


def drawn_joint(j: dict, rng) -> dict:
    """Joint ``j`` (a dumped preset joint) with its stiffness, R and lambda0 drawn +-10 % (in that order), without
    its data sheet, which fixes R and lambda0."""
    return dict({k: v for k, v in j.items() if k != "sheet"}, k=j["k"] * rng.uniform(0.9, 1.1),
                motor=dict(j["motor"], R=j["motor"]["R"] * rng.uniform(0.9, 1.1),
                           lambda0=j["motor"]["lambda0"] * rng.uniform(0.9, 1.1)))


def panda_scenarios(n_runs: int, duration: float, thermal: bool) -> list:
    """The Panda with its sized drives, stiffness, R and lambda0 drawn per run (so without the sheets, which fix R
    and lambda0), with or without the drives' thermal networks; the over-current protection off (i_peak = 0)."""
    rng = np.random.default_rng(21)
    base = presets.arm("panda").model_dump()
    out = []
    for _ in range(n_runs):
        plant = dict(base)
        plant["joints"] = [dict(drawn_joint(j, rng), inverter=dict(j["inverter"], i_peak=0.0))
                           for j in base["joints"]]
        if not thermal:
            for j in plant["joints"]:
                j["motor"]["thermal"] = None
        n = len(plant["joints"])
        out.append(fj.Scenario.build(dict(name="panda", plant=plant, controllers=[dict(type="dsmc")] * n,
                                          references=[dict(type="sine", amplitude=2.0, frequency=4.0)] * n,
                                          settings=dict(duration=duration, sample_time=1e-6, record_rate=1e3))))
    return out


def panda_task_scenarios(n_runs: int, duration: float) -> list:
    """The Panda doing a task: no references, so flexjoint.complete gives it the outer loop (1 kHz) and its tuned
    gains, drawn +-20 % here; a minimum-jerk motion of 0.05 to 0.1 rad per joint in 0.5 s from the start pose; the
    drives' ratings (the preset's sizing) kept, so the over-current protection checks every sample."""
    rng = np.random.default_rng(22)
    base = presets.arm("panda").model_dump()
    out = []
    for _ in range(n_runs):
        plant = dict(base)
        plant["joints"] = [drawn_joint(j, rng) for j in base["joints"]]  # the ratings kept
        n = len(plant["joints"])
        sc = fj.complete(fj.Scenario.build(dict(name="panda-task", plant=plant, controllers=[dict(type="dsmc")] * n,
                                                settings=dict(duration=duration, sample_time=1e-6,
                                                              record_rate=1e3))))
        q0 = np.array(sc.initial.q)
        outer = dict(sc.outer.model_dump(), K=[k * rng.uniform(0.8, 1.2) for k in sc.outer.K],
                     D=[d * rng.uniform(0.8, 1.2) for d in sc.outer.D])
        motion = dict(type="minjerk", points=[q0.tolist(), (q0 + rng.uniform(0.05, 0.1, n)).tolist()],
                      durations=[0.5])
        out.append(sc.with_updates(outer=outer, motion=motion))
    assert all(jp.inverter.i_peak > 0 for sc in out for jp in sc.plant.joints)
    return out


def same_state(a: _Built, b: _Built) -> bool:
    nx = a.m.nx
    return (bytes(ffi.buffer(a.d.x, 8 * nx)) == bytes(ffi.buffer(b.d.x, 8 * nx)) and a.d.k == b.d.k and
            bytes(ffi.buffer(a.d.acc)) == bytes(ffi.buffer(b.d.acc)))


def lanes_against_scalar(scs, n_samples: int, isa: str) -> tuple:
    """Best thread CPU time [s] of the scalar runs and of the batch over REPS interleaved rounds, and whether every
    lane ended with its scalar run's bits."""
    scalar = [_Built(sc, record=False) for sc in scs]
    lanes = [_Built(sc, record=False) for sc in scs]
    best_s = best_b = float("inf")
    for _ in range(REPS):
        for b in scalar:
            b.reset()
        t = time.thread_time()
        for b in scalar:
            b.advance(n_samples)
        best_s = min(best_s, time.thread_time() - t)
        for b in lanes:
            b.reset()
        batch = Batch(lanes, isa=isa)
        t = time.thread_time()
        batch.step(n_samples)
        best_b = min(best_b, time.thread_time() - t)
    return best_s, best_b, all(same_state(a, b) for a, b in zip(lanes, scalar))


MC_SPEC = """
name = "mc"
seed = 7
metrics = ["rms_error", "rms_error_steady", "max_error_steady", "peak_iq", "emf_ratio"]
[base]
preset = "paper"
case = "c"
controller = "dsmc"
stiffness = 10000
supply_voltage = 120
settings = {{ duration = 0.25, sample_time = 2e-6, t_steady = 0.1 }}
[[axis]]
path = "controllers.*.type"
values = ["pd", "dsmc", "sme"]
[montecarlo]
samples = {samples}
[[montecarlo.param]]
path = "plant.joints.*.k"
distribution = "lognormal"
median = 1.0
sigma = 0.2
relative = true
[[montecarlo.param]]
path = "plant.joints.*.motor.R"
distribution = "normal"
mean = 1.0
std = 0.1
low = 0.75
high = 1.25
relative = true
[[montecarlo.param]]
path = "plant.joints.*.motor.lambda0"
distribution = "uniform"
low = 0.228
high = 0.252
"""


def monte_carlo(n_runs: int) -> bool:
    from flexjoint.sweep.execute import run_sweep
    from flexjoint.sweep.store import read_results

    samples = max(1, -(-n_runs // 3))
    with tempfile.TemporaryDirectory() as d:
        spec = Path(d) / "mc.toml"
        spec.write_text(MC_SPEC.format(samples=samples))
        times, frames = {}, {}
        for lanes in (True, False):
            out = Path(d) / ("lanes" if lanes else "scalar")
            t, c = time.perf_counter(), time.process_time()
            run_sweep(spec, out, jobs=2, progress=False, lanes=lanes)
            times[lanes] = (time.perf_counter() - t, time.process_time() - c)
            frames[lanes] = read_results(out).sort_values("index").reset_index(drop=True)
            shutil.rmtree(out / "runs", ignore_errors=True)
        cols = [c for c in frames[True].columns if c != "elapsed"]
        same = frames[True][cols].equals(frames[False][cols])
    (wl, cl), (ws, cs) = times[True], times[False]
    print(f"Monte Carlo sweep of the paper robot, {3 * samples} runs (0.25 s at T_s = 2 us each), 2 threads:")
    print(f"  batched lanes: wall {wl:.1f} s, CPU {cl:.1f} s; every run scalar: wall {ws:.1f} s, CPU {cs:.1f} s; "
          f"{ws / wl:.2f}x wall, {cs / cl:.2f}x CPU; outputs {'identical' if same else 'DIFFERENT'}")
    return same


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--mc-runs", type=int, default=480)
    args = ap.parse_args()
    ok = True
    print(f"batched lanes: {best_isa()} ({lanes_per_vector('auto')} lanes per vector) is this CPU's best")
    for what, scs in (("panda (7 joints, DSMC)", panda_scenarios(16, 0.01, False)),
                      ("panda (7 joints, DSMC, the drives' thermal networks)", panda_scenarios(16, 0.01, True)),
                      ("panda task (outer loop 1 kHz, protection)", panda_task_scenarios(16, 0.01))):
        for isa in [i for i in ("avx512", "avx2", "portable") if lib.fj_batch_width(
                {"avx512": lib.FJ_ISA_AVX512, "avx2": lib.FJ_ISA_AVX2, "portable": lib.FJ_ISA_PORTABLE}[i])]:
            if isa != "portable" and {"avx512": 3, "avx2": 2}[isa] > lib.fj_batch_isa_best():
                continue
            n = 10_000
            ts, tb, same = lanes_against_scalar(scs, n, isa)
            ok &= same
            k = len(scs) * n
            print(f"{what} {isa}: scalar {ts / k * 1e9:.0f} ns/sample, batched {tb / k * 1e9:.0f} "
                  f"ns/sample per lane, {ts / tb:.2f}x" + ("" if same else "  (LANES DIFFER FROM THE SCALAR RUNS)"))
    if args.mc_runs > 0:
        ok &= monte_carlo(args.mc_runs)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
