"""``quav-ftc analyze``: the channel linearisation report (analysis.json, analysis.md, plots).

Rerun: ``quav-ftc analyze --out results/analysis`` (about 25 s of CPU time; wall time grows with
the machine's load). What is computed: :mod:`quav_ftc.analysis.report`.
"""

from __future__ import annotations

import math
from pathlib import Path

from quav_ftc.analysis.designs import DesignSettings
from quav_ftc.analysis.report import analyse, write_report
from quav_ftc.errors import UserError


def add_parser(subparsers, help_text: str) -> None:
    parser = subparsers.add_parser("analyze", help=help_text, description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("results/analysis"),
                        help="output folder (default: results/analysis)")
    parser.add_argument("--amplitude", type=float, default=DesignSettings().match_amplitude,
                        help="error amplitude of the describing-function design and the matched LADRC")
    parser.add_argument("--eps", type=float, default=DesignSettings().eps,
                        help="finite-difference step of control.linearize for ft_tangent")
    parser.add_argument("--no-drag", action="store_true", help="drop the drag term (plant b/s^2)")
    parser.add_argument("--no-plots", action="store_true", help="write only the JSON and markdown")
    parser.add_argument("--no-time-domain", action="store_true",
                        help="skip the cross-check against the core simulator (part 4)")
    parser.set_defaults(run=run)


def run(args) -> int:
    for name in ("amplitude", "eps"):
        value = getattr(args, name)
        if not (math.isfinite(value) and value > 0.0):
            raise UserError(f"--{name} must be a positive number, got {value}")
    settings = DesignSettings(match_amplitude=args.amplitude, eps=args.eps)
    try:
        # Fail on an unusable folder before the half-minute of analysis, not after.
        args.out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise UserError(f"cannot create the output folder {args.out}: {exc}") from exc
    loops, traces = (None, None) if args.no_plots else ({}, {})
    result = analyse(settings, with_drag=not args.no_drag, loops=loops, traces=traces,
                     time_domain=not args.no_time_domain)
    try:
        written = write_report(result, args.out, loops, traces)
    except OSError as exc:
        raise UserError(f"cannot write to {args.out}: {exc}") from exc
    for path in written:
        print(path)
    return 0
