"""``quav-ftc benchmark``: adrc, cc1 and cc2 over Monte Carlo sets of rotor and sensor faults.

::

    quav-ftc benchmark [FILE ...] [--out DIR] [--workers N | --scheduler ADDRESS] [--resume]
                       [--limit K] [--samples S] [--no-plots] [--quiet]

Runs each benchmark campaign (default: the shipped ones, quav_ftc/data/campaigns/benchmark/) with
the campaign machinery into DIR/<campaign>/ (results.csv appended as runs finish; --resume
continues), then writes DIR/benchmark.csv, DIR/benchmark.md and DIR/recovery_vs_severity.png:
recovery rate, crash rate (Wilson 95 % intervals), final altitude MAE (bootstrap 95 % interval)
and time to recover per campaign, fault type and controller (docs/faults.md).
"""

from __future__ import annotations

from pathlib import Path

from quav_ftc.campaign.benchmark import load_benchmark, read_tables, run_benchmark, summarise, write_summary
from quav_ftc.campaign.benchmark_plots import write_benchmark_plot
from quav_ftc.campaign.execute import BackendUnavailable
from quav_ftc.errors import UserError


def add_parser(subparsers, help_text: str) -> None:
    parser = subparsers.add_parser("benchmark", help=help_text, description=__doc__.split("\n\n")[0],
                                   epilog="See docs/faults.md for the models and the definitions.")
    parser.add_argument("files", type=Path, nargs="*", help="benchmark campaign files (default: the shipped ones)")
    parser.add_argument("--out", type=Path, default=Path("benchmark"), help="output folder (default: benchmark)")
    where = parser.add_mutually_exclusive_group()
    where.add_argument("--workers", type=int, default=2, help="worker processes of the local Dask cluster (default 2)")
    where.add_argument("--scheduler", metavar="ADDRESS", default=None,
                       help="use the existing Dask cluster at this scheduler address (tcp://host:8786)")
    parser.add_argument("--resume", action="store_true", help="continue the tables in --out, skipping recorded runs")
    parser.add_argument("--limit", type=int, default=None, metavar="K",
                        help="run at most K of the missing runs of each campaign this time")
    parser.add_argument("--samples", type=int, default=None, metavar="S",
                        help="Monte Carlo draws per campaign instead of the files' (e.g. a quick look)")
    parser.add_argument("--no-plots", action="store_true", help="skip the PNG plot")
    parser.add_argument("--quiet", action="store_true", help="no progress bars")
    parser.set_defaults(run=run)


def run(args) -> int:
    try:
        specs = load_benchmark(args.files, args.samples)
        done = run_benchmark(specs, args.out, scheduler=args.scheduler, workers=args.workers, resume=args.resume,
                             limit=args.limit, progress=not args.quiet)
        tables = read_tables(specs, args.out)
    except (ValueError, BackendUnavailable) as exc:
        raise UserError(str(exc)) from None
    summary = summarise(tables)
    table, document = write_summary(summary, args.out)
    figure = None if args.no_plots else write_benchmark_plot(tables, args.out)
    for name, progress in done.items():
        print(f"{name}: {progress.done} runs done now, {progress.skipped} already recorded, "
              f"{progress.remaining} remain")
    for s in summary:
        print(f"  {s['campaign']} / {s['fault_type']} / {s['controller']}: {s['runs']} runs, recovered "
              f"{s['recovery_rate']:.0%}, crashed {s['crash_rate']:.0%}")
    print(f"summary: {table}, {document}; figure: {figure or 'none'}")
    return 0
