"""``flexjoint reproduce --out DIR``: the seed paper's study (:func:`flexjoint.studies.paper.reproduce`)."""

from __future__ import annotations

import sys

from ._options import add_common


def add_arguments(p) -> None:
    add_common(p, duration=0.5, sample_time=True, out_help="output directory (created if missing)")


def main(args) -> int:
    from ..studies.paper import reproduce

    res = reproduce(args.out, duration=args.duration, sample_time=args.sample_time, jobs=args.jobs,
                    progress=not args.no_progress)
    for n, v in res.verdicts.items():
        print(f"claim {n}: {v}", file=sys.stderr)
    if res.failed:
        print(f"{len(res.failed)} run(s) failed: {', '.join(res.failed)} (see report.md)", file=sys.stderr)
    print(f"wrote {len(res.files)} files to {args.out}", file=sys.stderr)
    return 0
