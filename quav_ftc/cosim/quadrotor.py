"""The quadrotor SSP system: wiring, parameter sets generated from the core, results as SimulationResult.

System (``ssp/SystemStructure.ssd``): components ``Scenario`` (Scenario.fmu), ``Controller``
(FaultTolerantController.fmu, annotated as sampled) and ``Plant`` (QuadrotorPlant.fmu); every
connection joins two variables of the same name (docs/fmus.md): Scenario references ->
Controller, Scenario rho/F -> Plant, Controller controls -> Plant, Plant states -> Controller.

Parameter sets (``ssp/parameters/<set>.<Component>.ssv``, generated from the core presets and
the paper scenarios by :func:`parameter_set_files`; groups replace each other because every set
of a group sets the same parameters):

========================  ==========================  ==============================================
group                     sets                        components
========================  ==========================  ==============================================
preset                    ``table1``, ``rigid_body``  Plant (Table 1 values, coupling, x0, RK4 steps)
                                                      and Controller (every gain of the core preset)
controller                ``adrc``, ``cc1``, ``cc2``  Controller
fault case                ``none``, ``constant``,     Scenario (the whole paper scenario of section 4)
                          ``time_varying``
========================  ==========================  ==============================================

The SSD binds one set per component, ``default`` (``default.<Component>.ssv``): the merge of
``table1``, ``cc2`` and ``constant`` (:data:`DEFAULT_SETS`). One binding per component is what
ecos needs: it applies a binding only when asked for its ParameterSet ``name``
(``ecos simulate --parameterSet default``), and the parts of one set share that name.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np

from ..core.params import CHANNELS
from ..core.presets import get_preset
from ..core.result import CONTROL_NAMES, STATE_NAMES, SimulationResult
from ..core.scenario import FAULT_CASES, paper_scenario
from ..core.plant import total_disturbance
from ..fmu_interface import DISTURBANCE_NAMES, EFFECTIVENESS_NAMES, ESO_INPUT_NAMES, ESO_NAMES, REFERENCE_NAMES
from .ssp_files import ssd_text, ssv_text
from .system import ComponentDescription

SYSTEM_NAME = "QuadrotorFTC"
#: Component name -> FMU name (quav_ftc.fmus.FMU_SLAVES).
COMPONENT_FMUS = {"Scenario": "Scenario", "Controller": "FaultTolerantController", "Plant": "QuadrotorPlant"}
#: Parameter-set groups: group -> (sets, components).
GROUPS = {
    "preset": (("table1", "rigid_body"), ("Plant", "Controller")),
    "controller": (("adrc", "cc1", "cc2"), ("Controller",)),
    "fault case": (FAULT_CASES, ("Scenario",)),
}
#: The sets merged into the ``default`` set the SSD binds (one per group).
DEFAULT_SETS = ("table1", "cc2", "constant")
DEFAULT_SET = "default"
#: Core preset behind each preset set.
PRESET_OF_SET = {"table1": "paper", "rigid_body": "rigid_body"}
#: Prefix of the Controller FMU's per-channel gain parameters for each per-channel Preset field (docs/fmus.md).
GAIN_PREFIX = {"eso": "eso", "feedback": "feedback", "linear_eso": "leso", "adrc_law": "adrc"}
#: Preset fields the Controller FMU does not take as parameters (plant side, or the step size).
NOT_CONTROLLER_FIELDS = ("name", "description", "coupling", "sample_time", "plant_substeps", "plant")
#: eq. (37) disturbance slots of the Scenario FMU, in summation order (docs/fmus.md).
DISTURBANCE_SLOTS = (("sign", "sign_sin"), ("cos1", "cos"), ("cos2", "cos"))
STOP_TIME = 50.0
STEP_SIZE = 1e-3
CONTROLLER_OUTPUTS = CONTROL_NAMES + ("theta_d", "phi_d") + ESO_NAMES


def fmu_source(component: str) -> str:
    """Archive path of a component's FMU."""
    return f"resources/{COMPONENT_FMUS[component]}.fmu"


def set_file(set_name: str, component: str) -> str:
    """File name of one component's part of a parameter set."""
    return f"{set_name}.{component}.ssv"


def system_components() -> list:
    """The three components with their connectors and default bindings."""
    bindings = {c: [f"resources/{set_file(DEFAULT_SET, c)}"] for c in COMPONENT_FMUS}
    return [
        ComponentDescription("Scenario", fmu_source("Scenario"), [], list(REFERENCE_NAMES + EFFECTIVENESS_NAMES + DISTURBANCE_NAMES),
                      bindings["Scenario"]),
        ComponentDescription("Controller", fmu_source("Controller"), list(STATE_NAMES + REFERENCE_NAMES), list(CONTROLLER_OUTPUTS),
                      bindings["Controller"], sampled=True),
        ComponentDescription("Plant", fmu_source("Plant"), list(CONTROL_NAMES + EFFECTIVENESS_NAMES + DISTURBANCE_NAMES),
                      list(STATE_NAMES), bindings["Plant"]),
    ]


