"""Reference traces of the quadrotor FMUs from the core, tolerances that hold in every host, and
conformance evidence in the FMI cross-check layout.

Three parts, used by ``tools/reference_traces.py`` (the committed traces of tests/fmus/data) and by
``quav-ftc conformance`` (evidence a user hands on with the FMUs):

- **Traces from the core** (:data:`TRACES`, :func:`trace_columns`): the inputs an FMU is given and the
  outputs it must report, computed by the core library, never by an FMU. The plant and controller
  traces come from a reference-simulator run (:func:`quav_ftc.core.simulator.simulate`) of the paper
  scenario shortened to :data:`SHORT_DURATION` with its disturbance window and fault onset moved
  inside; the scenario traces evaluate the paper scenarios on a coarse grid over their full 50 s.
- **Host sensitivity** (:func:`measure`: :func:`host_runs`, :func:`choose_tolerances`): other hosts do not call
  an FMU exactly as ``quav-ftc fmu-test`` does. fmusim and FMPy's ``simulate_fmu`` pass
  ``h = t[k+1] - t[k]``, one ulp away from 1 ms on most steps, and fmusim prints 16 significant
  digits; the Compliance Checker passes the exact ``h`` but adds it to its time, so its
  communication points drift off the grid and it interpolates the recorded inputs there. The FMU is
  run in FMPy under each of these call sequences (:data:`HOST_MODELS`, plus random one-ulp step
  jitter) and the largest departure from the exact run is its sensitivity; a trace's tolerances
  cover it :data:`MARGIN` times over.
- **Evidence** (:func:`write_evidence`): per FMU ``<Model>/<Model>.fmu``, ``<Model>_in.csv``,
  ``<Model>_ref.csv`` (at most 10 variables), ``<Model>_ref.opt`` and ``ReadMe.md``, the files the
  FMI cross-check rules ask of an exporting tool, and ``<Model>_replay.lua`` for OMSimulator (whose
  command line reads no input file), from the trace of the FMU's default parameters
  (the cross-check rules have no place for parameter values, and the Compliance Checker can set
  none: a parameter in its input file is set again before every step, which the FMU refuses).
"""

from __future__ import annotations

import dataclasses
import shutil
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

import numpy as np

from quav_ftc.core.controllers import make_controller
from quav_ftc.core.presets import get_preset
from quav_ftc.core.scenario_file import paper_scenario
from quav_ftc.core.simulator import simulate
from quav_ftc.core.vocabulary import ATTITUDE_REFERENCE_NAMES, CONTROL_NAMES, STATE_NAMES
from quav_ftc.cosim.regression import FmuRunner, Trace, write_trace
from quav_ftc.cosim.values import parse_value
from quav_ftc.fmus.build import CONTROLLER_FMU, PLANT_FMU, SCENARIO_FMU, build_fmus
from quav_ftc.fmus.interface import DISTURBANCE_NAMES, EFFECTIVENESS_NAMES, ESO_INPUT_NAMES, ESO_NAMES, REFERENCE_NAMES

# ---------------------------------------------------------------------------- traces from the core
#: The closed-loop traces: length [s], disturbance window and fault onset squeezed into it.
SHORT_DURATION, SHORT_DISTURBANCE, SHORT_ONSET = 0.5, (0.1, 0.3), 0.2
#: Communication step of the scenario traces [s] (the FMU serves the same table as the simulator).
SCENARIO_TRACE_STEP = 0.1


@dataclasses.dataclass(frozen=True)
class TraceSpec:
    """One trace: which FMU, with which parameters, from which core run.

    Attributes
    ----------
    name : str
        The trace's name (its files are ``<name>_inputs.csv`` and ``<name>_reference.csv``).
    fmu : str
        The FMU it tests (a name of :mod:`quav_ftc.fmus.build`).
    description : str
    parameters : dict
        ``{name: value}`` the FMU is given (values as text or numbers; each is read as its
        variable's type from the modelDescription).
    preset, controller, fault_case : str
        The core run the trace comes from.
    """

    name: str
    fmu: str
    description: str
    parameters: dict
    preset: str = ""
    controller: str = ""
    fault_case: str = "time_varying"


TRACES = (
    TraceSpec("plant_paper", PLANT_FMU, "paper coupling driven by a cc2/paper closed loop, time-varying fault",
              {}, preset="paper", controller="cc2"),
    TraceSpec("plant_rigid_body", PLANT_FMU, "rigid_body coupling driven by an adrc/rigid_body closed loop, "
              "constant fault", {"coupling": "rigid_body"}, preset="rigid_body", controller="adrc",
              fault_case="constant"),
    TraceSpec("controller_cc2_paper", CONTROLLER_FMU, "cc2 with the paper preset, time-varying fault",
              {"controller": "cc2", "preset": "paper"}, preset="paper", controller="cc2"),
    TraceSpec("controller_cc1_paper", CONTROLLER_FMU, "cc1 with the paper preset, constant fault",
              {"controller": "cc1", "preset": "paper"}, preset="paper", controller="cc1", fault_case="constant"),
    TraceSpec("controller_adrc_rigid_body", CONTROLLER_FMU, "adrc with the rigid_body preset, "
              "time-varying fault", {"controller": "adrc", "preset": "rigid_body"}, preset="rigid_body",
              controller="adrc"),
    TraceSpec("scenario_constant", SCENARIO_FMU, "the paper's constant-fault scenario over 50 s",
              {"fault_case": "constant"}, fault_case="constant"),
    TraceSpec("scenario_time_varying", SCENARIO_FMU, "the paper's time-varying-fault scenario over 50 s",
              {"fault_case": "time_varying"}, fault_case="time_varying"),
)


