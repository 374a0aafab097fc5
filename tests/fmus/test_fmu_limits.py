"""Large but legal values from a hostile host: the work of one step is bounded (refused before any work, or stopped
by a wall-clock budget), results that overflow are refused naming where they came from, finite inputs are never
misreported, Ctrl-C reaches the host, and the Scenario clips a fault range outside [0, 1] as the core does."""

from __future__ import annotations

import json
import math
import os
import signal
import threading
import time
import warnings

import numpy as np
import pytest
from fmpy.fmi1 import FMICallException
from quadrotor_fmu_support import initialise, logged, open_fmu, refs

from pyfmu_build.builder import load_slave_class
from quav_ftc.core.plant import Plant
from quav_ftc.core.scenario_file import ScenarioWarning, scenario_from_dict
from quav_ftc.core.vocabulary import STATE_NAMES
from quav_ftc.fmus.build import slave_path
from quav_ftc.fmus.interface import EFFECTIVENESS_NAMES


@pytest.fixture
def plant(unzipped_fmus):
    slave = open_fmu(unzipped_fmus["QuadrotorPlant"])
    yield slave
    slave.freeInstance()


def _refused_quickly(slave, t, h, limit_s=2.0) -> str:
    started = time.perf_counter()
    with pytest.raises(FMICallException):
        slave.doStep(t, h)
    assert time.perf_counter() - started < limit_s
    return logged(slave)


@pytest.mark.parametrize("h, count", [(1e6, "1e+09"), (1e300, "1e+303")])
def test_a_step_needing_more_substeps_than_the_limit_is_refused_before_any_work(plant, h, count):
    initialise(plant)
    saved = plant.getFMUstate()
    before = plant.getReal(refs(plant, STATE_NAMES))
    text = _refused_quickly(plant, 0.0, h)
    assert (f"the step from t=0.0 over h={h!r} needs {count} RK4 sub-steps of at most max_substep = 0.001 s, more "
            "than substep_limit = 1000000; the step is refused before any work") in text
    assert plant.getReal(refs(plant, STATE_NAMES)) == before
    plant.setFMUstate(saved)  # FMI 2.0's way on after an error
    plant.doStep(0.0, 1e-3)
    plant.freeFMUstate(saved)


def test_a_tiny_max_substep_is_refused_at_the_first_step(plant):
    initialise(plant, reals={"max_substep": 1e-300})
    text = _refused_quickly(plant, 0.0, 1e-3)
    assert "needs 1e+297 RK4 sub-steps of at most max_substep = 1e-300 s, more than substep_limit" in text


def test_substeps_beyond_the_limit_fail_initialisation(plant):
    plant.setInteger(refs(plant, ["substeps"]), [2**31 - 1])
    with pytest.raises(FMICallException):
        initialise(plant)
    assert "parameter substeps = 2147483647 is more than substep_limit = 1000000" in logged(plant)


def test_a_step_running_over_its_wall_time_budget_stops_and_leaves_the_state_unchanged(plant):
    plant.setInteger(refs(plant, ["substep_limit"]), [2**31 - 1])
    initialise(plant, reals={"max_step_wall_time": 0.2})
    plant.setReal(refs(plant, ["U_Z"]), [9.8])
    plant.doStep(0.0, 1e-3)
    before = plant.getReal(refs(plant, STATE_NAMES))
    saved = plant.getFMUstate()
    text = _refused_quickly(plant, 1e-3, 1e4)  # 1e7 sub-steps, about a minute of work
    assert "the step from t=0.001 over h=10000.0 ran longer than max_step_wall_time = 0.2 s" in text
    assert "of its 10000000 RK4 sub-steps done); it is stopped and refused, the state unchanged" in text
    assert plant.getReal(refs(plant, STATE_NAMES)) == before
    plant.setFMUstate(saved)
    plant.doStep(1e-3, 1e-3)
    plant.freeFMUstate(saved)


