"""One campaign run, start to finish: simulate a row's scenario and turn the result into a table
record. This is what a Dask worker executes; it needs only ``quav_ftc`` importable.

A run never raises: an exception becomes status ``failed`` with the exception as reason; a
simulation the simulator stopped (non-finite or absurd state), or whose tracking error left the
campaign's envelope (:class:`~.spec.DivergenceBounds`), is ``diverged`` with the reason.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from quav_ftc.campaign.fault_metrics import fault_columns
from quav_ftc.campaign.spec import BACKENDS, DivergenceBounds, RunRow, SuccessCriterion
from quav_ftc.campaign.table import METRICS, metric_column
from quav_ftc.core import metrics
from quav_ftc.core.simulator import simulate
from quav_ftc.core.vocabulary import ATTITUDE_CHANNELS, CHANNELS
from quav_ftc.system.run import run_overrides, run_ssp


class BackendUnavailable(RuntimeError):
    """The requested simulation backend does not exist in this installation."""


@dataclass(frozen=True)
class RunTask:
    """Everything a worker needs for one run, built on the client (no files are read on workers).

    Attributes
    ----------
    row : RunRow
        The run's parameters.
    scenario : quav_ftc.core.scenario.Scenario
        The row's scenario (see :mod:`.rows`).
    preset : object
        The core preset, with the row's B0 mismatch applied.
    criterion : SuccessCriterion
        When the run counts as a success.
    metric_settings : quav_ftc.core.metrics.MetricSettings
        Windows and bands of the metrics.
    divergence : DivergenceBounds
        Tracking-error envelope of a flight that has not diverged.
    ssp : str, optional
        The .ssp archive of the FMU system, for backend ``fmu`` (a path the worker can read).
    """
    row: RunRow
    scenario: object
    preset: object
    criterion: SuccessCriterion
    metric_settings: object
    divergence: DivergenceBounds = DivergenceBounds()
    ssp: str | None = None


def simulate_task(task: RunTask):
    """Run the task's scenario on its backend; returns the :class:`SimulationResult`.

    Raises
    ------
    BackendUnavailable
        For ``backend = "fmu"`` without an archive or without the co-simulation master.
    """
    backend = task.row["backend"]
    require_backend(backend)
    controller = task.row["controller"]
    if backend == "core":
        return simulate(task.scenario, task.preset, controller)
    # the FMUs run every coupling (rotors too), rotor faults (Scenario FMU), sensor faults and noise (the Plant
    # FMU's measurement block) and wind (in the Scenario FMU's F_X .. F_Z): docs/fmus.md
    if task.ssp is None:
        raise BackendUnavailable("backend 'fmu' needs the .ssp archive of the FMU system "
                                 "(quav-ftc build writes build/quav_ftc.ssp)")
    # the FMUs run the same scenario and preset, given to them as parameters
    return run_ssp(task.ssp, overrides=run_overrides(task.scenario, task.preset, controller),
                   stop_time=task.scenario.duration, step_size=task.scenario.sample_time).result


def require_backend(backend: str) -> None:
    """Raise :class:`BackendUnavailable` unless ``backend`` can run here."""
    if backend in BACKENDS:
        return
    raise BackendUnavailable(f"unknown backend {backend!r}")


def run_task(task: RunTask, outcome=None):
    """Simulate one run; returns (its results-table record, the SimulationResult or None when the
    run failed). Never raises.

    ``outcome``: the run's simulation done elsewhere (a batch, :mod:`.batches`): its SimulationResult, or
    the exception its simulation raised; the record is then made from it as from a run simulated here.
    """
    started = time.perf_counter()
    row = task.row
    record = {"run_id": row.run_id, "sample": row.sample, "seed": row.seed, **row.values}
    result = None
    try:
        result = simulate_task(task) if outcome is None else _given(outcome)
        record["status"] = result.status
        record["reason"] = "" if result.status == "ok" else result.message
        escape = ""
        if result.status == "ok":
            escape = envelope_violation(result, task.divergence)
            if escape:
                record["status"], record["reason"] = "diverged", escape
        record.update(fault_columns(result, task.scenario.fault_onset, escape))
        if record["status"] == "ok":
            record.update(table_metrics(result, task.scenario, task.metric_settings))
    except Exception as exc:  # a run's failure is data for the table, not the end of the campaign
        record["status"] = "failed"
        record["reason"] = f"{type(exc).__name__}: {exc}"
    record["success"] = int(is_success(record, task.criterion))
    record["wall_time_s"] = time.perf_counter() - started
    return record, result


def _given(outcome):
    """A simulation outcome handed to :func:`run_task`: the result, or its exception raised again."""
    if isinstance(outcome, BaseException):
        raise outcome
    return outcome


def execute_run(task: RunTask) -> dict:
    """Simulate one run and return its results-table record (what a worker sends back)."""
    return run_task(task)[0]


def envelope_violation(result, bounds: DivergenceBounds) -> str:
    """Why ``result`` left the tracking-error envelope (the first channel to do so), or ''."""
    first = None
    for channel in CHANNELS:
        error = np.abs(result.channel_error(channel))
        attitude = channel in ATTITUDE_CHANNELS
        bound = math.radians(bounds.max_attitude_error_deg) if attitude else bounds.max_position_error_m
        outside = np.flatnonzero(error > bound)
        if outside.size and (first is None or outside[0] < first[0]):
            unit, scale = ("deg", math.degrees(1.0)) if attitude else ("m", 1.0)
            first = (outside[0], f"|e_{channel}| > {bound * scale:g} {unit} (tracking-error envelope) "
                                 f"at t={result.t[outside[0]]:.3f} s")
    return "" if first is None else first[1]


def table_metrics(result, scenario, settings) -> dict:
    """The table's metric columns for a finished run, from :mod:`quav_ftc.core.metrics`.

    A recovery time the metrics leave undefined although the fault happened within the run (the
    error is still outside its band at the end) is recorded as ``inf``: never recovered. An empty
    cell means "not defined" (no fault in the run, no samples in the window, or, for the relative
    recovery time, no samples before an onset at the start).
    """
    per_channel = metrics.run_metrics(result, scenario, settings)
    fault_in_run = scenario.fault_onset <= result.t[-1]
    # The relative band needs samples before the onset; without them it is undefined, not "never".
    defined = {"recovery_time_s": fault_in_run,
               "recovery_time_relative_s": fault_in_run and scenario.fault_onset > result.t[0]}
    columns = {}
    for m in METRICS:
        for c in CHANNELS:
            value = per_channel[c][m]
            if value is None and defined.get(m, False):
                value = math.inf
            columns[metric_column(m, c)] = None if value is None else float(value)
    return columns


def is_success(record: dict, criterion: SuccessCriterion) -> bool:
    """Status ok, and every criterion channel back in its band within the allowed time.

    A run without any fault has nothing to recover from: its recovery time is empty and only its
    status counts. A run that never recovered has recovery time ``inf``.
    """
    if record.get("status") != "ok":
        return False
    for channel in criterion.channels:
        recovery = record.get(metric_column("recovery_time_s", channel))
        if recovery is not None and not recovery <= criterion.max_recovery_time_s:
            return False
    return True
