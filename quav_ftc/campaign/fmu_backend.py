"""The ``fmu`` backend: a campaign run co-simulated as the SSP system of the three FMUs
(quav_ftc.cosim, issue 4) instead of the reference simulator.

The run's core scenario and preset are translated into parameters of the FMUs (every Plant,
Controller and Scenario parameter is set explicitly, so no parameter set of the archive decides
anything) and run with :class:`quav_ftc.cosim.master.CoSimulation` (Gauss-Seidel, communication
step = the scenario's sample time). The result is a :class:`~quav_ftc.core.result.SimulationResult`
like the core's, measured with the same metrics against the same core scenario.

The Scenario FMU knows the paper's fault cases only: no fault, a step per channel
(``constant``), or a sine per channel (``time_varying``), one onset, and eq. (37) disturbances in
three slots per channel (a sgn(sin) term, then two cosines). A row with a ramp or intermittent
profile, a total-loss interval, or other disturbance terms cannot run on it:
:func:`scenario_parameters` says why, and the campaign refuses such rows before anything runs.
"""

from __future__ import annotations

from ..core.params import CHANNELS
from ..core.result import STATE_NAMES

#: eq. (37) slots of the Scenario FMU per channel, in summation order (quav_ftc.cosim.quadrotor).
DISTURBANCE_SLOTS = (("sign", "sign_sin"), ("cos1", "cos"), ("cos2", "cos"))


class NotExpressible(ValueError):
    """A run the FMU system cannot represent (its Scenario FMU lacks the fault or disturbance form)."""


def scenario_parameters(scenario) -> dict:
    """Scenario FMU parameters that reproduce ``scenario`` (a core Scenario).

    Raises
    ------
    NotExpressible
        The scenario has a fault or disturbance form the Scenario FMU does not have.
    """
    faults = scenario.faults
    if faults.losses:
        raise NotExpressible("the Scenario FMU has no total-loss interval")
    kinds = {profile.type for profile in faults.profiles.values()}
    if kinds - {"step", "sine"} or len(kinds) > 1:
        raise NotExpressible(f"the Scenario FMU has step or sine faults only, one kind for all channels "
                             f"(this run: {', '.join(sorted(kinds))})")
    if any(profile.onset is not None for profile in faults.profiles.values()):
        raise NotExpressible("the Scenario FMU has one fault onset for all channels")
    case = "none" if not kinds else "constant" if kinds == {"step"} else "time_varying"
    origins = {profile.time for profile in faults.profiles.values() if profile.type == "sine"}
    if len(origins) > 1:
        raise NotExpressible("the Scenario FMU has one sine time origin for all channels")
    values = {"fault_case": case, "fault_onset": float(faults.onset),
              "fault_time_origin": origins.pop() if origins else "absolute",
              "duration": float(scenario.duration), "sample_time": float(scenario.sample_time)}
    for channel in CHANNELS:
        profile = faults.profiles.get(channel)
        # A healthy channel: step to 1, or a sine of amplitude 0 around 1.
        values[f"fault_value_{channel}"] = float(profile.value) if case == "constant" and profile else 1.0
        sine = profile if case == "time_varying" and profile else None
        values[f"fault_base_{channel}"] = float(sine.base) if sine else 1.0
        values[f"fault_amplitude_{channel}"] = float(sine.amplitude) if sine else 0.0
        values[f"fault_frequency_{channel}"] = float(sine.frequency) if sine else 1.0
    values.update({"disturbance_start": float(scenario.disturbances.start),
                   "disturbance_end": float(scenario.disturbances.end)})
    for channel in CHANNELS:
        terms = list(scenario.disturbances.channels.get(channel, ()))
        for slot, kind in DISTURBANCE_SLOTS:
            term = terms.pop(0) if terms and terms[0].type == kind else None
            values[f"disturbance_{slot}_amplitude_{channel}"] = float(term.amplitude) if term else 0.0
            values[f"disturbance_{slot}_frequency_{channel}"] = float(term.frequency) if term else 0.0
        if terms:
            raise NotExpressible(f"the disturbance of {channel} does not fit the Scenario FMU's terms "
                                 "(a sgn(sin) term, then two cosines)")
    reference = scenario.reference_spec
    values.update({"reference_radius": float(reference.radius),
                   "reference_angular_rate": float(reference.angular_rate),
                   "reference_climb_rate": float(reference.climb_rate),
                   "reference_z0": float(reference.z0), "reference_psi_deg": float(reference.psi_deg)})
    return values


def fmu_overrides(scenario, preset, controller: str) -> dict:
    """``{"Component.variable": value}`` for every parameter of the three FMUs."""
    from ..cosim.quadrotor import _controller_parameters, _plant_parameters

    plant = _plant_parameters(preset)
    plant.update({f"initial_{name}": float(v) for name, v in zip(STATE_NAMES, scenario.initial_state)})
    controller_values = {**_controller_parameters(preset), "controller": controller}
    overrides = {}
    for component, values in (("Scenario", scenario_parameters(scenario)), ("Plant", plant),
                              ("Controller", controller_values)):
        overrides.update({f"{component}.{name}": value for name, value in values.items()})
    return overrides


def cosimulate(ssp, scenario, preset, controller: str):
    """Co-simulate one run on the FMU system in the archive ``ssp``; returns a SimulationResult."""
    from ..cosim.master import CoSimulation
    from ..cosim.quadrotor import to_simulation_result

    with CoSimulation(ssp, (), overrides=fmu_overrides(scenario, preset, controller)) as cosim:
        run = cosim.run(stop_time=scenario.duration, step_size=scenario.sample_time)
    return to_simulation_result(run, preset.name, controller, scenario.name)
