"""Benchmark of the learning environments (docs/envs.md §5): environment steps per second per core of flexjoint's
single environment and native vector environment, beside gym-electric-motor's PMSM current-control environment
("Cont-CC-PMSM-v0") on the same drive parameters and the same control period, measured in one run of this script.

- the drive: the paper's PMSM (R = 0.68 ohm, L_d = L_q = 44.5 mH, lambda0 = 0.24 Wb, 4 pole pairs, J = 1.5 kg m^2),
  a 240 V DC link (flexjoint: phase amplitude U0 = 120 V), control period 1e-4 s (gym-electric-motor's tau);
- gym-electric-motor: its continuous (averaged) B6 bridge and its ODE solver, a constant action, reset on each
  end; flexjoint "PMSMCurrent-v0": dq voltages on the averaged inverter (engine sample time 1e-5 s: 10 RK4 samples
  per step; and 1e-4 s: one), a constant action, reset on each end (the time limit, 1000 steps);
- the vector environment: 16, 64 and 256 environments (batches of 16 lanes), next-step autoreset;
- exact switching beside: leg duties on the PWM inverter with its switching instants, 1 us samples (100 per step),
  single and vector (the lanes do not take exact instants: every run scalar, still one C call per step);
- the Python overhead beside: a `Simulator` loop of 50-sample steps (DSMC at 1 us) with the torque reference set
  before each, against the torque environment with the same inner loop and 50 samples per step;
- the arm environment (`ArmResidual-v0`: the Panda, FOC, one 1 ms outer-loop period per step), single and vector.

Each figure is the best of `--repeat` rounds (every round measures every row once, gym-electric-motor first) of
`--steps` environment steps (fewer for the slower rows), by the thread's CPU time (one core) and by wall time. gym-electric-motor runs in the interpreter given by `--gem-python` (or the environment variable
FLEXJOINT_GEM_PYTHON; default: this interpreter if it imports gym_electric_motor), as a child process running
this same file with `--gem-child`; it is skipped, and said so, when there is none.

    usage: python bench/bench_envs.py [--steps N] [--repeat R] [--gem-python PATH] [--out FILE.json] [--rows TEXT]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time

import numpy as np

MOTOR = dict(R=0.68, L=0.0445, lambda0=0.24, P=4.0)
U_DC = 240.0
TAU = 1e-4


def _timed(step_loop, steps: int, repeat: int, per_step: int = 1) -> dict:
    """Best thread-CPU and wall steps/s over `repeat` rounds of `step_loop(steps)`."""
    best_cpu = best_wall = 0.0
    for _ in range(repeat):
        c0, w0 = time.thread_time(), time.perf_counter()
        step_loop(steps)
        c1, w1 = time.thread_time(), time.perf_counter()
        best_cpu = max(best_cpu, steps * per_step / max(c1 - c0, 1e-12))
        best_wall = max(best_wall, steps * per_step / max(w1 - w0, 1e-12))
    return dict(cpu=best_cpu, wall=best_wall)


# ------------------------------------------------------------------ gym-electric-motor (child process)
def gem_child(steps: int, repeat: int) -> dict:
    import gym_electric_motor as gem

    mp = dict(p=int(MOTOR["P"]), l_d=MOTOR["L"], l_q=MOTOR["L"], r_s=MOTOR["R"], psi_p=MOTOR["lambda0"], j_rotor=1.5)
    env = gem.make("Cont-CC-PMSM-v0", tau=TAU, supply=dict(u_nominal=U_DC),
                   motor=dict(motor_parameter=mp, limit_values=dict(i=30.0, u=U_DC, omega=400.0),
                              nominal_values=dict(i=20.0, u=U_DC, omega=300.0)))
    env.reset(seed=0)
    a = np.zeros(env.action_space.shape)

    def loop(n):
        for _ in range(n):
            _, _, te, tr, _ = env.step(a)
            if te or tr:
                env.reset()

    r = _timed(loop, steps, repeat)
    ps = env.unwrapped.physical_system
    import importlib.metadata as md

    r.update(version=md.version("gym-electric-motor"), tau=ps.tau, solver=type(ps._ode_solver).__name__,
             converter=type(ps.converter).__name__, load=type(ps.mechanical_load).__name__,
             motor=dict(ps.electrical_motor.motor_parameter))
    return r


def gem_measure(python: str | None, steps: int, repeat: int):
    if python is None:
        try:
            import gym_electric_motor  # noqa: F401

            python = sys.executable
        except ImportError:
            return None, "gym-electric-motor not installed (give --gem-python or FLEXJOINT_GEM_PYTHON)"
    cmd = [python, os.path.abspath(__file__), "--gem-child", "--steps", str(steps), "--repeat", str(repeat)]
    p = subprocess.run(cmd, capture_output=True, text=True)
    if p.returncode != 0:
        return None, f"gym-electric-motor run failed: {p.stderr.strip().splitlines()[-1:]}"
    return json.loads(p.stdout.strip().splitlines()[-1]), ""


# ------------------------------------------------------------------ flexjoint
def fj_single(steps: int, repeat: int, **cfg) -> dict:
    import flexjoint.envs as fe

    env = fe.FlexjointEnv("current", joint=dict(motor=MOTOR, inverter=dict(U0=U_DC / 2)), **cfg)
    env.reset(seed=0)
    a = np.zeros(env.action_space.shape)
    a[-1] = 0.05

    def loop(n):
        for _ in range(n):
            _, _, te, tr, _ = env.step(a)
            if te or tr:
                env.reset()

    return dict(_timed(loop, steps, repeat), samples_per_step=env.metadata["samples_per_step"],
                sample_time=env.metadata["sample_time"])


def fj_vector(n_envs: int, steps: int, repeat: int, **cfg) -> dict:
    import flexjoint.envs as fe

    v = fe.FlexjointVectorEnv(n_envs, "current", joint=dict(motor=MOTOR, inverter=dict(U0=U_DC / 2)), **cfg)
    v.reset(seed=0)
    a = np.zeros(v.action_space.shape)
    a[:, -1] = 0.05

    def loop(n):
        for _ in range(n):
            v.step(a)

    return dict(_timed(loop, steps, repeat, per_step=n_envs), samples_per_step=v.metadata["samples_per_step"],
                sample_time=v.metadata["sample_time"], lanes=v.lane_notes[0])


def simulator_loop(steps: int, repeat: int) -> dict:
    """The loop a user writes today around flexjoint.Simulator: 50 samples (DSMC at 1 us) per step, the torque
    reference changed before each (the torque environment's run, stepped from Python)."""
    import flexjoint as fj
    from flexjoint.envs.config import make_config, scenario_of

    cfg = make_config("torque", dict(command="inner", control_period=5e-5))
    sim = fj.Simulator(scenario_of(cfg), record=False)
    rng = np.random.default_rng(0)
    refs = rng.uniform(-20, 20, 1024)

    def loop(n):
        for k in range(n):
            sim.set_reference(1, float(refs[k & 1023]))
            sim.step(50)
        sim.reset()

    return dict(_timed(loop, steps, repeat), samples_per_step=50, sample_time=1e-6)


def fj_torque(n_envs: int, steps: int, repeat: int) -> dict:
    """The torque environment with its DSMC inner loop at 50 samples per step: single (n_envs = 0) or vector."""
    import flexjoint.envs as fe

    cfg = dict(command="inner", control_period=5e-5)
    env = fe.FlexjointVectorEnv(n_envs, "torque", **cfg) if n_envs else fe.FlexjointEnv("torque", **cfg)
    env.reset(seed=0)
    a = np.full(env.action_space.shape, 0.1)

    def loop(n):
        for _ in range(n):
            _, _, te, tr, _ = env.step(a)
            if not n_envs and (te or tr):
                env.reset()

    return dict(_timed(loop, steps, repeat, per_step=max(n_envs, 1)),
                samples_per_step=env.metadata["samples_per_step"],
                sample_time=env.metadata["sample_time"])


def fj_arm(n_envs: int, steps: int, repeat: int, **cfg) -> dict:
    """The arm environment (the Panda's pick and place, FOC at 25 us, one outer-loop period of 1 ms per step: 40
    samples of 7 joints), a small constant residual: single (n_envs = 0) or vector (next-step autoreset)."""
    import flexjoint.envs as fe

    env = fe.FlexjointVectorEnv(n_envs, "arm", **cfg) if n_envs else fe.FlexjointEnv("arm", **cfg)
    env.reset(seed=0)
    a = np.full(env.action_space.shape, 0.05)

    def loop(n):
        for _ in range(n):
            _, _, te, tr, _ = env.step(a)
            if not n_envs and (te or tr):
                env.reset()

    notes = env.lane_notes[0] if n_envs else "scalar"
    return dict(_timed(loop, steps, repeat, per_step=max(n_envs, 1)),
                samples_per_step=env.metadata["samples_per_step"],
                sample_time=env.metadata["sample_time"], lanes=notes)


def arm_simulator(steps: int, repeat: int) -> dict:
    """The arm environment's run without the environment: a `Simulator` of its scenario stepped by 40 samples (one
    outer-loop period) from Python, no records: what the engine costs per step."""
    import flexjoint as fj
    from flexjoint.envs.config import make_config, scenario_of

    sim = fj.Simulator(scenario_of(make_config("arm", {})), record=False)

    def loop(n):
        for k in range(n):
            if k % 2500 == 2499:
                sim.reset()
            sim.step(40)

    return dict(_timed(loop, steps, repeat), samples_per_step=40, sample_time=2.5e-5)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=20000, help="environment steps per round (default 20000)")
    ap.add_argument("--repeat", type=int, default=3, help="rounds; the best counts (default 3)")
    ap.add_argument("--gem-python", default=os.environ.get("FLEXJOINT_GEM_PYTHON"),
                    help="the interpreter that has gym-electric-motor")
    ap.add_argument("--gem-child", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--out", help="write the numbers as JSON")
    ap.add_argument("--rows", default="", help="only the rows whose name contains this (e.g. 'arm')")
    args = ap.parse_args()
    if args.gem_child:
        print(json.dumps(gem_child(args.steps, args.repeat)))
        return 0
    S, R = args.steps, args.repeat
    # every round measures every row once, gym-electric-motor first: the rows share the machine's conditions (2 cores
    # shared with other work: one round's numbers can all be lower), and each row keeps its best round
    plan = [
        ("flexjoint single, dq, averaged", lambda: fj_single(S, 1)),
        ("flexjoint single, dq, averaged, T_s = 1e-4", lambda: fj_single(S, 1, sample_time=1e-4)),
        ("flexjoint vector x16, dq, averaged", lambda: fj_vector(16, max(S // 4, 200), 1)),
        ("flexjoint vector x64, dq, averaged", lambda: fj_vector(64, max(S // 16, 200), 1)),
        ("flexjoint vector x256, dq, averaged", lambda: fj_vector(256, max(S // 64, 100), 1)),
        ("flexjoint vector x16, dq, averaged, T_s = 1e-4", lambda: fj_vector(16, max(S // 4, 200), 1,
                                                                             sample_time=1e-4)),
        ("flexjoint single, duty, exact PWM at 1 us", lambda: fj_single(max(S // 10, 200), 1, command="duty",
                                                                        inverter="pwm")),
        ("flexjoint vector x16, duty, exact PWM at 1 us", lambda: fj_vector(16, max(S // 40, 50), 1, command="duty",
                                                                            inverter="pwm")),
        ("Simulator loop: set_reference + step(50), DSMC at 1 us", lambda: simulator_loop(max(S // 4, 200), 1)),
        ("flexjoint single, torque, DSMC inner loop, 50 samples", lambda: fj_torque(0, max(S // 4, 200), 1)),
        ("flexjoint vector x16, torque, DSMC inner loop, 50 samples", lambda: fj_torque(16, max(S // 16, 100), 1)),
        ("Simulator loop: step(40) of the arm's scenario (Panda, FOC)", lambda: arm_simulator(max(S // 10, 100), 1)),
        ("flexjoint single, arm (Panda, FOC), 40 samples x 7 joints", lambda: fj_arm(0, max(S // 10, 100), 1)),
        ("flexjoint vector x16, arm (Panda, FOC), 40 samples x 7 joints", lambda: fj_arm(16, max(S // 40, 50), 1)),
        ("flexjoint vector x64, arm (Panda, FOC), 40 samples x 7 joints", lambda: fj_arm(64, max(S // 160, 20), 1)),
        ("flexjoint vector x16, arm (Panda, FOC), scalar runs (lanes=False)", lambda: fj_arm(16, max(S // 40, 50), 1,
                                                                                           lanes=False)),
    ]
    plan = [(name, f) for name, f in plan if args.rows in name]
    best: dict = {}
    gem, why = None, ""
    for _ in range(R):
        g, why = gem_measure(args.gem_python, S, 1)
        if g is not None and (gem is None or g["cpu"] > gem["cpu"]):
            gem = g
        for name, f in plan:
            r = f()
            if name not in best or r["cpu"] > best[name]["cpu"]:
                best[name] = r
    rows = []
    if gem is not None:
        rows.append(("gym-electric-motor Cont-CC-PMSM-v0 (averaged B6, %s)" % gem["solver"], gem, "1 ODE solve"))
    rows += [(name, best[name], None) for name, _ in plan]
    base = gem["cpu"] if gem is not None else None
    print(f"environment steps per second per core (best of {R}; thread CPU time, wall time beside)")
    print(f"{'environment':58s} {'samples/step':>12s} {'steps/s cpu':>12s} {'wall':>10s} {'x GEM':>7s}")
    for name, r, note in rows:
        sps = note or str(r.get("samples_per_step", ""))
        ratio = f"{r['cpu'] / base:7.1f}" if base else "      -"
        print(f"{name:58s} {sps:>12s} {r['cpu']:12.0f} {r['wall']:10.0f} {ratio}")
    if gem is None:
        print(f"gym-electric-motor: skipped: {why}")
    else:
        print(f"gym-electric-motor {gem['version']}: tau = {gem['tau']} s, {gem['converter']}, {gem['load']}, "
              f"motor {gem['motor']}")
    if args.out:
        with open(args.out, "w") as f:
            json.dump(dict(rows=[dict(name=n, **r) for n, r, _ in rows], gem_skipped=why if gem is None else ""), f,
                      indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
