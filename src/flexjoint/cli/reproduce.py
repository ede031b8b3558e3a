"""``flexjoint reproduce --out DIR``: the seed paper's study (:func:`flexjoint.studies.study.reproduce`)."""

from __future__ import annotations

import sys

from ..studies.study import reproduce


def add_arguments(p) -> None:
    p.add_argument("--out", required=True, help="output directory (created if missing)")
    p.add_argument("--duration", type=float, default=0.5, help="simulated time of every run [s] (default 0.5)")
    p.add_argument("--sample-time", type=float, default=1e-6, help="controller sample time T_s [s] (default 1e-6)")
    p.add_argument("--jobs", type=int, default=None, help="parallel runs (default: the number of cores)")
    p.add_argument("--no-progress", action="store_true", help="do not show a progress bar")


def main(args) -> int:
    res = reproduce(args.out, duration=args.duration, sample_time=args.sample_time, jobs=args.jobs,
                    progress=not args.no_progress)
    for n, v in res["verdicts"].items():
        print(f"claim {n}: {v}", file=sys.stderr)
    if res["failed"]:
        print(f"{len(res['failed'])} run(s) failed: {', '.join(res['failed'])} (see report.md)", file=sys.stderr)
    print(f"wrote {len(res['files'])} files to {args.out}", file=sys.stderr)
    return 0
