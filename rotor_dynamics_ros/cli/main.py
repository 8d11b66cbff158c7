"""`rotor-dynamics`: the offline command line. Each group of subcommands lives in its own module."""
from __future__ import annotations

import argparse
import os
import importlib
import sys

# The modal fits and the semi-discretization are many small LAPACK calls, which OpenBLAS's threads make
# 10-100x slower on a busy 2-core machine (bench/bench_sd.py); set before numpy is first imported, and
# only if the user has not chosen.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from ..numerics.limits import one_line

# Modules that each define `register(subparsers)`; a subcommand's handler is stored as `func`.
_COMMAND_MODULES = (
    "rotor_dynamics_ros.cli.physics",  # frf, modes, verify
    "rotor_dynamics_ros.cli.stability",  # lobes, depth
    "rotor_dynamics_ros.cli.modal",  # modal-fit
    "rotor_dynamics_ros.cli.mcap",  # mcap-recover
    "rotor_dynamics_ros.cli.calibration",  # calibrate
    "rotor_dynamics_ros.cli.tools",  # tools import, tools list
    "rotor_dynamics_ros.cli.learning",  # next-cut
)


def build_parser() -> argparse.ArgumentParser:
    from rotor_dynamics_ros import __version__

    parser = argparse.ArgumentParser(
        prog="rotor-dynamics",
        description="Tool-point FRFs of a spinning spindle-holder-tool assembly and milling stability.",
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    parser.add_argument("--debug", action="store_true",
                        help="show the Python traceback of an error instead of the one-line message")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in _COMMAND_MODULES:
        try:
            module = importlib.import_module(name)
        except ModuleNotFoundError as exc:
            if exc.name != name:
                raise
            continue  # that group is not built yet
        module.register(subparsers)
    return parser


def main(argv=None) -> int:
    parser = build_parser()
    argv = list(sys.argv[1:] if argv is None else argv)
    debug = "--debug" in argv  # accepted after the subcommand too
    args = parser.parse_args([a for a in argv if a != "--debug"])
    args.debug = debug
    if not getattr(args, "func", None):
        parser.print_help()
        return 0 if args.command is None else 2
    try:
        return int(args.func(args) or 0)
    except Exception as exc:  # bad input; ModelError, FrfFileError are ValueErrors (limits.one_line)
        if args.debug:
            raise
        print(f"rotor-dynamics {args.command}: error: {one_line(exc)}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"rotor-dynamics {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
