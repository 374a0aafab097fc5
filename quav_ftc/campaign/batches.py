"""Batches: the campaign's unit of work when its core runs are simulated in lockstep.

:func:`plan_batches` (on the client) cuts the pending runs into batches: the runs of one batch share
what a lockstep batch needs (:func:`quav_ftc.core.batch_simulator.batch_key`: controller, the preset's
structure, coupling, sample grid), runs that can share a prefix (:mod:`quav_ftc.core.forks`) sit next
to each other, and a batch holds at most :attr:`Batching.size` runs, fewer when the machine's memory or
an even spread over the workers asks for it, and at least :attr:`Batching.minimum` (smaller remainders
run alone, where the scalar simulator is faster). Runs the batched simulator does not take
(backend ``fmu``, a refused coupling or scenario: :func:`quav_ftc.core.batch_simulator.batch_refusal`)
are units of one, simulated as before.

:func:`execute_batch` (on a worker) simulates a batch and returns one table record per run, each
made by :func:`quav_ftc.campaign.execute.run_task` from the run's result exactly as for a run
simulated alone; a run's ``wall_time_s`` is its metrics' time plus its share of the batch's
simulation time. In a process whose numpy is not :func:`~quav_ftc.core.exact_math.libm_exact` the
batch is simulated run by run instead, so that the table never depends on where it was computed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from quav_ftc.campaign.execute import RunTask, execute_run, run_task
from quav_ftc.core.batch_simulator import BatchRun, batch_key, batch_refusal, batch_runs_fitting, iter_batch
from quav_ftc.core.exact_math import libm_exact
from quav_ftc.core.forks import prefix_signature
from quav_ftc.limits import available_memory

#: Runs per batch at most (docs/campaign.md: the throughput per run flattens out above a few hundred).
DEFAULT_BATCH_SIZE = 256
#: Fewer runs than this are simulated alone: a batch's per-sample numpy overhead makes a small one slower
#: than the scalar simulator (benchmarks/campaign_batched.py: N = 10 runs at about 0.6x of it).
DEFAULT_BATCH_MINIMUM = 24
#: Share of this machine's available memory the batches of all workers may hold together.
MEMORY_SHARE = 0.5


@dataclass(frozen=True)
class Batching:
    """How a campaign batches its core runs.

    Attributes
    ----------
    size : int
        Runs per batch at most (1: every run alone, the scalar simulator).
    fork : bool
        Simulate the prefix that runs of a batch share once (:mod:`quav_ftc.core.forks`).
    minimum : int
        A batch of fewer runs is not made: its runs are simulated alone.
    """

    size: int = DEFAULT_BATCH_SIZE
    fork: bool = True
    minimum: int = DEFAULT_BATCH_MINIMUM


def batchable(task: RunTask) -> bool:
    """The run goes to the batched simulator: backend ``core`` and nothing the batch refuses."""
    return task.row["backend"] == "core" and not batch_refusal(task.scenario, task.preset)


def _batch_run(task: RunTask) -> BatchRun:
    return BatchRun(task.scenario, task.preset, task.row["controller"])


def plan_batches(tasks: list[RunTask], batching: Batching, workers: int) -> list[list[RunTask]]:
    """The units of work of ``tasks`` (module docstring): lists of tasks, each simulated by :func:`execute_batch`."""
    if batching.size <= 1:
        return [[task] for task in tasks]
    units, groups = [], {}
    for task in tasks:
        if not batchable(task):
            units.append([task])
            continue
        try:
            key = batch_key(_batch_run(task))
        except (ValueError, TypeError):  # the simulator will say why, in the run's own record
            units.append([task])
            continue
        groups.setdefault(key, []).append(task)
    for key, members in groups.items():
        samples = key[-1]
        fit = batch_runs_fitting(samples, MEMORY_SHARE * available_memory() / max(workers, 1))
        # spread over the workers, but not below the smallest batch worth making
        even = max(math.ceil(len(members) / max(workers, 1)), batching.minimum)
        size = max(1, min(batching.size, fit, even))
        # runs that may share a prefix next to each other, each kind in order of its first fault
        members.sort(key=lambda t: (prefix_signature(t.scenario, t.preset, t.row["controller"]),
                                    t.scenario.fault_onset, t.row.run_id))
        for i in range(0, len(members), size):
            batch = members[i:i + size]
            units += [batch] if len(batch) >= batching.minimum else [[task] for task in batch]
    return units


def execute_batch(tasks: list[RunTask], fork: bool = True) -> list[dict]:
    """Simulate a unit of :func:`plan_batches` and return its runs' table records (what a worker sends back)."""
    if len(tasks) == 1 or not (libm_exact() and all(batchable(task) for task in tasks)):
        # One run is faster alone; and with numpy's SIMD transcendental functions here a batch would differ from
        # the scalar runs in the last bits, which the closed loop can amplify (quav_ftc.core.exact_math).
        return [execute_run(task) for task in tasks]
    records = [None] * len(tasks)
    for i, outcome in iter_batch([_batch_run(task) for task in tasks], fork=fork):
        record, _ = run_task(tasks[i], outcome)
        if not isinstance(outcome, BaseException):
            record["wall_time_s"] += outcome.meta["wall_time_s"]
        records[i] = record
    return records
