"""``quav-ftc reproduce``: the paper's simulations (section 4), its figures and a metrics table.

What is run and written: :mod:`quav_ftc.paper.reproduce`.
"""

from __future__ import annotations

import os
from pathlib import Path

from quav_ftc.core.vocabulary import CONTROLLERS
from quav_ftc.errors import UserError
from quav_ftc.paper.reproduce import QUICK_DURATION, reproduce, reproduce_scenario, write_regression


def add_parser(subparsers, help_text: str) -> None:
    parser = subparsers.add_parser(
        "reproduce",
        help=help_text,
        description="Run the paper's simulations (section 4: adrc, cc1, cc2 x fault cases none, constant, "
        "time_varying) and write figures 3-24, metrics.json/md and the claim-by-claim check.",
    )
    parser.add_argument("--out", type=Path, default=Path("results"), metavar="DIR",
                        help="output folder (default: results)")
    parser.add_argument("--quick", action="store_true", help=f"cut every run to {QUICK_DURATION:g} s (for tests)")
    parser.add_argument("--preset", default="paper", metavar="NAME",
                        help="controller/plant preset: paper (default), rigid_body or a literal variant (docs/core.md)")
    parser.add_argument(
        "--scenario-dir", type=Path, default=None, metavar="DIR",
        help="read paper_none.json, paper_constant.json, paper_time_varying.json from this folder "
        "instead of the shipped ones",
    )
    parser.add_argument(
        "--scenario", type=Path, default=None, metavar="FILE",
        help="run this one scenario file, or campaign run file (*.run.json: its preset, b0_scale and metric "
        "settings too), instead of the paper's three cases",
    )
    parser.add_argument("--controller", action="append", choices=CONTROLLERS, default=None,
                        help="with --scenario: run only this controller (repeatable; default: all three)")
    parser.add_argument(
        "--discretisation-preset", default=None, metavar="NAME",
        help="preset whose cc2 is run with both eq. (15) discretisations for the side-by-side "
        "(default: --preset; e.g. paper_unit_b0 shows the explicit sampling's period-2 chattering)",
    )
    parser.add_argument("--jobs", type=int, default=min(2, os.cpu_count() or 1), metavar="N",
                        help="parallel processes (default: 2, or 1 on a one-core machine)")
    parser.add_argument("--no-figures", action="store_true", help="skip the figures (metrics only)")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    parser.add_argument("--write-regression", type=Path, default=None, metavar="PATH",
                        help="also write the metrics as a regression file (see tests/test_reproduce.py)")
    parser.set_defaults(run=run)


def run(args) -> int:
    if args.scenario is not None:
        return _run_scenario(args)
    if args.controller is not None:
        raise UserError("--controller needs --scenario (the paper's runs are always all three controllers)")
    summary = reproduce(
        args.out,
        preset=args.preset,
        quick=args.quick,
        scenario_dir=args.scenario_dir,
        discretisation_preset=args.discretisation_preset,
        jobs=args.jobs,
        figures=not args.no_figures,
        progress=not args.no_progress,
    )
    if args.write_regression is not None:
        write_regression(summary, args.write_regression)
    failed = [key for key, info in summary["runs"].items() if info["status"] != "ok"]
    written = "metrics.json, metrics.md, claims.md, discretisation.json, runs.json, scenarios/"
    print(f"wrote {args.out}/: {written}" + (", figures/" if not args.no_figures else ""))
    if failed:
        print(f"{len(failed)} run(s) did not finish: {', '.join(failed)} (see runs.json)")
    return 0


def _run_scenario(args) -> int:
    for option, given in (("--scenario-dir", args.scenario_dir), ("--discretisation-preset", args.discretisation_preset),
                          ("--write-regression", args.write_regression)):
        if given is not None:
            raise UserError(f"{option} does not go with --scenario")
    summary = reproduce_scenario(args.out, args.scenario, preset=args.preset, controllers=args.controller or CONTROLLERS,
                                 quick=args.quick, jobs=args.jobs, figures=not args.no_figures,
                                 progress=not args.no_progress)
    failed = [key for key, info in summary["runs"].items() if info["status"] != "ok"]
    print(f"wrote {args.out}/: metrics.json, metrics.md, runs.json, scenarios/" + (", figures/" if not args.no_figures else ""))
    if failed:
        print(f"{len(failed)} run(s) did not finish: {', '.join(failed)} (see runs.json)")
    return 0
