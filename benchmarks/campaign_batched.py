"""Campaign throughput of the batched core backend: runs per second, side by side in one run, of the scalar
campaign (each run alone) and of lockstep batches of N = 1, 10, 100, 1000 runs, forked and unforked; with
``--campaign-runs`` also a 2-worker LocalCluster campaign, scalar and batched, on the same runs. The target
itself (10^4 variants of the paper's scenario, 50 s at 1 ms, faults varied after 25 s, in under 10 minutes on
this 2-core machine, at least 15x the scalar campaign) is measured by running it: benchmarks/campaign_target.py.

The runs: variants of the paper scenario (constant fault case) shortened to ``--duration`` seconds with the
faults varied after its middle, as the target's after 25 of 50 s: a Z (and sometimes X) effectiveness level,
a profile (step, ramp, sine, intermittent) and an onset in the second half's first fifth, all per run
(quav_ftc.campaign.rows does the same for a campaign file). Each measurement is the campaign's unit of
work as a worker does it (quav_ftc.campaign.batches.execute_batch: simulation, envelope check, metrics,
table record), in this process, one configuration after the other within each repeat; medians over
``--repeats``. Batches of 50 s runs that do not fit in half the available memory are skipped with a note.

    python3 benchmarks/campaign_batched.py                       # about 6-8 minutes here
    python3 benchmarks/campaign_batched.py --sizes 1 10 100 --repeats 5 --duration 4
    python3 benchmarks/campaign_batched.py --controller mixed --campaign-runs 120

The batches take their records' memory from the worker's pool (quav_ftc.campaign.batches.WORKER_POOL), as a
campaign worker does; the memory a batch needs is checked before it starts and a size that does not fit is
skipped with a note. The kernels are compiled (or loaded from numba's cache) before the timing.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import statistics
import time

import numpy as np

from quav_ftc.campaign.batches import Batching, execute_batch
from quav_ftc.campaign.execute import RunTask, execute_run
from quav_ftc.campaign.runner import dask_client, execute_tasks
from quav_ftc.campaign.spec import PARAMETERS, DivergenceBounds, RunRow, SuccessCriterion
from quav_ftc.core.batch_simulator import batch_runs_fitting
from quav_ftc.core.metrics import MetricSettings
from quav_ftc.core.presets import get_preset
from quav_ftc.core.scenario import FaultProfile, Faults
from quav_ftc.core.scenario_file import paper_scenario
from quav_ftc.limits import available_memory


def variant_tasks(count: int, duration: float, controller: str, seed: int = 16) -> list[RunTask]:
    """``count`` variants of the paper scenario, ``duration`` s long, faults varied after its middle."""
    rng = np.random.default_rng(seed)
    base = paper_scenario("constant")
    scale = duration / base.duration
    base = dataclasses.replace(base, duration=duration, disturbances=dataclasses.replace(
        base.disturbances, start=base.disturbances.start * scale, end=base.disturbances.end * scale))
    preset = get_preset("paper")
    controllers = ("adrc", "cc1", "cc2") if controller == "mixed" else (controller,)
    defaults = {p.name: p.default for p in PARAMETERS}
    tasks = []
    for i in range(count):
        onset = duration / 2 + rng.uniform(0.0, duration / 10)
        kind = ("step", "ramp", "sine", "intermittent")[int(rng.integers(4))]
        level = float(rng.uniform(0.3, 0.9))
        profile = {"step": FaultProfile(type="step", value=level),
                   "ramp": FaultProfile(type="ramp", value=level, duration=0.5),
                   "sine": FaultProfile(type="sine", base=level, amplitude=0.1, frequency=1.0, time="since_onset"),
                   "intermittent": FaultProfile(type="intermittent", value=level, period=0.5, duty=0.5)}[kind]
        profiles = {"Z": profile}
        if rng.uniform() < 0.3:
            profiles["X"] = FaultProfile(type="step", value=float(rng.uniform(0.5, 1.0)))
        scenario = dataclasses.replace(base, name=f"variant{i}", faults=Faults(onset=onset, profiles=profiles))
        values = {**defaults, "controller": controllers[i % len(controllers)], "fault_onset_s": onset,
                  "fault_profile": kind, "rho_Z": level}
        tasks.append(RunTask(row=RunRow(i, i, seed, values), scenario=scenario, preset=preset,
                             criterion=SuccessCriterion(), metric_settings=MetricSettings(transient_end=1.0),
                             divergence=DivergenceBounds()))
    return tasks


def _rate(function) -> float:
    """Runs per second of ``function()`` (which returns the records it made)."""
    started = time.perf_counter()
    records = function()
    elapsed = time.perf_counter() - started
    failed = [r for r in records if r["status"] == "failed"]
    if failed:
        raise RuntimeError(f"{len(failed)} runs failed, e.g.: {failed[0]['reason']}")
    return len(records) / elapsed


def measure(tasks, sizes, scalar_runs, repeats):
    """Medians of runs/s: 'scalar' and ('batched', N, fork) for each N; every repeat measures each in turn."""
    rates: dict = {"scalar": []}
    configurations = [(n, fork) for n in sizes for fork in (False, True)]
    for n, fork in configurations:
        rates[n, fork] = []
    execute_batch(tasks[:2], fork=True)  # first-call costs out of the timing
    for repeat in range(repeats):
        rates["scalar"].append(_rate(lambda: [execute_run(t) for t in tasks[:scalar_runs]]))
        for n, fork in configurations:
            rates[n, fork].append(_rate(lambda: execute_batch(tasks[:n], fork=fork)))
        print(f"  repeat {repeat + 1}/{repeats} done, load average {os.getloadavg()[0]:.1f}", flush=True)
    return rates


def campaign_rates(tasks, workers: int = 2) -> tuple[float, float]:
    """Runs per second of the scalar and of the batched campaign on a LocalCluster of ``workers`` (warmed up)."""
    out = []
    for batching in (None, Batching()):
        with dask_client(None, workers) as client:
            execute_tasks(client, tasks[:workers], lambda record: None, batching=batching)  # warm-up
            started = time.perf_counter()
            execute_tasks(client, tasks, lambda record: None, batching=batching)
            out.append(len(tasks) / (time.perf_counter() - started))
    return out[0], out[1]


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[1, 10, 100, 1000], help="batch sizes N")
    parser.add_argument("--duration", type=float, default=4.0, help="simulated seconds per run (default 4)")
    parser.add_argument("--controller", default="cc2", choices=("adrc", "cc1", "cc2", "mixed"))
    parser.add_argument("--scalar-runs", type=int, default=8, help="runs of the scalar measurement (default 8)")
    parser.add_argument("--repeats", type=int, default=3, help="repeats (default 3)")
    parser.add_argument("--campaign-runs", type=int, default=0,
                        help="also run the scalar and the batched campaign of this many runs on 2 local workers")
    args = parser.parse_args(argv)
    for bound in (1, args.repeats, args.scalar_runs, args.duration):
        if not bound > 0:
            raise SystemExit("every count and the duration must be positive")
    samples = int(round(args.duration / 1e-3)) + 1
    fit = batch_runs_fitting(samples, 0.5 * available_memory())
    sizes = [n for n in args.sizes if 0 < n <= fit]
    for n in sorted(set(args.sizes) - set(sizes)):
        print(f"note: N = {n} skipped: {n} runs of {args.duration:g} s need more than half the available memory "
              f"(at most {fit} fit)")
    tasks = variant_tasks(max(sizes + [args.scalar_runs, args.campaign_runs, 2]), args.duration, args.controller)
    print(f"{args.controller}, {args.duration:g} s runs at 1 ms (faults after {args.duration / 2:g} s); "
          f"{os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.1f}", flush=True)
    rates = measure(tasks, sizes, args.scalar_runs, args.repeats)
    medians = {key: statistics.median(values) for key, values in rates.items()}
    scalar = medians["scalar"]
    print(f"\n{'configuration':>24} | runs/s ({args.duration:g} s runs) | x scalar | repeats")
    print(f"{'scalar (each run alone)':>24} | {scalar:21.2f} | {1.0:8.2f} | "
          + ", ".join(f"{r:.2f}" for r in rates["scalar"]))
    for (n, fork), values in ((k, v) for k, v in rates.items() if k != "scalar"):
        label = f"batch N={n} {'forked' if fork else 'unforked'}"
        print(f"{label:>24} | {medians[n, fork]:21.2f} | {medians[n, fork] / scalar:8.2f} | "
              + ", ".join(f"{r:.2f}" for r in values))
    if args.campaign_runs:
        scalar_campaign, batched_campaign = campaign_rates(tasks[:args.campaign_runs])
        print(f"\n2-worker LocalCluster, {args.campaign_runs} runs: scalar campaign {scalar_campaign:.2f} runs/s, "
              f"batched campaign {batched_campaign:.2f} runs/s ({batched_campaign / scalar_campaign:.2f}x); "
              f"scalar 2 workers / 1 process: {scalar_campaign / scalar:.2f}")
    print(f"load average after: {os.getloadavg()[0]:.1f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
