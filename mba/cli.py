"""The ``mba`` command: one entry point, one subcommand per job.

Each subsystem owns its subcommands in a module with a ``register(subparsers)``
function; this file only lists those modules.
"""

import argparse
import importlib
import sys

from .errors import MbaError

#: Modules that add subcommands, in the order ``mba --help`` lists them.
COMMAND_MODULES = [
    "mba.decoder.cli",
    "mba.hdl.cli",
    "mba.sim.cli",
]


def build_parser():
    parser = argparse.ArgumentParser(
        prog="mba",
        description="Modular Behavioral Agent: ARM decoder RTL, firmware, robot world.")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for name in COMMAND_MODULES:
        try:
            module = importlib.import_module(name)
        except ModuleNotFoundError as exc:
            if exc.name == name:  # a subsystem not written yet
                continue
            raise
        module.register(sub)
    return parser


def main(argv=None):
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.func(args) or 0
    except MbaError as exc:
        print(f"mba: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("mba: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
