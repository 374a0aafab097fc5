"""Running the quadrotor .ssp into a :class:`~quav_ftc.core.result.SimulationResult`.

:func:`run_ssp` is the one way the FMU system is run for results: ``quav-ftc simulate`` (through
:mod:`quav_ftc.paper.simulate`) and the campaign's ``fmu`` backend both call it. It co-simulates
the archive with :class:`quav_ftc.cosim.master.CoSimulation` and reads back what ran from the
components' effective parameters (the last value applied, else the FMU's start value; a choice,
an FMI Enumeration, by its item's name): the core
scenario of the Scenario FMU's parameters (:func:`quav_ftc.fmus.parameters.scenario_document`, the
function the slave itself reads them with) with the Plant's initial state, the Controller's preset
(:func:`quav_ftc.fmus.parameters.resolve_preset` of its ``preset`` and of every parameter the master
applied to it, as the slave resolves it from the parameters its host set) and controller, and the
Plant's Table 1 values and coupling. The true total disturbance (for
``eso_estimation_error``) comes from the Controller's ``eso_input_*`` outputs through
:func:`quav_ftc.core.plant.total_disturbance` with that plant and preset.

:func:`run_overrides` hands a core run (scenario, preset, controller) to the FMUs as parameters:
every Plant and Controller parameter set explicitly (a choice as its item's value, the int an
``ssv:Integer`` carries) and the scenario whole through the Scenario FMU's ``scenario_json``, so no
parameter set of the archive decides anything.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

from quav_ftc.core.controllers import make_controller
from quav_ftc.core.params import PlantParameters
from quav_ftc.core.plant import Plant
from quav_ftc.core.presets import Preset
from quav_ftc.core.result import SimulationResult
from quav_ftc.core.rotors import RotorPlant
from quav_ftc.core.scenario import InitialState, Scenario
from quav_ftc.core.scenario_file import scenario_from_dict
from quav_ftc.core.vocabulary import STATE_NAMES
from quav_ftc.cosim.master import CoSimulation, CoSimulationRun
from quav_ftc.fmus.parameters import (
    PLANT_TABLE1,
    SELECTORS,
    controller_parameter_values,
    plant_parameter_values,
    resolve_preset,
    rotor_parameters,
    scenario_document,
    scenario_json_parameters,
    sensor_parameter_values,
    sensor_scenario,
)
from quav_ftc.system.quadrotor import COMPONENT_FMUS, to_simulation_result


@dataclass(frozen=True)
class SystemRun:
    """One run of the quadrotor system (:func:`run_ssp`).

    Attributes
    ----------
    run : quav_ftc.cosim.master.CoSimulationRun
        Every recorded output.
    result : quav_ftc.core.result.SimulationResult
        The run as the core's result, with the true total disturbance.
    scenario : quav_ftc.core.scenario.Scenario
        The scenario the Scenario FMU ran, with the Plant's initial state.
    preset : quav_ftc.core.presets.Preset
        The Controller's effective preset.
    controller : str
        The Controller's effective controller.
    """

    run: CoSimulationRun
    result: SimulationResult
    scenario: Scenario
    preset: Preset
    controller: str


def run_ssp(ssp, parameter_sets=(), *, overrides=None, stop_time=None, step_size=None, algorithm="gauss-seidel",
            progress=None, resume=None) -> SystemRun:
    """Co-simulate the quadrotor archive ``ssp`` and read back what ran (module docstring).

    Parameters
    ----------
    ssp : path-like
    parameter_sets : sequence of str
        Extra parameter sets, applied in order after the SSD's bindings.
    overrides : dict, optional
        ``{"Component.variable": value}`` applied last.
    stop_time, step_size : float, optional
        Default: the SSD's.
    algorithm : {"gauss-seidel", "jacobi"}
    progress : callable, optional
        ``progress(steps_done, steps_total)`` (:meth:`CoSimulation.run`).
    resume : quav_ftc.cosim.snapshot.Snapshot, optional
        Continue this snapshot of a run of the same archive (a fork: :meth:`CoSimulation.run`'s ``resume``).

    Raises
    ------
    ValueError
        A bad archive or set, parameters an FMU refuses, or an archive that is not the quadrotor system.
    """
    with CoSimulation(ssp, parameter_sets, overrides=dict(overrides or {}), algorithm=algorithm) as cosim:
        run = cosim.run(stop_time=stop_time, step_size=step_size, progress=progress, resume=resume)
        missing = sorted(set(COMPONENT_FMUS) - set(cosim.components))
        if missing:
            raise ValueError(f"{ssp}: not the quadrotor system (no component {missing[0]!r})")
        scenario_of, controller_of, plant_of = (_named_values(cosim.components[name])
                                                for name in ("Scenario", "Controller", "Plant"))
        scenario = _scenario_with_initial_state(
            scenario_from_dict(scenario_document(scenario_of), "the Scenario component's parameters"),
            [plant_of(f"initial_{name}") for name in STATE_NAMES])
        if plant_of("sensors_json"):   # the sensor faults the Plant's measurement block ran
            scenario = dataclasses.replace(scenario, sensors=sensor_scenario(
                plant_of("sensors_json"), plant_of("sensor_sample_time"), plant_of("sensor_duration")).sensors)
        # the parameters the master set, as the Controller FMU records them (set_by_host): each counts
        preset = resolve_preset(controller_of("preset"),
                                {name: controller_of(name) for name in cosim.components["Controller"].applied})
        table1 = PlantParameters(**{name: plant_of(name) for name in PLANT_TABLE1})
        plant = (RotorPlant(table1, rotor_parameters(plant_of)) if plant_of("coupling") == "rotors" else
                 Plant(table1, plant_of("coupling")))
        controller = controller_of("controller")
    result = to_simulation_result(run, preset.name, controller, scenario.name, plant=plant,
                                  eso_gains=make_controller(controller, preset).eso_gains)
    return SystemRun(run=run, result=result, scenario=scenario, preset=preset, controller=controller)


def _named_values(component):
    """``name -> effective value`` of a component's parameters, an Enumeration (controller, preset, coupling,
    fault_case, ...) by its item's name, as the core takes it."""
    return lambda name: component.effective_value(name, item_names=True)


