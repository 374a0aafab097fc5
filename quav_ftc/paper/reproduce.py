"""The paper's simulations (section 4), its figures and a metrics table (``quav-ftc reproduce``).

Runs the three controllers (``adrc``, ``cc1``, ``cc2``) on the three paper scenarios (fault cases
``none``, ``constant``, ``time_varying``) for one preset, in parallel processes, and writes into
``--out``:

- ``metrics.json``: ``{fault_case: {controller: {channel: {metric: value}}}}``
  (:mod:`quav_ftc.core.metrics`; ``null`` where a metric is undefined or the run diverged);
- ``metrics.md``: the same as tables;
- ``claims.md`` / ``claims.json``: the paper's section-4 claims, each with a numeric criterion,
  a verdict and the numbers behind it (:mod:`quav_ftc.paper.claims`);
- ``discretisation.json``: cc2 on the constant-fault case with eq. (15) sampled implicitly and
  explicitly (its figure: ``figures/discretisation_cc2_U.png``);
- ``runs.json``: per run the status (``ok`` / ``diverged`` and why), the preset, the scenario;
- ``scenarios/``: the scenario files used (load them with ``quav_ftc.core.scenario.load_scenario``);
- ``figures/``: PNG figures named after the paper's Figures 3-24 (:mod:`quav_ftc.paper.plots`).

``--scenario FILE`` runs one scenario file instead (or a campaign run file, ``*.run.json``: its
scenario with its preset, ``b0_scale`` and metric settings), for the three controllers or those
given with ``--controller``; it writes ``metrics.json``, ``metrics.md``, ``runs.json``,
``scenarios/`` and ``figures/`` (no claims, no discretisation comparison: those need the paper's
three cases). The reader is quav_ftc.campaign.replay's, the one ``quav-ftc campaign --replay`` uses.

``--discretisation-preset NAME`` picks the preset whose cc2 is compared under both eq. (15)
discretisations (default: ``--preset``).
``--quick`` cuts every scenario to :data:`QUICK_DURATION` s (the fault at 25 s stays in) for tests;
``--write-regression PATH`` stores the metrics as a pinned regression file (the tests' is
``tests/data/reproduce_quick_<preset>.json``).
"""

from __future__ import annotations

import dataclasses
import json
import math
import multiprocessing
import signal
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path

from tqdm import tqdm

from quav_ftc.campaign.replay import read_scenario_run
from quav_ftc.core.metrics import MetricSettings, finite_or_none, format_metric, run_metrics
from quav_ftc.core.presets import get_preset
from quav_ftc.core.scenario import Scenario
from quav_ftc.core.scenario_file import load_scenario, paper_scenario, save_scenario
from quav_ftc.core.simulator import check_memory, run_memory, simulate
from quav_ftc.core.vocabulary import CHANNELS, CONTROLLERS, FAULT_CASES, REFERENCE_CHANNELS
from quav_ftc.errors import UserError
from quav_ftc.paper import plots
from quav_ftc.paper.claims import claims_markdown, evaluate_claims

#: Duration [s] of every run under ``--quick``: the 25 s fault onset plus 5 s of recovery.
QUICK_DURATION = 30.0
#: Columns of the markdown table (all metrics are in metrics.json).
TABLE_METRICS = (
    "rmse", "max_abs_error", "rmse_disturbed", "rmse_post_fault", "recovery_time_s", "recovery_time_relative_s",
    "settling_time_s",
    "overshoot", "control_effort", "max_abs_control", "chattering_index", "eso_estimation_error",
)


# --------------------------------------------------------------------------------------------
# Inputs


def load_scenarios(scenario_dir: Path | None = None, quick: bool = False) -> dict[str, Scenario]:
    """The three fault-case scenarios, from ``scenario_dir`` or the shipped files; cut short when ``quick``."""
    scenarios = {}
    for case in FAULT_CASES:
        if scenario_dir is None:
            scenario = paper_scenario(case)
        else:
            path = Path(scenario_dir) / f"paper_{case}.json"
            try:
                scenario = load_scenario(path)
            except ValueError as exc:
                raise UserError(str(exc)) from None
        if quick:
            scenario = dataclasses.replace(
                scenario, duration=min(scenario.duration, QUICK_DURATION),
                description=f"{scenario.description} [--quick: cut to {QUICK_DURATION:g} s]",
            )
        scenarios[case] = scenario
    return scenarios


