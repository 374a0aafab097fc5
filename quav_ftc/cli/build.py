"""``quav-ftc build [--out DIR] [--linked] [--fmi-version {2,3}] [--clocks {clock,step}] [--parameter-set F.ssv ...]``:
the three FMUs and the .ssp archive.

Standalone FMUs by default (they run on a machine without Python; a user hands them on); ``--linked``
for the small, fast-to-build FMUs that need this Python (quav_ftc.fmus.build). FMI 2.0 co-simulation
FMUs by default, ``--fmi-version 3`` for FMI 3.0 ones (the controller with a periodic input clock;
``--clocks step``: without it, every doStep a sample, for FMI 3.0 engines without event mode such as ecos).
What is written and how a user's parameter sets are checked: :mod:`quav_ftc.system.archive`.
"""

from __future__ import annotations

from pathlib import Path

from pyfmu_build.builder import BuildError
from pyfmu_build.clocks import CLOCK_MODES
from quav_ftc.errors import UserError
from quav_ftc.fmus.build import FMI_VERSIONS
from quav_ftc.system.archive import build_ssp


def add_parser(subparsers, help_text: str) -> None:
    parser = subparsers.add_parser("build", help=help_text,
                                   description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, default=Path("build"), help="output folder (default: build)")
    kind = parser.add_mutually_exclusive_group()
    kind.add_argument("--standalone", dest="standalone", action="store_true", default=True,
                      help="FMUs that carry their Python runtime and run without Python (the default)")
    kind.add_argument("--linked", dest="standalone", action="store_false",
                      help="FMUs linked to this Python: a few MB, built in seconds, run only where it is installed")
    parser.add_argument("--fmi-version", type=int, choices=FMI_VERSIONS, default=2,
                        help="FMI 2.0 (default) or FMI 3.0 co-simulation FMUs (3: the controller has a periodic input "
                             "clock at its sample time)")
    parser.add_argument("--clocks", choices=CLOCK_MODES, default=None,
                        help="FMI 3.0: the controller's sample clock as an input clock ticked in event mode ('clock', "
                             "the default) or left out, every doStep a sample ('step': for engines without event mode, "
                             "such as ecos)")
    parser.add_argument("--parameter-set", type=Path, nargs="+", action="extend", default=[], metavar="FILE.ssv",
                        help="also pack these parameter sets, each named <set>.<Component>.ssv (Component: "
                             "Scenario, Controller or Plant); quav-ftc simulate --parameter-set <set> applies them")
    parser.set_defaults(run=run)


def run(args) -> int:
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise UserError(f"--out {out}: exists and is not a folder")
    try:
        out.mkdir(parents=True, exist_ok=True)
        path = build_ssp(out, parameter_files=args.parameter_set, standalone=args.standalone,
                         fmi_version=args.fmi_version, clocks=args.clocks)
    except (BuildError, OSError, ValueError) as exc:
        raise UserError(f"building into {out}: {exc}") from None
    added = sorted({p.name.rsplit(".", 2)[0] for p in args.parameter_set})
    kind = "standalone" if args.standalone else "linked"
    clocked = ", the controller's clock as steps" if args.fmi_version == 3 and args.clocks == "step" else ""
    print(f"wrote {out}/fmus/*.fmu ({kind}, FMI {args.fmi_version}.0{clocked}) and {path}"
          + (f" (with your parameter sets: {', '.join(added)})" if added else ""))
    return 0
