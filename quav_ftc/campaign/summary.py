"""Per-controller summary of a results table, and the worst case of each controller exported as a
scenario file that replays it.

Per controller: runs, counts per status, success rate (the campaign's criterion), and for each
criterion channel the recovery-time percentiles over the finished runs that had a fault
(a run that never recovered counts as ``inf``, so a percentile can be ``inf``: more than that
share of runs did not recover), plus the share of such runs that did not recover.

The worst case of a controller is its run with the highest :func:`severity`: a diverged run is
worse than any finished one; among finished runs, one that never recovered is worse than one that
did, and otherwise the longer worst-channel recovery time, then the larger post-fault error,
is worse. Failed runs (an exception, not a flight) are counted and listed, not ranked.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from quav_ftc.campaign.rows import base_scenario, row_scenario
from quav_ftc.campaign.spec import PARAMETER_BY_NAME, CampaignSpec, RunRow, run_settings_dict
from quav_ftc.campaign.table import STATUSES, metric_column
from quav_ftc.core.scenario_file import save_scenario
from quav_ftc.core.vocabulary import CHANNELS

PERCENTILES = (50, 90, 95, 100)
SUMMARY_JSON = "summary.json"
SUMMARY_MD = "summary.md"
WORST_DIR = "worst"


def severity(row: dict, channels: tuple[str, ...]) -> tuple:
    """Sort key: larger is worse (see the module docstring)."""
    if row["status"] == "diverged":
        return (2, 0.0, 0.0)
    recoveries = [row[metric_column("recovery_time_s", c)] for c in channels]
    recoveries = [r for r in recoveries if not math.isnan(r)]
    worst_recovery = max(recoveries, default=0.0)
    errors = [row[metric_column("max_abs_error", c)] for c in channels]
    worst_error = max((e for e in errors if not math.isnan(e)), default=0.0)
    return (1 if math.isinf(worst_recovery) else 0, worst_recovery, worst_error)


def _percentiles(values: list[float]) -> dict:
    if not values:
        return {f"p{q}": None for q in PERCENTILES}
    # inverted_cdf returns actual samples, so an inf ("never recovered") is never interpolated.
    data = np.asarray(values, dtype=float)
    return {f"p{q}": float(np.percentile(data, q, method="inverted_cdf")) for q in PERCENTILES}


def summarise(rows: list[dict], spec: CampaignSpec) -> dict:
    """``{controller: {...}}`` for every controller in ``rows`` (see the module docstring)."""
    channels = spec.success.channels
    summary = {}
    for controller in sorted({row["controller"] for row in rows}):
        mine = [row for row in rows if row["controller"] == controller]
        counts = {status: sum(row["status"] == status for row in mine) for status in STATUSES}
        recovery = {}
        for channel in channels:
            values = [row[metric_column("recovery_time_s", channel)] for row in mine
                      if row["status"] == "ok"]
            values = [v for v in values if not math.isnan(v)]
            recovery[channel] = {
                "runs_with_fault": len(values),
                "never_recovered_share": (sum(math.isinf(v) for v in values) / len(values)
                                          if values else None),
                **_percentiles(values),
            }
        ranked = [row for row in mine if row["status"] != "failed"]
        worst = max(ranked, key=lambda row: severity(row, channels)) if ranked else None
        summary[controller] = {
            "runs": len(mine),
            "status_counts": counts,
            "success_rate": sum(row["success"] for row in mine) / len(mine),
            "recovery_time_s": recovery,
            "worst_case": None if worst is None else _describe(worst),
            "failed_runs": [{"run_id": row["run_id"], "reason": row["reason"]}
                            for row in mine if row["status"] == "failed"],
        }
    return summary


def _describe(row: dict) -> dict:
    changed = {name: row[name] for name, p in PARAMETER_BY_NAME.items() if row[name] != p.default}
    return {"run_id": row["run_id"], "status": row["status"], "reason": row["reason"],
            "parameters_changed_from_default": changed,
            "recovery_time_s": {c: row[metric_column("recovery_time_s", c)]
                                for c in CHANNELS}}


def export_run(spec: CampaignSpec, row: RunRow, folder: Path, ssp: str | None = None
               ) -> tuple[Path, Path]:
    """Write run ``row`` as ``<campaign>_run<K>.scenario.json`` (a scenario file) and
    ``<campaign>_run<K>.run.json`` (that scenario + preset + controller + backend + b0_scale),
    which :func:`quav_ftc.campaign.replay.replay_run_file` and ``quav-ftc campaign --replay`` run.
    An ``fmu`` run's file also names its archive ``ssp``.
    """
    folder.mkdir(parents=True, exist_ok=True)
    stem = f"{spec.name}_run{row.run_id}"
    scenario_path = save_scenario(row_scenario(base_scenario(spec), row, spec.name),
                                  folder / f"{stem}.scenario.json")
    run_path = folder / f"{stem}.run.json"
    run_path.write_text(json.dumps({
        "scenario": scenario_path.name,
        "preset": spec.preset,
        "controller": row["controller"],
        "backend": row["backend"],
        "b0_scale": row["b0_scale"],
        "campaign": spec.name,
        "run_id": row.run_id,
        **run_settings_dict(spec.metric_settings, spec.divergence, spec.success),
        **({"ssp": ssp} if row["backend"] == "fmu" and ssp else {}),
    }, indent=2) + "\n")
    return scenario_path, run_path


def write_summary(rows: list[dict], spec: CampaignSpec, out_dir: Path, ssp: str | None = None) -> dict:
    """Write summary.json, summary.md and each controller's worst case (under worst/); ``ssp``
    is the FMU archive the campaign's ``fmu`` runs used."""
    out_dir = Path(out_dir)
    summary = summarise(rows, spec)
    spec_rows = None
    for controller, entry in summary.items():
        if entry["worst_case"] is not None:
            spec_rows = spec_rows or spec.rows()
            scenario_path, run_path = export_run(spec, spec_rows[entry["worst_case"]["run_id"]],
                                                 out_dir / WORST_DIR, ssp)
            entry["worst_case"]["scenario_file"] = str(scenario_path.relative_to(out_dir))
            entry["worst_case"]["run_file"] = str(run_path.relative_to(out_dir))
    document = {"campaign": spec.name, "runs_in_table": len(rows), "runs_in_campaign": spec.run_count,
                "success_criterion": {"max_recovery_time_s": spec.success.max_recovery_time_s,
                                      "channels": list(spec.success.channels)},
                "controllers": summary}
    (out_dir / SUMMARY_JSON).write_text(json.dumps(_json_safe(document), indent=2) + "\n")
    (out_dir / SUMMARY_MD).write_text(summary_markdown(document))
    return document