def _check_preset(name: str):
    try:
        return get_preset(name)
    except ValueError as exc:
        raise UserError(str(exc)) from None


def _prepare_out_dir(out: Path) -> Path:
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise UserError(f"--out {out}: exists and is not a folder")
    try:
        (out / "figures").mkdir(parents=True, exist_ok=True)
        (out / "scenarios").mkdir(exist_ok=True)
    except OSError as exc:
        raise UserError(f"--out {out}: cannot create folder ({exc.strerror or exc})") from None
    return out


# --------------------------------------------------------------------------------------------
# Running


def _simulate_run(preset, controller: str, scenario: Scenario):
    """One closed-loop run (in a worker process)."""
    return simulate(scenario, preset, controller)


def _ignore_interrupts() -> None:
    # A Ctrl-C reaches the whole process group: the parent reports "interrupted" and stops the
    # pool; workers printing their own KeyboardInterrupt tracebacks would only bury that line.
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _pool(jobs: int) -> ProcessPoolExecutor:
    # forkserver, not fork: a caller with threads (a Dask client, a test session) must not hand
    # their held locks to the workers; the workers start from a clean single-threaded server
    return ProcessPoolExecutor(max_workers=jobs, mp_context=multiprocessing.get_context("forkserver"),
                               initializer=_ignore_interrupts)


def run_simulations(tasks: dict, jobs: int, progress: bool) -> dict:
    """Run ``{key: (preset, controller, scenario)}`` over ``jobs`` processes; returns ``{key: result}``.

    Raises
    ------
    UserError
        A run that would not fit in memory, beside the others running at once (before any starts).
    """
    at_once = max(1, min(jobs, len(tasks)))
    for key, (preset, _, scenario) in tasks.items():
        try:
            check_memory(run_memory(scenario, preset), f"run {key}", runs=at_once)
        except ValueError as exc:
            raise UserError(str(exc)) from None
    bar = tqdm(total=len(tasks), unit="run", desc="simulating", disable=not progress)
    results = {}
    try:
        if jobs <= 1:
            for key, task in tasks.items():
                results[key] = _simulate_run(*task)
                bar.update()
        else:
            with _pool(jobs) as pool:
                futures = {pool.submit(_simulate_run, *task): key for key, task in tasks.items()}
                for future in as_completed(futures):
                    results[futures[future]] = future.result()
                    bar.update()
    finally:
        bar.close()
    return {key: results[key] for key in tasks}


#: Labels of eq. (15)'s discretisations (``Preset.feedback_discretisation``) in the comparison.
DISCRETISATION_LABELS = {"implicit": "implicit (consistent)", "explicit": "explicit (as printed)"}
#: The fault case of that comparison.
COMPARISON_CASE = "constant"


def discretisation_variants(preset) -> dict:
    """``{label: preset}``: ``preset`` with each eq. (15) discretisation, for the side-by-side of cc2's U."""
    return {
        label: dataclasses.replace(preset, name=f"{preset.name}[{choice}]", feedback_discretisation=choice)
        for choice, label in DISCRETISATION_LABELS.items()
    }


# --------------------------------------------------------------------------------------------
# Outputs


def summary_columns(settings: MetricSettings = MetricSettings(), disturbance_window=None) -> tuple:
    """Columns of the summary table, ``(metric, channel, scale, header)``, headed with the windows in use.

    Parameters
    ----------
    settings : MetricSettings
        The metrics' settings (the evaluation window starts at ``transient_end``).
    disturbance_window : (float, float), optional
        The scenarios' disturbance window, when they share one.
    """
    window = "disturbed" if disturbance_window is None else f"{disturbance_window[0]:g}-{disturbance_window[1]:g} s"
    return (
        ("rmse", "X", 1e3, "RMSE X [mm]"), ("rmse", "Y", 1e3, "RMSE Y [mm]"), ("rmse", "Z", 1e3, "RMSE Z [mm]"),
        ("rmse", "psi", math.degrees(1.0), "RMSE psi [deg]"),
        ("max_abs_error_disturbed", "Z", 1e3, f"max err Z {window} [mm]"),
        ("max_abs_error_post_fault", "Z", 1e3, "max err Z after fault [mm]"),
        ("recovery_time_relative_s", "Z", 1.0, "recovery Z (relative band) [s]"),
        ("chattering_index_post_fault", "Z", 1.0, "chattering U_Z after fault [1/s]"),
        ("max_abs_control", "Z", 1.0, f"max abs U_Z (t >= {settings.transient_end:g} s)"),
    )


