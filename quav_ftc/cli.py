"""The ``quav-ftc`` command line.

Each subcommand lives in its own module, which exposes ``add_parser(subparsers)`` and a
``run(args) -> int``. A user's mistake (bad file, bad value) is raised as :class:`UserError`
and printed as one line on stderr with exit status 2; anything else is a bug and keeps its
traceback.
"""

from __future__ import annotations

import argparse
import importlib
import sys

#: Subcommand name -> module that implements it.
SUBCOMMANDS = {
    "reproduce": "quav_ftc.reproduce",
    "campaign": "quav_ftc.campaign.cli",
    "analyze": "quav_ftc.analysis.report",
    "fmu-test": "quav_ftc.fmu_test",
    "build": "quav_ftc.build",
    "simulate": "quav_ftc.simulate",
}


class UserError(Exception):
    """A mistake in the user's input: reported as one line, never as a traceback."""


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="quav-ftc", description=__doc__.splitlines()[0])
    subparsers = parser.add_subparsers(dest="command", required=True)
    for name, module_name in SUBCOMMANDS.items():
        module = importlib.import_module(module_name)
        module.add_parser(subparsers)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.run(args) or 0)
    except UserError as exc:
        print(f"quav-ftc {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"quav-ftc {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
