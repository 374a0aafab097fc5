"""Bad inputs and bad parameters give fmi2Error with the reason logged; the FMU stays usable where FMI allows."""

from __future__ import annotations

import math

import pytest
from fmpy.fmi1 import FMICallException
from quadrotor_fmu_support import initialise, logged, open_fmu, refs

from quav_ftc.core.vocabulary import CONTROL_NAMES, STATE_NAMES
from quav_ftc.fmus.interface import EFFECTIVENESS_NAMES


@pytest.fixture
def plant(unzipped_fmus):
    slave = open_fmu(unzipped_fmus["QuadrotorPlant"])
    yield slave
    slave.freeInstance()


@pytest.fixture
def controller(unzipped_fmus):
    slave = open_fmu(unzipped_fmus["FaultTolerantController"])
    yield slave
    slave.freeInstance()


@pytest.fixture
def scenario(unzipped_fmus):
    slave = open_fmu(unzipped_fmus["Scenario"])
    yield slave
    slave.freeInstance()


def test_rho_outside_range_refuses_the_step_and_a_saved_state_restores_usability(plant):
    initialise(plant)
    plant.setReal(refs(plant, ["U_Z"]), [9.8])
    plant.doStep(0.0, 1e-3)
    saved = plant.getFMUstate()
    before = plant.getReal(refs(plant, STATE_NAMES))
    plant.setReal(refs(plant, ["rho_theta"]), [1.5])
    with pytest.raises(FMICallException):
        plant.doStep(1e-3, 1e-3)
    assert "input rho_theta = 1.5 at t=0.001 is outside [0, 1]; the step is refused" in logged(plant)
    assert plant.getReal(refs(plant, STATE_NAMES)) == before  # nothing moved
    plant.setFMUstate(saved)
    plant.setReal(refs(plant, ["rho_theta"]), [0.5])
    plant.doStep(1e-3, 1e-3)
    assert plant.getReal(refs(plant, ["Z"]))[0] == pytest.approx(2.0, abs=1e-6)
    plant.freeFMUstate(saved)


@pytest.mark.parametrize("name, value", [("U1", math.nan), ("F_Z", math.inf), ("U_psi", -math.inf)])
def test_non_finite_plant_input_is_an_error_naming_it(plant, name, value):
    initialise(plant)
    plant.setReal(refs(plant, [name]), [value])
    with pytest.raises(FMICallException):
        plant.doStep(0.0, 1e-3)
    assert f"input {name} = {value!r} at t=0.0 is not finite" in logged(plant)


def test_non_finite_controller_input_is_an_error_naming_it(controller):
    initialise(controller)
    controller.setReal(refs(controller, ["psi_ref_dot"]), [math.nan])
    with pytest.raises(FMICallException):
        controller.doStep(0.0, 1e-3)
    assert "input psi_ref_dot = nan at t=0.0 is not finite" in logged(controller)


@pytest.mark.parametrize("fmu, reals, strings, message", [
    ("QuadrotorPlant", {"M": -1.0}, {}, "plant parameter M must be a finite number > 0, got -1.0"),
    ("QuadrotorPlant", {"KF": math.nan}, {}, "plant parameter KF must be a finite number >= 0"),
    ("QuadrotorPlant", {"initial_Z": math.inf}, {}, "parameter initial_Z is not finite"),
    ("QuadrotorPlant", {"max_substep": -1e-3}, {}, "parameter max_substep = -0.001: must be a finite number >= 0"),
    ("QuadrotorPlant", {"max_step_wall_time": math.inf}, {}, "parameter max_step_wall_time = inf: must be a finite"),
    ("FaultTolerantController", {"eso_A_X": 1.5}, {}, "fixed-time ESO needs 0 < A < 1 < B"),
    ("FaultTolerantController", {"M": 0.0}, {}, "parameter M = 0.0: the mass must be a finite number > 0"),
    ("FaultTolerantController", {"feedback_l1_Z": math.nan}, {}, "parameter feedback_l1_Z = nan is not finite"),
    ("Scenario", {"disturbance_end": 5.0}, {}, "disturbances.end: must not be before start"),
    ("Scenario", {"sample_time": 1e-6}, {}, "ask for a table of 50000001 samples"),
    ("Scenario", {}, {"scenario_json": "[1, 2]"}, "parameter scenario_json must hold a JSON object, not list"),
])
def test_bad_parameter_fails_initialisation_with_the_reason_and_reset_recovers(unzipped_fmus, fmu, reals, strings,
                                                                               message):
    slave = open_fmu(unzipped_fmus[fmu])
    try:
        with pytest.raises(FMICallException):
            initialise(slave, reals=reals, strings=strings)
        assert message in logged(slave)
        slave.reset()
        initialise(slave)  # start values again: valid
        slave.doStep(0.0, 1e-3)
    finally:
        slave.freeInstance()