def disturbance_window_of(scenarios) -> tuple | None:
    """``(start, end)`` of the disturbance window the scenarios share, else None."""
    windows = {(float(s.disturbances.start), float(s.disturbances.end)) for s in scenarios}
    return windows.pop() if len(windows) == 1 else None


def summary_markdown(metrics: dict, settings: MetricSettings = MetricSettings(), disturbance_window=None) -> str:
    """A compact table, one row per fault case and controller, in mm and deg (:func:`summary_columns`)."""
    columns = summary_columns(settings, disturbance_window)
    lines = [
        "| fault case | controller | " + " | ".join(header for *_, header in columns) + " |",
        "|---|---|" + "---|" * len(columns),
    ]
    for case, per_controller in metrics.items():
        for controller, per_channel in per_controller.items():
            cells = []
            for metric, channel, scale, _ in columns:
                value = per_channel[channel][metric]
                cells.append(format_metric(None if value is None else value * scale))
            lines.append(f"| {case} | {controller} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def metrics_markdown(metrics: dict, runs: dict, preset: str, quick: bool, settings: MetricSettings = MetricSettings(),
                     disturbance_window=None) -> str:
    """A summary table, then the metrics as one markdown table per fault case (rows: channel x controller)."""
    lines = [
        f"# Metrics, preset `{preset}`{' (--quick)' if quick else ''}",
        "",
        "Definitions and windows: docs/reproduce.md (`quav_ftc/core/metrics.py`). `-`: undefined or run diverged.",
        "",
        "## Summary",
        "",
        summary_markdown(metrics, settings, disturbance_window).rstrip("\n"),
        "",
        "## All metrics",
        "",
        "Units: m for X, Y, Z; rad for theta, phi, psi; s for times; control in the channel's input units.",
    ]
    for case, per_controller in metrics.items():
        lines += ["", f"### Fault case `{case}`", ""]
        for controller in per_controller:
            info = runs[f"{case}/{controller}"]
            if info["status"] != "ok":
                lines += [f"- {controller}: **{info['status']}** at t = {info['end_time']:.3f} s: {info['message']}", ""]
        lines += [
            "| channel | controller | " + " | ".join(TABLE_METRICS) + " |",
            "|---|---|" + "---|" * len(TABLE_METRICS),
        ]
        for channel in CHANNELS:
            for controller, per_channel in per_controller.items():
                row = [format_metric(per_channel[channel][m]) for m in TABLE_METRICS]
                lines.append(f"| {channel} | {controller} | " + " | ".join(row) + " |")
    return "\n".join(lines) + "\n"


def discretisation_markdown(discretisation: dict, preset: str) -> str:
    """cc2 under both eq. (15) discretisations, tracked channels only."""
    columns = ("rmse", "max_abs_error", "control_effort", "max_abs_control", "chattering_index")
    lines = [
        "", f"### Discretisation of eq. (15): cc2 of preset `{preset}`, fault case `{COMPARISON_CASE}`", "",
        "| channel | discretisation | " + " | ".join(columns) + " |",
        "|---|---|" + "---|" * len(columns),
    ]
    for channel in REFERENCE_CHANNELS:
        for label, per_channel in discretisation.items():
            lines.append(f"| {channel} | {label} | " + " | ".join(format_metric(per_channel[channel][m]) for m in columns) + " |")
    return "\n".join(lines) + "\n"