def trace_spec(name: str) -> TraceSpec:
    """The :data:`TRACES` entry called ``name``."""
    for spec in TRACES:
        if spec.name == name:
            return spec
    raise ValueError(f"no trace {name!r}; the traces are {[spec.name for spec in TRACES]}")


def short_scenario(fault_case: str):
    """The paper scenario shortened to :data:`SHORT_DURATION` with its events moved inside it."""
    base = paper_scenario(fault_case)
    start, end = SHORT_DISTURBANCE
    return dataclasses.replace(
        base, name=f"{base.name}_short", duration=SHORT_DURATION,
        disturbances=dataclasses.replace(base.disturbances, start=start, end=end),
        faults=dataclasses.replace(base.faults, onset=SHORT_ONSET),
    )


def short_scenario_parameters() -> dict:
    """The Scenario FMU parameters that reproduce :func:`short_scenario` (for closed-loop checks)."""
    start, end = SHORT_DISTURBANCE
    return {"duration": SHORT_DURATION, "disturbance_start": start, "disturbance_end": end,
            "fault_onset": SHORT_ONSET}


def _closed_loop(spec: TraceSpec):
    result = simulate(short_scenario(spec.fault_case), spec.preset, spec.controller)
    if result.status != "ok":
        raise RuntimeError(f"trace {spec.name}: the core run {spec.preset}/{spec.controller} {result.status}: "
                           f"{result.message}")
    return result


def trace_columns(spec: TraceSpec) -> tuple[np.ndarray, dict, dict]:
    """``(t, inputs, reference)`` of one trace, from the core.

    Returns
    -------
    t : numpy.ndarray (N,)
        The communication points.
    inputs, reference : dict
        FMI variable name -> numpy.ndarray (N,): the inputs for the step from each ``t[k]``, the
        outputs at each ``t[k]`` (after initialisation for the first row).
    """
    if spec.fmu == SCENARIO_FMU:
        scenario = paper_scenario(spec.fault_case)
        t = np.arange(round(scenario.duration / SCENARIO_TRACE_STEP) + 1) * SCENARIO_TRACE_STEP
        rows = [np.concatenate([scenario.reference(tk).ravel(), scenario.effectiveness(tk), scenario.disturbance(tk)])
                for tk in t]
        names = REFERENCE_NAMES + EFFECTIVENESS_NAMES + DISTURBANCE_NAMES
        return t, {}, dict(zip(names, np.array(rows).T))
    result = _closed_loop(spec)
    t = result.t
    if spec.fmu == PLANT_FMU:
        inputs = np.hstack([result.control, result.effectiveness, result.disturbance])
        return (t, dict(zip(CONTROL_NAMES + EFFECTIVENESS_NAMES + DISTURBANCE_NAMES, inputs.T)),
                dict(zip(STATE_NAMES, result.state.T)))
    scenario = short_scenario(spec.fault_case)
    reference = scenario.reference_trace(t).reshape(t.size, 12)
    inputs = np.hstack([result.state, reference])
    samples = _controller_samples(spec, result, reference)
    # the output at t[k+1] is the sample computed at t[k]; after initialisation it is the first sample
    reported = np.vstack([samples[:1], samples[:-1]])
    names = CONTROL_NAMES + ATTITUDE_REFERENCE_NAMES + ESO_NAMES + ESO_INPUT_NAMES
    return t, dict(zip(STATE_NAMES + REFERENCE_NAMES, inputs.T)), dict(zip(names, reported.T))


def _controller_samples(spec: TraceSpec, result, reference: np.ndarray) -> np.ndarray:
    """Every controller output at each sample: the core controller replayed on the run's inputs.

    The replay also yields what the ESOs were fed (not kept in a SimulationResult); its controls
    must equal the run's, which checks that the replay is the run.
    """
    controller = make_controller(spec.controller, get_preset(spec.preset))
    controller.reset(result.state[0])
    rows = []
    for x, r in zip(result.state.tolist(), reference.tolist()):
        u, theta_d, phi_d, eso, fed = controller.step(x, [r[0:3], r[3:6], r[6:9], r[9:12]])
        rows.append(u + [theta_d, phi_d] + eso + fed)
    samples = np.array(rows)
    if not np.array_equal(samples[:, :7], result.control):
        raise RuntimeError(f"trace {spec.name}: replaying the core controller did not reproduce the run's controls")
    return samples


def traces_of(spec: TraceSpec) -> tuple[Trace, Trace]:
    """``(inputs, reference)`` of one trace as :class:`~quav_ftc.cosim.regression.Trace` objects (not written)."""
    t, inputs, reference = trace_columns(spec)
    return Trace(Path(f"{spec.name}_inputs.csv"), t, inputs), Trace(Path(f"{spec.name}_reference.csv"), t, reference)


