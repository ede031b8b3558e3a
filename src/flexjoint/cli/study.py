"""``flexjoint study sensing|arm --out DIR``: further studies (sensing: ideal vs realistic sensors,
:func:`flexjoint.studies.sensing.sensing_study`; arm: joint-torque tracking on every joint of a serial robot,
:func:`flexjoint.studies.arm.arm_study`)."""

from __future__ import annotations

import sys

from ..config.presets import PAPER_STIFFNESSES
from ..studies.sensing import CASES, sensing_study


def add_arguments(p):
    sub = p.add_subparsers(dest="study", required=True)
    s = sub.add_parser("sensing", help="the paper's cases with ideal vs realistic sensing",
                       description="the paper's cases with ideal vs realistic sensing (docs/sensing.md)")
    s.add_argument("--out", required=True, help="output directory")
    s.add_argument("--duration", type=float, default=0.5, help="simulated time per run [s] (default 0.5)")
    s.add_argument("--jobs", type=int, default=None, help="parallel runs (default: number of cores)")
    s.add_argument("--stiffness", type=float, nargs="+", default=list(PAPER_STIFFNESSES[:1]),
                   help="joint stiffness values [N m/rad] (default 10000; the paper also uses 1000)")
    s.add_argument("--cases", nargs="+", default=list(CASES), choices=CASES, help="cases to run (default a b c)")
    s.add_argument("--seed", type=int, default=0, help="noise seed of the realistic sensors (default 0)")
    s.add_argument("--no-progress", action="store_true", help="do not show a progress bar")
    _add_arm(sub)


def _add_arm(sub):
    from ..config.robots import ROBOTS

    a = sub.add_parser("arm", help="joint-torque tracking on every joint of a serial robot under gravity",
                       description="joint-torque tracking on every joint of a preset robot (docs/serial.md)")
    a.add_argument("--robot", default="panda", choices=sorted(ROBOTS), help="preset robot (default panda)")
    a.add_argument("--out", required=True, help="output directory")
    a.add_argument("--duration", type=float, default=0.3, help="simulated time per run [s] (default 0.3)")
    a.add_argument("--sample-time", type=float, default=1e-6, help="controller sample time T_s [s] (default 1e-6)")
    a.add_argument("--jobs", type=int, default=None, help="parallel runs (default: number of cores)")
    a.add_argument("--no-progress", action="store_true", help="do not show a progress bar")


def main(args) -> int:
    if args.study == "arm":
        from ..studies.arm import arm_study

        out = arm_study(args.out, robot=args.robot, duration=args.duration, sample_time=args.sample_time,
                        jobs=args.jobs, progress=not args.no_progress)
        print(f"wrote {len(out['files'])} files to {args.out}" +
              (f"; failed runs: {', '.join(out['failed'])}" if out["failed"] else ""), file=sys.stderr)
        return 0 if not out["failed"] else 1
    if args.study == "sensing":
        out = sensing_study(args.out, duration=args.duration, jobs=args.jobs, stiffness=args.stiffness,
                            cases=args.cases, seed=args.seed, progress=not args.no_progress)
        print(f"wrote {out['summary']}, {out['metrics']} and {len(out['figures'])} figures", file=sys.stderr)
        return 0
    raise SystemExit(f"unknown study {args.study!r}")  # pragma: no cover - argparse restricts it
