"""The fault benchmark: adrc, cc1 and cc2 over Monte Carlo sets of rotor and sensor faults, with wind
and measurement noise, summarised per controller and fault type with 95 % confidence intervals.

A benchmark is a set of ordinary campaign files (shipped: ``quav_ftc/data/campaigns/benchmark/``),
each run by the campaign machinery (:func:`~.runner.run_campaign`: Dask, the results table appended
as runs finish, ``--resume``) into ``<out>/<campaign>/``; this module then reads the tables and
writes, into ``<out>``:

- ``benchmark.csv``: one row per campaign x fault type x controller (:data:`SUMMARY_COLUMNS`);
- ``benchmark.md``: the same as a table, with the definitions;
- ``recovery_vs_severity.png`` (:mod:`.benchmark_plots`).

Per group (definitions of the per-run numbers: :mod:`.fault_metrics`):

- recovery rate = recovered runs / runs, crash rate = crashed runs / runs, each with its Wilson
  score interval (95 %, :func:`wilson_interval`); a failed run (an exception, not a flight) is
  counted apart and left out of both;
- MAE = mean of the final altitude MAE over the runs that did not crash, with a percentile
  bootstrap interval (95 %, 2000 resamples, :func:`bootstrap_mean_interval`, seeded: the same table
  gives the same interval);
- time to recover: the median over the recovered runs.

The fault type of a row is its ``rotor_fault`` (``rotor effectiveness`` ...) or else its
``sensor_fault`` with the state (``sensor bias theta``), else ``none``; its severity is
``rotor_severity`` for rotor faults, ``sensor_fault_duration_s`` for a frozen sensor and
``sensor_value`` for the other sensor faults.
"""

from __future__ import annotations

import csv
import dataclasses
import math
from pathlib import Path

import numpy as np

from quav_ftc.campaign.fault_metrics import FINAL_WINDOW_S, RECOVERY_BAND_M
from quav_ftc.campaign.runner import run_campaign
from quav_ftc.campaign.spec import CampaignSpec, load_campaign
from quav_ftc.campaign.table import read_table

#: The shipped benchmark's campaign files.
BENCHMARK_DIR = Path(__file__).resolve().parent.parent / "data" / "campaigns" / "benchmark"
#: z of a two-sided 95 % interval.
Z95 = 1.959963984540054
BOOTSTRAP_RESAMPLES = 2000
SUMMARY_CSV = "benchmark.csv"
SUMMARY_MD = "benchmark.md"
SUMMARY_COLUMNS = ("campaign", "fault_type", "controller", "runs", "failed", "recovered", "recovery_rate",
                   "recovery_low", "recovery_high", "crashed", "crash_rate", "crash_low", "crash_high",
                   "mae_m", "mae_low", "mae_high", "time_to_recover_median_s")


def shipped_campaigns() -> list[Path]:
    """The shipped benchmark's campaign files, in name order."""
    return sorted(BENCHMARK_DIR.glob("*.json"))


def wilson_interval(successes: int, n: int, z: float = Z95) -> tuple:
    """The Wilson score interval of a proportion (``(nan, nan)`` for n = 0)."""
    if n == 0:
        return math.nan, math.nan
    p = successes / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z / (1 + z * z / n) * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    # At 0 or n successes one bound is exactly 0 or 1; the formula leaves a rounding error there.
    return (0.0 if successes == 0 else centre - half), (1.0 if successes == n else centre + half)


def bootstrap_mean_interval(values, resamples: int = BOOTSTRAP_RESAMPLES, seed: int = 0) -> tuple:
    """``(mean, low, high)``: the mean and its 95 % percentile-bootstrap interval (nan without values)."""
    data = np.asarray(values, dtype=float)
    if data.size == 0:
        return math.nan, math.nan, math.nan
    rng = np.random.default_rng(seed)
    means = data[rng.integers(0, data.size, size=(resamples, data.size))].mean(axis=1)
    low, high = np.percentile(means, [2.5, 97.5])
    return float(data.mean()), float(low), float(high)


def fault_type(row: dict) -> str:
    """The row's fault type (module docstring)."""
    if row["rotor_fault"] != "none":
        return f"rotor {row['rotor_fault']}"
    if row["sensor_fault"] != "none":
        return f"sensor {row['sensor_fault']} {row['sensor_state']}"
    return "none"


def severity(row: dict) -> float:
    """The row's severity (module docstring)."""
    if row["rotor_fault"] != "none":
        return row["rotor_severity"]
    return row["sensor_fault_duration_s"] if row["sensor_fault"] == "frozen" else row["sensor_value"]


def recovered(row: dict) -> bool:
    """Finished without a crash, final altitude MAE within the band."""
    return row["crashed"] == 0 and row["altitude_mae_final_m"] <= RECOVERY_BAND_M


def _flights(rows: list[dict]) -> list[dict]:
    return [row for row in rows if row["status"] != "failed" and not math.isnan(row["crashed"])]