def test_a_step_of_many_substeps_in_slices_equals_the_cores_one_call_bit_for_bit():
    slave = load_slave_class(slave_path("QuadrotorPlant"))()
    slave.coupling = "rigid_body"
    slave.setup(0.0)
    slave.U1, slave.U_theta, slave.U_psi, slave.rho_Z, slave.F_X = 20.0, 0.3, -0.1, 0.8, 0.05
    x0 = [getattr(slave, f"initial_{name}") for name in STATE_NAMES]
    slave.step(0.0, 2.5)  # 2500 sub-steps: three slices
    assert slave._substeps == 2500
    expected = Plant(coupling="rigid_body").advance_fast(x0, [20.0, 0, 0, 0, 0.3, 0, -0.1], [1, 1, 0.8, 1, 1, 1],
                                                         [0.05, 0, 0, 0, 0, 0], 2.5, 2500)
    assert [getattr(slave, name) for name in STATE_NAMES] == list(expected)


def test_an_input_whose_integration_overflows_is_refused_naming_it(plant):
    initialise(plant)
    before = plant.getReal(refs(plant, STATE_NAMES))
    plant.setReal(refs(plant, ["U_theta"]), [1e308])
    with pytest.raises(FMICallException):
        plant.doStep(0.0, 1e-3)
    assert ("output theta_dot would be inf after the step from t=0.0 (h=0.001): the integration overflowed; largest "
            "input: U_theta = 1e+308") in logged(plant)
    assert plant.getReal(refs(plant, STATE_NAMES)) == before


def test_initial_rates_whose_products_overflow_are_refused_naming_the_parameters(plant):
    rates = {f"initial_{name}_dot": 1e200 for name in ("theta", "phi", "psi")}
    initialise(plant, reals=rates)
    with pytest.raises(FMICallException):
        plant.doStep(0.0, 1e-3)
    text = logged(plant)
    assert "after the step from t=0.0 (h=0.001): the integration overflowed" in text
    assert ("largest state at the start of the step: theta_dot = 1e+200 (parameter initial_theta_dot), phi_dot = "
            "1e+200 (parameter initial_phi_dot), psi_dot = 1e+200 (parameter initial_psi_dot)") in text


def test_finite_inputs_whose_sum_overflows_are_taken_or_their_overflow_named(plant):
    initialise(plant)
    # finite inputs whose sum overflows (U1 is unused in the paper coupling): a legal step, which used to be refused
    # with "tuple.index(x): x not in tuple"
    plant.setReal(refs(plant, ["U1", "U_Z"]), [1.79e308, 1e306])
    plant.doStep(0.0, 1e-3)
    assert all(math.isfinite(v) for v in plant.getReal(refs(plant, STATE_NAMES)))
    before = plant.getReal(refs(plant, STATE_NAMES))
    plant.setReal(refs(plant, ["U1", "U_Z", "U_X", "U_Y"]), [0.0, 9.8, 1e308, 1e308])
    with pytest.raises(FMICallException):
        plant.doStep(1e-3, 1e-3)  # RK4's weighted sum of accelerations of 1e308 overflows
    text = logged(plant)
    assert "tuple.index" not in text
    assert ("output X_dot would be inf after the step from t=0.001 (h=0.001): the integration overflowed; largest "
            "input: U_X = 1e+308, U_Y = 1e+308; largest state at the start of the step: ") in text
    assert plant.getReal(refs(plant, STATE_NAMES)) == before


def test_controller_inputs_whose_sum_overflows_are_not_misreported(unzipped_fmus):
    controller = open_fmu(unzipped_fmus["FaultTolerantController"])
    try:
        initialise(controller, reals={"Z": 2.0, "Z_ref": 2.0})
        controller.setReal(refs(controller, ["X_ref", "Y_ref"]), [1e308, 1e308])
        with pytest.raises(FMICallException):
            controller.doStep(0.0, 1e-3)
        text = logged(controller)
        assert "tuple.index" not in text and "the controller produced a non-finite" in text
    finally:
        controller.freeInstance()


