"""``quav-ftc simulate SSP``: run the quadrotor .ssp with the FMPy master and write results, metrics, figures.

What is run and written: :mod:`quav_ftc.paper.simulate`.
"""

from __future__ import annotations

import math
from pathlib import Path

from quav_ftc.cosim.master import ALGORITHMS
from quav_ftc.errors import UserError
from quav_ftc.paper.simulate import simulate_ssp_file, write_outputs


def add_parser(subparsers, help_text: str) -> None:
    parser = subparsers.add_parser("simulate", help=help_text,
                                   description=__doc__.split("\n\n")[0])
    parser.add_argument("ssp", type=Path, help="the .ssp archive (quav-ftc build writes build/quav_ftc.ssp)")
    parser.add_argument("--parameter-set", action="append", default=[], metavar="NAME",
                        help="apply resources/NAME.<Component>.ssv after the SSD's bindings (repeatable, in order), "
                             "e.g. rigid_body, adrc, time_varying")
    parser.add_argument("--scenario", type=Path, default=None, metavar="FILE",
                        help="a scenario file or a campaign run file (*.run.json): the scenario goes whole into "
                             "Scenario.scenario_json (a run file also sets the preset and the controller)")
    parser.add_argument("--stop-time", type=float, default=None,
                        help="stop time [s] (default: the scenario's duration with --scenario, else the SSD's)")
    parser.add_argument("--step", type=float, default=None,
                        help="communication step [s] (default: the scenario's sample time with --scenario, "
                             "else the SSD's)")
    parser.add_argument("--algorithm", choices=ALGORITHMS, default="gauss-seidel", help="master algorithm")
    parser.add_argument("--out", type=Path, default=Path("results/simulate"), help="output folder")
    parser.add_argument("--no-figures", action="store_true", help="skip the figures")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    parser.set_defaults(run=run)


def run(args) -> int:
    for name in ("stop_time", "step"):
        value = getattr(args, name)
        if value is not None and not (math.isfinite(value) and value > 0):
            raise UserError(f"--{name.replace('_', '-')} must be a positive number, got {value!r}")
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise UserError(f"--out {out}: exists and is not a folder")
    try:
        outcome = simulate_ssp_file(args.ssp, args.parameter_set, scenario_file=args.scenario,
                                    stop_time=args.stop_time, step_size=args.step, algorithm=args.algorithm,
                                    progress=not args.no_progress)
    except ValueError as exc:
        raise UserError(str(exc)) from None
    write_outputs(out, outcome, figures=not args.no_figures)
    run_ = outcome.run
    print(f"{run_.status}: {run_.meta['steps']} steps of {run_.meta['step_size']:g} s "
          f"({run_.meta['algorithm']}, order {' -> '.join(run_.meta['order'])}) in {run_.meta['wall_time_s']:.2f} s"
          + (f": {run_.message}" if run_.message else ""))
    print(f"wrote {out}/results.csv, metrics.json, metrics.md, run.json" + ("" if args.no_figures else ", figures/"))
    return 0 if run_.status == "ok" else 1