def system_connections() -> list:
    """Every connection of the loop, as (start element, start connector, end element, end connector)."""
    return ([("Scenario", n, "Controller", n) for n in REFERENCE_NAMES]
            + [("Scenario", n, "Plant", n) for n in EFFECTIVENESS_NAMES + DISTURBANCE_NAMES]
            + [("Controller", n, "Plant", n) for n in CONTROL_NAMES]
            + [("Plant", n, "Controller", n) for n in STATE_NAMES])


def system_ssd() -> str:
    """The text of ssp/SystemStructure.ssd."""
    return ssd_text(SYSTEM_NAME, system_components(), system_connections(), stop_time=STOP_TIME, step_size=STEP_SIZE,
                    description="Liu et al. 2022 QUAV: Scenario -> FaultTolerantController -> QuadrotorPlant -> "
                                "FaultTolerantController (quav-ftc)")


# --------------------------------------------------------------------------------------------
# Parameter sets from the core


def _plant_parameters(preset) -> dict:
    x0 = paper_scenario("none").initial_state
    values = {name: float(getattr(preset.plant, name)) for name in ("J1", "J2", "J3", "KF", "M", "G")}
    values.update({"coupling": preset.coupling, "substeps": int(preset.plant_substeps),
                   # exactly plant_substeps RK4 steps per communication step, as the reference simulator
                   "max_substep": 0.0})
    values.update({f"initial_{name}": float(v) for name, v in zip(STATE_NAMES, x0)})
    return values


def _controller_parameters(preset) -> dict:
    values = {"preset": preset.name, "M": float(preset.plant.M)}
    for f in dataclasses.fields(preset):
        if f.name in NOT_CONTROLLER_FIELDS:
            continue
        value = getattr(preset, f.name)
        if isinstance(value, tuple) and value and dataclasses.is_dataclass(value[0]):
            for channel, gains in zip(CHANNELS, value):
                for gain in dataclasses.fields(gains):
                    values[f"{GAIN_PREFIX[f.name]}_{gain.name}_{channel}"] = float(getattr(gains, gain.name))
        elif isinstance(value, tuple):
            for channel, number in zip(CHANNELS, value):
                values[f"{f.name}_{channel}"] = 0.0 if number == math.inf else float(number)
        else:
            values[f.name] = value if isinstance(value, (bool, int, str)) else float(value)
    return values


def scenario_parameters(case: str) -> dict:
    """``{parameter: value}`` of the Scenario FMU that make it the paper scenario of fault case ``case``."""
    # Every fault-case set gives every fault parameter (the step values of the constant case, the
    # sine of the time-varying one), so that a later set replaces an earlier one completely.
    s = paper_scenario(case)
    step, sine = paper_scenario("constant").faults.profiles, paper_scenario("time_varying").faults.profiles
    values = {"fault_case": case, "fault_onset": float(s.faults.onset), "duration": float(s.duration),
              "sample_time": float(s.sample_time), "fault_time_origin": sine[CHANNELS[0]].time}
    for channel in CHANNELS:
        values[f"fault_value_{channel}"] = float(step[channel].value)
        for key in ("base", "amplitude", "frequency"):
            values[f"fault_{key}_{channel}"] = float(getattr(sine[channel], key))
    for channel, profile in s.faults.profiles.items():
        expected = step[channel] if case == "constant" else sine[channel]
        if profile != expected:
            raise ValueError(f"paper scenario {case!r}: the fault profile of {channel} is not the one of its case")
    values.update({"disturbance_start": float(s.disturbances.start), "disturbance_end": float(s.disturbances.end)})
    for channel in CHANNELS:
        terms = list(s.disturbances.channels.get(channel, ()))
        for slot, kind in DISTURBANCE_SLOTS:
            term = terms.pop(0) if terms and terms[0].type == kind else None
            values[f"disturbance_{slot}_amplitude_{channel}"] = float(term.amplitude) if term else 0.0
            values[f"disturbance_{slot}_frequency_{channel}"] = float(term.frequency) if term else 0.0
        if terms:
            raise ValueError(f"paper scenario {case!r}: the disturbance of {channel} does not fit the slots "
                             f"{DISTURBANCE_SLOTS} of the Scenario FMU")
    ref = s.reference_spec
    values.update({"reference_radius": float(ref.radius), "reference_angular_rate": float(ref.angular_rate),
                   "reference_climb_rate": float(ref.climb_rate), "reference_z0": float(ref.z0),
                   "reference_psi_deg": float(ref.psi_deg)})
    return values


def parameter_sets() -> dict:
    """``{set: {component: {parameter: value}}}`` of every set (module docstring)."""
    sets: dict = {}
    for set_name, preset_name in PRESET_OF_SET.items():
        preset = get_preset(preset_name)
        sets[set_name] = {"Plant": _plant_parameters(preset), "Controller": _controller_parameters(preset)}
    for controller in GROUPS["controller"][0]:
        sets[controller] = {"Controller": {"controller": controller}}
    for case in FAULT_CASES:
        sets[case] = {"Scenario": scenario_parameters(case)}
    default: dict = {}
    for name in DEFAULT_SETS:
        for component, values in sets[name].items():
            default.setdefault(component, {}).update(values)
    sets[DEFAULT_SET] = default
    return sets


