"""Forks of the campaign's ``fmu`` runs: the shared prefix co-simulated once, each run continued from its snapshot.

Which runs share a prefix, and up to which sample K, is :mod:`quav_ftc.core.forks`' rule, as for the core
backend (:func:`fmu_fork_groups`). A group's first run is co-simulated up to ``t_K`` and paused there
(``CoSimulation.run(pause_at=K)``), its snapshot taken (:mod:`quav_ftc.cosim.snapshot`: each FMU's serialized
state and the master's buffer, step index and rows); each run of the group then runs in its own
co-simulation, built with its own parameters (:func:`quav_ftc.system.run.run_overrides`), resumed from the
snapshot (:func:`quav_ftc.system.run.run_ssp` with ``resume``). Its Plant and Controller get the same
parameters in every run of a group (the preset, controller, initial state and sensors are equal), so their
states are restored; the Scenario FMU's ``scenario_json`` differs (the faults), a parameter fixed at
initialisation, so the fork's own Scenario FMU is advanced alone from t = 0 to ``t_K`` (its outputs depend on
no input: the SSD connects nothing into it, which the restore checks, refusing otherwise). Its outputs before
``t_K`` are the prefix's because the scenarios agree there (the fork rule), so the forked run is the unforked
one bit for bit (tests/campaign/test_fmu_forks.py).

A prefix that does not reach ``t_K`` (a failed step), an archive whose start time is not 0 (the fork rule
works on the scenario's grid ``t_k = k h``), and a fork that cannot be set up fall back to the run
co-simulated from t = 0: what the table records is always the unforked run.
"""

from __future__ import annotations

import time

from quav_ftc.campaign.execute import RunTask
from quav_ftc.core.forks import fork_groups
from quav_ftc.cosim.master import CoSimulation
from quav_ftc.cosim.snapshot import take_snapshot
from quav_ftc.system.run import run_overrides, run_ssp


def forkable(task: RunTask) -> bool:
    """The run is an ``fmu`` run with an archive (what :func:`simulate_group` takes)."""
    return task.row["backend"] == "fmu" and task.ssp is not None


def fmu_fork_groups(tasks: list[RunTask]) -> list[tuple[list[int], int]]:
    """Groups of ``tasks`` (:func:`forkable`) that share a prefix: ``[(task indices, K), ...]``.

    Tasks share a prefix only on one archive and one sample grid, and as :func:`quav_ftc.core.forks.fork_groups`
    decides (same controller, preset and initial state, scenarios equal before sample K). Every task is in
    exactly one group; a group of one has ``K = 0``, any other ``0 < K < N`` (N steps), unless N = 1.
    """
    buckets: dict = {}
    for i, task in enumerate(tasks):
        buckets.setdefault((task.ssp, task.scenario.duration, task.scenario.sample_time), []).append(i)
    out = []
    for members in buckets.values():
        t = tasks[members[0]].scenario.times()
        runs = [_fork_run(tasks[i]) for i in members]
        groups, _ = fork_groups(runs, t)
        for group in groups:
            # fork_groups' K is the smallest over its groups: each group's own from a call on it alone; runs that
            # share every sample (they differ in their labels only) fork before the last step
            shared = min(fork_groups([runs[j] for j in group], t)[1], t.size - 2) if len(group) > 1 else 0
            out.append(([members[j] for j in group], max(shared, 0)))
    return out


def _fork_run(task: RunTask) -> tuple:
    return (task.scenario, task.preset, task.row["controller"], task.scenario.initial_state)


def _overrides(task: RunTask) -> dict:
    return run_overrides(task.scenario, task.preset, task.row["controller"])


def _unforked(task: RunTask) -> tuple:
    """``(outcome, wall s)`` of the run co-simulated from t = 0 (its exception as the outcome)."""
    started = time.perf_counter()
    try:
        outcome = run_ssp(task.ssp, overrides=_overrides(task), stop_time=task.scenario.duration,
                          step_size=task.scenario.sample_time).result
    except Exception as exc:  # the run's failure, recorded by run_task as it is for a run alone
        outcome = exc
    return outcome, time.perf_counter() - started


def simulate_group(tasks: list[RunTask], shared: int):
    """Simulate a group of :func:`fmu_fork_groups` that shares its first ``shared`` samples.

    Yields
    ------
    (outcome, wall_time_s)
        Per task, in order, one at a time (a caller that reduces each to a table record holds one result at a
        time): its :class:`~quav_ftc.core.result.SimulationResult` (the ``meta`` of a forked run has
        ``cosim_resumed_at`` = K) or the exception its simulation raised, and the wall time it took (its own
        co-simulation plus an equal share of the prefix's).
    """
    first = tasks[0]
    steps = first.scenario.sample_count - 1
    if len(tasks) < 2 or not 0 < shared < steps:
        yield from map(_unforked, tasks)
        return
    started = time.perf_counter()
    snapshot = None
    try:
        with CoSimulation(first.ssp, overrides=_overrides(first)) as prefix:
            if prefix.system.start_time == 0.0:  # the fork rule's grid is the scenario's, t_k = k h
                run = prefix.run(stop_time=first.scenario.duration, step_size=first.scenario.sample_time,
                                 pause_at=shared)
                if run.status == "ok":
                    snapshot = take_snapshot(prefix, run)
    except Exception:  # a prefix that cannot run: each run raises it again, in its own record
        snapshot = None
    if snapshot is None:
        yield from map(_unforked, tasks)
        return
    share = (time.perf_counter() - started) / len(tasks)
    for task in tasks:
        started = time.perf_counter()
        try:
            outcome = run_ssp(task.ssp, overrides=_overrides(task), stop_time=task.scenario.duration,
                              step_size=task.scenario.sample_time, resume=snapshot).result
        except Exception:  # a fork that cannot be set up: the run from t = 0 says what the run itself does
            outcome = _unforked(task)[0]
        yield outcome, time.perf_counter() - started + share
