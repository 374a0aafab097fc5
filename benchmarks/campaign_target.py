"""The campaign-throughput target, measured by running it: 10^4 variants of the paper's scenario (50 s at 1 ms,
faults varied after 25 s) as one `quav-ftc campaign` on a 2-worker LocalCluster, against the same campaign's
first runs simulated one by one on the scalar simulator (`--no-batch`), in one invocation.

The campaign file is quav_ftc/data/campaigns/throughput.json (cc2, every channel's effectiveness, four profile
kinds, onsets 25-27 s). Both campaigns go through `run_campaign` exactly as the command does (tasks built on
the client, units of work on the workers, the results table written as runs finish); the wall time of each
is measured from the call to its return, cluster start-up included. The scalar campaign runs
``--scalar-runs`` runs (the full 10^4 would take hours) and its time is scaled to 10^4 linearly; the batched
one runs ``--runs`` (default all). The ratio is of the runs per second.

    python3 benchmarks/campaign_target.py                        # about 10-20 minutes here
    python3 benchmarks/campaign_target.py --runs 2000 --scalar-runs 40

The kernels are compiled (or loaded from numba's cache) by a warm-up batch before the timing.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

from quav_ftc.campaign.batches import Batching, execute_batch
from quav_ftc.campaign.runner import build_tasks, run_campaign
from quav_ftc.campaign.spec import load_campaign

CAMPAIGN = Path(__file__).resolve().parents[1] / "quav_ftc" / "data" / "campaigns" / "throughput.json"
TARGET_SECONDS = 600.0


def _timed_campaign(spec, folder: Path, limit: int | None, batching) -> tuple[float, int]:
    started = time.perf_counter()
    outcome = run_campaign(spec, folder, workers=2, limit=limit, progress=True, batching=batching)
    return time.perf_counter() - started, outcome.done


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=None, help="runs of the batched campaign (default: all 10^4)")
    parser.add_argument("--scalar-runs", type=int, default=60, help="runs of the scalar campaign (default 60)")
    parser.add_argument("--out", default=None, help="folder for the two campaigns' outputs (default: a temporary one)")
    args = parser.parse_args(argv)
    for bound in (args.scalar_runs, args.runs or 1):
        if not bound > 0:
            raise SystemExit("the run counts must be positive")
    spec = load_campaign(CAMPAIGN)
    total = spec.samples
    execute_batch(build_tasks(spec)[:2])  # compile (or load) the kernels in this process and its cache
    print(f"{spec.name}: {total} runs of {spec.duration_s:g} s; {os.cpu_count()} CPUs, load average "
          f"{os.getloadavg()[0]:.1f}", flush=True)
    with tempfile.TemporaryDirectory(prefix="quav-throughput-") as tmp:
        out = Path(args.out) if args.out else Path(tmp)
        batched_s, batched_runs = _timed_campaign(spec, out / "batched", args.runs, Batching())
        print(f"batched campaign: {batched_runs} runs in {batched_s / 60:.2f} min "
              f"({batched_runs / batched_s:.2f} runs/s); load average {os.getloadavg()[0]:.1f}", flush=True)
        scalar_s, scalar_runs = _timed_campaign(spec, out / "scalar", args.scalar_runs, None)
        print(f"scalar campaign (--no-batch): {scalar_runs} runs in {scalar_s / 60:.2f} min "
              f"({scalar_runs / scalar_s:.3f} runs/s); load average {os.getloadavg()[0]:.1f}", flush=True)
    batched_rate, scalar_rate = batched_runs / batched_s, scalar_runs / scalar_s
    print(f"\n{total} runs: batched {total / batched_rate / 60:.1f} min"
          f"{'' if batched_runs == total else ' (scaled from ' + str(batched_runs) + ' runs)'}, scalar "
          f"{total / scalar_rate / 60:.1f} min (scaled from {scalar_runs} runs); ratio "
          f"{batched_rate / scalar_rate:.1f}x (target: < {TARGET_SECONDS / 60:g} min, >= 15x)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
