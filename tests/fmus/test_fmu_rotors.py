"""The rotors coupling, rotor faults and sensor faults through the FMUs: the co-simulation (our master on the .ssp,
FMI 2.0 and 3.0) equals the core's reference simulator, FMU state round trips are bit for bit with noise running,
and bad rotor inputs or sensor parameters are one-line errors."""

from __future__ import annotations

import json

import numpy as np
import pytest
from fmpy.fmi1 import FMICallException
from quadrotor_fmu_support import initialise, logged, open_fmu, refs

from quav_ftc.campaign.execute import RunTask, simulate_task
from quav_ftc.core.metrics import MetricSettings
from quav_ftc.core.presets import get_preset
from quav_ftc.core.rotors import ROTOR_INPUT_NAMES
from quav_ftc.core.scenario_file import paper_scenario, scenario_from_dict
from quav_ftc.core.simulator import simulate
from quav_ftc.core.vocabulary import CONTROL_NAMES, STATE_NAMES
from quav_ftc.fmus.interface import MEASURED_NAMES, MOTOR_NAMES
from quav_ftc.system.run import run_overrides, run_ssp

DURATION = 0.5
SENSORS = {"seed": 7, "faults": [{"state": "Z", "type": "noise", "value": 1e-3},
                                 {"state": "theta_dot", "type": "noise", "value": 2e-3},
                                 {"state": "phi", "type": "bias", "value": 0.01, "start": 0.1},
                                 {"state": "Y", "type": "drift", "value": 0.02, "start": 0.1},
                                 {"state": "X", "type": "delay", "value": 3, "start": 0.05},
                                 {"state": "theta", "type": "frozen", "start": 0.25, "end": 0.35}]}
ROTOR_FAULTS = {
    "effectiveness": [{"rotor": 1, "type": "effectiveness", "onset": 0.2,
                       "profile": {"type": "sine", "base": 0.6, "amplitude": 0.2, "frequency": 20.0}}],
    "stuck": [{"rotor": 3, "type": "stuck", "onset": 0.2, "end": 0.4, "thrust": 4.0}],
    "float": [{"rotor": 2, "type": "float", "onset": 0.3}],
    "loss": [{"rotor": 4, "type": "loss", "onset": 0.3}],
}
# every column of the result; total_disturbance of the rotors coupling from the recorded motor states through
# RotorPlant.accelerations_now, the core's from its RK4's first stage: equal to rounding
COLUMNS = ("state", "control", "eso", "reference", "effectiveness", "disturbance")
TOTAL_DISTURBANCE_TOLERANCE = 1e-9


def _scenario(rotor_faults=(), sensors=None):
    document = paper_scenario("none").to_dict()
    document["duration"] = DURATION
    if rotor_faults:
        document["rotor_faults"] = list(rotor_faults)
    if sensors:
        document["sensors"] = sensors
    return scenario_from_dict(json.loads(json.dumps(document)), "test")


def _compare(ssp, scenario, preset_name, controller):
    preset = get_preset(preset_name)
    reference = simulate(scenario, preset, controller)
    ours = run_ssp(ssp, overrides=run_overrides(scenario, preset, controller), stop_time=scenario.duration,
                   step_size=scenario.sample_time)
    result = ours.result
    assert result.status == reference.status == "ok", result.message
    np.testing.assert_array_equal(result.t, reference.t)
    for name in COLUMNS + (("rotor_thrust",) if preset.coupling == "rotors" else ()):
        np.testing.assert_array_equal(getattr(result, name), getattr(reference, name), err_msg=name)
    difference = np.abs(result.total_disturbance - reference.total_disturbance).max()
    assert difference <= TOLERANCE_OF(reference), f"total_disturbance: {difference:g}"
    return ours, reference


def TOLERANCE_OF(reference):  # noqa: N802 - read as a constant of the run
    return TOTAL_DISTURBANCE_TOLERANCE * max(1.0, float(np.abs(reference.total_disturbance).max()))


@pytest.mark.parametrize("fault", list(ROTOR_FAULTS))
def test_a_rotor_fault_cosimulates_bit_for_bit_as_the_core(quadrotor_ssp, fault):
    scenario = _scenario(ROTOR_FAULTS[fault])
    ours, reference = _compare(quadrotor_ssp, scenario, "rotors", "cc2")
    # the fault reached the plant: the faulty rotor's applied thrust leaves the healthy run's
    healthy = simulate(_scenario(), "rotors", "cc2")
    rotor = ROTOR_FAULTS[fault][0]["rotor"] - 1
    assert np.abs(reference.rotor_thrust[:, rotor] - healthy.rotor_thrust[:, rotor]).max() > 0.1
    assert ours.run.column(f"Scenario.{ROTOR_INPUT_NAMES[rotor]}").min() < 1.0 or fault in ("stuck", "float")


@pytest.mark.parametrize("preset, controller", [("rotors", "adrc"), ("rotors_paper", "cc1"), ("paper", "cc2"),
                                                ("rigid_body", "cc2")])