def reproduce(
    out,
    *,
    preset: str = "paper",
    quick: bool = False,
    scenario_dir=None,
    discretisation_preset: str | None = None,
    jobs: int = 2,
    figures: bool = True,
    progress: bool = True,
) -> dict:
    """Run the reproduction and write its outputs into ``out`` (see the module docstring).

    Returns
    -------
    dict
        ``{"preset", "quick", "metrics", "runs"}``: the metrics as in metrics.json and the run
        records as in runs.json.
    """
    chosen = _check_preset(preset)
    compared_preset = chosen if discretisation_preset is None else _check_preset(discretisation_preset)
    if jobs < 1:
        raise UserError(f"--jobs must be at least 1, got {jobs}")
    scenarios = load_scenarios(scenario_dir, quick)
    out = _prepare_out_dir(out)

    tasks = {f"{case}/{controller}": (chosen, controller, scenarios[case])
             for case in FAULT_CASES for controller in CONTROLLERS}
    # The side-by-side of eq. (15)'s discretisations: cc2 on the constant-fault case; a variant
    # equal to the preset itself reuses that run.
    same_as_preset = {}
    for label, variant in discretisation_variants(compared_preset).items():
        if dataclasses.replace(variant, name=chosen.name) == chosen:
            same_as_preset[label] = f"{COMPARISON_CASE}/cc2"
        else:
            tasks[f"discretisation/{label}"] = (variant, "cc2", scenarios[COMPARISON_CASE])
    results = run_simulations(tasks, jobs, progress)
    compared = {
        label: results[same_as_preset.get(label, f"discretisation/{label}")] for label in DISCRETISATION_LABELS.values()
    }

    metrics = finite_or_none({
        case: {controller: run_metrics(results[f"{case}/{controller}"], scenarios[case]) for controller in CONTROLLERS}
        for case in FAULT_CASES
    })
    discretisation = finite_or_none(
        {label: run_metrics(result, scenarios[COMPARISON_CASE]) for label, result in compared.items()}
    )
    runs = {key: _run_record(tasks[key], result) for key, result in results.items()}
    claims = evaluate_claims(metrics, runs, initial_tracking_errors(scenarios["constant"]))

    for case, scenario in scenarios.items():
        save_scenario(scenario, out / "scenarios" / f"paper_{case}.json")
    (out / "metrics.json").write_text(json.dumps(metrics, indent=1) + "\n")
    (out / "discretisation.json").write_text(json.dumps(discretisation, indent=1) + "\n")
    (out / "runs.json").write_text(json.dumps(runs, indent=1) + "\n")
    (out / "claims.json").write_text(json.dumps(claims, indent=1) + "\n")
    (out / "claims.md").write_text(claims_markdown(claims, preset, quick))
    (out / "metrics.md").write_text(
        metrics_markdown(metrics, runs, preset, quick, disturbance_window=disturbance_window_of(scenarios.values()))
        + discretisation_markdown(discretisation, compared_preset.name)
    )
    if figures:
        _write_figures(scenarios, results, compared, out / "figures", jobs, progress)
    return {"preset": preset, "quick": quick, "metrics": metrics, "discretisation": discretisation, "runs": runs,
            "claims": claims}


