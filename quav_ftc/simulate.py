"""``quav-ftc simulate SSP``: run the quadrotor .ssp with the FMPy master and write results, metrics, figures.

Runs the archive of ``quav-ftc build`` with :class:`quav_ftc.cosim.master.CoSimulation`
(Gauss-Seidel by default, ``--algorithm jacobi`` for the delayed variant) and writes into ``--out``:

- ``results.csv``: ``time`` and every Real output of every component (``Component.variable``),
  one row per communication point ``t_k = k h`` (values as in :mod:`quav_ftc.cosim.master`);
- ``metrics.json``: ``{fault_case: {controller: {channel: {metric: value}}}}``, the structure and
  metrics of ``quav-ftc reproduce`` (:func:`quav_ftc.core.metrics.run_metrics`), and ``metrics.md``;
- ``run.json``: status, parameter sets, effective controller/preset/fault case, order, timing;
- ``figures/``: the figures ``reproduce`` draws for one fault case (:mod:`quav_ftc.plots`).

The metrics windows and the scenario figures need the scenario: when the Scenario component's
effective parameters are exactly a paper scenario's (the ``none``/``constant``/``time_varying``
sets) that scenario is used; otherwise the windows come from the parameters ``fault_onset``,
``disturbance_start``, ``disturbance_end`` and the scenario-only figures are skipped.
``eso_estimation_error`` is undefined (``null``): the Controller FMU does not output its ESOs' inputs.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from types import SimpleNamespace

import numpy as np

from .cli import UserError


def add_parser(subparsers) -> None:
    from .cosim.master import ALGORITHMS

    parser = subparsers.add_parser("simulate", help="co-simulate an .ssp with the FMPy master",
                                   description=__doc__.split("\n\n")[0])
    parser.add_argument("ssp", type=Path, help="the .ssp archive (quav-ftc build writes build/quav_ftc.ssp)")
    parser.add_argument("--parameter-set", action="append", default=[], metavar="NAME",
                        help="apply resources/NAME.<Component>.ssv after the SSD's bindings (repeatable, in order), "
                             "e.g. rigid_body, adrc, time_varying")
    parser.add_argument("--stop-time", type=float, default=None, help="stop time [s] (default: the SSD's)")
    parser.add_argument("--step", type=float, default=None, help="communication step [s] (default: the SSD's)")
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
        outcome = simulate_ssp_file(args.ssp, args.parameter_set, stop_time=args.stop_time, step_size=args.step,
                                    algorithm=args.algorithm, progress=not args.no_progress)
    except ValueError as exc:
        raise UserError(str(exc)) from None
    write_outputs(out, outcome, figures=not args.no_figures)
    run_ = outcome.run
    print(f"{run_.status}: {run_.meta['steps']} steps of {run_.meta['step_size']:g} s "
          f"({run_.meta['algorithm']}, order {' -> '.join(run_.meta['order'])}) in {run_.meta['wall_time_s']:.2f} s"
          + (f": {run_.message}" if run_.message else ""))
    print(f"wrote {out}/results.csv, metrics.json, metrics.md, run.json" + ("" if args.no_figures else ", figures/"))
    return 0 if run_.status == "ok" else 1


def simulate_ssp_file(ssp, parameter_sets=(), *, stop_time=None, step_size=None, algorithm="gauss-seidel",
                      overrides=None, progress=False) -> SimpleNamespace:
    """Run the quadrotor .ssp; the Python API of ``quav-ftc simulate``.

    Parameters
    ----------
    ssp : path-like
    parameter_sets : sequence of str
        Extra parameter sets, applied in order after the SSD's bindings.
    stop_time, step_size : float, optional
        Default: the SSD's.
    algorithm : {"gauss-seidel", "jacobi"}
    overrides : dict, optional
        ``{"Component.variable": value}`` applied last.
    progress : bool
        Show a tqdm progress bar.

    Returns
    -------
    types.SimpleNamespace
        ``run`` (:class:`~quav_ftc.cosim.master.CoSimulationRun`), ``result``
        (:class:`~quav_ftc.core.result.SimulationResult`), ``controller``, ``preset``,
        ``fault_case``, ``scenario`` (a core Scenario, or None when the Scenario parameters are not
        a paper scenario's) and ``windows`` (what the metrics use).
    """
    from tqdm import tqdm

    from .cosim.master import CoSimulation
    from .cosim.quadrotor import to_simulation_result

    with CoSimulation(ssp, parameter_sets, overrides=overrides, algorithm=algorithm) as cosim:
        bar = tqdm(total=1, unit="step", desc="co-simulating", disable=not progress, unit_scale=True)

        def report(done, total):
            bar.total = total
            bar.n = done
            bar.refresh()

        try:
            run_ = cosim.run(stop_time=stop_time, step_size=step_size, progress=report)
        finally:
            bar.close()
        applied = {name: dict(c.applied) for name, c in cosim.components.items()}
        starts = {name: {v.name: v.start for v in c.model.modelVariables} for name, c in cosim.components.items()}

    def effective(component, name):
        return applied.get(component, {}).get(name, starts.get(component, {}).get(name))

    controller, preset = effective("Controller", "controller"), effective("Controller", "preset")
    fault_case = effective("Scenario", "fault_case")
    scenario = _paper_scenario_if_exact(fault_case, applied.get("Scenario", {}), starts.get("Scenario", {}))
    result = to_simulation_result(run_, preset or "", controller or "", scenario.name if scenario else "")
    if scenario is not None:
        windows = scenario
    else:
        onset = float(effective("Scenario", "fault_onset")) if fault_case != "none" else math.inf
        windows = SimpleNamespace(fault_onset=onset, disturbances=SimpleNamespace(
            start=float(effective("Scenario", "disturbance_start")), end=float(effective("Scenario", "disturbance_end"))))
    return SimpleNamespace(run=run_, result=result, controller=controller, preset=preset, fault_case=fault_case,
                           scenario=scenario, windows=windows, parameter_sets=list(parameter_sets))


def _paper_scenario_if_exact(fault_case, applied: dict, starts: dict):
    """The paper scenario whose parameter set equals the Scenario's effective parameters, else None."""
    from .core.scenario import FAULT_CASES, paper_scenario
    from .cosim.quadrotor import scenario_parameters

    if fault_case not in FAULT_CASES:
        return None
    for name, value in scenario_parameters(fault_case).items():
        if not _same_value(applied.get(name, starts.get(name)), value):
            return None
    return paper_scenario(fault_case)


def _same_value(text, value) -> bool:
    """Whether a parameter's value text (applied or the FMU's start) means ``value``."""
    if text is None:
        return False
    if isinstance(value, str):
        return text == value
    try:
        return float(text) == float(value)
    except ValueError:
        return False


def write_outputs(out, outcome, *, figures: bool = True) -> Path:
    """Write results.csv, metrics.json/md, run.json and figures/ (module docstring) into ``out``."""
    from .core.metrics import run_metrics
    from .reproduce import _finite_or_none, metrics_markdown

    out = Path(out)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise UserError(f"--out {out}: cannot create folder ({exc.strerror or exc})") from None
    run_, result = outcome.run, outcome.result
    write_csv(out / "results.csv", run_)
    case, controller = outcome.fault_case or "custom", outcome.controller or "controller"
    metrics = _finite_or_none({case: {controller: run_metrics(result, outcome.windows)}})
    record = {
        "status": result.status, "message": result.message, "end_time": float(result.t[-1]) if result.t.size else 0.0,
        "preset": outcome.preset, "controller": controller, "scenario": outcome.scenario.name if outcome.scenario else "",
        "fault_case": case, "parameter_sets": outcome.parameter_sets, **run_.meta,
    }
    (out / "metrics.json").write_text(json.dumps(metrics, indent=1) + "\n")
    (out / "metrics.md").write_text(metrics_markdown(metrics, {f"{case}/{controller}": record}, outcome.preset or "", False))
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
    runs = {case: {controller: outcome.result}}
    if outcome.scenario is not None:
        batches = plots.figure_batches({case: outcome.scenario}, runs, folder)
    else:  # no scenario object: the figures of the run itself
        batches = [[(plots.plot_trajectory, (runs[case], case, folder / f"{case}_trajectory.png")),
                    (plots.plot_controls, (runs[case], case, folder / f"{case}_control.png"))]
                   + [(plots.plot_response, (runs[case], case, ch, folder / f"{case}_response_{ch}.png"))
                      for ch in plots.TRACKED_CHANNELS]]
    for batch in batches:
        # the ESO error needs the true total disturbance, which the FMUs do not give
        plots.draw([job for job in batch if job[0] is not plots.plot_eso_error])
