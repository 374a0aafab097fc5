"""The ``quav-ftc`` command line: the top of the package, imported by nothing in it.

Each subcommand is one module of this package with ``add_parser(subparsers, help)`` and
``run(args) -> int``; it parses arguments and turns library errors into :class:`UserError`, and
does nothing else. Only the chosen subcommand's module is imported (each imports its library at
the top, so ``quav-ftc build`` does not pay for matplotlib and Dask). A user's mistake is printed
as one line on stderr with exit status 2; a Ctrl-C is "interrupted" with status 130; anything
else is a bug and keeps its traceback.
"""

from __future__ import annotations

import argparse
import errno
import importlib
import sys

from quav_ftc.errors import UserError

#: Subcommand -> (module of this package, one-line help).
SUBCOMMANDS = {
    "reproduce": ("reproduce", "run the paper's simulations and write figures and metrics"),
    "campaign": ("campaign", "run a fault campaign on Dask, or replay one of its runs"),
    "benchmark": ("benchmark", "adrc, cc1, cc2 over Monte Carlo rotor and sensor faults: recovery and crash rates"),
    "analyze": ("analyze", "linearise each channel: LADRC vs the fixed-time design (python-control)"),
    "fmu-test": ("fmu_test", "regression-test one FMU in isolation against a reference trace"),
    "conformance": ("conformance", "write the FMUs' conformance evidence in the FMI cross-check layout"),
    "build": ("build", "build the three FMUs and the .ssp archive"),
    "simulate": ("simulate", "co-simulate an .ssp with the FMPy master"),
}


#: What a full disk leaves behind, per command (the default: :data:`KEPT`).
KEPT = "the files written before it are kept; free some space and run the command again"
KEPT_ON_FULL_DISK = {
    "campaign": "results.csv keeps every run recorded before it; free some space and continue with --resume",
    "benchmark": "each campaign's results.csv keeps every run recorded before it; free some space and continue "
                 "with --resume",
}


def build_parser(command: str | None = None) -> argparse.ArgumentParser:
    """The parser; only ``command``'s subparser has its arguments (the others list their help)."""
    parser = argparse.ArgumentParser(prog="quav-ftc", description=__doc__.splitlines()[0].split(":")[0])
    subparsers = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name, (module_name, help_text) in SUBCOMMANDS.items():
        if name == command:
            importlib.import_module(f"{__name__}.{module_name}").add_parser(subparsers, help_text)
        else:
            subparsers.add_parser(name, help=help_text)
    return parser


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    command = next((arg for arg in argv if not arg.startswith("-")), None)
    try:
        parser = build_parser(command if command in SUBCOMMANDS else None)
        args = parser.parse_args(argv)
        return int(args.run(args) or 0)
    except UserError as exc:
        print(f"quav-ftc {command}: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:
        if exc.errno not in (errno.ENOSPC, errno.EDQUOT):
            raise
        # every output is written in whole files or appended row by row (a campaign's table), so
        # what stands on disk before the failed write is complete
        where = f" writing {exc.filename}" if exc.filename else ""
        print(f"quav-ftc {command}: error: no space left on the device{where}; {KEPT_ON_FULL_DISK.get(command, KEPT)}",
              file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"quav-ftc {command or ''}: interrupted".replace("  ", " "), file=sys.stderr)
        return 130


__all__ = ["SUBCOMMANDS", "UserError", "build_parser", "main"]