def test_controller_eso_substeps_beyond_the_bound_fail_initialisation(unzipped_fmus):
    controller = open_fmu(unzipped_fmus["FaultTolerantController"])
    try:
        controller.setInteger(refs(controller, ["eso_substeps"]), [2**31 - 1])
        with pytest.raises(FMICallException):
            initialise(controller)
        assert "parameter eso_substeps = 2147483647: at most 10000" in logged(controller)
    finally:
        controller.freeInstance()


def test_scenario_outputs_that_overflow_are_refused_naming_the_parameters(unzipped_fmus):
    scenario = open_fmu(unzipped_fmus["Scenario"])
    try:
        with pytest.raises(FMICallException), np.errstate(over="ignore"):
            initialise(scenario, reals={"disturbance_start": 0.0, "disturbance_cos1_amplitude_X": 1e308,
                                        "disturbance_cos2_amplitude_X": 1e308})
        assert ("output F_X = inf at t=0.0 is not finite; its parameters of largest magnitude: "
                "disturbance_cos1_amplitude_X = 1e+308, disturbance_cos2_amplitude_X = 1e+308") in logged(scenario)
    finally:
        scenario.freeInstance()


def test_ctrl_c_during_a_long_plant_step_reaches_the_host(plant):
    initialise(plant)
    timer = threading.Timer(0.3, os.kill, (os.getpid(), signal.SIGINT))
    started = time.perf_counter()
    timer.start()
    try:
        with pytest.raises(KeyboardInterrupt):
            plant.doStep(0.0, 900.0)  # 900,000 sub-steps: several seconds
    finally:
        timer.cancel()
    assert time.perf_counter() - started < 3.0
    assert "QuadrotorPlant.step: interrupted (KeyboardInterrupt); the call did not complete" in logged(plant)


SINE_ABOVE_ONE = {"version": 1, "name": "clipped", "duration": 2.0, "sample_time": 0.001,
                  "faults": {"onset": 0.1, "profiles": {"X": {"type": "sine", "base": 0.968, "amplitude": 0.2,
                                                              "frequency": 5.0}}}}


def test_a_fault_range_beyond_one_is_clipped_and_warned_once_exactly_as_the_core_evaluates_it(unzipped_fmus):
    text = json.dumps(SINE_ABOVE_ONE)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", ScenarioWarning)
        core = scenario_from_dict(json.loads(text), "core")
    assert "asks for rho in [0.768, 1.168]; it is clipped to [0, 1]" in str(caught[0].message)
    h, steps = 1e-3, 2000
    expected = core.effectiveness_trace(np.arange(steps + 1) * h)
    scenario = open_fmu(unzipped_fmus["Scenario"])
    try:
        scenario.setString(refs(scenario, ["scenario_json"]), [text])
        scenario.setupExperiment(startTime=0.0)
        scenario.enterInitializationMode()
        scenario.getReal(refs(scenario, ["rho_X"]))       # set-up in initialisation mode ...
        scenario.setString(refs(scenario, ["scenario_json"]), [text])
        scenario.getReal(refs(scenario, ["rho_X"]))       # ... again after a set: still one warning
        scenario.exitInitializationMode()
        rows = [scenario.getReal(refs(scenario, EFFECTIVENESS_NAMES))]
        for k in range(steps):
            scenario.doStep(k * h, h)
            rows.append(scenario.getReal(refs(scenario, EFFECTIVENESS_NAMES)))
        warned = [message for status, message in scenario.logger.messages if status == 1]
        assert warned == ["parameter scenario_json: fault parameters of X: asks for rho in [0.768, 1.168]; it is "
                          "clipped to [0, 1]"]
    finally:
        scenario.freeInstance()
    rows = np.array(rows)
    assert np.array_equal(rows, expected)  # bit for bit
    assert rows[:, 0].max() == 1.0 and np.count_nonzero(rows[:, 0] == 1.0) > 100  # clipped, not refused
