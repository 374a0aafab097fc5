"""The three FMUs closed in a Gauss-Seidel loop reproduce the core reference simulator (docs/fmus.md semantics)."""

from __future__ import annotations

import numpy as np
import pytest
from quadrotor_fmu_support import initialise, open_fmu, refs
from reference_traces import short_scenario, short_scenario_parameters

from quav_ftc.core.simulator import simulate
from quav_ftc.core.vocabulary import CONTROL_NAMES, STATE_NAMES
from quav_ftc.fmus.interface import DISTURBANCE_NAMES, EFFECTIVENESS_NAMES, REFERENCE_NAMES

H = 1e-3
STEPS = 300  # past the disturbance onset (0.1 s) and the fault onset (0.2 s) of the short scenario


def _loop(unzipped_fmus, preset, controller, fault_case, scenario_first=False):
    plant = open_fmu(unzipped_fmus["QuadrotorPlant"], "plant")
    control = open_fmu(unzipped_fmus["FaultTolerantController"], "controller")
    scenario = open_fmu(unzipped_fmus["Scenario"], "scenario")
    coupling = "rigid_body" if preset == "rigid_body" else "paper"
    try:
        initialise(plant, strings={"coupling": coupling})
        initialise(control, strings={"controller": controller, "preset": preset})
        initialise(scenario, reals=short_scenario_parameters(), strings={"fault_case": fault_case})
        signal_refs = refs(scenario, REFERENCE_NAMES + EFFECTIVENESS_NAMES + DISTURBANCE_NAMES)
        control_in = refs(control, STATE_NAMES + REFERENCE_NAMES)
        control_out, plant_out = refs(control, CONTROL_NAMES), refs(plant, STATE_NAMES)
        plant_in = refs(plant, CONTROL_NAMES + EFFECTIVENESS_NAMES + DISTURBANCE_NAMES)
        states = [plant.getReal(plant_out)]
        for k in range(STEPS):
            t = k * H
            if scenario_first:
                scenario.doStep(t, H)
            signals = scenario.getReal(signal_refs)
            control.setReal(control_in, states[-1] + signals[:12])
            control.doStep(t, H)
            plant.setReal(plant_in, control.getReal(control_out) + signals[12:])
            plant.doStep(t, H)
            if not scenario_first:
                scenario.doStep(t, H)
            states.append(plant.getReal(plant_out))
    finally:
        for slave in (plant, control, scenario):
            slave.freeInstance()
    return np.array(states)


@pytest.mark.parametrize("preset, controller, fault_case", [("paper", "cc2", "time_varying"),
                                                            ("rigid_body", "adrc", "constant")])
def test_gauss_seidel_controller_plant_scenario_reproduces_the_reference_simulator(unzipped_fmus, preset,
                                                                                    controller, fault_case):
    reference = simulate(short_scenario(fault_case), preset, controller).state[:STEPS + 1]
    cosim = _loop(unzipped_fmus, preset, controller, fault_case)
    assert np.max(np.abs(cosim - reference)) <= 1e-12


def test_stepping_the_scenario_first_feeds_the_next_samples_values(unzipped_fmus):
    reference = simulate(short_scenario("time_varying"), "paper", "cc2").state[:STEPS + 1]
    early = _loop(unzipped_fmus, "paper", "cc2", "time_varying", scenario_first=True)
    assert np.max(np.abs(early - reference)) > 1e-9