def parameter_set_files() -> dict:
    """``{file name: text}`` of ssp/parameters/."""
    files = {}
    for set_name, per_component in parameter_sets().items():
        for component, values in per_component.items():
            files[set_file(set_name, component)] = ssv_text(set_name, values)
    return files


def generated_files() -> dict:
    """``{path relative to ssp/: text}`` of every generated file under ssp/."""
    return {"SystemStructure.ssd": system_ssd(), **{f"parameters/{k}": v for k, v in parameter_set_files().items()}}


def write_generated(ssp_dir) -> list:
    """Write :func:`generated_files` into ``ssp_dir`` (the repository's ssp/); returns the paths."""
    written = []
    for relative, text in generated_files().items():
        path = Path(ssp_dir) / relative
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
        written.append(path)
    return written


# --------------------------------------------------------------------------------------------
# Results


def to_simulation_result(run, preset_name: str = "", controller: str = "", scenario: str = "", *,
                         plant=None, eso_gains=None) -> SimulationResult:
    """The outputs of a co-simulation of this system as a :class:`SimulationResult` (result.py columns).

    Parameters
    ----------
    run : quav_ftc.cosim.master.CoSimulationRun
    preset_name, controller, scenario : str
        Labels for ``meta``.
    plant : quav_ftc.core.plant.Plant, optional
        The plant the Plant FMU ran (its Table 1 values and coupling), and
    eso_gains : array_like (6,), optional
        the Controller's ESO input gains (``Controller.eso_gains`` of its preset): with both,
        ``total_disturbance`` is the true total disturbance (:func:`true_total_disturbance`);
        without, NaN (``eso_estimation_error`` is then undefined).
    """
    col = run.column
    state = np.column_stack([col(f"Plant.{n}") for n in STATE_NAMES])
    reference = np.column_stack([col("Scenario.X_ref"), col("Scenario.Y_ref"), col("Scenario.Z_ref"),
                                 col("Controller.theta_d"), col("Controller.phi_d"), col("Scenario.psi_ref")])
    n = run.t.size
    control = np.column_stack([col(f"Controller.{c}") for c in CONTROL_NAMES]).reshape(n, 7)
    effectiveness = np.column_stack([col(f"Scenario.{c}") for c in EFFECTIVENESS_NAMES]).reshape(n, 6)
    disturbance = np.column_stack([col(f"Scenario.{c}") for c in DISTURBANCE_NAMES]).reshape(n, 6)
    if plant is not None and eso_gains is not None:
        eso_input = np.column_stack([col(f"Controller.{c}") for c in ESO_INPUT_NAMES]).reshape(n, 6)
        truth = true_total_disturbance(plant, eso_gains, state, control, effectiveness, disturbance, eso_input)
    else:
        truth = np.full((n, 6), np.nan)
    return SimulationResult(
        t=run.t.copy(), state=state, reference=reference, control=control, effectiveness=effectiveness,
        disturbance=disturbance, eso=np.column_stack([col(f"Controller.{c}") for c in ESO_NAMES]).reshape(n, 6, 3),
        total_disturbance=truth,
        status="ok" if run.status == "ok" else "diverged", message=run.message,
        meta={"preset": preset_name, "controller": controller, "scenario": scenario, "sample_time": run.meta["step_size"],
              "samples": n, **{f"cosim_{k}": v for k, v in run.meta.items()}},
    )


def true_total_disturbance(plant, eso_gains, state, control, effectiveness, disturbance, eso_input) -> np.ndarray:
    """Row by row, what each ESO's Z3 should equal: :func:`quav_ftc.core.plant.total_disturbance`.

    The core's function on the recorded rows (the state, the held control, rho, F and the input each
    ESO was fed at that sample), as the reference simulator records it; a row with a non-finite
    value (the last rows of a failing run) gets NaN.

    Returns
    -------
    numpy.ndarray (N, 6)
    """
    truth = np.full((state.shape[0], 6), np.nan)
    finite = np.isfinite(np.hstack([state, control, effectiveness, disturbance, eso_input])).all(axis=1)
    for k in np.flatnonzero(finite):
        truth[k] = total_disturbance(plant, state[k], control[k], effectiveness[k], disturbance[k], eso_input[k],
                                     eso_gains)
    return truth


if __name__ == "__main__":  # pragma: no cover
    # Regenerate the committed files: python3 -m quav_ftc.cosim.quadrotor [SSP_DIR]
    import sys

    target = Path(sys.argv[1]) if len(sys.argv) > 1 else Path(__file__).resolve().parents[2] / "ssp"
    for written in write_generated(target):
        print(written)
