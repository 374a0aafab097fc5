"""Campaign throughput: runs per minute with 1 and with 2 Dask workers, and their ratio.

Each measurement starts a cluster, warms every worker up (imports, one short run each), then times
from submitting a fixed batch of runs until the last result is back (cluster start-up is not
counted: it is paid once per campaign, not per run). Repeated ``--repeats`` times per worker
count; the medians are compared. Runs are a campaign file's first ``--runs`` rows (default: the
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
    short = [dataclasses.replace(t, scenario=dataclasses.replace(t.scenario, duration=0.2))
             for t in tasks[:1] * max(workers, 1)]
    execute_tasks(client, short, lambda record: None)


def measure(tasks, *, workers: int | None, scheduler: str | None, repeats: int) -> list[float]:
    """Runs per minute of each repeat."""
    rates = []
    for _ in range(repeats):
        with dask_client(scheduler, workers or 1) as client:
            count = len(client.scheduler_info()["workers"])
            warm_up(client, tasks, count)
            rates.append(60.0 * len(tasks) / time_batch(client, tasks))
    return rates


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
    results = {}
    configurations = [None] if args.scheduler else args.workers
    for workers in configurations:
        rates = measure(tasks, workers=workers, scheduler=args.scheduler, repeats=args.repeats)
        label = "cluster" if args.scheduler else f"{workers} worker{'s' if workers > 1 else ''}"
        results[workers] = statistics.median(rates)
        print(f"{label:>10}: median {results[workers]:7.1f} runs/min "
              f"(repeats: {', '.join(f'{r:.1f}' for r in rates)})")
    if not args.scheduler and 1 in results:
        for workers, rate in results.items():
            if workers != 1:
                print(f"speed-up {workers} vs 1 worker: {rate / results[1]:.2f}x")
    print(f"load average after: {os.getloadavg()[0]:.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
