"""``flexjoint study sensing|switching --out DIR``: further studies (sensing: ideal vs realistic sensors,
:func:`flexjoint.studies.sensing.sensing_study`; switching: the paper's controllers at realistic switching rates
and the FOC baseline, :func:`flexjoint.studies.switching.switching_study`)."""

from __future__ import annotations

import sys

from ..config.presets import PAPER_STIFFNESSES
from ..studies import switching as _switching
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
    w = sub.add_parser("switching", help="the paper's controllers at realistic switching rates, and FOC",
                       description="the paper's cases with the direct switching controllers sampled at 1 MHz, 100, "
                                   "50, 20 kHz and FOC at f_pwm = 10, 20, 40 kHz (docs/drives.md §6)")
    w.add_argument("--out", required=True, help="output directory")
    w.add_argument("--duration", type=float, default=0.3, help="simulated time per run [s] (default 0.3)")
    w.add_argument("--jobs", type=int, default=None, help="parallel runs (default: number of cores)")
    w.add_argument("--stiffness", type=float, default=PAPER_STIFFNESSES[0],
                   help="joint stiffness [N m/rad] (default 10000)")
    w.add_argument("--cases", nargs="+", default=list(_switching.CASES), choices=_switching.CASES,
                   help="cases to run (default a b c)")
    w.add_argument("--rates", type=float, nargs="+", default=list(_switching.RATES),
                   help="sample rates of the paper's controllers [Hz] (default 1e6 1e5 5e4 2e4)")
    w.add_argument("--foc-rates", type=float, nargs="+", default=list(_switching.FOC_RATES),
                   help="carrier frequencies of FOC [Hz] (default 1e4 2e4 4e4)")
    w.add_argument("--no-progress", action="store_true", help="do not show a progress bar")


def main(args) -> int:
    if args.study == "sensing":
        out = sensing_study(args.out, duration=args.duration, jobs=args.jobs, stiffness=args.stiffness,
                            cases=args.cases, seed=args.seed, progress=not args.no_progress)
        print(f"wrote {out['summary']}, {out['metrics']} and {len(out['figures'])} figures", file=sys.stderr)
        return 0
    if args.study == "switching":
        out = _switching.switching_study(args.out, duration=args.duration, stiffness=args.stiffness,
                                         cases=args.cases, jobs=args.jobs, progress=not args.no_progress,
                                         rates=args.rates, foc_rates=args.foc_rates)
        print(f"wrote {', '.join(sorted(out['files']))} to {args.out}", file=sys.stderr)
        return 0
    raise SystemExit(f"unknown study {args.study!r}")  # pragma: no cover - argparse restricts it
