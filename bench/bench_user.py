"""Benchmark of the controllers of one's own (docs/your-controller.md §8): each figure against a built-in drive
measured in the same run.

    PYTHONPATH=src .venv/bin/python bench/bench_user.py [--quick] [--callgrind]

1. Start-up: a fresh process that builds and runs a 1 ms scenario (``flexjoint.simulate``), with the built-in DSMC
   and with the DSMC written as a user file (examples/controllers/dsmc_c.c), the file's compiled form already in
   the cache (a first process compiles it); the time of the first compile is printed too. Median of 5 processes
   each, interleaved.
2. Speed of the run: the paper's case (b), 0.2 s at T_s = 1 us, built-in DSMC vs dsmc_c.c (best of 3, in process),
   and the tutorial's PI (pi_torque.c) at 50 us; with ``--callgrind``, instructions per sample of the sample loop
   (``run_planar2``, everything the engine does per sample) under valgrind for the built-in DSMC and dsmc_c.c
   (100 000 samples each).
3. Python controllers: the tutorial's PI in Python (examples/controllers/pi_torque.py) against pi_torque.c at the
   same period, 20 and 50 us, 0.1 s, each stepped through a Simulator (its construction not timed, best of 3); the
   cost per call (the Python run's extra wall time over the calls), and the part of it spent in the controller's
   own step function (timed alone on one measurement).

The cache is a temporary folder (FLEXJOINT_CACHE_DIR). Nothing is asserted: the numbers go into the docs.
"""

from __future__ import annotations

import argparse
import math
import os
import statistics
import subprocess
import sys
import tempfile
import time
import warnings
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples" / "controllers"
DSMC = dict(type="c", source=str(EXAMPLES / "dsmc_c.c"), params=dict(c0=20000.0, c1=200.0, kappa=3.84e5))

_STARTUP = """
import time
t0 = time.perf_counter()
import warnings
warnings.simplefilter("ignore")
import flexjoint as fj
sc = fj.paper_scenario("a", {ctrl}, duration=1e-3)
fj.simulate(sc)
print(time.perf_counter() - t0)
"""


def _proc(ctrl: str, env: dict) -> float:
    p = subprocess.run([sys.executable, "-c", _STARTUP.format(ctrl=ctrl)], env=env, capture_output=True, text=True,
                       check=True)
    return float(p.stdout.split()[-1])


def startup(n: int = 5) -> None:
    env = dict(os.environ)
    first = _proc(repr(DSMC), env)  # compiles into the (empty) cache
    b, u = [], []
    for _ in range(n):
        b.append(_proc('"dsmc"', env))
        u.append(_proc(repr(DSMC), env))
    mb, mu = statistics.median(b), statistics.median(u)
    print(f"1. start-up (import, build, 1 ms run), median of {n} fresh processes: built-in dsmc {mb * 1e3:.0f} ms, "
          f"dsmc_c.c from the cache {mu * 1e3:.0f} ms: ratio {mu / mb:.3f} ({(mu / mb - 1) * 100:+.1f} %); the first "
          f"process, which compiled it: {first * 1e3:.0f} ms")


def _best(f, k=3) -> float:
    out = []
    for _ in range(k):
        t0 = time.perf_counter()
        f()
        out.append(time.perf_counter() - t0)
    return min(out)


def speed(duration: float) -> None:
    import flexjoint as fj

    sc = fj.paper_scenario("b", "dsmc", duration=duration, record_rate=1e4)
    user = sc.with_updates(controllers=[DSMC, DSMC])
    fj.simulate(user, record=False)  # compile
    tb = _best(lambda: fj.simulate(sc))
    tu = _best(lambda: fj.simulate(user))
    n = sc.settings.n_samples
    print(f"2. run of case b, {duration:g} s: built-in dsmc {tb / n * 1e9:.0f} ns/sample, dsmc_c.c "
          f"{tu / n * 1e9:.0f} ns/sample (ratio {tu / tb:.3f})")
    pi = fj.Scenario.load(EXAMPLES / "pi_torque.toml").with_updates(settings=dict(duration=duration))
    fj.simulate(pi, record=False)
    tp = _best(lambda: fj.simulate(pi))
    print(f"   pi_torque.c (period 50 us, averaged inverter): {tp / n * 1e9:.0f} ns/sample")


