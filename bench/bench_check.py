"""The static check of a 10 s motion of a 7-joint arm (issue: "at most 1 s"), against the simulated check of the same
motion as the baseline, in the same process.

    PYTHONPATH=src .venv/bin/python bench/bench_check.py [--runs N]

The motion: the Panda's pick and place (examples/check/panda_pick_and_place.toml) played four times slower
(motion.time_scale = 4: 10 s). Timed, each the median of N runs (default 5) after one warm-up:

1. ``static_check`` (flexjoint.analysis.feasibility): the motion sampled every 1 ms (10 001 samples), the plant
   run backwards twice in C (cold, then at the temperatures), the thermal and I2t networks of the 7 motors, the
   margins and verdicts; the figures are not part of it;
2. the whole ``flexjoint check`` library call without files (``studies.check.check``: loading the robot and the
   motion, the limit checks, the static check);
3. the baseline: the simulated check of the same motion (FOC at T_s = 25 us, 400 000 closed-loop samples, its
   margins from the records), one run.

Prints the wall times, the ratio baseline / static, and the load average. No number here is asserted by the tests.
"""

from __future__ import annotations

import argparse
import os
import statistics
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=5)
    args = ap.parse_args()
    import tomllib

    from flexjoint.analysis.feasibility import static_check
    from flexjoint.config import robots
    from flexjoint.studies.check import check, load_check_motion

    data = tomllib.loads((ROOT / "examples/check/panda_pick_and_place.toml").read_text())
    data["motion"]["time_scale"] = 4.0
    with tempfile.TemporaryDirectory() as tmp:
        import tomli_w

        f = Path(tmp) / "slow.toml"
        f.write_text(tomli_w.dumps(data))
        plant = robots.arm("panda")
        motion = load_check_motion(f, plant)
        assert abs(motion.end - 10.0) < 1e-12
        static_check(plant, motion)  # warm-up
        ts, tc = [], []
        for _ in range(args.runs):
            t0 = time.perf_counter()
            c = static_check(plant, motion, torque_rate=[1000.0] * 7)
            ts.append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            check(f, robot="panda")
            tc.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        r = check(f, robot="panda", simulate="foc", progress=False)
        t_sim = time.perf_counter() - t0
    s, w = statistics.median(ts), statistics.median(tc)
    print(f"static check, 10 s, 7 joints, {c.t.size} samples: {s:.3f} s (median of {args.runs}; "
          f"{min(ts):.3f}-{max(ts):.3f})")
    print(f"flexjoint check library call without files: {w:.3f} s (median; {min(tc):.3f}-{max(tc):.3f})")
    print(f"baseline, the simulated check (FOC, T_s = {r.settings['sample_time']:g} s, closed loop "
          f"{r.settings['simulated_seconds']:.2f} s): {t_sim:.2f} s")
    print(f"ratio baseline / static: {t_sim / s:.0f}")
    print(f"load average: {' '.join(f'{v:.2f}' for v in os.getloadavg())}")


if __name__ == "__main__":
    main()
