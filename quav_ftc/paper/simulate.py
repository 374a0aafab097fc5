"""The ``simulate`` job: one co-simulated run of the quadrotor .ssp, filed like ``reproduce``'s runs.

:func:`simulate_ssp_file` (the Python API of ``quav-ftc simulate``) runs the archive through
:func:`quav_ftc.system.run.run_ssp` (Gauss-Seidel by default, ``algorithm="jacobi"`` for the
delayed variant); :func:`write_outputs` writes into a folder:

- ``results.csv``: ``time`` and every Real output of every component (``Component.variable``),
  one row per communication point ``t_k = k h`` (values as in :mod:`quav_ftc.cosim.master`);
- ``metrics.json``: ``{fault_case: {controller: {channel: {metric: value}}}}``, the structure and
  metrics of ``quav-ftc reproduce`` (:func:`quav_ftc.core.metrics.run_metrics`), and ``metrics.md``;
- ``run.json``: status, parameter sets, effective controller/preset/fault case, order, timing;
- ``figures/``: the figures ``reproduce`` draws for one fault case (:mod:`quav_ftc.paper.plots`).

The metrics and the figures use the scenario the Scenario FMU ran (:mod:`quav_ftc.system.run`), so a
``scenario_json`` run is measured on its own windows. The run is filed under the paper's fault
case whose scenario that is (``none``/``constant``/``time_varying``), else under the scenario's name.

A scenario file, or a campaign run file (``*.run.json``), runs on the archive: the scenario goes
whole into the Scenario FMU's ``scenario_json`` and its initial state into the Plant's
``initial_*``; a run file also sets every Controller and Plant parameter from its preset,
controller and ``b0_scale`` (:func:`quav_ftc.system.run.run_overrides`, as the campaign's ``fmu``
backend does) and its metric settings are used. Stop time and step default to the scenario's
duration and sample time.
"""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from tqdm import tqdm

from quav_ftc.campaign.replay import read_scenario_run
from quav_ftc.core.metrics import MetricSettings, finite_or_none, run_metrics
from quav_ftc.core.result import SimulationResult
from quav_ftc.core.scenario import Scenario
from quav_ftc.core.scenario_file import paper_scenario
from quav_ftc.core.vocabulary import FAULT_CASES
from quav_ftc.cosim.master import CoSimulationRun
from quav_ftc.errors import UserError
from quav_ftc.paper import plots
from quav_ftc.paper.reproduce import metrics_markdown
from quav_ftc.system.run import run_overrides, run_ssp, scenario_overrides


@dataclass(frozen=True)
class SimulateOutcome:
    """What :func:`simulate_ssp_file` ran and measured.

    Attributes
    ----------
    run : quav_ftc.cosim.master.CoSimulationRun
    result : quav_ftc.core.result.SimulationResult
        With the true total disturbance.
    controller, preset : str
        The Controller's effective controller and preset name.
    fault_case : str
        The label the run is filed under (module docstring).
    scenario : quav_ftc.core.scenario.Scenario
        The scenario the Scenario FMU ran, with the Plant's initial state.
    settings : quav_ftc.core.metrics.MetricSettings
    parameter_sets : list of str
    scenario_file : str or None
    """

    run: CoSimulationRun
    result: SimulationResult
    controller: str
    preset: str
    fault_case: str
    scenario: Scenario
    settings: MetricSettings
    parameter_sets: list
    scenario_file: str | None


