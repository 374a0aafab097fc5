"""``quav-ftc fmu-test FMU --inputs CSV --reference CSV``: regression-test one FMU in isolation.

How the FMU is run and compared: :mod:`quav_ftc.cosim.regression`.
"""

from __future__ import annotations

from pathlib import Path

from quav_ftc.cosim.regression import DEFAULT_ATOL, DEFAULT_RTOL, check_fmu
from quav_ftc.errors import UserError


# ---------------------------------------------------------------------------- CLI
def _parameter(text: str) -> tuple:
    name, sep, value = text.partition("=")
    if not sep or not name.strip():
        raise UserError(f"--parameter {text!r}: expected NAME=VALUE")
    return name.strip(), value


def add_parser(subparsers, help_text: str) -> None:
    parser = subparsers.add_parser(
        "fmu-test", help=help_text,
        description="Run one FMU alone in FMPy on recorded inputs and compare its outputs with a reference trace "
                    "(CSV files: a 'time' column, then FMI variable names). Exit 0: every sample within "
                    "atol + rtol |reference|; 1: a mismatch (the worst channel is printed); 2: a bad file or FMU.")
    parser.add_argument("fmu", metavar="FMU", help="the .fmu to test")
    parser.add_argument("--inputs", required=True, metavar="CSV", help="input trace: time + input variable columns")
    parser.add_argument("--reference", required=True, metavar="CSV",
                        help="reference trace: time + output variable columns")
    parser.add_argument("--rtol", type=float, default=DEFAULT_RTOL, help=f"relative tolerance (default {DEFAULT_RTOL:g})")
    parser.add_argument("--atol", type=float, default=DEFAULT_ATOL, help=f"absolute tolerance (default {DEFAULT_ATOL:g})")
    parser.add_argument("--parameter", action="append", default=[], metavar="NAME=VALUE",
                        help="set a parameter before initialisation (repeatable)")
    parser.set_defaults(run=run)


def run(args) -> int:
    parameters = dict(_parameter(text) for text in args.parameter)
    comparison = check_fmu(args.fmu, args.inputs, args.reference, rtol=args.rtol, atol=args.atol,
                           parameters=parameters)
    print(f"quav-ftc fmu-test: {Path(args.fmu).name}: {comparison.summary()}")
    return 0 if comparison.passed else 1