def test_sensor_faults_and_noise_cosimulate_bit_for_bit_as_the_core(quadrotor_ssp, preset, controller):
    scenario = _scenario(ROTOR_FAULTS["effectiveness"] if get_preset(preset).coupling == "rotors" else (), SENSORS)
    ours, reference = _compare(quadrotor_ssp, scenario, preset, controller)
    measured = np.column_stack([ours.run.column(f"Plant.{name}") for name in MEASURED_NAMES])
    truth = np.column_stack([ours.run.column(f"Plant.{name}") for name in STATE_NAMES])
    # the controller read the measurements, which differ from the states where the faults act
    assert np.abs(measured[:, STATE_NAMES.index("Z")] - truth[:, STATE_NAMES.index("Z")]).max() > 1e-3
    np.testing.assert_array_equal(measured[:, STATE_NAMES.index("psi")], truth[:, STATE_NAMES.index("psi")])
    assert ours.scenario.sensors == scenario.sensors


def test_the_fmi3_fmus_run_rotor_and_sensor_faults_as_the_core(fmi3_ssp):
    _compare(fmi3_ssp, _scenario(ROTOR_FAULTS["stuck"], SENSORS), "rotors", "cc2")


def test_the_campaign_fmu_backend_runs_a_rotor_fault_with_noise_and_wind(quadrotor_ssp):
    document = _scenario(ROTOR_FAULTS["loss"], SENSORS).to_dict()
    document["wind"] = {"seed": 3, "w20": 5.0}
    scenario = scenario_from_dict(document, "test")
    preset = get_preset("rotors")
    row = {"backend": "fmu", "controller": "cc2"}
    task = RunTask(row=row, scenario=scenario, preset=preset, criterion=None, metric_settings=MetricSettings(),
                   ssp=str(quadrotor_ssp))
    result = simulate_task(task)
    reference = simulate(scenario, preset, "cc2")
    assert np.any(reference.disturbance[:, :3] != 0)   # the wind blew
    for name in COLUMNS + ("rotor_thrust",):
        np.testing.assert_array_equal(getattr(result, name), getattr(reference, name), err_msg=name)


# ------------------------------------------------------------------ the Plant FMU alone

H = 1e-3
PLANT_INPUTS = CONTROL_NAMES + ROTOR_INPUT_NAMES


def _plant(unzipped_fmus, name="plant", coupling="rotors", sensors=SENSORS, duration=1.0, **reals):
    slave = open_fmu(unzipped_fmus["QuadrotorPlant"], name)
    strings = {"coupling": coupling, "sensors_json": json.dumps(sensors) if sensors else ""}
    initialise(slave, strings=strings, reals={"sensor_duration": duration, "initial_Z": 1.0, **reals})
    return slave


def _inputs(k):
    """Hover thrust with a small roll/pitch wobble; rotor 2 at 70 % from sample 50, rotor 4 stuck from sample 120."""
    u = [19.6 + np.sin(0.05 * k), 0.0, 0.0, 0.0, 0.5 * np.sin(0.1 * k), 0.3 * np.cos(0.07 * k), 0.0]
    eta = [1.0, 0.7 if k >= 50 else 1.0, 1.0, 1.0]
    stuck = [-1.0, -1.0, -1.0, 3.0 if k >= 120 else -1.0]
    return u + eta + stuck


def _steps(slave, first, last):
    outputs = STATE_NAMES + MEASURED_NAMES + MOTOR_NAMES
    rows = []
    for k in range(first, last):
        slave.setReal(refs(slave, PLANT_INPUTS), _inputs(k))
        slave.doStep(k * H, H)
        rows.append(slave.getReal(refs(slave, outputs)))
    return np.array(rows)


def test_plant_state_round_trips_are_bit_for_bit_with_rotors_and_noise_running(unzipped_fmus):
    slave = _plant(unzipped_fmus)
    try:
        _steps(slave, 0, 100)
        saved = slave.getFMUstate()
        serialized = slave.serializeFMUstate(saved)
        first = _steps(slave, 100, 300)
        slave.setFMUstate(saved)
        again = _steps(slave, 100, 300)
        restored = slave.deSerializeFMUstate(serialized)
        slave.setFMUstate(restored)
        from_bytes = _steps(slave, 100, 300)
        slave.freeFMUstate(saved)
        slave.freeFMUstate(restored)
    finally:
        slave.freeInstance()
    states, measured, motors = first[:, :12], first[:, 12:24], first[:, 24:]
    z = STATE_NAMES.index("Z")
    assert np.std(measured[:, z] - states[:, z]) > 0.01   # the noise runs (1e-3 / sqrt(1 ms) = 0.032 m)
    assert np.ptp(motors[:, 1]) > 0.1                      # the motors move
    np.testing.assert_array_equal(again, first)
    np.testing.assert_array_equal(from_bytes, first)


