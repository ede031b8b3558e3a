"""``flexjoint study sensing|embedded|bandwidth|switching|arm --out DIR``: further studies (sensing: ideal vs
realistic sensors, :func:`flexjoint.studies.sensing.sensing_study`; embedded: double vs single-precision
controllers, :func:`flexjoint.studies.embedded.embedded_study`; bandwidth: the torque bandwidth of every joint,
:func:`flexjoint.studies.bandwidth.bandwidth_study`; switching: the paper's controllers at realistic switching
rates and the FOC baseline, :func:`flexjoint.studies.switching.switching_study`; arm: a serial robot doing a
pick-and-place task under impedance control, every torque controller tuned by its rule,
:func:`flexjoint.studies.arm.arm_study`)."""

from __future__ import annotations

import sys

from ._options import add_common

#: study -> help line; a study's options (and the modules their defaults come from) are built only for that study
_STUDIES = {
    "sensing": "the paper's cases with ideal vs realistic sensing",
    "embedded": "the paper's 18 runs with double vs single-precision controllers",
    "switching": "the paper's controllers at realistic switching rates, and FOC",
    "bandwidth": "torque bandwidth of each joint, every controller, both stiffnesses",
    "arm": "joint-torque tracking on every joint of a serial robot under gravity",
}


def add_arguments(p, argv=None):
    """The studies' sub-parsers; with ``argv`` (the command line), only the study it names gets its options, so
    that `flexjoint study sensing ...` does not import the bandwidth study to build its defaults."""
    sub = p.add_subparsers(dest="study", required=True)
    named = None
    if argv is not None:
        rest = [a for a in argv if not a.startswith("-")]
        named = rest[1] if len(rest) > 1 and rest[0] == "study" and rest[1] in _STUDIES else None
    builders = {"sensing": _add_sensing, "embedded": _add_embedded, "switching": _add_switching,
                "bandwidth": _add_bandwidth, "arm": _add_arm}
    for name, help_ in _STUDIES.items():
        if argv is None or named == name:
            builders[name](sub)
        else:
            sub.add_parser(name, help=help_, description=help_)


def _add_sensing(sub):
    from ..config.presets import PAPER_STIFFNESSES
    from ..studies.sensing import CASES

    s = sub.add_parser("sensing", help=_STUDIES["sensing"],
                       description="the paper's cases with ideal vs realistic sensing (docs/sensing.md)")
    add_common(s, duration=0.5)
    s.add_argument("--stiffness", type=float, nargs="+", default=list(PAPER_STIFFNESSES[:1]),
                   help="joint stiffness values [N m/rad] (default 10000; the paper also uses 1000)")
    s.add_argument("--cases", nargs="+", default=list(CASES), choices=CASES, help="cases to run (default a b c)")
    s.add_argument("--seed", type=int, default=0, help="noise seed of the realistic sensors (default 0)")


def _add_embedded(sub):
    e = sub.add_parser("embedded", help=_STUDIES["embedded"],
                       description="the paper's 18 runs with double vs single-precision (float build) controllers "
                                   "(docs/embedded.md)")
    add_common(e, duration=0.5)


def _add_switching(sub):
    from ..config.presets import PAPER_STIFFNESSES
    from ..studies import switching as _switching

    w = sub.add_parser("switching", help=_STUDIES["switching"],
                       description="the paper's cases with the direct switching controllers sampled at 1 MHz, 100, "
                                   "50, 20 kHz and FOC at f_pwm = 10, 20, 40 kHz (docs/drives.md §6)")
    add_common(w, duration=0.3)
    w.add_argument("--stiffness", type=float, default=PAPER_STIFFNESSES[0],
                   help="joint stiffness [N m/rad] (default 10000)")
    w.add_argument("--cases", nargs="+", default=list(_switching.CASES), choices=_switching.CASES,
                   help="cases to run (default a b c)")
    w.add_argument("--rates", type=float, nargs="+", default=list(_switching.RATES),
                   help="sample rates of the paper's controllers [Hz] (default 1e6 1e5 5e4 2e4)")
    w.add_argument("--foc-rates", type=float, nargs="+", default=list(_switching.FOC_RATES),
                   help="carrier frequencies of FOC [Hz] (default 1e4 2e4 4e4)")


