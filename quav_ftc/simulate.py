"""``quav-ftc simulate SSP``: run the quadrotor .ssp with the FMPy master and write results, metrics, figures.

Runs the archive of ``quav-ftc build`` with :class:`quav_ftc.cosim.master.CoSimulation`
(Gauss-Seidel by default, ``--algorithm jacobi`` for the delayed variant) and writes into ``--out``:

- ``results.csv``: ``time`` and every Real output of every component (``Component.variable``),
  one row per communication point ``t_k = k h`` (values as in :mod:`quav_ftc.cosim.master`);
- ``metrics.json``: ``{fault_case: {controller: {channel: {metric: value}}}}``, the structure and
  metrics of ``quav-ftc reproduce`` (:func:`quav_ftc.core.metrics.run_metrics`), and ``metrics.md``;
- ``run.json``: status, parameter sets, effective controller/preset/fault case, order, timing;
- ``figures/``: the figures ``reproduce`` draws for one fault case (:mod:`quav_ftc.plots`).

The metrics and the figures use the scenario the Scenario FMU ran: the core scenario document of
its effective parameters (:func:`quav_ftc.fmu_parameters.scenario_document`, the function the
slave itself reads them with), so a ``scenario_json`` run is measured on its own windows. The run
is filed under the paper's fault case whose scenario that is (``none``/``constant``/
``time_varying``), else under the scenario's name. The true total disturbance (for
``eso_estimation_error`` and the ESO-error figure) comes from the Controller's ``eso_input_*``
outputs through :func:`quav_ftc.core.plant.total_disturbance`, with the Plant's effective
parameters and the Controller's effective preset.

``--scenario FILE`` runs a scenario file, or a campaign run file (``*.run.json``), on the archive:
the scenario goes whole into the Scenario FMU's ``scenario_json`` and its initial state into the
Plant's ``initial_*``; a run file also sets every Controller and Plant parameter from its preset,
controller and ``b0_scale`` (quav_ftc.campaign.fmu_backend, the campaign's ``fmu`` backend) and its
metric settings are used. Stop time and step default to the scenario's duration and sample time.
"""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path
from types import SimpleNamespace

import numpy as np

from .cli import UserError
from .metrics_json import finite_or_none


def add_parser(subparsers) -> None:
    from .cosim.master import ALGORITHMS

    parser = subparsers.add_parser("simulate", help="co-simulate an .ssp with the FMPy master",
                                   description=__doc__.split("\n\n")[0])
    parser.add_argument("ssp", type=Path, help="the .ssp archive (quav-ftc build writes build/quav_ftc.ssp)")
    parser.add_argument("--parameter-set", action="append", default=[], metavar="NAME",
                        help="apply resources/NAME.<Component>.ssv after the SSD's bindings (repeatable, in order), "
                             "e.g. rigid_body, adrc, time_varying")
    parser.add_argument("--scenario", type=Path, default=None, metavar="FILE",
                        help="a scenario file or a campaign run file (*.run.json): the scenario goes whole into "
                             "Scenario.scenario_json (a run file also sets the preset and the controller)")
    parser.add_argument("--stop-time", type=float, default=None,
                        help="stop time [s] (default: the scenario's duration with --scenario, else the SSD's)")
    parser.add_argument("--step", type=float, default=None,
                        help="communication step [s] (default: the scenario's sample time with --scenario, "
                             "else the SSD's)")
    parser.add_argument("--algorithm", choices=ALGORITHMS, default="gauss-seidel", help="master algorithm")
    parser.add_argument("--out", type=Path, default=Path("results/simulate"), help="output folder")
    parser.add_argument("--no-figures", action="store_true", help="skip the figures")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    parser.set_defaults(run=run)


def run(args) -> int:
    for name in ("stop_time", "step"):
        value = getattr(args, name)
        if value is not None and not (math.isfinite(value) and value > 0):
            raise UserError(f"--{name.replace('_', '-')} must be a positive number, got {value!r}")
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise UserError(f"--out {out}: exists and is not a folder")
    try:
        outcome = simulate_ssp_file(args.ssp, args.parameter_set, scenario_file=args.scenario,
                                    stop_time=args.stop_time, step_size=args.step, algorithm=args.algorithm,
                                    progress=not args.no_progress)
    except ValueError as exc:
        raise UserError(str(exc)) from None
    write_outputs(out, outcome, figures=not args.no_figures)
    run_ = outcome.run
    print(f"{run_.status}: {run_.meta['steps']} steps of {run_.meta['step_size']:g} s "
          f"({run_.meta['algorithm']}, order {' -> '.join(run_.meta['order'])}) in {run_.meta['wall_time_s']:.2f} s"
          + (f": {run_.message}" if run_.message else ""))
    print(f"wrote {out}/results.csv, metrics.json, metrics.md, run.json" + ("" if args.no_figures else ", figures/"))
    return 0 if run_.status == "ok" else 1


