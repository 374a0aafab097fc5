"""Forked against unforked fmu runs of one prefix group, side by side in one process.

A group of ``--runs`` fmu runs of the paper scenario (cc2, preset paper, the eq. (37) disturbances) whose
faults differ after ``--onset`` (a step and a sine fault on Z at levels spread over [0.5, 0.9]): the
campaign's fork (:func:`quav_ftc.campaign.fmu_forks.simulate_group`: the prefix co-simulated once, each run
resumed from its snapshot in its own co-simulation, its Scenario FMU advanced alone over the prefix) and the
same runs each co-simulated from t = 0, in turns, ``--repeats`` times; each repeat's forked results must equal
the unforked ones bit for bit. Reported: the median wall time of each and the median over the repeats of the
ratio unforked / forked; the ideal ratio if every run cost only its steps; and how much of it the step loops
take (``cosim_wall_time_s``: the rest is each run's instantiation, initialisation and reading back, the same in
both, which bounds the gain).

Rerun: ``python3 benchmarks/fmu_forks.py [--duration 50] [--onset 25] [--runs 8] [--repeats 3] [--ssp ARCHIVE]
[--fmi-version 2]`` (quick: ``--duration 4 --onset 2``; default archive: a freshly built linked one).
"""

from __future__ import annotations

import argparse
import dataclasses
import statistics
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))

from quav_ftc.campaign.fmu_forks import fmu_fork_groups, simulate_group  # noqa: E402
from quav_ftc.campaign.runner import build_tasks  # noqa: E402
from quav_ftc.campaign.spec import parse_campaign  # noqa: E402
from quav_ftc.system.archive import default_ssp  # noqa: E402
from quav_ftc.system.run import run_overrides, run_ssp  # noqa: E402


def group_tasks(ssp: str, duration: float, onset: float, runs: int) -> list:
    """``runs`` fmu tasks of the paper scenario, faults on Z after ``onset`` (module docstring)."""
    levels = np.round(np.linspace(0.5, 0.9, max(1, (runs + 1) // 2)), 6).tolist()
    spec = parse_campaign({
        "version": 1, "name": "fmu_forks", "base_scenario": "none", "preset": "paper", "duration_s": duration,
        "sample_time_s": 0.001, "samples": 1, "seed": 1, "metrics": {"transient_end_s": min(5.0, duration / 2)},
        "parameters": {"backend": "fmu", "controller": "cc2", "fault_onset_s": onset,
                       "fault_profile": {"grid": ["step", "sine"]}, "rho_Z": {"grid": levels}}})
    return build_tasks(spec, ssp=ssp)[:runs]


def unforked(task):
    return run_ssp(task.ssp, overrides=run_overrides(task.scenario, task.preset, task.row["controller"]),
                   stop_time=task.scenario.duration, step_size=task.scenario.sample_time).result


def _same(a, b) -> bool:
    return all(np.array_equal(getattr(a, f.name), getattr(b, f.name)) for f in dataclasses.fields(a)
               if isinstance(getattr(b, f.name), np.ndarray))


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=50.0, help="run length [s] (default 50)")
    parser.add_argument("--onset", type=float, default=25.0, help="fault onset [s] (default 25)")
    parser.add_argument("--runs", type=int, default=8, help="runs in the group (default 8)")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--ssp", type=Path, help="the archive (default: build a linked one)")
    parser.add_argument("--fmi-version", type=int, choices=(2, 3), default=2)
    args = parser.parse_args(argv)
    if not 2 <= args.runs <= 256 or not 1 <= args.repeats <= 100:
        parser.error("--runs must be in [2, 256] and --repeats in [1, 100]")
    if not 0 < args.onset < args.duration:
        parser.error("--onset must lie inside the run")
    ssp = str(args.ssp or default_ssp(args.fmi_version))
    tasks = group_tasks(ssp, args.duration, args.onset, args.runs)
    (members, shared), *others = fmu_fork_groups(tasks)
    if others or len(members) != len(tasks):
        raise SystemExit("the runs do not form one fork group")
    forked_s, unforked_s, ratios, loops = [], [], [], []
    for _ in range(args.repeats):
        started = time.perf_counter()
        forked = [outcome for outcome, _ in simulate_group(tasks, shared)]
        forked_s.append(time.perf_counter() - started)
        started = time.perf_counter()
        alone = [unforked(task) for task in tasks]
        unforked_s.append(time.perf_counter() - started)
        ratios.append(unforked_s[-1] / forked_s[-1])
        loops.append(tuple(sum(r.meta["cosim_wall_time_s"] for r in runs) for runs in (alone, forked)))
        if not all(_same(a, b) and a.meta.get("cosim_resumed_at") == shared for a, b in zip(forked, alone)):
            raise SystemExit("a forked run differs from its unforked run, or was not forked")
    steps = tasks[0].scenario.sample_count - 1
    ideal = len(tasks) * steps / (shared + len(tasks) * (steps - shared))
    print(f"{ssp} (FMI {args.fmi_version}.0): {len(tasks)} runs of {args.duration:g} s at 1 ms, fork at sample "
          f"{shared} (t = {args.onset:g} s), {args.repeats} repeats, forked = unforked bit for bit")
    print(f"unforked {statistics.median(unforked_s):.2f} s, forked {statistics.median(forked_s):.2f} s (medians); "
          f"unforked / forked {statistics.median(ratios):.2f} (repeats {min(ratios):.2f}-{max(ratios):.2f}); "
          f"if a run cost only its steps it would be {ideal:.2f}")
    unforked_loops, fork_loops = (statistics.median(x) for x in zip(*loops))
    print(f"step loops (medians): unforked {unforked_loops:.2f} s of the {statistics.median(unforked_s):.2f} s; "
          f"the forks' continuations {fork_loops:.2f} s of the {statistics.median(forked_s):.2f} s (with the prefix "
          "and the Scenario FMU's replay)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