def _add_bandwidth(sub):
    from ..config.presets import PAPER_STIFFNESSES
    from ..studies import bandwidth as bw

    b = sub.add_parser("bandwidth", help=_STUDIES["bandwidth"],
                       description="closed-loop frequency response tau/tau_d of the paper's robot (docs/bandwidth.md)")
    add_common(b, sample_time=True)
    b.add_argument("--stiffness", type=float, nargs="+", default=list(PAPER_STIFFNESSES),
                   help="joint stiffness values [N m/rad] (default 10000 1000)")
    b.add_argument("--amplitudes", type=float, nargs="+", default=list(bw.AMPLITUDES),
                   help="excitation amplitudes [N m] (default 1 10 50)")
    b.add_argument("--frequencies", type=float, nargs="+", default=None,
                   help=f"frequencies [Hz] (default {len(bw.FREQUENCIES)} points from {bw.FREQUENCIES[0]:g} to "
                        f"{bw.FREQUENCIES[-1]:g} Hz)")
    b.add_argument("--periods", type=int, default=bw.PERIODS, help=f"analysed periods (default {bw.PERIODS})")
    b.add_argument("--controllers", nargs="+", default=list(bw.CONTROLLERS), metavar="CONTROLLER",
                   help="the paper's controllers by name (default pd dsmc sme), or scenario files whose joint-1 "
                        "controller is one's own (a C controller, docs/your-controller.md)")


def _add_arm(sub):
    from ..config.robots import ROBOTS
    from ..studies import arm

    a = sub.add_parser("arm", help=_STUDIES["arm"],
                       description="a preset robot or any URDF arm doing a pick-and-place task under impedance "
                                   "control with gravity compensation and feed-forward, each torque controller tuned "
                                   "by its rule, drives sized from the URDF (docs/task.md §6)")
    add_common(a)
    which = a.add_mutually_exclusive_group()
    which.add_argument("--robot", default=None, choices=sorted(ROBOTS), help="preset robot (default panda)")
    which.add_argument("--urdf", default=None, help="any serial arm's URDF file (its drives sized from its limits; "
                                                   "`flexjoint urdfs` lists those the robots extra installs)")
    a.add_argument("--lock", nargs="+", default=[], help="joints of --urdf to freeze at 0 (grippers, fingers)")
    a.add_argument("--controllers", nargs="+", default=list(arm.CONTROLLERS), choices=arm.CONTROLLERS,
                   help="torque controllers to run (default foc pd dsmc sme)")
    a.add_argument("--duration", type=float, default=arm.DURATION,
                   help=f"simulated time per run [s] (default: the whole motion, {arm.DURATION:g} s)")
    a.add_argument("--sample-time", type=float, default=arm.SWITCHED_SAMPLE_TIME,
                   help="sample time of the switched controllers (pd, dsmc, sme) [s] (default 1e-6)")
    a.add_argument("--foc-sample-time", type=float, default=None,
                   help="FOC's sample time [s] (default: its carrier's update period, 25 us)")


def _controller_arg(c: str):
    """A controller name, or the joint-1 controller of a scenario file (a path ending in .toml)."""
    if not c.endswith(".toml"):
        return c
    from ..config.scenario import Scenario

    return Scenario.load(c).controllers[0]


def main(args) -> int:
    res = _run(args)
    print(f"wrote {len(res.files)} files to {args.out}: {', '.join(sorted(res.files))}" +
          (f"; failed runs: {', '.join(res.failed)}" if res.failed else ""), file=sys.stderr)
    for n, v in res.verdicts.items():
        print(f"claim {n}: {v}", file=sys.stderr)
    return 0 if not res.failed or args.study != "arm" else 1


def _run(args):
    """The study's library function on the parsed arguments (each returns a StudyResult)."""
    if args.study == "arm":
        from ..studies.arm import arm_study

        robot = args.robot if args.robot or args.urdf else "panda"
        return arm_study(args.out, robot=robot, urdf=args.urdf, lock=args.lock, controllers=args.controllers,
                         duration=args.duration, sample_time=args.sample_time, foc_sample_time=args.foc_sample_time,
                         jobs=args.jobs, progress=not args.no_progress)
    if args.study == "embedded":
        from ..studies.embedded import embedded_study

        return embedded_study(args.out, duration=args.duration, jobs=args.jobs, progress=not args.no_progress)
    if args.study == "sensing":
        from ..studies.sensing import sensing_study

        return sensing_study(args.out, duration=args.duration, jobs=args.jobs, stiffness=args.stiffness,
                             cases=args.cases, seed=args.seed, progress=not args.no_progress)
    if args.study == "bandwidth":
        from ..studies.bandwidth import FREQUENCIES, bandwidth_study

        return bandwidth_study(args.out, stiffness=args.stiffness, amplitudes=args.amplitudes,
                               frequencies=args.frequencies or FREQUENCIES, periods=args.periods,
                               sample_time=args.sample_time, jobs=args.jobs, progress=not args.no_progress,
                               controllers=[_controller_arg(c) for c in args.controllers])
    if args.study == "switching":
        from ..studies import switching as _switching

        return _switching.switching_study(args.out, duration=args.duration, stiffness=args.stiffness,
                                          cases=args.cases, jobs=args.jobs, progress=not args.no_progress,
                                          rates=args.rates, foc_rates=args.foc_rates)
    raise SystemExit(f"unknown study {args.study!r}")  # pragma: no cover - argparse restricts it
