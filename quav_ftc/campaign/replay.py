"""Replaying one campaign run from its run file (a scenario file + preset + controller + backend +
B0 mismatch), on this machine, without Dask.

A run file is what :func:`quav_ftc.campaign.summary.export_run` writes::

    {"scenario": "example_run12.scenario.json", "preset": "paper", "controller": "cc2",
     "backend": "core", "b0_scale": 1.0, "campaign": "example", "run_id": 12,
     "metrics": {"transient_end_s": 1.0, "position_band_m": 0.05, "attitude_band_deg": 1.0},
     "divergence": {"max_position_error_m": 10.0, "max_attitude_error_deg": 90.0},
     "success": {"max_recovery_time_s": 2.0, "channels": ["X", "Y", "Z", "psi"]}}

The scenario path (and ``ssp``, the FMU system archive of an ``fmu`` run) is relative to the run
file unless absolute. The scenario file alone is an ordinary scenario
(quav_ftc.core.scenario): with ``b0_scale`` 1 it is the whole run.

:func:`read_scenario_run` reads either kind of file; it is the one reader behind
``quav-ftc campaign --replay``, ``quav-ftc reproduce --scenario`` and ``quav-ftc simulate --scenario``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

from quav_ftc.campaign.execute import RunTask, run_task
from quav_ftc.campaign.rows import scale_input_gains
from quav_ftc.campaign.spec import (
    PARAMETER_BY_NAME,
    DivergenceBounds,
    RunRow,
    SuccessCriterion,
    read_run_settings,
)
from quav_ftc.campaign.table import metric_column
from quav_ftc.core.json_files import read_json
from quav_ftc.core.metrics import MetricSettings, run_metrics
from quav_ftc.core.presets import get_preset
from quav_ftc.core.scenario_file import load_scenario
from quav_ftc.core.vocabulary import CHANNELS

RUN_FILE_KEYS = {"scenario", "preset", "controller", "backend", "b0_scale", "ssp", "campaign", "run_id",
                 "metrics", "divergence", "success"}


def load_run_file(path: str | Path) -> tuple[dict, object]:
    """Read a run file and its scenario; returns (the run file's content, the scenario).

    Raises
    ------
    ValueError
        Unreadable file, unknown or missing key, bad value (message names the file and key).
    """
    path = Path(path)
    data = read_json(path, "run file")
    if not isinstance(data, dict):
        raise ValueError(f"{path}: a run file holds a JSON object")
    unknown = sorted(set(data) - RUN_FILE_KEYS)
    if unknown:
        raise ValueError(f"{path}: {unknown[0]}: unknown key (expected {', '.join(sorted(RUN_FILE_KEYS))})")
    for key in ("scenario", "preset", "controller"):
        if not isinstance(data.get(key), str):
            raise ValueError(f"{path}: {key}: missing or not a string")
    data.setdefault("backend", "core")
    data.setdefault("b0_scale", 1.0)
    for key in ("controller", "backend", "b0_scale"):
        reason = PARAMETER_BY_NAME[key].check(data[key])
        if reason:
            raise ValueError(f"{path}: {key}: {reason}")
    return data, load_scenario(path.parent / data["scenario"])


@dataclass(frozen=True)
class ScenarioRun:
    """One run to replay, read from a scenario file or a run file (:func:`read_scenario_run`).

    Attributes
    ----------
    path : Path
        The file read.
    scenario : quav_ftc.core.scenario.Scenario
    preset : Preset or None
        The run file's preset with its ``b0_scale`` applied; None for a plain scenario file.
    controller, backend : str or None
        The run file's (None for a scenario file).
    ssp : str or None
        The archive of an ``fmu`` run file, resolved against the run file's folder.
    settings : quav_ftc.core.metrics.MetricSettings
        The run file's metric windows and bands (the campaign's), else the defaults.
    divergence, criterion :
        The run file's envelope and success criterion, else the defaults.
    run_file : dict or None
        The run file's content.
    """
    path: Path
    scenario: object
    preset: object = None
    controller: str | None = None
    backend: str | None = None
    ssp: str | None = None
    settings: object = None
    divergence: DivergenceBounds = DivergenceBounds()
    criterion: SuccessCriterion = SuccessCriterion()
    run_file: dict | None = None


def is_run_file(data) -> bool:
    """Whether a JSON document is a run file (it names its scenario file) rather than a scenario."""
    return isinstance(data, dict) and isinstance(data.get("scenario"), str)


def read_scenario_run(path: str | Path) -> ScenarioRun:
    """Read a scenario file or a run file (module docstring) into a :class:`ScenarioRun`.

    Raises
    ------
    ValueError
        Unreadable file, bad scenario, or a bad key of a run file (the message names the file
        and the element).
    """
    path = Path(path)
    if not is_run_file(read_json(path, "scenario or run file")):
        return ScenarioRun(path=path, scenario=load_scenario(path), settings=MetricSettings())
    data, scenario = load_run_file(path)

    def fail(where: str, why: str) -> None:
        raise ValueError(f"{path}: {where}: {why}")

    settings, bounds, criterion = read_run_settings(data, fail)
    try:
        preset = scale_input_gains(get_preset(data["preset"]), data["b0_scale"])
    except ValueError as exc:
        raise ValueError(f"{path}: preset: {exc}") from None
    ssp = str(path.parent / data["ssp"]) if isinstance(data.get("ssp"), str) else None
    return ScenarioRun(path=path, scenario=scenario, preset=preset, controller=data["controller"],
                       backend=data["backend"], ssp=ssp, settings=settings, divergence=bounds,
                       criterion=criterion, run_file=data)


def replay_run_file(path: str | Path) -> dict:
    """Simulate the run a run file describes.

    Returns
    -------
    dict
        ``status``, ``reason``, ``success`` (per the run file's criterion), ``wall_time_s``,
        ``recovery_time_s`` per channel as in the results table, and ``metrics``:
        ``{channel: {metric: value}}`` from :func:`quav_ftc.core.metrics.run_metrics` (None when
        the run did not finish).
    """
    run = read_scenario_run(path)
    if run.run_file is None:
        raise ValueError(f"{path}: a run file names its scenario file (key 'scenario'); this is a scenario "
                         "file: run it with quav-ftc reproduce --scenario")
    # The executor reads only controller and backend from the row: the scenario holds the rest.
    values = {p.name: p.default for p in PARAMETER_BY_NAME.values()}
    values.update(controller=run.controller, backend=run.backend, b0_scale=run.run_file["b0_scale"])
    row = RunRow(run_id=int(run.run_file.get("run_id", 0)), sample=0, seed=0, values=values)
    record, result = run_task(RunTask(row=row, scenario=run.scenario, preset=run.preset,
                                      criterion=run.criterion, metric_settings=run.settings,
                                      divergence=run.divergence, ssp=run.ssp))
    recovery = {c: record.get(metric_column("recovery_time_s", c)) for c in CHANNELS}
    return {"run_file": str(path), "status": record["status"], "reason": record["reason"],
            "success": record["success"], "wall_time_s": record["wall_time_s"],
            # As in the results table: "never" = not back in band by the end, null = no fault.
            "recovery_time_s": {c: "never" if v == math.inf else v for c, v in recovery.items()},
            "metrics": run_metrics(result, run.scenario, run.settings) if record["status"] == "ok" else None}
