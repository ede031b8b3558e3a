"""``flexjoint export fmu SCENARIO.toml --out NAME.fmu [--fmi 3|2]``: a scenario as a Co-Simulation FMU for
Simulink, Dymola, OpenModelica, fmpy or any FMI tool (:func:`flexjoint.export.export_fmu`, docs/fmi.md)."""

from __future__ import annotations

import sys


def add_arguments(p):
    sub = p.add_subparsers(dest="format", required=True)
    f = sub.add_parser("fmu", help="a Co-Simulation FMU (FMI 3.0 or 2.0) with the C core and the scenario inside",
                       description="a Co-Simulation FMU (FMI 3.0 or 2.0): binary for this machine and C sources, the "
                                   "scenario in its resources (docs/fmi.md)")
    f.add_argument("scenario", help="scenario TOML file (see examples/)")
    f.add_argument("--out", required=True, help="the .fmu file to write (written atomically)")
    f.add_argument("--fmi", type=int, choices=(3, 2), default=3, help="FMI version (default 3)")
    f.add_argument("--mode", choices=("torque", "drive"), default="torque",
                   help="torque: torque references in, joint states out (default); drive: link q, q_dot, q_ddot from "
                        "the host's multibody model in, joint torque out")
    f.add_argument("--references", choices=("input", "scenario"), default="input",
                   help="input: the torque references are FMU inputs (default); scenario: the scenario's references "
                        "run inside the FMU")
    f.add_argument("--step", type=float, default=None,
                   help="default communication step [s], a whole number of samples (default: the record interval)")
    f.add_argument("--no-binary", action="store_true", help="no compiled binary: a source FMU only")
    f.add_argument("--no-sources", action="store_true", help="no C sources: a binary FMU only")


def main(args) -> int:
    from pathlib import Path

    from .._atomic import check_destination
    from ..config.scenario import Scenario
    from ..errors import FlexjointError
    from ..export import export_fmu

    if Path(args.out).suffix != ".fmu":
        raise FlexjointError(f"--out {args.out}: an FMU's file name ends in .fmu")
    sc = Scenario.load(args.scenario)
    check_destination(args.out, kind="file", what="--out")
    path = export_fmu(sc, args.out, fmi=args.fmi, mode=args.mode, references=args.references, step=args.step,
                      binary=not args.no_binary, sources=not args.no_sources)
    print(f"wrote {path} (FMI {args.fmi}.0 Co-Simulation, {args.mode} mode, {sc.plant.n} joints, "
          f"T_s = {sc.settings.sample_time:g} s)", file=sys.stderr)
    return 0