# ---------------------------------------------------------------------------- host sensitivity
#: How the other hosts call an FMU on recorded inputs, each reproduced in FMPy by :func:`host_runs`.
HOST_MODELS = {
    "differences": "h[k] = t[k+1] - t[k] on the grid points, inputs of row k (fmusim, FMPy simulate_fmu)",
    "differences_16_digits": "the same, outputs printed with 16 significant digits (fmusim's %.16g)",
    "accumulated_time": "exact h added to the host's time, inputs interpolated linearly there, last step to the "
                        "stop time (the FMU Compliance Checker)",
    "ulp_jitter": "h[k] one ulp above or below h at random, 5 seeds (any host computing h its own way)",
}
#: Seeds of the random one-ulp step jitter.
JITTER_SEEDS = (0, 1, 2, 3, 4)
#: Every sample of a trace passes with this factor to spare over the largest deviation of any host model.
#: The models are single realisations of rounding, and realisations of one kind spread about tenfold
#: (cc2: 1.2e-9 to 9.6e-9 over the jitter seeds, 1.6e-8 for the Checker's drift), so 100 leaves ten
#: times that spread for a host that rounds its own way; a real change of the core or of a parameter
#: moves the traces by orders of magnitude more (tests/fmus/test_fmu_traces.py).
MARGIN = 100.0
#: The candidate tolerances: 1, 2 and 5 times each power of ten from 1e-16 to 5e-3.
_GRID = tuple(m * 10.0 ** e for e in range(-16, -2) for m in (1.0, 2.0, 5.0))


