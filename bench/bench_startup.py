"""Start-up time of the command line (issue: "a CLI that starts fast"), measured against baselines in the same run.

    PYTHONPATH=src .venv/bin/python bench/bench_startup.py [--runs N]

Each figure is the median wall time of N fresh interpreters (default 9) started with ``sys.executable``:

1. ``python -c pass``: the interpreter alone, the floor;
2. ``python -m flexjoint.cli --help`` (what ``flexjoint --help`` runs): the package and the command line, with the
   commands' modules left unimported until one is chosen;
3. ``python -m flexjoint.cli run --help``: one command's options;
4. the eager baseline: an interpreter importing what ``flexjoint --help`` imported before the command line and the
   package became lazy (``flexjoint.config``, ``flexjoint.sim``, ``flexjoint.analysis`` and every command's
   module with the studies and sweeps behind them), then printing the help.

Prints each median with its spread (min-max) and the ratios eager / lazy and lazy / interpreter. The goal for (2)
is under 0.5 s on a quiet machine; the load average is printed with the numbers. No number here is asserted by
the tests.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import time

EAGER = ("import flexjoint.config, flexjoint.sim, flexjoint.analysis, flexjoint.studies.study, flexjoint.sweep, "
         "flexjoint.studies.sensing, flexjoint.studies.switching, flexjoint.studies.bandwidth, "
         "flexjoint.config.robots, flexjoint.studies.vectors; from flexjoint.cli import main; main(['--help'])")


def timed(argv, runs):
    out = []
    env = dict(os.environ)
    for _ in range(runs):
        t0 = time.perf_counter()
        r = subprocess.run(argv, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, env=env)
        out.append(time.perf_counter() - t0)
        if r.returncode not in (0,):
            raise SystemExit(f"{' '.join(argv)} exited {r.returncode}: {r.stderr.decode()[-400:]}")
    return statistics.median(out), min(out), max(out)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=9, help="interpreters per figure (default 9)")
    args = ap.parse_args()
    py = sys.executable
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(f"start-up, median of {args.runs} fresh interpreters ({os.cpu_count()} cores, load average {load:.2f}):")
    rows = {
        "python -c pass": [py, "-c", "pass"],
        "flexjoint --help": [py, "-m", "flexjoint.cli", "--help"],
        "flexjoint run --help": [py, "-m", "flexjoint.cli", "run", "--help"],
        "eager baseline (before)": [py, "-c", EAGER],
    }
    res = {}
    for name, argv in rows.items():
        med, lo, hi = timed(argv, args.runs)
        res[name] = med
        print(f"  {name:26s} {med:6.3f} s  ({lo:.3f} .. {hi:.3f})")
    lazy, eager, floor = res["flexjoint --help"], res["eager baseline (before)"], res["python -c pass"]
    print(f"ratios: eager / lazy = {eager / lazy:.1f}x; flexjoint --help / bare interpreter = {lazy / floor:.1f}x; "
          f"goal: flexjoint --help under 0.5 s on a quiet machine ({lazy:.3f} s measured at load {load:.2f})")


if __name__ == "__main__":
    main()
