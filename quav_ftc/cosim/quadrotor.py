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

from pathlib import Path

import numpy as np

from ..core.presets import get_preset
from ..core.result import CONTROL_NAMES, STATE_NAMES, SimulationResult
from ..core.scenario import FAULT_CASES, paper_scenario
from ..core.plant import total_disturbance
from ..fmu_parameters import controller_parameter_values, plant_parameter_values, scenario_parameter_values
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


def parameter_sets() -> dict:
    """``{set: {component: {parameter: value}}}`` of every set (module docstring)."""
    sets: dict = {}
    for set_name, preset_name in PRESET_OF_SET.items():
        preset = get_preset(preset_name)
        sets[set_name] = {"Plant": plant_parameter_values(preset, paper_scenario("none").initial_state),
                           "Controller": controller_parameter_values(preset)}
    for controller in GROUPS["controller"][0]:
        sets[controller] = {"Controller": {"controller": controller}}
    for case in FAULT_CASES:
        # every fault-case set gives every fault parameter (the constant case's steps and the time-varying
        # case's sines), so that a later set replaces an earlier one completely
        sets[case] = {"Scenario": scenario_parameter_values(paper_scenario(case))}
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
