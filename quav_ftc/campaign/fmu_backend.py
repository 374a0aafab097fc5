"""The ``fmu`` backend: a campaign run co-simulated as the SSP system of the three FMUs
(quav_ftc.cosim, issue 4) instead of the reference simulator.

The run's core scenario and preset are handed to the FMUs as parameters (every Plant and
Controller parameter set explicitly, the scenario whole through the Scenario FMU's
``scenario_json``, so no parameter set of the archive decides anything; the mapping is
quav_ftc.fmu_parameters', the one the slaves and the SSP parameter sets use) and run with
:class:`quav_ftc.cosim.master.CoSimulation` (Gauss-Seidel, communication step = the scenario's
sample time). The result is a :class:`~quav_ftc.core.result.SimulationResult` like the core's,
measured with the same metrics against the same core scenario. Every fault form of a campaign
(ramps, intermittent faults, total-loss intervals) runs on it.
"""

from __future__ import annotations

from ..fmu_parameters import (controller_parameter_values, plant_parameter_values,
                              scenario_json_parameters)


def fmu_overrides(scenario, preset, controller: str) -> dict:
    """``{"Component.variable": value}`` for every parameter of the three FMUs."""
    per_component = {
        "Scenario": scenario_json_parameters(scenario),
        "Plant": plant_parameter_values(preset, scenario.initial_state),
        "Controller": {**controller_parameter_values(preset), "controller": controller},
    }
    return {f"{component}.{name}": value for component, values in per_component.items()
            for name, value in values.items()}


def cosimulate(ssp, scenario, preset, controller: str):
    """Co-simulate one run on the FMU system in the archive ``ssp``; returns a SimulationResult."""
    from ..core.controllers import make_controller
    from ..core.plant import Plant
    from ..cosim.master import CoSimulation
    from ..cosim.quadrotor import to_simulation_result

    with CoSimulation(ssp, (), overrides=fmu_overrides(scenario, preset, controller)) as cosim:
        run = cosim.run(stop_time=scenario.duration, step_size=scenario.sample_time)
    # the plant and ESO gains the FMUs were given, for the true total disturbance
    return to_simulation_result(run, preset.name, controller, scenario.name, plant=Plant(preset.plant, preset.coupling),
                                eso_gains=make_controller(controller, preset).eso_gains)