def _json_safe(value):
    """Strict JSON: ``inf`` (never recovered) as the string "never", NaN (undefined) as null."""
    if isinstance(value, float) and not math.isfinite(value):
        return "never" if math.isinf(value) else None
    if isinstance(value, dict):
        return {k: _json_safe(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_json_safe(v) for v in value]
    return value


def _cell(value) -> str:
    if value is None:
        return "-"
    if isinstance(value, float):
        return "never" if math.isinf(value) else f"{value:.3g}"
    return str(value)


def summary_markdown(document: dict) -> str:
    """The summary as Markdown tables (one row per controller)."""
    criterion = document["success_criterion"]
    lines = [f"# Campaign {document['campaign']}", "",
             f"{document['runs_in_table']} of {document['runs_in_campaign']} runs recorded. "
             f"Success: status ok and {', '.join(criterion['channels'])} back in band within "
             f"{criterion['max_recovery_time_s']:g} s of the fault onset.", "",
             "| controller | runs | ok | diverged | failed | success rate | worst run | worst status |",
             "|---|---|---|---|---|---|---|---|"]
    for controller, entry in document["controllers"].items():
        c, worst = entry["status_counts"], entry["worst_case"] or {}
        lines.append(f"| {controller} | {entry['runs']} | {c['ok']} | {c['diverged']} | {c['failed']} "
                     f"| {entry['success_rate']:.1%} | {worst.get('run_id', '-')} "
                     f"| {worst.get('status', '-')} |")
    lines += ["", "Recovery time [s] over finished runs with a fault (never = not back in band by the end):", "",
              "| controller | channel | runs | never recovered | p50 | p90 | p95 | max |",
              "|---|---|---|---|---|---|---|---|"]
    for controller, entry in document["controllers"].items():
        for channel, r in entry["recovery_time_s"].items():
            share = r["never_recovered_share"]
            lines.append(f"| {controller} | {channel} | {r['runs_with_fault']} | "
                         f"{'-' if share is None else f'{share:.0%}'} | {_cell(r['p50'])} | "
                         f"{_cell(r['p90'])} | {_cell(r['p95'])} | {_cell(r['p100'])} |")
    return "\n".join(lines) + "\n"
