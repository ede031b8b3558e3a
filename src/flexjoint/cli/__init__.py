"""Command-line interface. Thin: each command wraps one library function.

    flexjoint run SCENARIO.toml --out FILE.nc      one scenario -> netCDF
    flexjoint reproduce --out DIR                   the seed paper's study -> figures, metrics, report
    flexjoint study sensing --out DIR               ideal vs realistic sensing
    flexjoint study embedded --out DIR              double vs single-precision controllers
    flexjoint study bandwidth --out DIR             torque bandwidth of every joint and controller
    flexjoint study switching --out DIR             the paper's controllers at realistic switching rates, and FOC
    flexjoint study arm --robot panda --out DIR     a serial robot doing a pick-and-place task (or --urdf PATH)
    flexjoint drives --robot panda                  the drives sized from a URDF's limits, as data sheets
    flexjoint check MOTION --robot panda            can the drives do this motion? margins per joint
    flexjoint urdfs                                 the URDFs the robots extra installs
    flexjoint vectors --out DIR                     golden vectors of the controllers (tests/vectors)
    flexjoint embedded --controller F --scenario S --out DIR   a user controller on emulated MCUs
    flexjoint sweep SPEC.toml --out DIR             parameter sweeps / Monte Carlo
    flexjoint export fmu SCENARIO.toml --out X.fmu  a Co-Simulation FMU (FMI 3.0 / 2.0) of the scenario
"""

from __future__ import annotations

import argparse
import importlib
import sys

from .._version import __version__
from ..errors import FlexjointError

# command -> (module providing add_arguments(parser) and main(args) -> int, help). A command's module is imported
# only when that command runs (or its --help is asked for): `flexjoint --help` imports none of them, and each module
# imports its heavy libraries inside its functions.
_COMMANDS = {
    "run": (".run", "run one scenario file and write its results to netCDF"),
    "reproduce": (".reproduce", "reproduce the seed paper's simulation study"),
    "sweep": (".sweep", "parameter sweeps and Monte Carlo over scenario fields"),
    "study": (".study", "further studies (sensing: ideal vs realistic sensors; embedded: double vs float controllers; "
                        "bandwidth: torque frequency response; switching: realistic switching rates and FOC; arm: a "
                        "serial robot doing a task)"),
    "drives": (".drives", "the drive of every joint sized from a URDF's limits, printed as data sheets"),
    "check": (".check", "can the drives do this motion? per joint margins of torque, speed, voltage, current, "
                        "temperature and gear life (exit status 0 feasible, 1 infeasible)"),
    "urdfs": (".urdfs", "list the URDFs the robots extra installs (for study arm --urdf)"),
    "vectors": (".vectors", "write the controllers' golden vectors (inputs and outputs of closed-loop runs)"),
    "export": (".export", "export a scenario for other tools (fmu: a Co-Simulation FMU, FMI 3.0 or 2.0)"),
    "embedded": (".embedded", "a user controller's C file on emulated MCUs: golden vectors, QEMU replay, cost"),
}


def _command_of(argv) -> str | None:
    """The command named in ``argv`` (its first argument that is not an option), or None."""
    for a in argv:
        if not a.startswith("-"):
            return a if a in _COMMANDS else None
    return None


def build_parser(argv=None) -> argparse.ArgumentParser:
    """The parser; with ``argv``, only the command it names gets its arguments (the others their help line), so
    building it imports that command's module alone. Without, every command is complete."""
    only = _command_of(argv) if argv is not None else None
    p = argparse.ArgumentParser(prog="flexjoint", description="Flexible-joint robot drive simulator")
    p.add_argument("--version", action="version", version=f"flexjoint {__version__}")
    sub = p.add_subparsers(dest="command", required=True)
    for name, (mod_name, help_) in _COMMANDS.items():
        sp = sub.add_parser(name, help=help_, description=help_)
        if argv is None or name == only:
            mod = importlib.import_module(mod_name, __name__)
            if "argv" in mod.add_arguments.__code__.co_varnames:  # a command with sub-commands builds the one named
                mod.add_arguments(sp, argv=argv)
            else:
                mod.add_arguments(sp)
            sp.set_defaults(_main=mod.main)
    return p


def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    args = build_parser(argv).parse_args(argv)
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