def _scenario_with_initial_state(scenario: Scenario, x0) -> Scenario:
    """``scenario`` with the Plant's initial state ``x0`` (SI units; the Scenario FMU has none)."""
    degrees = [math.degrees(value) for value in x0]
    return dataclasses.replace(scenario, initial=InitialState(
        position_m=tuple(x0[0:3]), attitude_deg=tuple(degrees[3:6]), velocity_m_s=tuple(x0[6:9]),
        angular_rate_deg_s=tuple(degrees[9:12])))


def scenario_overrides(scenario: Scenario) -> dict:
    """``{"Component.variable": value}`` that run ``scenario`` (whole, and its initial state) on the FMUs."""
    values = {f"Scenario.{name}": value for name, value in scenario_json_parameters(scenario).items()}
    values.update({f"Plant.initial_{name}": float(v) for name, v in zip(STATE_NAMES, scenario.initial_state)})
    values.update({f"Plant.{name}": value for name, value in sensor_parameter_values(scenario).items()})
    return values


def run_overrides(scenario: Scenario, preset: Preset, controller: str) -> dict:
    """``{"Component.variable": value}`` for every parameter of the three FMUs: the core run on the FMUs."""
    per_component = {
        "Scenario": scenario_json_parameters(scenario),
        "Plant": {**plant_parameter_values(preset, scenario.initial_state), **sensor_parameter_values(scenario)},
        "Controller": {**controller_parameter_values(preset), "controller": SELECTORS["controller"].value(controller)},
    }
    return {f"{component}.{name}": value for component, values in per_component.items()
            for name, value in values.items()}


__all__ = ["SystemRun", "run_overrides", "run_ssp", "scenario_overrides"]
