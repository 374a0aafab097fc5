"""``pyfmu-build SLAVE.py [--out DIR] [--fmi-version 3 [--clocks step]]``: build an FMI 2.0 or 3.0 FMU from a slave."""

from __future__ import annotations

import argparse
import sys

from .builder import BuildError, build_fmu
from .clocks import CLOCK_MODES
from .wrapper_files import FMI_VERSIONS


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="pyfmu-build", description=__doc__.splitlines()[0].split(": ", 1)[1])
    parser.add_argument("slave", help="Python file defining one pyfmu_build.Slave subclass")
    parser.add_argument("--out", default=".", help="directory for the .fmu (default: current directory)")
    parser.add_argument("--class", dest="class_name", help="Slave subclass to build when the file has several")
    parser.add_argument("--bundle", action="append", default=[], metavar="MODULE",
                        help="top-level module or package to bundle into resources/ (repeatable; adds to "
                             "the class's `bundle`)")
    parser.add_argument("--standalone", action="store_true",
                        help="carry a Python runtime in the FMU, so that it runs on a machine without Python "
                             "(default: linked to this interpreter, which must then be installed where it runs)")
    parser.add_argument("--license", action="append", default=[], metavar="FILE",
                        help="licence text of the slave's code, stored in documentation/licenses/ (repeatable)")
    parser.add_argument("--fmi-version", type=int, choices=FMI_VERSIONS, default=2,
                        help="FMI version of the FMU: 2 (FMI 2.0 co-simulation, the default) or 3 (FMI 3.0 "
                             "co-simulation with event mode and the slave's clock)")
    parser.add_argument("--clocks", choices=CLOCK_MODES, default=None,
                        help="the slave's clock as an FMI 3.0 input clock ticked in event mode ('clock', the FMI 3.0 "
                             "default) or left out, every doStep a sample ('step', FMI 2.0's way; for FMI 3.0 hosts "
                             "without event mode)")
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        path = build_fmu(args.slave, args.out, class_name=args.class_name, bundle=args.bundle,
                         standalone=args.standalone, license_files=args.license, fmi_version=args.fmi_version,
                         clocks=args.clocks)
    except (BuildError, OSError) as exc:
        print(f"pyfmu-build: error: {exc}", file=sys.stderr)
        return 2
    print(path)
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
