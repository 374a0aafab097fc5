"""Batches: the campaign's unit of work when its core runs are simulated in lockstep.

:func:`plan_batches` (on the client) cuts the pending runs into batches: the runs of one batch share
what a lockstep batch needs (:func:`quav_ftc.core.batch_simulator.batch_key`: controller, the preset's
structure, coupling, sample grid), runs that can share a prefix (:mod:`quav_ftc.core.forks`) sit next
to each other, and a batch holds at most :attr:`Batching.size` runs, fewer when the machine's memory or
an even spread over the workers asks for it, and at least :attr:`Batching.minimum` (default 1; smaller
remainders run alone). Runs the batched simulator does not take (backend ``fmu``, a scenario it refuses:
:func:`quav_ftc.core.batch_simulator.batch_refusal`)
are units of one, simulated as before, except that ``fmu`` runs which share a prefix
(:func:`quav_ftc.campaign.fmu_forks.fmu_fork_groups`) are, with :attr:`Batching.fork`, units of a fork
group: the prefix co-simulated once, each run continued from its snapshot (:mod:`.fmu_forks`). A group
is cut into units of at most an even share per worker (at least 2 runs) and :attr:`Batching.size`.

:func:`execute_batch` (on a worker) simulates a batch and returns one table record per run, each
made by :func:`quav_ftc.campaign.execute.run_task` from the run's result exactly as for a run
simulated alone; a run's ``wall_time_s`` is its metrics' time plus its share of the batch's
simulation time. A worker's batches take their records' memory from one
:class:`~quav_ftc.core.batch_simulator.RecordPool` (:data:`WORKER_POOL`).
A unit of ``fmu`` runs is simulated by :func:`quav_ftc.campaign.fmu_forks.simulate_group` (the FMUs
compute on Python floats, whatever numpy does); a run's ``wall_time_s`` holds its share of the prefix.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from quav_ftc.campaign.execute import RunTask, execute_run, run_task
from quav_ftc.campaign.fmu_forks import fmu_fork_groups, forkable, simulate_group
from quav_ftc.core.batch_simulator import (
    BatchRun,
    RecordPool,
    batch_key,
    batch_refusal,
    batch_runs_fitting,
    iter_batch,
)
from quav_ftc.core.forks import prefix_signature
from quav_ftc.limits import available_memory

#: Runs per batch at most (docs/campaign.md: the throughput per run flattens out above a few hundred).
DEFAULT_BATCH_SIZE = 256
#: Fewer runs than this are simulated alone (the compiled batch is faster than the scalar simulator from one
#: run on: benchmarks/campaign_batched.py, N = 1).
DEFAULT_BATCH_MINIMUM = 1
#: The records' memory of the batches this process simulates (RecordPool: why it is kept).
WORKER_POOL = RecordPool()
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
        Simulate the prefix that runs of a batch share once (:mod:`quav_ftc.core.forks`), and that ``fmu`` runs
        share (:mod:`.fmu_forks`).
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
    units, groups, fmu = [], {}, []
    for task in tasks:
        if batching.fork and forkable(task):
            fmu.append(task)
            continue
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
    return units + _fork_units(fmu, batching.size, workers)


def _fork_units(tasks: list[RunTask], size: int, workers: int) -> list[list[RunTask]]:
    """The ``fmu`` tasks as units (module docstring): each fork group cut into even parts, the others alone."""
    units = []
    for members, shared in fmu_fork_groups(tasks):
        if shared == 0:
            units += [[tasks[i]] for i in members]
            continue
        # a part repeats the prefix: as few parts as keep every worker busy, each of at least 2 runs
        part = max(2, min(size, math.ceil(len(members) / max(workers, 1))))
        count = math.ceil(len(members) / part)
        units += [[tasks[i] for i in members[j::count]] for j in range(count)]
    return units


def execute_batch(tasks: list[RunTask], fork: bool = True) -> list[dict]:
    """Simulate a unit of :func:`plan_batches` and return its runs' table records (what a worker sends back)."""
    if fork and len(tasks) > 1 and all(forkable(task) for task in tasks):
        return _execute_fork_groups(tasks)
    if not all(batchable(task) for task in tasks):
        return [execute_run(task) for task in tasks]
    records = [None] * len(tasks)
    for i, outcome in iter_batch([_batch_run(task) for task in tasks], fork=fork, pool=WORKER_POOL):
        record, _ = run_task(tasks[i], outcome)
        if not isinstance(outcome, BaseException):
            record["wall_time_s"] += outcome.meta["wall_time_s"]
        records[i] = record
    return records


def _execute_fork_groups(tasks: list[RunTask]) -> list[dict]:
    """The records of a unit of ``fmu`` runs, each fork group (:func:`fmu_fork_groups`) simulated once to its fork."""
    records = [None] * len(tasks)
    for members, shared in fmu_fork_groups(tasks):
        for i, (outcome, wall) in zip(members, simulate_group([tasks[i] for i in members], shared)):
            record, _ = run_task(tasks[i], outcome)
            record["wall_time_s"] += wall
            records[i] = record
    return records