def _accumulated_time(t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The Compliance Checker's communication points and steps for a stop time ``t[-1]`` and step ``t[1] - t[0]``.

    Its loop (FMUComplianceChecker, fmi2_cs_sim.c) adds the step to its time and shortens the last
    step to end on the stop time (the FMUs can handle a variable step size).
    """
    h, stop = t[1] - t[0], t[-1]
    times, steps = [t[0]], []
    current = t[0]
    while current < stop:
        following = current + h
        step = h
        if following > stop - 1e-3 * h:
            step, following = stop - current, stop
        steps.append(step)
        times.append(following)
        current = following
    return np.array(times), np.array(steps)


def _interpolated(inputs: Trace, times: np.ndarray) -> dict:
    """The inputs at ``times`` as the Compliance Checker interpolates them (fmi2_input_reader.c)."""
    t = inputs.time
    columns = {}
    upper = np.clip(np.searchsorted(t, times, side="left"), 1, t.size - 1)
    lower = upper - 1
    weight = (times - t[lower]) / (t[upper] - t[lower])
    for name, values in inputs.columns.items():
        mixed = values[lower] * (1.0 - weight) + values[upper] * weight
        mixed = np.where(times <= t[0], values[0], mixed)
        columns[name] = np.where(times >= t[-1], values[-1], mixed)
    return columns


def _jittered(t: np.ndarray, seed: int) -> np.ndarray:
    h = t[1] - t[0]
    choice = np.random.default_rng(seed).integers(-1, 2, size=t.size - 1)
    return np.where(choice < 0, np.nextafter(h, 0.0), np.where(choice > 0, np.nextafter(h, np.inf), h))


def _printed(values: np.ndarray, digits: int) -> np.ndarray:
    return np.vectorize(lambda v: float(f"{v:.{digits}g}"))(values)


def host_runs(fmu, inputs: Trace, outputs: list, parameters: dict | None = None) -> dict:
    """The FMU's ``outputs`` under the exact call sequence and under each host model, in FMPy.

    Parameters
    ----------
    fmu : path-like
        The .fmu.
    inputs : Trace
        The recorded inputs (a uniform grid).
    outputs : list of str
        Output names, the columns of every returned array.
    parameters : dict, optional
        As for :meth:`quav_ftc.cosim.regression.FmuRunner.run`.

    Returns
    -------
    dict
        ``"exact"`` (what ``quav-ftc fmu-test`` does) and one entry per model of :data:`HOST_MODELS`
        (``ulp_jitter_<seed>`` per seed): name -> numpy.ndarray (N, len(outputs)), row k at the
        k-th communication point of that host.
    """
    t = inputs.time
    runs = {}
    with FmuRunner(fmu) as runner:
        def run(trace, steps):
            return runner.run(trace, outputs, parameters, steps=steps)

        runs["exact"] = run(inputs, "grid")
        runs["differences"] = run(inputs, "differences")
        runs["differences_16_digits"] = _printed(runs["differences"], 16)
        times, steps = _accumulated_time(t)
        if times.size != t.size:
            raise RuntimeError(f"the Compliance Checker's loop would make {times.size} points of {t.size}")
        runs["accumulated_time"] = run(Trace(inputs.path, times, _interpolated(inputs, times)), steps)
        for seed in JITTER_SEEDS:
            runs[f"ulp_jitter_{seed}"] = run(inputs, _jittered(t, seed))
    return runs


@dataclasses.dataclass(frozen=True)
class Sensitivity:
    """How far the host models move one trace's outputs, and the tolerances chosen from it.

    Attributes
    ----------
    deviation : numpy.ndarray (N, channels)
        Per sample, the largest ``|host - exact|`` over the host models.
    worst_model, worst_channel : str
    worst_time, worst_deviation, worst_value : float
        Where the largest deviation is, and the exact value there.
    relative_to_peak : float
        The largest deviation of any channel relative to that channel's peak ``max |reference|``.
    rtol, atol : float
        The chosen tolerances (:func:`choose_tolerances`).
    margin : float
        The smallest ``(atol + rtol |reference|) / deviation`` over the samples (at least :data:`MARGIN`).
    """

    deviation: np.ndarray
    worst_model: str
    worst_channel: str
    worst_time: float
    worst_deviation: float
    worst_value: float
    relative_to_peak: float
    rtol: float
    atol: float
    margin: float

    def record(self) -> dict:
        """The numbers for the manifest and the ReadMe (JSON types)."""
        return {"worst_deviation": self.worst_deviation, "worst_model": self.worst_model,
                "worst_channel": self.worst_channel, "worst_time": self.worst_time, "worst_value": self.worst_value,
                "relative_to_peak": self.relative_to_peak,
                # infinite when no host model moves any sample: JSON has no infinity
                "margin": self.margin if np.isfinite(self.margin) else None, "required_margin": MARGIN}


def host_deviation(runs: dict) -> tuple[np.ndarray, np.ndarray]:
    """``(deviation, model)``: per sample the largest ``|run - exact|`` over the host runs, and that run's index."""
    exact = runs["exact"]
    models = [name for name in runs if name != "exact"]
    stacked = np.stack([np.abs(runs[name] - exact) for name in models])
    return stacked.max(axis=0), stacked.argmax(axis=0)


def choose_tolerances(reference: np.ndarray, deviation: np.ndarray, margin: float = MARGIN) -> tuple[float, float]:
    """The tightest ``(rtol, atol)`` on the 1-2-5 grid that passes every sample ``margin`` times over.

    Parameters
    ----------
    reference : numpy.ndarray (N, channels)
        The reference values.
    deviation : numpy.ndarray (N, channels)
        The host models' deviations (:func:`host_deviation`).
    margin : float

    Returns
    -------
    (float, float)
        Among the pairs of the grid with ``atol + rtol |reference| >= margin * deviation`` at every
        sample, the one whose band at each channel's peak, relative to that peak
        (``atol / peak + rtol``), is narrowest on geometric average over the channels (ties: the
        smaller atol); rtol may be 0. One scalar pair cannot be tight on channels whose peaks
        differ by five orders of magnitude (the controller's ``Z2_psi`` peaks at 0.05, its
        ``eso_input_phi`` at 3300): the geometric mean weighs every channel alike, where the
        narrowest band on the largest or the smallest channel alone would loosen all the others.

    Raises
    ------
    ValueError
        No pair of the grid (up to 5e-3) covers the deviations.
    """
    peaks = np.abs(reference).max(axis=0)
    peaks = peaks[peaks > 0] if np.any(peaks > 0) else np.ones(1)
    needed = margin * deviation
    magnitude = np.abs(reference)
    best = None
    # rtol may be 0 (a purely absolute band); atol may not, so that a sample the hosts leave exact
    # at 0 still has a band in a host that rounds differently
    for rtol in (0.0, *_GRID):
        rest = float(np.max(needed - rtol * magnitude))
        atol = next((a for a in _GRID if a >= rest), None)
        if atol is None:
            continue
        key = (float(np.mean(np.log(atol / peaks + rtol))), atol)
        if best is None or key < best[0]:
            best = (key, rtol, atol)
    if best is None:
        raise ValueError(f"no tolerance up to {_GRID[-1]:g} covers {margin:g} times a deviation of "
                         f"{float(deviation.max()):g}")
    return best[1], best[2]


def measure(fmu, inputs: Trace, reference: Trace, parameters: dict | None = None) -> Sensitivity:
    """Run the FMU under every host model (:func:`host_runs`) and choose the trace's tolerances.

    The exact run must reproduce the reference bit for bit: the deviations are then the hosts' alone.

    Parameters
    ----------
    fmu : path-like
        The .fmu.
    inputs, reference : Trace
        The trace (:func:`traces_of`, or read with :func:`quav_ftc.cosim.regression.read_trace`).
    parameters : dict, optional
        ``{name: value}`` the FMU is given, each read as its variable's type.

    Returns
    -------
    Sensitivity

    Raises
    ------
    ValueError
        The exact run differs from the reference (the FMU or the core changed: regenerate the traces,
        or the FMU is not this quav-ftc's).
    """
    runs = host_runs(fmu, inputs, reference.names, parameters)
    expected = np.column_stack(list(reference.columns.values()))
    if not np.array_equal(runs["exact"], expected):
        worst = float(np.max(np.abs(runs["exact"] - expected)))
        raise ValueError(f"{fmu}: does not reproduce the core's trace {reference.path.stem} exactly (largest "
                         f"difference {worst:.3g}): the FMU and this quav-ftc's core disagree")
    deviation, model = host_deviation(runs)
    rtol, atol = choose_tolerances(expected, deviation)
    k, j = np.unravel_index(int(np.argmax(deviation)), deviation.shape)
    peaks = np.abs(expected).max(axis=0)
    allowed = atol + rtol * np.abs(expected)
    spare = np.where(deviation > 0, allowed / np.where(deviation > 0, deviation, 1.0), np.inf)
    models = [name for name in runs if name != "exact"]
    relative = deviation / np.where(peaks > 0, peaks, 1.0)
    return Sensitivity(deviation=deviation, worst_model=models[int(model[k, j])], worst_channel=reference.names[j],
                       worst_time=float(reference.time[k]), worst_deviation=float(deviation[k, j]),
                       worst_value=float(expected[k, j]), relative_to_peak=float(relative.max()),
                       rtol=rtol, atol=atol, margin=float(spare.min()))


# ---------------------------------------------------------------------------- parameter values for other hosts
def _enumeration_value(variable, value) -> int:
    items = list(getattr(variable.declaredType, "items", None) or ())
    text = str(value).strip()
    for item in items:
        if item.name == text:
            return int(item.value)
    try:
        return int(text)
    except ValueError:
        names = [item.name for item in items]
        raise ValueError(f"{variable.name} = {value!r}: not an item of its enumeration {names}") from None


def host_value_text(variable, value) -> str:
    """The text a C host takes for ``value`` of the FMU variable ``variable`` (fmusim's ``--start-value``).

    The type comes from the modelDescription (an FMPy ``ModelVariable``): an Enumeration (the
    FMUs' selectors such as ``controller``) is passed by its item's value, whether ``value`` names
    the item or gives its value.

    Parameters
    ----------
    variable : fmpy.model_description.ModelVariable
    value : str, float, int or bool
        The value as a trace's parameters give it (an Enumeration by item name or value).

    Raises
    ------
    ValueError
        ``value`` is not a value of the variable's type.
    """
    kind = variable.type
    if kind == "Enumeration":
        return str(_enumeration_value(variable, value))
    typed = parse_value(kind, value)
    if kind == "Boolean":
        return "true" if typed else "false"
    return repr(typed) if kind == "Real" else str(typed)


def is_start_value(variable, value) -> bool:
    """Whether ``value`` equals the start value ``variable`` declares in the modelDescription (by its type)."""
    if variable.start is None:
        return False
    if variable.type == "Enumeration":
        return _enumeration_value(variable, value) == _enumeration_value(variable, variable.start)
    return parse_value(variable.type, value) == parse_value(variable.type, variable.start)


# ---------------------------------------------------------------------------- evidence in the cross-check layout
#: FMU -> (the trace of its default parameters, the at most 10 variables of its ``_ref.csv``).
EVIDENCE = {
    PLANT_FMU: ("plant_paper", ("X", "Y", "Z", "theta", "phi", "psi", "X_dot", "Y_dot", "Z_dot", "psi_dot")),
    CONTROLLER_FMU: ("controller_cc2_paper",
                     ("U1", "U_X", "U_Y", "U_Z", "U_theta", "U_phi", "U_psi", "theta_d", "phi_d", "Z3_Z")),
    SCENARIO_FMU: ("scenario_constant",
                   ("X_ref", "Y_ref", "Z_ref", "psi_ref", "rho_X", "rho_theta", "F_X", "F_Y", "F_Z", "F_psi")),
}
#: The FMI cross-check rules' limit on a CSV file [bytes].
CSV_LIMIT = 1_000_000


@dataclasses.dataclass(frozen=True)
class Evidence:
    """What :func:`write_evidence` wrote for one FMU.

    Attributes
    ----------
    model : str
        The model name (FMU file stem and folder).
    folder : pathlib.Path
    spec : TraceSpec
        The trace it comes from.
    sensitivity : Sensitivity
        The host models' deviations and the tolerances (RelTol, AbsTol of the ``_ref.opt``).
    start, stop, step : float
        StartTime, StopTime, StepSize.
    input_names : tuple of str
        The columns of ``_in.csv`` (every input of the FMU; empty: no ``_in.csv``).
    """

    model: str
    folder: Path
    spec: TraceSpec
    sensitivity: Sensitivity
    start: float
    stop: float
    step: float
    input_names: tuple = ()

    def file(self, suffix: str) -> Path:
        """``<folder>/<model><suffix>``, e.g. ``file("_ref.csv")``."""
        return self.folder / f"{self.model}{suffix}"

    @property
    def has_inputs(self) -> bool:
        return bool(self.input_names)


def write_cross_check_csv(path, t: np.ndarray, columns: dict) -> Path:
    """A CSV by the FMI cross-check rules: names quoted on line 1, ``time`` first, numbers with 17 digits.

    Parameters
    ----------
    path : path-like
    t : numpy.ndarray (N,)
    columns : dict
        FMI variable name -> numpy.ndarray (N,).

    Returns
    -------
    pathlib.Path

    Raises
    ------
    ValueError
        The file exceeds the rules' 1 MB.
    """
    path = write_trace(path, t, columns, quoted=True)
    if path.stat().st_size > CSV_LIMIT:
        raise ValueError(f"{path}: {path.stat().st_size} bytes, over the cross-check rules' limit of {CSV_LIMIT}")
    return path


def _lua_string(text: str) -> str:
    return '"' + str(text).replace("\\", "\\\\").replace('"', '\\"') + '"'


def _lua_value(kind: str, text: str) -> str:
    if kind == "String":
        return _lua_string(text)
    if kind == "Boolean":
        return "true" if text == "true" else "false"
    return text


#: How the OMSimulator script sets a parameter, by FMI type.
_OMS_SETTERS = {"Real": "oms_setReal", "Integer": "oms_setInteger", "Enumeration": "oms_setInteger",
                "Boolean": "oms_setBoolean", "String": "oms_setString"}


def omsimulator_script(fmu, outputs, result_csv, *, inputs_csv=None, start=0.0, stop=1.0, step=1e-3,
                       parameters=()) -> str:
    """A Lua script that replays recorded inputs into one FMU with OMSimulator and writes its outputs.

    OMSimulator's command line takes no input file; its Lua interface does. The script reads the
    inputs CSV (``time`` then input names, quoted or not), and for each row k sets the inputs of
    row k and makes one step of the fixed step size (``oms_stepUntil`` half a step short of the next
    row's time: OMSimulator steps while its own time, a sum of steps, is below the target, and with
    the next row's time itself it made two steps wherever the sum rounded below it), writing every
    output after initialisation and after each step with 17 significant digits. Without an inputs
    file it steps on the grid ``start + k * step`` up to ``stop``.

    Parameters
    ----------
    fmu, result_csv, inputs_csv : str or path-like
        Paths as the script will see them (relative to OMSimulator's working directory, or absolute).
    outputs : iterable of str
    start, stop, step : float
    parameters : iterable of (str, str, str)
        ``(FMI type, name, value text)`` set before instantiation (:func:`host_value_text`).

    Returns
    -------
    str
        The script; run it with ``OMSimulator script.lua``.
    """
    setters = "\n".join(f'{_OMS_SETTERS[kind]}("m.root.F.{name}", {_lua_value(kind, value)})'
                        for kind, name, value in parameters)
    names = ", ".join(_lua_string(name) for name in outputs)
    inputs = _lua_string(inputs_csv) if inputs_csv is not None else "nil"
    return f'''-- Replays recorded inputs into one FMU with OMSimulator (written by quav-ftc conformance).
-- Run: OMSimulator <this file>   (from the folder the paths below are relative to)
local fmu, inputs_csv, result_csv = {_lua_string(fmu)}, {inputs}, {_lua_string(result_csv)}
local outputs = {{{names}}}
local start, stop, step = {float(start)!r}, {float(stop)!r}, {float(step)!r}

local function fields(line)
  local cells = {{}}
  for cell in string.gmatch((line:gsub("\\r$", "")), "[^,]+") do cells[#cells + 1] = (cell:gsub('^"(.*)"$', "%1")) end
  return cells
end
local header, rows = {{"time"}}, {{}}
if inputs_csv then
  local file = assert(io.open(inputs_csv, "r"))
  header = fields(file:read("*l"))
  for line in file:lines() do
    local row = fields(line)
    if #row > 0 then
      for i = 1, #row do row[i] = tonumber(row[i]) end
      rows[#rows + 1] = row
    end
  end
  file:close()
else
  -- integer step counting, as a fixed-step master does it
  for k = 0, math.floor((stop - start) / step + 0.5) do rows[#rows + 1] = {{start + k * step}} end
end

oms_setTempDirectory(".")
oms_newModel("m")
oms_addSystem("m.root", oms_system_wc)
oms_addSubModel("m.root.F", fmu)
oms_setResultFile("m", "")
oms_setStartTime("m", rows[1][1])
oms_setStopTime("m", rows[#rows][1])
oms_setFixedStepSize("m.root", rows[2][1] - rows[1][1])
{setters}
oms_instantiate("m")
local function set_inputs(row)
  for i = 2, #header do oms_setReal("m.root.F." .. header[i], row[i]) end
end
set_inputs(rows[1])
oms_initialize("m")
local result = assert(io.open(result_csv, "w"))
local quoted = {{'"time"'}}
for i = 1, #outputs do quoted[#quoted + 1] = '"' .. outputs[i] .. '"' end
result:write(table.concat(quoted, ",") .. "\\n")
local function write_row(time)
  local cells = {{string.format("%.17g", time)}}
  for i = 1, #outputs do cells[#cells + 1] = string.format("%.17g", oms_getReal("m.root.F." .. outputs[i])) end
  result:write(table.concat(cells, ",") .. "\\n")
end
write_row(rows[1][1])
for k = 1, #rows - 1 do
  set_inputs(rows[k])
  -- OMSimulator steps its fixed step while its own time (a sum of steps) is below the target, so a
  -- target half a step short of the next row makes exactly one step whichever way the sum rounds
  oms_stepUntil("m", rows[k + 1][1] - 0.5 * (rows[k + 1][1] - rows[k][1]))
  write_row(rows[k + 1][1])
end
result:close()
oms_terminate("m")
oms_delete("m")
'''


def _check_default_parameters(spec: TraceSpec, runner: FmuRunner) -> None:
    """The evidence replays the FMU with its start values: the trace's parameters must be those."""
    for name, value in spec.parameters.items():
        variable = runner.variables.get(name)
        if variable is None or not is_start_value(variable, value):
            start = None if variable is None else variable.start
            raise ValueError(f"{runner.path}: {name} starts at {start!r}, but the evidence trace {spec.name} "
                             f"needs {value!r} (the cross-check and its tools replay an FMU with its start values)")


def _ref_opt(start: float, stop: float, step: float, rtol: float, atol: float) -> str:
    # the rules' required elements, then two optional ones; no SolverType: FMPy's reader
    # (fmpy.util.read_ref_opt_file) takes every "Name, value" line as a number and fails on its text
    return (f"StartTime, {start!r}\nStopTime, {stop!r}\nStepSize, {step!r}\nRelTol, {rtol!r}\nAbsTol, {atol!r}\n"
            f"OutputIntervalLength, {step!r}\n")


def _fmu_source(fmus_dir, model: str, destination: Path) -> Path:
    if fmus_dir is None:
        return build_fmus(destination, names=[model], standalone=True)[model]
    source = Path(fmus_dir) / f"{model}.fmu"
    if not source.is_file():
        raise ValueError(f"{source}: FMU not found (--fmus must hold {', '.join(f'{m}.fmu' for m in EVIDENCE)})")
    target = destination / f"{model}.fmu"
    if source.resolve() != target.resolve():
        shutil.copyfile(source, target)
    return target


def write_evidence(out_dir, fmus_dir=None, models=None) -> dict:
    """Write the conformance evidence of each FMU into ``out_dir/<Model>/`` (module docstring).

    Parameters
    ----------
    out_dir : path-like
        The folder of the model folders (created). For the cross-check repository it is
        ``fmus/2.0/cs/linux64/quav-ftc/<version>``.
    fmus_dir : path-like, optional
        A folder with ``<Model>.fmu`` of each FMU, copied in; default: the FMUs are built standalone
        into the model folders.
    models : iterable of str, optional
        A subset of :data:`EVIDENCE` (default: all three).

    Returns
    -------
    dict of str to Evidence

    Raises
    ------
    ValueError
        A missing FMU, a trace parameter that is not the FMU's start value, an FMU that does not
        reproduce the core's trace exactly (not this quav-ftc's FMU), or a CSV over 1 MB.
    quav_ftc.errors.UserError
        An FMU that cannot be read or instantiated (from :class:`~quav_ftc.cosim.regression.FmuRunner`).
    """
    out = Path(out_dir)
    written = {}
    for model in (tuple(EVIDENCE) if models is None else tuple(models)):
        trace_name, ref_names = EVIDENCE[model]
        spec = trace_spec(trace_name)
        folder = out / model
        folder.mkdir(parents=True, exist_ok=True)
        fmu = _fmu_source(fmus_dir, model, folder)
        with FmuRunner(fmu) as runner:
            identifier = runner.description.coSimulation.modelIdentifier
            if identifier != model:
                raise ValueError(f"{fmu}: its model identifier is {identifier!r}, not {model!r}")
            _check_default_parameters(spec, runner)
        inputs, reference = traces_of(spec)
        # every input of the FMU in its order: one the trace does not drive (the Plant's rotor inputs on a paper
        # or rigid_body trace) holds its start value
        inputs = Trace(inputs.path, inputs.time, {
            v.name: inputs.columns[v.name] if v.name in inputs.columns else np.full(inputs.time.size, float(v.start))
            for v in runner.description.modelVariables if v.causality == "input"})
        sensitivity = measure(fmu, inputs, reference, {})
        t = reference.time
        step = float(t[1] - t[0])
        evidence = Evidence(model, folder, spec, sensitivity, float(t[0]), float(t[-1]), step, tuple(inputs.names))
        if evidence.has_inputs:
            write_cross_check_csv(evidence.file("_in.csv"), t, inputs.columns)
        else:
            # a folder written over keeps no input file the FMU has no inputs for
            evidence.file("_in.csv").unlink(missing_ok=True)
        write_cross_check_csv(evidence.file("_ref.csv"), t, {name: reference.columns[name] for name in ref_names})
        evidence.file("_ref.opt").write_text(_ref_opt(evidence.start, evidence.stop, step, sensitivity.rtol,
                                                      sensitivity.atol), encoding="utf-8")
        evidence.file("_replay.lua").write_text(omsimulator_script(
            f"{model}.fmu", ref_names, f"{model}_out.csv",
            inputs_csv=f"{model}_in.csv" if evidence.has_inputs else None, start=evidence.start, stop=evidence.stop,
            step=step), encoding="utf-8")
        (folder / "ReadMe.md").write_text(readme(evidence, runner.description, ref_names), encoding="utf-8")
        written[model] = evidence
    return written


def _version() -> str:
    try:
        return version("quav-ftc")
    except PackageNotFoundError:  # a checkout run without installing: still say which code wrote it
        return "unknown"


def readme(evidence: Evidence, description, ref_names) -> str:
    """The ``ReadMe.md`` of one model folder: what it holds, how it was made, how to replay and compare it.

    Parameters
    ----------
    evidence : Evidence
    description : fmpy.model_description.ModelDescription
        The FMU's model description (for its GUID, description, inputs and outputs).
    ref_names : sequence of str
        The variables of ``_ref.csv``.
    """
    m, s, spec = evidence.model, evidence.sensitivity, evidence.spec
    start, stop, step = evidence.start, evidence.stop, evidence.step
    rtol, atol = s.rtol, s.atol
    n_inputs = sum(v.causality == "input" for v in description.modelVariables)
    n_outputs = sum(v.causality == "output" for v in description.modelVariables)
    kind = ("linked: it starts the Python that built it and runs only where that is installed"
            if description.coSimulation.needsExecutionTool else
            "standalone: it carries its Python runtime and runs on x86-64 Linux without Python")
    rows = 1 + round((stop - start) / step)
    outputs = "[" + ", ".join(repr(name) for name in ref_names) + "]"
    if evidence.has_inputs:
        inputs_row = (f"| `{m}_in.csv` | its {n_inputs} inputs at each communication point: row k is what it is "
                      f"given for the step from t[k] |\n")
        fmpy_input, fmusim_input, check_input = f', input=read_csv("{m}_in.csv")', f" --input-file {m}_in.csv", \
            f" -i {m}_in.csv"
        oms_cli = ("OMSimulator's command line reads no input file; the script drives the FMU through its Lua "
                   "interface (`oms_setReal` of row k, `oms_stepUntil` the next time).")
    else:
        inputs_row = ""
        fmpy_input = fmusim_input = check_input = ""
        oms_cli = (f"The FMU has no inputs, so the command line replays it too: `OMSimulator {m}.fmu --mode=cs "
                   f"--startTime={start!r} --stopTime={stop!r} --stepSize={step!r} --resultFile={m}_out.mat` (the "
                   ".mat result has every digit; a .csv result prints 12 significant digits, which the tolerance "
                   "does not cover).")
    models = "\n".join(f"- `{name}`: {text}" for name, text in HOST_MODELS.items())
    made_of = "The inputs and the reference" if evidence.has_inputs else "The reference values"
    source = (f"the core's reference simulator, {spec.controller}/{spec.preset}, fault case {spec.fault_case}"
              if spec.controller else f"the core scenario, fault case {spec.fault_case}")
    parameters = ", ".join(f"{name} = {value}" for name, value in spec.parameters.items())
    return f"""# {m}: conformance evidence (quav-ftc {_version()})

## What

`{m}.fmu` (GUID `{description.guid}`) is an FMI 2.0 co-simulation FMU of quav-ftc {_version()}, {kind}.
{description.description}

This folder holds, in the layout of the FMI cross-check repository, a run of it from recorded
inputs and the outputs it must report:

| file | holds |
|---|---|
| `{m}.fmu` | the FMU |
{inputs_row}| `{m}_ref.csv` | {len(ref_names)} of its {n_outputs} outputs at each communication point (row 0 after initialisation, then after the step ending there) |
| `{m}_ref.opt` | StartTime {start!r}, StopTime {stop!r}, StepSize {step!r}, RelTol {rtol!r}, AbsTol {atol!r} |
| `{m}_replay.lua` | the replay in OMSimulator |

{rows} communication points, every {step!r} s from {start!r} s to {stop!r} s.

## How it was made

By `quav-ftc conformance --out DIR` (quav-ftc {_version()}). {made_of} come from the core
library, not from the FMU: the trace `{spec.name}` ({spec.description}; {source}). The FMU runs with the start
values of all its parameters ({parameters or 'the trace sets none'}): the cross-check rules have no
place for parameter values, and the Compliance Checker can set none (a parameter in its input
file is set again before every step, which FMI 2.0 forbids and the FMU refuses). In FMPy,
called with the exact step {step!r} s, it reproduces the reference exactly (error 0).

## Tolerance

A sample passes when `|value - reference| <= AbsTol + RelTol * |reference|`. Other hosts do not call
the FMU exactly as `quav-ftc fmu-test` does, and these tolerances are measured to cover that. The
FMU was run in FMPy under each of these call sequences:

{models}

The largest deviation from the exact run, over all {n_outputs} outputs, is {s.worst_deviation:.3g} ({s.worst_model}: `{s.worst_channel}` at
t = {s.worst_time!r} s, value {s.worst_value!r}), {s.relative_to_peak:.2g} of that channel's peak. Every
sample passes {s.margin:.3g} times over (at least {MARGIN:g} is required). Among the 1-2-5 pairs with that
margin, RelTol and AbsTol are the pair whose band, relative to each channel's peak, is narrowest on
geometric average over the outputs.

## How to replay it (from this folder)

FMPy:

```python
import fmpy
from fmpy.util import read_csv, write_csv
result = fmpy.simulate_fmu("{m}.fmu", start_time={start!r}, stop_time={stop!r}, output_interval={step!r}{fmpy_input},
                           output={outputs})
write_csv("{m}_out.csv", result)
```

fmusim (Modelica Reference-FMUs):

```bash
fmusim --interface-type cs --start-time {start!r} --stop-time {stop!r} --output-interval {step!r}{fmusim_input} --output-file {m}_out.csv {m}.fmu
```

FMU Compliance Checker (`-n 0` writes a row at every step; by default it keeps 500):

```bash
fmuCheck.linux64 -k cs -s {stop!r} -h {step!r} -n 0{check_input} -o {m}_out.csv {m}.fmu   # "0 Warning(s)", "0 Error(s)"
```

OMSimulator:

```bash
OMSimulator {m}_replay.lua     # writes {m}_out.csv
```

{oms_cli}

## How to compare

```bash
python3 -c "from quav_ftc.cosim.regression import compare_result; print(compare_result('{m}_out.csv', '{m}_ref.csv', rtol={rtol!r}, atol={atol!r}).summary())"
```

prints `... match ...` or `MISMATCH ...` with the worst channel. It matches each reference row with
the result's row at that time (the Compliance Checker's times drift a few ulps off the grid).
FMPy's cross-check check is coarser: `fmpy.util.validate_result(read_csv('{m}_out.csv'),
read_csv('{m}_ref.csv'))` is the fraction of samples outside a band of 10 % of each signal's range (0
passes).
"""


__all__ = ["CSV_LIMIT", "EVIDENCE", "HOST_MODELS", "JITTER_SEEDS", "MARGIN", "SCENARIO_TRACE_STEP", "SHORT_DISTURBANCE",
           "SHORT_DURATION", "SHORT_ONSET", "TRACES", "Evidence", "Sensitivity", "TraceSpec", "choose_tolerances",
           "host_deviation", "host_runs", "host_value_text", "is_start_value", "measure", "omsimulator_script",
           "readme", "short_scenario", "short_scenario_parameters", "trace_columns", "trace_spec", "traces_of",
           "write_cross_check_csv", "write_evidence"]