def reproduce_scenario(out, scenario_file, *, preset: str = "paper", controllers=CONTROLLERS, quick: bool = False,
                       jobs: int = 2, figures: bool = True, progress: bool = True) -> dict:
    """Run one scenario file or campaign run file for ``controllers`` and write its outputs (module docstring).

    A run file's preset (with its ``b0_scale``) replaces ``preset``, and its metric settings are
    used; the backend is always the core simulator (``quav-ftc simulate --scenario`` runs the FMUs).

    Returns
    -------
    dict
        ``{"preset", "quick", "scenario", "metrics", "runs"}`` as written to metrics.json and runs.json.
    """
    if jobs < 1:
        raise UserError(f"--jobs must be at least 1, got {jobs}")
    try:
        replay = read_scenario_run(scenario_file)
    except ValueError as exc:
        raise UserError(str(exc)) from None
    if replay.preset is not None and preset != "paper":
        raise UserError(f"{scenario_file}: a run file names its preset ({replay.run_file['preset']}); "
                        f"--preset {preset} does not go with it")
    chosen = replay.preset if replay.preset is not None else _check_preset(preset)
    scenario = replay.scenario
    if quick:
        scenario = dataclasses.replace(scenario, duration=min(scenario.duration, QUICK_DURATION),
                                       description=f"{scenario.description} [--quick: cut to {QUICK_DURATION:g} s]")
    controllers = tuple(dict.fromkeys(controllers))
    try:
        check_memory(run_memory(scenario, chosen), f"{scenario_file}: duration {scenario.duration:g} s at "
                     f"sample_time {scenario.sample_time:g} s", runs=max(1, min(jobs, len(controllers))))
    except ValueError as exc:
        raise UserError(str(exc)) from None
    out = _prepare_out_dir(out)
    case = scenario.name
    tasks = {f"{case}/{controller}": (chosen, controller, scenario) for controller in controllers}
    results = run_simulations(tasks, jobs, progress)
    metrics = finite_or_none({case: {key.split("/", 1)[1]: run_metrics(result, scenario, replay.settings)
                                     for key, result in results.items()}})
    runs = {key: _run_record(tasks[key], result) for key, result in results.items()}
    window = disturbance_window_of([scenario])
    save_scenario(scenario, out / "scenarios" / f"{case}.json")
    (out / "metrics.json").write_text(json.dumps(metrics, indent=1) + "\n")
    (out / "runs.json").write_text(json.dumps(runs, indent=1) + "\n")
    (out / "metrics.md").write_text(metrics_markdown(metrics, runs, chosen.name, quick, replay.settings, window))
    if figures:

        runs_by_case = {case: {key.split("/", 1)[1]: result for key, result in results.items()}}
        _draw_batches(plots.figure_batches({case: scenario}, runs_by_case, out / "figures"), jobs, progress)
    return {"preset": chosen.name, "quick": quick, "scenario": str(scenario_file), "metrics": metrics, "runs": runs}


def initial_tracking_errors(scenario: Scenario) -> dict:
    """e(0) = y(0) - y_d(0) of X, Y, Z, psi (theta_d, phi_d come from the controller's AISC)."""
    reference = scenario.reference(0.0)[:, 0]
    state = scenario.initial_state
    return {channel: float(state[CHANNELS.index(channel)] - reference[row])
            for row, channel in enumerate(REFERENCE_CHANNELS)}


def _run_record(task, result) -> dict:
    preset, controller, scenario = task
    return {
        "status": result.status,
        "message": result.message,
        "end_time": float(result.t[-1]) if result.t.size else 0.0,
        "preset": preset.name,
        "controller": controller,
        "scenario": scenario.name,
        "duration": scenario.duration,
    }


def _write_figures(scenarios, results, compared, folder: Path, jobs: int, progress: bool) -> None:
    """Draw every figure, one batch per fault case per worker (a batch pickles its runs once)."""
    runs = {case: {c: results[f"{case}/{c}"] for c in CONTROLLERS} for case in FAULT_CASES}
    batches = plots.figure_batches(scenarios, runs, folder)
    batches.append([(plots.plot_discretisation, (compared, "cc2", folder / "discretisation_cc2_U.png"))])
    _draw_batches(batches, jobs, progress)


def _draw_batches(batches: list, jobs: int, progress: bool) -> None:
    """Draw figure batches (quav_ftc.paper.plots.figure_batches) over ``jobs`` processes, with a progress bar."""


    bar = tqdm(total=sum(len(b) for b in batches), unit="figure", desc="plotting", disable=not progress)
    try:
        if jobs <= 1:
            for batch in batches:
                bar.update(len(plots.draw(batch)))
        else:
            with _pool(jobs) as pool:
                for done in as_completed([pool.submit(plots.draw, batch) for batch in batches]):
                    bar.update(len(done.result()))
    finally:
        bar.close()


def write_regression(summary: dict, path) -> Path:
    """Write the metrics of a run as a pinned regression file (compared by tests/test_reproduce.py)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    record = {
        "regenerate": f"quav-ftc reproduce --preset {summary['preset']}{' --quick' if summary['quick'] else ''} "
        f"--no-figures --out /tmp/quav-regression --write-regression {path}",
        "preset": summary["preset"],
        "quick": summary["quick"],
        "status": {key: info["status"] for key, info in summary["runs"].items()},
        "metrics": summary["metrics"],
        "discretisation": summary["discretisation"],
    }
    path.write_text(json.dumps(record, indent=1) + "\n")
    return path


