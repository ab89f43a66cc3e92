"""The ``gt-fdi`` command line.

Each sub-command lives in its own module under :mod:`gt_fdi.commands` and exposes
``register(subparsers)``, which adds its parser and sets ``func`` to a callable taking the
parsed arguments and returning the exit status.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from gt_fdi import __version__

# Sub-command modules, in the order ``--help`` lists them.
COMMANDS = (
    "gt_fdi.commands.demo",
    "gt_fdi.commands.doctor",
    "gt_fdi.commands.simulate",
    "gt_fdi.commands.train",
    "gt_fdi.commands.record",
    "gt_fdi.commands.replay",
    "gt_fdi.commands.evaluate",
    "gt_fdi.commands.reproduce",
    "gt_fdi.commands.bags",
    "gt_fdi.commands.fleet",
)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="gt-fdi",
        description="Model-based fault detection and isolation for an industrial gas turbine.",
    )
    parser.add_argument("--version", action="version", version=f"gt-fdi {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in COMMANDS:
        importlib.import_module(name).register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        return int(args.func(args) or 0)
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
