"""The ``fmu`` backend: a campaign run co-simulated as the SSP system of the three FMUs
(quav_ftc.cosim, issue 4) instead of the reference simulator.

The run's core scenario and preset are translated into parameters of the FMUs (every Plant,
Controller and Scenario parameter is set explicitly, so no parameter set of the archive decides
anything) and run with :class:`quav_ftc.cosim.master.CoSimulation` (Gauss-Seidel, communication
step = the scenario's sample time). The result is a :class:`~quav_ftc.core.result.SimulationResult`
like the core's, measured with the same metrics against the same core scenario.

The parameter mapping is quav_ftc.fmu_parameters' (the one the slaves and the SSP parameter sets
use). The Scenario FMU knows the paper's fault cases only: no fault, a step per channel
(``constant``), or a sine per channel (``time_varying``), one onset, and eq. (37) disturbances in
three slots per channel (a sgn(sin) term, then two cosines). A row with a ramp or intermittent
profile, a total-loss interval, or other disturbance terms cannot run on it:
:func:`scenario_parameters` says why, and the campaign refuses such rows before anything runs.
"""

from __future__ import annotations

from ..fmu_parameters import (controller_parameter_values, plant_parameter_values,
                              scenario_parameter_values)


class NotExpressible(ValueError):
    """A run the FMU system cannot represent (its Scenario FMU lacks the fault or disturbance form)."""


def scenario_parameters(scenario) -> dict:
    """Scenario FMU parameters that reproduce ``scenario`` (a core Scenario), by
    :func:`quav_ftc.fmu_parameters.scenario_parameter_values`.

    Raises
    ------
    NotExpressible
        The scenario has a fault or disturbance form the Scenario FMU does not have.
    """
    try:
        return scenario_parameter_values(scenario)
    except ValueError as exc:
        raise NotExpressible(str(exc)) from None


def fmu_overrides(scenario, preset, controller: str) -> dict:
    """``{"Component.variable": value}`` for every parameter of the three FMUs."""
    per_component = {
        "Scenario": scenario_parameters(scenario),
        "Plant": plant_parameter_values(preset, scenario.initial_state),
        "Controller": {**controller_parameter_values(preset), "controller": controller},
    }
    return {f"{component}.{name}": value for component, values in per_component.items()
            for name, value in values.items()}


def cosimulate(ssp, scenario, preset, controller: str):
    """Co-simulate one run on the FMU system in the archive ``ssp``; returns a SimulationResult."""
    from ..cosim.master import CoSimulation
    from ..cosim.quadrotor import to_simulation_result

    with CoSimulation(ssp, (), overrides=fmu_overrides(scenario, preset, controller)) as cosim:
        run = cosim.run(stop_time=scenario.duration, step_size=scenario.sample_time)
    return to_simulation_result(run, preset.name, controller, scenario.name)