def summarise(tables: dict) -> list[dict]:
    """One summary row per campaign x fault type x controller, from ``{campaign: table rows}``."""
    out = []
    for campaign, rows in tables.items():
        for kind in sorted({fault_type(row) for row in rows}):
            for controller in sorted({row["controller"] for row in rows}):
                mine = [row for row in rows if fault_type(row) == kind and row["controller"] == controller]
                flights = _flights(mine)
                n = len(flights)
                good = [row for row in flights if recovered(row)]
                crashed = sum(int(row["crashed"]) for row in flights)
                mae = bootstrap_mean_interval([row["altitude_mae_final_m"] for row in flights if row["crashed"] == 0])
                times = [row["time_to_recover_s"] for row in good if not math.isnan(row["time_to_recover_s"])]
                out.append({
                    "campaign": campaign, "fault_type": kind, "controller": controller, "runs": n,
                    "failed": len(mine) - n, "recovered": len(good),
                    "recovery_rate": len(good) / n if n else math.nan,
                    **dict(zip(("recovery_low", "recovery_high"), wilson_interval(len(good), n))),
                    "crashed": crashed, "crash_rate": crashed / n if n else math.nan,
                    **dict(zip(("crash_low", "crash_high"), wilson_interval(crashed, n))),
                    **dict(zip(("mae_m", "mae_low", "mae_high"), mae)),
                    "time_to_recover_median_s": float(np.median(times)) if times else math.nan,
                })
    return out


def _cell(value) -> str:
    if isinstance(value, float):
        return "-" if math.isnan(value) else f"{value:.4g}"
    return str(value)


def fault_kind(fault_type_name: str) -> str:
    """A fault type without its state (``sensor bias theta`` -> ``sensor bias``): the short table's rows."""
    return " ".join(fault_type_name.split()[:2])


def pivot_markdown(summary: list[dict]) -> str:
    """Recovery and crash rate per fault kind (rows; the states of a sensor fault pooled) and controller."""
    controllers = sorted({s["controller"] for s in summary})
    pooled: dict = {}
    for s in summary:
        key = (s["campaign"], fault_kind(s["fault_type"]), s["controller"])
        runs, good, crashed = pooled.get(key, (0, 0, 0))
        pooled[key] = (runs + s["runs"], good + s["recovered"], crashed + s["crashed"])
    header = " | ".join(f"{c}: recovered / crashed" for c in controllers)
    lines = [f"| fault (runs per controller) | {header} |", "|---" * (len(controllers) + 1) + "|"]
    for campaign, kind in dict.fromkeys(key[:2] for key in pooled):
        cells = []
        for c in controllers:
            runs, good, crashed = pooled.get((campaign, kind, c), (0, 0, 0))
            cells.append(f"{good / runs:.0%} / {crashed / runs:.0%}" if runs else "-")
        runs = sorted({pooled[(campaign, kind, c)][0] for c in controllers if (campaign, kind, c) in pooled})
        lines.append(f"| {kind} ({'/'.join(map(str, runs))}) | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def summary_markdown(summary: list[dict]) -> str:
    """The short table, then the full summary table with the definitions."""
    lines = [pivot_markdown(summary), 
        "| campaign | fault type | controller | runs | recovery rate [95 % CI] | crash rate [95 % CI] | "
        "MAE Z last 5 s [m] [95 % CI] | median time to recover [s] |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for s in summary:
        lines.append(
            f"| {s['campaign']} | {s['fault_type']} | {s['controller']} | {s['runs']} | "
            f"{s['recovery_rate']:.0%} [{_cell(s['recovery_low'])}, {_cell(s['recovery_high'])}] | "
            f"{s['crash_rate']:.0%} [{_cell(s['crash_low'])}, {_cell(s['crash_high'])}] | "
            f"{_cell(s['mae_m'])} [{_cell(s['mae_low'])}, {_cell(s['mae_high'])}] | "
            f"{_cell(s['time_to_recover_median_s'])} |")
    lines += ["", f"Recovered: no crash and altitude MAE over the last {FINAL_WINDOW_S:g} s <= {RECOVERY_BAND_M:g} m "
              "(fdcl-ftc's definition). Crashed: diverged, below ground or |theta|, |phi| > 90 deg. Rates with Wilson "
              "95 % intervals; MAE over the runs that did not crash, percentile-bootstrap 95 % interval; time to "
              "recover: median over the recovered runs (docs/faults.md)."]
    return "\n".join(lines) + "\n"


def write_summary(summary: list[dict], out: Path) -> tuple:
    """``benchmark.csv`` and ``benchmark.md`` into ``out``; returns their paths."""
    out.mkdir(parents=True, exist_ok=True)
    table, document = out / SUMMARY_CSV, out / SUMMARY_MD
    with table.open("w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=SUMMARY_COLUMNS)
        writer.writeheader()
        for s in summary:
            writer.writerow({k: repr(v) if isinstance(v, float) else v for k, v in s.items()})
    document.write_text(summary_markdown(summary), encoding="utf-8")
    return table, document


def load_benchmark(files, samples: int | None = None) -> list[CampaignSpec]:
    """The benchmark's campaigns (``files`` None: the shipped ones), ``samples`` overriding each one's."""
    specs = [load_campaign(path) for path in (files or shipped_campaigns())]
    names = [spec.name for spec in specs]
    if len(set(names)) != len(names):
        raise ValueError(f"benchmark campaigns need distinct names (each has its own folder), got {names}")
    if samples is not None:
        if samples < 1:
            raise ValueError(f"samples must be at least 1, got {samples}")
        specs = [dataclasses.replace(spec, samples=samples) for spec in specs]
    return specs


def run_benchmark(specs: list[CampaignSpec], out: str | Path, **campaign_options) -> dict:
    """Run each campaign into ``out/<name>`` (:func:`~.runner.run_campaign` with ``campaign_options``);
    returns ``{name: CampaignProgress}``."""
    out = Path(out)
    return {spec.name: run_campaign(spec, out / spec.name, **campaign_options) for spec in specs}


def read_tables(specs: list[CampaignSpec], out: str | Path) -> dict:
    """``{name: rows}`` of each campaign's results table under ``out``."""
    return {spec.name: read_table(Path(out) / spec.name / "results.csv") for spec in specs}