_CG = """
import sys, warnings
warnings.simplefilter("ignore")
import flexjoint as fj
sc = fj.paper_scenario("b", "dsmc", duration=1e-1, record_rate=1e3)
if sys.argv[1] == "user":
    c = {dsmc!r}
    sc = sc.with_updates(controllers=[c, c])
fj.simulate(sc)
"""


def callgrind(n: int = 100_000) -> None:
    import re

    out = {}
    for which in ("builtin", "user"):
        with tempfile.TemporaryDirectory() as d:
            script = Path(d) / "cg.py"
            script.write_text(_CG.format(dsmc=DSMC).replace("1e-1", repr(n * 1e-6)))
            p = subprocess.run(["valgrind", "--tool=callgrind", "--toggle-collect=run_planar2",
                                f"--callgrind-out-file={d}/cg.out", sys.executable, str(script), which],
                               capture_output=True, text=True)
            m = re.search(r"Collected : (\d+)", p.stderr)
            out[which] = int(m.group(1)) / n if m else math.nan
    print(f"   callgrind, instructions per sample of the sample loop (run_planar2, {n} samples, record at 1 kHz): "
          f"built-in dsmc {out['builtin']:.0f}, dsmc_c.c {out['user']:.0f}: ratio {out['user'] / out['builtin']:.3f} "
          f"({(out['user'] / out['builtin'] - 1) * 100:+.1f} %)")


def python_controllers(duration: float) -> None:
    import flexjoint as fj

    sys.path.insert(0, str(EXAMPLES))
    import pi_torque

    for period in (20e-6, 50e-6):
        sc = fj.Scenario.load(EXAMPLES / "pi_torque.toml")
        tab = [dict(c.model_dump(exclude_none=True), period=period) for c in sc.controllers]
        sc = sc.with_updates(controllers=tab, settings=dict(duration=duration, t_steady=0.0))
        fj.simulate(sc, record=False)
        pi_torque.PERIOD = period

        def stepped(controllers):
            """The wall time of stepping the whole run (the Simulator built beforehand, untimed)."""
            def f():
                sim = fj.Simulator(sc, controllers=controllers() if controllers else None)
                t0 = time.perf_counter()
                sim.step(sc.settings.n_samples)
                return time.perf_counter() - t0
            return min(f() for _ in range(3))

        tc = stepped(None)
        tp = stepped(lambda: {1: pi_torque.controller(**pi_torque.GAINS), 2: pi_torque.controller(**pi_torque.GAINS)})
        calls = 2 * round(duration / period)
        # the step function alone, on one measurement
        ctl = pi_torque.PITorque(**pi_torque.GAINS)
        sim = fj.Simulator(sc)
        env = fj.ControllerEnv(T_s=period, T_u=1e-6, U0=120.0, u_max=160.0, f_pwm=2e4, R=0.68, L=0.0445,
                               lambda0=0.24, P=4.0, k_t=1.44, k=1e4, J=1.5, gamma=40.0)
        ctl.init(env)
        m = sim.measurement(1)
        ctl.reset(m)
        k = 20000
        t0 = time.perf_counter()
        for _ in range(k):
            ctl.step(m)
        own = (time.perf_counter() - t0) / k
        per = (tp - tc) / calls
        print(f"3. Python PI at {period * 1e6:g} us, {duration:g} s, {calls} calls: C {tc * 1e3:.0f} ms, Python "
              f"{tp * 1e3:.0f} ms ({tp / tc:.2f} x): {per * 1e6:.2f} us per call, of which the step function itself "
              f"{own * 1e6:.2f} us")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="shorter runs")
    ap.add_argument("--callgrind", action="store_true", help="also count instructions under valgrind")
    a = ap.parse_args(argv)
    warnings.simplefilter("ignore")
    with tempfile.TemporaryDirectory(prefix="fjcache-bench-") as cache:
        os.environ["FLEXJOINT_CACHE_DIR"] = cache
        startup(3 if a.quick else 5)
        speed(0.05 if a.quick else 0.2)
        if a.callgrind:
            callgrind(20_000 if a.quick else 100_000)
        python_controllers(0.02 if a.quick else 0.1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