def test_the_serialized_state_restores_into_a_fresh_instance(unzipped_fmus):
    source, target = _plant(unzipped_fmus, "source"), _plant(unzipped_fmus, "target")
    try:
        _steps(source, 0, 140)
        state = source.getFMUstate()
        serialized = source.serializeFMUstate(state)
        source.freeFMUstate(state)
        expected = _steps(source, 140, 200)
        moved = target.deSerializeFMUstate(serialized)
        target.setFMUstate(moved)
        target.freeFMUstate(moved)
        np.testing.assert_array_equal(_steps(target, 140, 200), expected)
    finally:
        source.freeInstance()
        target.freeInstance()


def test_noise_is_seeded_and_reproducible(unzipped_fmus):
    runs = []
    for seed in (7, 7, 8):
        slave = _plant(unzipped_fmus, sensors={**SENSORS, "seed": seed})
        try:
            runs.append(_steps(slave, 0, 50)[:, 12:24])
        finally:
            slave.freeInstance()
    np.testing.assert_array_equal(runs[0], runs[1])
    assert np.any(runs[0] != runs[2])


@pytest.mark.parametrize("name, value, message", [
    ("eta_rotor3", 1.5, r"input eta_rotor3 = 1.5 at t=0.0 is outside \[0, 1\]; the step is refused"),
    ("stuck_rotor1", 50.0, r"input stuck_rotor1 = 50.0 at t=0.0 is more than the rotor's T_max = 11.19.* N"),
    ("eta_rotor2", float("nan"), r"input eta_rotor2 = nan at t=0.0 is not finite"),
])
def test_bad_rotor_inputs_are_refused_in_one_line(unzipped_fmus, name, value, message):
    slave = _plant(unzipped_fmus, sensors=None)
    try:
        before = slave.getReal(refs(slave, STATE_NAMES + MOTOR_NAMES))
        slave.setReal(refs(slave, PLANT_INPUTS), _inputs(0))
        slave.setReal([slave.vr[name]], [value])
        with pytest.raises(FMICallException):
            slave.doStep(0.0, H)
        assert slave.getReal(refs(slave, STATE_NAMES + MOTOR_NAMES)) == before
    finally:
        slave.freeInstance()
    assert __import__("re").search(message, logged(slave)), logged(slave)


def test_a_communication_point_off_the_sensor_grid_is_refused(unzipped_fmus):
    slave = _plant(unzipped_fmus)
    try:
        slave.setReal(refs(slave, PLANT_INPUTS), _inputs(0))
        with pytest.raises(FMICallException):
            slave.doStep(0.0, 2 * H)
    finally:
        slave.freeInstance()
    assert "is not the next point 0.001 s of the sensor grid" in logged(slave)


@pytest.mark.parametrize("sensors_json, message", [
    ("{", "parameter sensors_json is not valid JSON"),
    (json.dumps({"faults": [{"state": "Q", "type": "bias", "value": 1}]}),
     "parameter sensors_json: sensors.faults[0].state: unknown state 'Q'"),
    (json.dumps({"faults": [{"state": "Z", "type": "delay", "value": 1e9}]}), "a delay must be an integer"),
])
def test_bad_sensor_parameters_are_refused_at_initialisation(unzipped_fmus, sensors_json, message):
    slave = open_fmu(unzipped_fmus["QuadrotorPlant"])
    try:
        with pytest.raises(FMICallException):
            initialise(slave, strings={"sensors_json": sensors_json})
    finally:
        slave.freeInstance()
    assert message in logged(slave), logged(slave)


def test_a_sensor_grid_beyond_its_bound_is_refused_before_any_work(unzipped_fmus):
    slave = open_fmu(unzipped_fmus["QuadrotorPlant"])
    try:
        with pytest.raises(FMICallException):
            initialise(slave, strings={"sensors_json": json.dumps(SENSORS)}, reals={"sensor_duration": 1e9})
    finally:
        slave.freeInstance()
    assert "ask for a sensor grid of 1000000000001 samples (at most 1000000)" in logged(slave), logged(slave)


def test_a_bad_rotor_parameter_is_refused_at_initialisation(unzipped_fmus):
    slave = open_fmu(unzipped_fmus["QuadrotorPlant"])
    try:
        with pytest.raises(FMICallException):
            initialise(slave, strings={"coupling": "rotors"}, reals={"arm_length": -1.0})
    finally:
        slave.freeInstance()
    assert "parameter arm_length must be a finite number > 0, got -1.0" in logged(slave), logged(slave)


def test_model_exchange_refuses_the_rotors_coupling_naming_why(unzipped_fmus):
    from fmpy import simulate_fmu  # lazy

    messages = []
    with pytest.raises(FMICallException):
        simulate_fmu(str(unzipped_fmus["QuadrotorPlant"]), fmi_type="ModelExchange", stop_time=0.01,
                     start_values={"coupling": 3}, logger=lambda *args: messages.append(args[-1].decode()))
    assert any("coupling 'rotors' runs in co-simulation only: its four motor states" in text for text in messages)