@pytest.mark.parametrize("fmu, name, value, message", [
    ("QuadrotorPlant", "coupling", 4, "fmi2SetInteger: 4 is not a value of the Enumeration Coupling "
                                      "(1 = paper, 2 = rigid_body, 3 = rotors), the type of 'coupling'"),
    ("FaultTolerantController", "controller", 0, "0 is not a value of the Enumeration Controller "
                                                 "(1 = adrc, 2 = cc1, 3 = cc2)"),
    ("FaultTolerantController", "preset", 8, "8 is not a value of the Enumeration Preset (1 = paper, "),
    ("FaultTolerantController", "closure", -1, "-1 is not a value of the Enumeration Closure "
                                               "(1 = input_gain, 2 = law_gain)"),
    ("Scenario", "fault_case", 4, "4 is not a value of the Enumeration FaultCase "
                                  "(1 = none, 2 = constant, 3 = time_varying)"),
])
def test_a_choice_outside_its_enumeration_is_refused_when_set_and_nothing_changes(unzipped_fmus, fmu, name, value,
                                                                                   message):
    slave = open_fmu(unzipped_fmus[fmu])
    try:
        variable = next(v for v in slave.description.modelVariables if v.name == name)
        with pytest.raises(FMICallException):
            slave.setInteger([slave.vr[name]], [value])
        assert message in logged(slave) and "nothing was set" in logged(slave)
        initialise(slave)  # the start value stands: valid
        assert slave.getInteger([slave.vr[name]]) == [int(variable.start)]
        slave.doStep(0.0, 1e-3)
    finally:
        slave.freeInstance()


def test_error_is_logged_with_debug_logging_off(plant):
    # open_fmu instantiates with loggingOn=False: the reason must still reach the logger
    initialise(plant)
    plant.setReal(refs(plant, EFFECTIVENESS_NAMES[:1]), [-0.1])
    with pytest.raises(FMICallException):
        plant.doStep(0.0, 1e-3)
    assert any(status >= 3 for status, _ in plant.logger.messages)


def test_controller_outputs_are_set_after_initialisation(controller):
    controller.setupExperiment(startTime=0.0)
    controller.enterInitializationMode()
    controller.setReal(refs(controller, ["Z", "Z_ref"]), [2.0, 2.0])
    controller.exitInitializationMode()
    u1 = controller.getReal(refs(controller, CONTROL_NAMES[:1]))[0]
    assert u1 == pytest.approx(2.0 * 9.8)  # hover thrust of the 2 kg vehicle at rest on its reference


def test_a_refused_set_leaves_the_fmu_usable(plant):
    initialise(plant)
    plant.doStep(0.0, 1e-3)
    with pytest.raises(FMICallException):
        plant.setReal(refs(plant, ["M"]), [3.0])  # a fixed parameter, while stepping
    assert "'M'" in logged(plant) and "cannot be set" in logged(plant)
    with pytest.raises(FMICallException):
        plant.setReal(refs(plant, ["X"]), [1.0])  # an output
    plant.setReal(refs(plant, ["U_Z"]), [9.8])
    plant.doStep(1e-3, 1e-3)
    assert plant.getReal(refs(plant, ["X"]))[0] == 0.0
