"""Campaign throughput: runs per minute with 1 and with 2 Dask workers, and their ratio.

Each measurement starts a cluster, warms every worker up (imports, one short run each), then times
from submitting a fixed batch of runs until the last result is back (cluster start-up is not
counted: it is paid once per campaign, not per run). A serial loop in this process (no Dask) is
the reference for Dask's overhead. Each repeat measures every configuration in turn; the medians
over ``--repeats`` are compared. Runs are a campaign file's first ``--runs`` rows (default: the
shipped example, shortened with ``--duration``).

    python3 benchmarks/campaign_throughput.py                      # 1 vs 2 local workers
    python3 benchmarks/campaign_throughput.py --workers 1 2 4      # more worker counts
    python3 benchmarks/campaign_throughput.py --scheduler tcp://host:8786   # an existing cluster

With ``--scheduler`` it measures that cluster as it is (all its workers) once per repeat; start it
with ``dask scheduler`` and ``dask worker tcp://host:8786 --nworkers N --nthreads 1`` on each
machine (quav_ftc installed there). The load average of this machine is printed before and after:
on a shared machine other processes take cores from the workers.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import statistics
import time
from pathlib import Path

from quav_ftc.campaign.execute import execute_run
from quav_ftc.campaign.runner import EXAMPLE_CAMPAIGN, build_tasks, dask_client, execute_tasks
from quav_ftc.campaign.spec import load_campaign


def time_batch(client, tasks) -> float:
    """Wall seconds to run ``tasks`` on ``client`` (results collected, not written)."""
    records = []
    started = time.perf_counter()
    execute_tasks(client, tasks, records.append)
    elapsed = time.perf_counter() - started
    failed = [r for r in records if r["status"] == "failed"]
    if failed:
        raise RuntimeError(f"{len(failed)} runs failed, e.g.: {failed[0]['reason']}")
    return elapsed


def warm_up(client, tasks, workers: int) -> None:
    """One short run per worker so that imports and first-call costs are not timed."""
    execute_tasks(client, [_shortened(tasks[0])] * max(workers, 1), lambda record: None)


def _shortened(task):
    return dataclasses.replace(task, scenario=dataclasses.replace(task.scenario, duration=0.2))


def measure_once(tasks, *, workers: int | None, scheduler: str | None) -> float:
    """Runs per minute of one batch on a fresh cluster (or on the cluster at ``scheduler``)."""
    with dask_client(scheduler, workers or 1) as client:
        warm_up(client, tasks, len(client.scheduler_info()["workers"]))
        return 60.0 * len(tasks) / time_batch(client, tasks)


def measure_serial(tasks) -> float:
    """Runs per minute in this process, one after the other, no Dask: the reference for overhead."""
    execute_run(_shortened(tasks[0]))
    started = time.perf_counter()
    for task in tasks:
        execute_run(task)
    return 60.0 * len(tasks) / (time.perf_counter() - started)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--campaign", type=Path, default=EXAMPLE_CAMPAIGN)
    parser.add_argument("--runs", type=int, default=24, help="runs per batch (default 24)")
    parser.add_argument("--duration", type=float, default=4.0,
                        help="simulated seconds per run (default 4; 0 keeps the campaign's)")
    parser.add_argument("--repeats", type=int, default=5, help="repetitions per worker count (default 5)")
    parser.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    parser.add_argument("--scheduler", default=None, help="measure this existing cluster instead")
    args = parser.parse_args(argv)

    spec = load_campaign(args.campaign)
    if args.duration > 0:
        spec = dataclasses.replace(spec, duration_s=args.duration)
    tasks = build_tasks(spec)[: args.runs]
    simulated = sum(t.scenario.duration for t in tasks)
    print(f"campaign {spec.name}: {len(tasks)} runs per batch, {simulated:.0f} simulated s in all, "
          f"sample time {tasks[0].scenario.sample_time} s; {args.repeats} repeats; "
          f"{os.cpu_count()} CPUs; load average before: {os.getloadavg()[0]:.2f}")
    configurations = ["cluster"] if args.scheduler else ["serial"] + list(args.workers)
    rates = {c: [] for c in configurations}
    # Configurations alternate within each repeat, so a change of load on a shared machine hits
    # all of them alike instead of biasing the ratio.
    for _ in range(args.repeats):
        for config in configurations:
            if config == "serial":
                rates[config].append(measure_serial(tasks))
            else:
                rates[config].append(measure_once(tasks, workers=None if args.scheduler else config,
                                                  scheduler=args.scheduler))
    medians = {c: statistics.median(r) for c, r in rates.items()}
    for config, values in rates.items():
        label = config if isinstance(config, str) else f"{config} worker{'s' if config > 1 else ''}"
        print(f"{label:>10}: median {medians[config]:7.1f} runs/min "
              f"(repeats: {', '.join(f'{r:.1f}' for r in values)})")
    if 1 in medians:
        for config, rate in medians.items():
            if not isinstance(config, str) and config != 1:
                # Best-of compares the repeats least disturbed by other processes on a shared machine.
                best = max(rates[config]) / max(rates[1])
                print(f"speed-up {config} vs 1 worker: {rate / medians[1]:.2f}x of the medians, "
                      f"{best:.2f}x of the best repeats")
    print(f"load average after: {os.getloadavg()[0]:.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
