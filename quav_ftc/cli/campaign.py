"""``quav-ftc campaign``: run a fault campaign, summarise it, replay one of its runs.

::

    quav-ftc campaign FILE [--out DIR] [--workers N | --scheduler ADDRESS] [--resume] [--limit K]
                           [--map PARAM PARAM] [--no-plots] [--no-batch | --no-fork] [--batch-size N]
    quav-ftc campaign FILE --replay K [--out DIR]

The first form runs the campaign's missing runs on Dask (a LocalCluster of N worker processes,
or the cluster at ADDRESS), appending each to DIR/results.csv as it finishes, then writes
DIR/summary.json, DIR/summary.md, each controller's worst case under DIR/worst/ and the plots
(PNG). The second runs run K alone on this machine: it writes DIR/<campaign>_runK.scenario.json
(a scenario file), DIR/<campaign>_runK.run.json (scenario + preset + controller + backend +
b0_scale) and DIR/<campaign>_runK.metrics.json, and prints its status. FILE may also be a run
file (``*.run.json``, e.g. from DIR/worst/): ``--replay`` is then implied.
"""

from __future__ import annotations

import json
from pathlib import Path

from quav_ftc.campaign.batches import DEFAULT_BATCH_SIZE, Batching
from quav_ftc.campaign.execute import BackendUnavailable
from quav_ftc.campaign.plots import write_plots
from quav_ftc.campaign.replay import replay_run_file
from quav_ftc.campaign.runner import fmu_archive, run_campaign
from quav_ftc.campaign.spec import PARAMETER_BY_NAME, load_campaign
from quav_ftc.campaign.summary import export_run, write_summary
from quav_ftc.campaign.table import read_table
from quav_ftc.errors import UserError


def add_parser(subparsers, help_text: str) -> None:
    parser = subparsers.add_parser(
        "campaign", help=help_text,
        description=__doc__.split("\n\n")[0], epilog="See docs/campaign.md for the file format.")
    parser.add_argument("file", type=Path, help="campaign file (JSON), or a run file (*.run.json) to replay")
    parser.add_argument("--out", type=Path, default=None,
                        help="output folder (default: campaign-<name> for a campaign, the current folder for --replay)")
    where = parser.add_mutually_exclusive_group()
    where.add_argument("--workers", type=int, default=2,
                       help="worker processes of the local Dask cluster (default 2)")
    where.add_argument("--scheduler", metavar="ADDRESS", default=None,
                       help="use the existing Dask cluster at this scheduler address (tcp://host:8786)")
    parser.add_argument("--resume", action="store_true",
                        help="continue the table in --out, skipping runs already recorded")
    parser.add_argument("--limit", type=int, default=None, metavar="K",
                        help="run at most K of the missing runs this time (resume later for the rest)")
    parser.add_argument("--map", nargs=2, metavar="PARAM", default=None,
                        help="the two parameters of the success map (default: the first two swept numbers)")
    parser.add_argument("--no-plots", action="store_true", help="skip the PNG plots")
    parser.add_argument("--replay", type=int, default=None, metavar="K",
                        help="run only run K, on this machine, and export it as a scenario file")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    parser.add_argument("--no-batch", action="store_true",
                        help="simulate every run alone on the scalar simulator (default: core runs in lockstep "
                             "batches; the table is the same, bit for bit)")
    parser.add_argument("--no-fork", action="store_true",
                        help="simulate every run from t = 0 (default: the prefix runs share, up to their first "
                             "fault or disturbance difference, is simulated once: core runs in their batch, fmu "
                             "runs from the FMUs' saved states)")
    parser.add_argument("--batch-size", type=int, default=DEFAULT_BATCH_SIZE, metavar="N",
                        help=f"runs per batch at most (default {DEFAULT_BATCH_SIZE}; fewer when memory or an even "
                             "spread over the workers asks for it)")
    parser.set_defaults(run=run)


def run(args) -> int:
    if args.file.name.endswith(".run.json"):
        return _replay_file(args.file, args.out or Path("."))
    try:
        spec = load_campaign(args.file)
    except ValueError as exc:
        raise UserError(str(exc)) from None
    if args.replay is not None:
        return _replay_row(spec, args.replay, args.out or Path("."))
    return _run_campaign(spec, args)


def _run_campaign(spec, args) -> int:
    if args.map is not None:
        for name in args.map:
            if name not in PARAMETER_BY_NAME:
                raise UserError(f"--map: unknown parameter {name!r} (expected one of {', '.join(PARAMETER_BY_NAME)})")
    if args.batch_size < 1:
        raise UserError(f"--batch-size: {args.batch_size} is not a positive number of runs")
    out = args.out or Path(f"campaign-{spec.name}")
    batching = None if args.no_batch else Batching(size=args.batch_size, fork=not args.no_fork)
    try:
        progress = run_campaign(spec, out, scheduler=args.scheduler, workers=args.workers,
                                resume=args.resume, limit=args.limit, progress=not args.quiet,
                                batching=batching)
    except (ValueError, BackendUnavailable) as exc:
        raise UserError(str(exc)) from None
    rows = read_table(progress.table)
    document = write_summary(rows, spec, out, progress.ssp)
    figures = [] if args.no_plots else write_plots(rows, spec, out, success_map=args.map)
    print(f"{progress.done} runs done now, {progress.skipped} were already recorded, "
          f"{progress.remaining} remain; table: {progress.table}")
    for controller, entry in document["controllers"].items():
        counts = entry["status_counts"]
        print(f"  {controller}: {entry['runs']} runs, success {entry['success_rate']:.1%} "
              f"(ok {counts['ok']}, diverged {counts['diverged']}, failed {counts['failed']})")
    print(f"summary: {out / 'summary.md'}; figures: {', '.join(str(f) for f in figures) or 'none'}")
    return 0


def _replay_row(spec, run_id: int, out: Path) -> int:
    try:
        row = spec.row(run_id)
        ssp = fmu_archive(spec, out) if row["backend"] == "fmu" else None
        _, run_file = export_run(spec, row, out, ssp)
    except (ValueError, BackendUnavailable) as exc:
        raise UserError(str(exc)) from None
    return _replay_file(run_file, out)


def _replay_file(run_file: Path, out: Path) -> int:
    try:
        outcome = replay_run_file(run_file)
    except (ValueError, BackendUnavailable) as exc:
        raise UserError(str(exc)) from None
    out.mkdir(parents=True, exist_ok=True)
    metrics_path = out / run_file.name.replace(".run.json", ".metrics.json")
    metrics_path.write_text(json.dumps(outcome, indent=2) + "\n")
    line = f"{run_file}: {outcome['status']}"
    if outcome["reason"]:
        line += f" ({outcome['reason']})"
    if outcome["status"] == "ok":
        line += "; recovery_time_s " + ", ".join(
            f"{c} {'-' if v is None else v if isinstance(v, str) else f'{v:.3g}'}"
            for c, v in outcome["recovery_time_s"].items())
    print(line)
    print(f"metrics: {metrics_path}")
    return 0 if outcome["status"] == "ok" else 1
