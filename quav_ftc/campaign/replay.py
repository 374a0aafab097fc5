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
"""

from __future__ import annotations

import math
from pathlib import Path

from ..core.params import CHANNELS
from ..core.scenario import load_scenario
from .execute import RunTask, run_task
from .rows import scale_input_gains
from .spec import PARAMETER_BY_NAME, RunRow, read_json, read_run_settings
from .table import metric_column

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
    from ..core.metrics import run_metrics
    from ..core.presets import get_preset

    data, scenario = load_run_file(path)

    def fail(where: str, why: str) -> None:
        raise ValueError(f"{path}: {where}: {why}")

    settings, bounds, criterion = read_run_settings(data, fail)
    preset = scale_input_gains(get_preset(data["preset"]), data["b0_scale"])
    # The executor reads only controller and backend from the row: the scenario holds the rest.
    values = {p.name: p.default for p in PARAMETER_BY_NAME.values()}
    values.update(controller=data["controller"], backend=data["backend"], b0_scale=data["b0_scale"])
    row = RunRow(run_id=int(data.get("run_id", 0)), sample=0, seed=0, values=values)
    ssp = str(Path(path).parent / data["ssp"]) if isinstance(data.get("ssp"), str) else None
    record, result = run_task(RunTask(row=row, scenario=scenario, preset=preset,
                                      criterion=criterion, metric_settings=settings,
                                      divergence=bounds, ssp=ssp))
    recovery = {c: record.get(metric_column("recovery_time_s", c)) for c in CHANNELS}
    return {"run_file": str(path), "status": record["status"], "reason": record["reason"],
            "success": record["success"], "wall_time_s": record["wall_time_s"],
            # As in the results table: "never" = not back in band by the end, null = no fault.
            "recovery_time_s": {c: "never" if v == math.inf else v for c, v in recovery.items()},
            "metrics": run_metrics(result, scenario, settings) if record["status"] == "ok" else None}
