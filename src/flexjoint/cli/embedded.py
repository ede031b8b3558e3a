"""``flexjoint embedded --controller FILE --scenario X.toml --out DIR``: a user controller on emulated MCUs
(:func:`flexjoint.studies.mcu.embedded_user`, docs/your-controller.md §7): golden vectors from the simulation, the
file cross-compiled for Cortex-M4F (float) and Cortex-M7 (double) and replayed on QEMU, agreement with the host
builds, instructions per step, flash and RAM, in DIR/report.md."""

from __future__ import annotations

import sys


def add_arguments(p):
    p.add_argument("--controller", default=None,
                   help="the controller's C file (a joint of the scenario runs it; default: the scenario's first C "
                        "controller)")
    p.add_argument("--scenario", required=True, help="scenario TOML file whose run records the golden vectors")
    p.add_argument("--out", required=True, help="output directory (report.md, report.json, the vectors)")
    p.add_argument("--joint", type=int, default=None, help="the joint (1-based) whose controller is replayed")
    p.add_argument("--samples", type=int, default=2000, help="controller steps to replay (default 2000, at most 4096)")
    p.add_argument("--targets", nargs="+", default=["m4f", "m7"], choices=["m4f", "m7", "m7f"],
                   help="MCU targets (default m4f m7)")
    p.add_argument("--host-only", action="store_true",
                   help="compare the host builds only (no cross toolchain or QEMU needed)")


def main(args) -> int:
    from .._atomic import check_destination
    from ..config.scenario import Scenario
    from ..studies.mcu import embedded_user

    sc = Scenario.load(args.scenario)
    check_destination(args.out, kind="folder", what="--out")
    res = embedded_user(args.out, args.controller, sc, joint=args.joint, samples=args.samples,
                        targets=args.targets, host_only=args.host_only)
    print(f"wrote {len(res.files)} files to {args.out}: {', '.join(sorted(res.files))}", file=sys.stderr)
    for name, verdict in res.verdicts.items():
        print(f"{name}: {verdict}", file=sys.stderr)
    return 0 if all(v != "differs" for k, v in res.verdicts.items() if k != "host_float_vs_double") else 1