def simulate_ssp_file(ssp, parameter_sets=(), *, scenario_file=None, stop_time=None, step_size=None,
                      algorithm="gauss-seidel", overrides=None, progress=False) -> SimpleNamespace:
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

    Returns
    -------
    types.SimpleNamespace
        ``run`` (:class:`~quav_ftc.cosim.master.CoSimulationRun`), ``result``
        (:class:`~quav_ftc.core.result.SimulationResult`, with the true total disturbance),
        ``controller``, ``preset`` (name), ``fault_case`` (the label the run is filed under),
        ``scenario`` (the core Scenario the Scenario FMU ran; also as ``windows``, the name callers
        of the earlier API use for what the metrics' windows come from), ``settings`` (the
        MetricSettings), ``parameter_sets`` and ``scenario_file``.

    Raises
    ------
    ValueError
        A bad archive, set, scenario or run file, or parameters an FMU refuses.
    """
    from tqdm import tqdm

    from .core.metrics import MetricSettings
    from .cosim.master import CoSimulation
    from .cosim.quadrotor import to_simulation_result

    settings, chosen = MetricSettings(), dict(overrides or {})
    if scenario_file is not None:
        replay = _scenario_file_run(scenario_file)
        settings = replay.settings
        chosen = {**_scenario_overrides(replay), **chosen}
        stop_time = replay.scenario.duration if stop_time is None else stop_time
        step_size = replay.scenario.sample_time if step_size is None else step_size

    with CoSimulation(ssp, parameter_sets, overrides=chosen, algorithm=algorithm) as cosim:
        bar = tqdm(total=1, unit="step", desc="co-simulating", disable=not progress, unit_scale=True)

        def report(done, total):
            bar.total = total
            bar.n = done
            bar.refresh()

        try:
            run_ = cosim.run(stop_time=stop_time, step_size=step_size, progress=report)
        finally:
            bar.close()
        value_of = {name: _effective_values(c) for name, c in cosim.components.items()}

    scenario, preset, plant, controller = _what_ran(value_of, ssp)
    result = to_simulation_result(run_, preset.name, controller, scenario.name, plant=plant,
                                  eso_gains=_eso_gains(controller, preset))
    return SimpleNamespace(run=run_, result=result, controller=controller, preset=preset.name,
                           fault_case=paper_case_of(scenario) or scenario.name, scenario=scenario,
                           windows=scenario, settings=settings, parameter_sets=list(parameter_sets),
                           scenario_file=None if scenario_file is None else str(scenario_file))


def _scenario_file_run(path):
    from .campaign.replay import read_scenario_run

    return read_scenario_run(path)


def _scenario_overrides(replay) -> dict:
    """The overrides that run a :class:`~quav_ftc.campaign.replay.ScenarioRun` on the archive's FMUs."""
    from .campaign.fmu_backend import fmu_overrides
    from .fmu_interface import STATE_NAMES
    from .fmu_parameters import scenario_json_parameters

    if replay.preset is not None:  # a run file: the campaign's fmu backend, every parameter set
        return fmu_overrides(replay.scenario, replay.preset, replay.controller)
    values = {f"Scenario.{name}": value for name, value in scenario_json_parameters(replay.scenario).items()}
    values.update({f"Plant.initial_{name}": float(v) for name, v in zip(STATE_NAMES, replay.scenario.initial_state)})
    return values


def _effective_values(component):
    """``name -> value`` (typed) of a component's parameters: the last applied, else the FMU's start."""
    variables = component.variables
    applied = dict(component.applied)

    def value_of(name):
        variable = variables[name]
        text = applied.get(name, variable.start)
        if variable.type == "Real":
            return float(text)
        if variable.type in ("Integer", "Enumeration"):
            return int(text)
        if variable.type == "Boolean":
            return text in ("true", "1", True)
        return "" if text is None else str(text)

    return value_of


def _what_ran(value_of: dict, ssp):
    """(scenario, controller preset, plant, controller name) from the components' effective parameters."""
    from .core.params import PlantParameters
    from .core.plant import Plant
    from .core.scenario import InitialState, scenario_from_dict
    from .fmu_interface import STATE_NAMES
    from .fmu_parameters import PLANT_TABLE1, resolve_preset, scenario_document

    missing = sorted({"Scenario", "Controller", "Plant"} - set(value_of))
    if missing:
        raise ValueError(f"{ssp}: not the quadrotor system (no component {missing[0]!r})")
    scenario_of, controller_of, plant_of = value_of["Scenario"], value_of["Controller"], value_of["Plant"]
    scenario = scenario_from_dict(scenario_document(scenario_of), "the Scenario component's parameters")
    # the initial state is the Plant's (the Scenario FMU has none)
    x0 = [plant_of(f"initial_{name}") for name in STATE_NAMES]
    degrees = [math.degrees(value) for value in x0]
    scenario = dataclasses.replace(scenario, initial=InitialState(
        position_m=tuple(x0[0:3]), attitude_deg=tuple(degrees[3:6]), velocity_m_s=tuple(x0[6:9]),
        angular_rate_deg_s=tuple(degrees[9:12])))
    preset = resolve_preset(controller_of("preset"), controller_of)
    plant = Plant(PlantParameters(**{name: plant_of(name) for name in PLANT_TABLE1}), plant_of("coupling"))
    return scenario, preset, plant, controller_of("controller")


def _eso_gains(controller: str, preset):
    from .core.controllers import make_controller

    return make_controller(controller, preset).eso_gains


def paper_case_of(scenario) -> str | None:
    """The paper fault case (``none``, ``constant``, ``time_varying``) whose scenario ``scenario`` is, else None.

    Names and descriptions are not compared; the initial state (the Plant's, in rad, read back in
    degrees) to 1e-12.
    """
    from .core.scenario import FAULT_CASES, paper_scenario

    for case in FAULT_CASES:
        paper = paper_scenario(case)
        if (dataclasses.replace(paper, name=scenario.name, description=scenario.description,
                                initial=scenario.initial) == scenario
                and np.allclose(paper.initial_state, scenario.initial_state, rtol=0.0, atol=1e-12)):
            return case
    return None


def write_outputs(out, outcome, *, figures: bool = True) -> Path:
    """Write results.csv, metrics.json/md, run.json and figures/ (module docstring) into ``out``."""
    from .core.metrics import run_metrics
    from .reproduce import metrics_markdown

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
    from . import plots

    folder.mkdir(parents=True, exist_ok=True)
    for batch in plots.figure_batches({case: outcome.scenario}, {case: {controller: outcome.result}}, folder):
        plots.draw(batch)
