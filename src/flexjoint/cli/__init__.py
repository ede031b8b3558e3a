"""Command-line interface. Thin: each command wraps one library function.

    flexjoint run SCENARIO.toml --out FILE.nc      one scenario -> netCDF
    flexjoint reproduce --out DIR                   the seed paper's study -> figures, metrics, report
    flexjoint study sensing --out DIR               ideal vs realistic sensing
    flexjoint study embedded --out DIR              double vs single-precision controllers
    flexjoint study bandwidth --out DIR             torque bandwidth of every joint and controller
    flexjoint study switching --out DIR             the paper's controllers at realistic switching rates, and FOC
    flexjoint study arm --robot panda --out DIR     torque tracking on every joint of a serial robot
    flexjoint vectors --out DIR                     golden vectors of the controllers (tests/vectors)
    flexjoint embedded --controller F --scenario S --out DIR   a user controller on emulated MCUs
    flexjoint sweep SPEC.toml --out DIR             parameter sweeps / Monte Carlo
"""

from __future__ import annotations

import argparse
import sys

from .._version import __version__
from ..errors import FlexjointError
from . import embedded, reproduce, run, study, sweep, vectors

# command -> (module providing add_arguments(parser) and main(args) -> int, help)
_COMMANDS = {
    "run": (run, "run one scenario file and write its results to netCDF"),
    "reproduce": (reproduce, "reproduce the seed paper's simulation study"),
    "sweep": (sweep, "parameter sweeps and Monte Carlo over scenario fields"),
    "study": (study, "further studies (sensing: ideal vs realistic sensors; embedded: double vs float controllers; "
                     "bandwidth: torque frequency response; switching: realistic switching rates and FOC; arm: a "
                     "serial robot)"),
    "vectors": (vectors, "write the controllers' golden vectors (inputs and outputs of closed-loop runs)"),
    "embedded": (embedded, "a user controller's C file on emulated MCUs: golden vectors, QEMU replay, cost"),
}


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="flexjoint", description="Flexible-joint robot drive simulator")
    p.add_argument("--version", action="version", version=f"flexjoint {__version__}")
    sub = p.add_subparsers(dest="command", required=True)
    for name, (mod, help_) in _COMMANDS.items():
        sp = sub.add_parser(name, help=help_, description=help_)
        mod.add_arguments(sp)
        sp.set_defaults(_main=mod.main)
    return p


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return int(args._main(args) or 0)
    except FlexjointError as e:
        print(f"flexjoint {args.command}: error: {e}", file=sys.stderr)
        return 2
    except OSError as e:  # full disk, read-only folder, ... met while writing: a message, never a traceback
        from .._atomic import os_error_message

        print(f"flexjoint {args.command}: error: {os_error_message(e)}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"flexjoint {args.command}: interrupted", file=sys.stderr)
        return 130