def simulate_ssp_file(ssp, parameter_sets=(), *, scenario_file=None, stop_time=None, step_size=None,
                      algorithm="gauss-seidel", overrides=None, progress=False) -> SimulateOutcome:
    """Run the quadrotor .ssp; the Python API of ``quav-ftc simulate``.

    Parameters
    ----------
    ssp : path-like
    parameter_sets : sequence of str
        Extra parameter sets, applied in order after the SSD's bindings.
    scenario_file : path-like, optional
        A scenario file or a campaign run file, applied after the sets (module docstring).
    stop_time, step_size : float, optional
        Default: the scenario file's duration and sample time, else the SSD's.
    algorithm : {"gauss-seidel", "jacobi"}
    overrides : dict, optional
        ``{"Component.variable": value}`` applied last.
    progress : bool
        Show a tqdm progress bar.

    Raises
    ------
    ValueError
        A bad archive, set, scenario or run file, or parameters an FMU refuses.
    """
    settings, chosen = MetricSettings(), dict(overrides or {})
    if scenario_file is not None:
        replay = read_scenario_run(scenario_file)
        settings = replay.settings
        given = (run_overrides(replay.scenario, replay.preset, replay.controller) if replay.preset is not None
                 else scenario_overrides(replay.scenario))
        chosen = {**given, **chosen}
        stop_time = replay.scenario.duration if stop_time is None else stop_time
        step_size = replay.scenario.sample_time if step_size is None else step_size
    bar = tqdm(total=1, unit="step", desc="co-simulating", disable=not progress, unit_scale=True)

    def report(done, total):
        bar.total = total
        bar.n = done
        bar.refresh()

    try:
        ran = run_ssp(ssp, parameter_sets, overrides=chosen, stop_time=stop_time, step_size=step_size,
                      algorithm=algorithm, progress=report)
    finally:
        bar.close()
    return SimulateOutcome(run=ran.run, result=ran.result, controller=ran.controller, preset=ran.preset.name,
                           fault_case=paper_case_of(ran.scenario) or ran.scenario.name, scenario=ran.scenario,
                           settings=settings, parameter_sets=list(parameter_sets),
                           scenario_file=None if scenario_file is None else str(scenario_file))


def paper_case_of(scenario) -> str | None:
    """The paper fault case (``none``, ``constant``, ``time_varying``) whose scenario ``scenario`` is, else None.

    Names and descriptions are not compared; the initial state (the Plant's, in rad, read back in
    degrees) to 1e-12.
    """
    for case in FAULT_CASES:
        paper = paper_scenario(case)
        if (dataclasses.replace(paper, name=scenario.name, description=scenario.description,
                                initial=scenario.initial) == scenario
                and np.allclose(paper.initial_state, scenario.initial_state, rtol=0.0, atol=1e-12)):
            return case
    return None


def write_outputs(out, outcome, *, figures: bool = True) -> Path:
    """Write results.csv, metrics.json/md, run.json and figures/ (module docstring) into ``out``."""
    out = Path(out)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise UserError(f"--out {out}: cannot create folder ({exc.strerror or exc})") from None
    run_, result = outcome.run, outcome.result
    write_csv(out / "results.csv", run_)
    case, controller = outcome.fault_case, outcome.controller
    metrics = finite_or_none({case: {controller: run_metrics(result, outcome.scenario, outcome.settings)}})
    record = {
        "status": result.status, "message": result.message, "end_time": float(result.t[-1]) if result.t.size else 0.0,
        "preset": outcome.preset, "controller": controller, "scenario": outcome.scenario.name,
        "fault_case": case, "parameter_sets": outcome.parameter_sets, "scenario_file": outcome.scenario_file,
        **run_.meta,
    }
    (out / "metrics.json").write_text(json.dumps(metrics, indent=1) + "\n")
    (out / "metrics.md").write_text(metrics_markdown(metrics, {f"{case}/{controller}": record}, outcome.preset, False,
                                                     outcome.settings))
    (out / "run.json").write_text(json.dumps(record, indent=1) + "\n")
    if figures:
        _write_figures(out / "figures", outcome, case, controller)
    return out


def write_csv(path, run_) -> Path:
    """``time`` and every recorded output, 17 significant digits (exact round trip)."""
    np.savetxt(path, np.column_stack([run_.t, run_.values]), delimiter=",", fmt="%.17g",
               header=",".join(["time", *run_.names]), comments="")
    return Path(path)


def _write_figures(folder: Path, outcome, case: str, controller: str) -> None:
    folder.mkdir(parents=True, exist_ok=True)
    for batch in plots.figure_batches({case: outcome.scenario}, {case: {controller: outcome.result}}, folder):
        plots.draw(batch)
