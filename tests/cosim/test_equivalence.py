"""The FMU co-simulation (Gauss-Seidel) reproduces the core reference simulator to 1e-9.

Short runs with the fault onset and the disturbance window moved into them, so that every part
of the scenario is exercised: every controller on both presets, both fault cases, and a 2 ms step.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from quav_ftc.core.scenario_file import paper_scenario
from quav_ftc.core.simulator import simulate
from quav_ftc.paper.simulate import simulate_ssp_file

TOLERANCE = 1e-9
DURATION, ONSET, WINDOW = 0.6, 0.3, (0.1, 0.45)


def _scenario(case: str, step: float):
    s = paper_scenario(case)
    return dataclasses.replace(
        s, duration=DURATION, sample_time=step, faults=dataclasses.replace(s.faults, onset=ONSET),
        disturbances=dataclasses.replace(s.disturbances, start=WINDOW[0], end=WINDOW[1]))


def _cosim(ssp, preset_set, controller, case, step):
    overrides = {"Scenario.fault_onset": ONSET, "Scenario.disturbance_start": WINDOW[0],
                 "Scenario.disturbance_end": WINDOW[1], "Scenario.duration": DURATION, "Scenario.sample_time": step}
    return simulate_ssp_file(ssp, [preset_set, controller, case], stop_time=DURATION, step_size=step,
                             overrides=overrides).result


@pytest.mark.parametrize("preset_set, preset, controller, case, step", [
    ("table1", "paper", "adrc", "constant", 1e-3),
    ("table1", "paper", "cc1", "constant", 1e-3),
    ("table1", "paper", "cc2", "constant", 1e-3),
    ("table1", "paper", "cc2", "time_varying", 1e-3),
    ("rigid_body", "rigid_body", "adrc", "time_varying", 1e-3),
    ("rigid_body", "rigid_body", "cc1", "constant", 1e-3),
    ("rigid_body", "rigid_body", "cc2", "constant", 1e-3),
    ("table1", "paper", "cc2", "constant", 2e-3),
])
def test_cosimulation_reproduces_the_reference_simulator(quadrotor_ssp, preset_set, preset, controller, case, step):
    ours = _cosim(quadrotor_ssp, preset_set, controller, case, step)
    reference = simulate(_scenario(case, step), preset, controller)
    assert ours.status == reference.status == "ok", ours.message
    np.testing.assert_array_equal(ours.t, reference.t)
    # total_disturbance: the true Z3, from the Controller's eso_input outputs through the core's function
    for name in ("state", "control", "eso", "reference", "effectiveness", "disturbance", "total_disturbance"):
        difference = np.abs(getattr(ours, name) - getattr(reference, name)).max()
        assert difference <= TOLERANCE, f"{name}: max |co-simulation - reference| = {difference:g}"
    # the run crossed the disturbance window and the fault
    assert np.any(reference.disturbance != 0) and np.any(reference.effectiveness < 1)


def test_jacobi_differs_by_its_one_step_delay(quadrotor_ssp):
    step = 1e-3
    jacobi = simulate_ssp_file(quadrotor_ssp, ["cc2"], stop_time=0.2, step_size=step, algorithm="jacobi").result
    exact = simulate_ssp_file(quadrotor_ssp, ["cc2"], stop_time=0.2, step_size=step).result
    # the plant's first step is the same (Jacobi applies the initial output u(x0, r0)) ...
    np.testing.assert_array_equal(jacobi.state[:2], exact.state[:2])
    np.testing.assert_array_equal(jacobi.control[0], exact.control[0])
    # ... then it applies the controller's previous sample
    assert np.abs(jacobi.state[2:] - exact.state[2:]).max() > 1e-6


def test_a_parameter_the_fmu_refuses_is_reported_with_its_message(quadrotor_ssp):
    with pytest.raises(ValueError, match=r"initialisation failed: Controller: .*fmi2Error: ValueError: parameter "
                                         r"M = 0.0: the mass must be a finite number > 0"):
        simulate_ssp_file(quadrotor_ssp, overrides={"Controller.M": 0.0}, stop_time=0.01)
    # a choice that is no item of its Enumeration does not reach the FMU
    with pytest.raises(ValueError, match=r"override: parameter 'controller': 'cc9' is not an item of the Enumeration "
                                         r"Controller: choose one of adrc \(1\), cc1 \(2\), cc2 \(3\)"):
        simulate_ssp_file(quadrotor_ssp, overrides={"Controller.controller": "cc9"}, stop_time=0.01)


def test_other_fmpy_users_keep_their_log_messages(quadrotor_ssp, quadrotor_fmus, tmp_path, capsys):
    # FMPy's logger proxy is process-wide: messages of instances that are not ours still reach FMPy's printer
    import zipfile

    from fmpy import read_model_description
    from fmpy.fmi2 import FMU2Slave

    with pytest.raises(ValueError):
        simulate_ssp_file(quadrotor_ssp, overrides={"Controller.controller": "cc9"}, stop_time=0.01)
    with zipfile.ZipFile(quadrotor_fmus["FaultTolerantController"]) as archive:
        archive.extractall(tmp_path)
    model = read_model_description(str(tmp_path))
    fmu = FMU2Slave(guid=model.guid, unzipDirectory=str(tmp_path), modelIdentifier=model.coSimulation.modelIdentifier,
                    instanceName="someone_else")
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    with pytest.raises(Exception):
        fmu.setInteger([next(v.valueReference for v in model.modelVariables if v.name == "controller")], [8])
    fmu.freeInstance()
    assert "8 is not a value of the Enumeration Controller" in capsys.readouterr().out


def test_metrics_windows_come_from_the_scenario_the_scenario_fmu_ran(quadrotor_ssp):
    paper = simulate_ssp_file(quadrotor_ssp, ["time_varying"], stop_time=0.01)
    assert paper.scenario.faults == paper_scenario("time_varying").faults
    assert (paper.controller, paper.preset, paper.fault_case) == ("cc2", "paper", "time_varying")
    moved = simulate_ssp_file(quadrotor_ssp, stop_time=0.01,
                              overrides={"Scenario.fault_onset": ONSET, "Scenario.disturbance_start": WINDOW[0],
                                         "Scenario.disturbance_end": WINDOW[1]})
    assert moved.fault_case == "fmu_constant"      # no longer the paper's scenario: filed under its own name
    assert (moved.scenario.fault_onset, moved.scenario.disturbances.start, moved.scenario.disturbances.end) == (
        ONSET, *WINDOW)
    healthy = simulate_ssp_file(quadrotor_ssp, ["none"], stop_time=0.01, overrides={"Scenario.fault_onset": ONSET})
    assert healthy.scenario.fault_onset == float("inf")
    # the initial state is the Plant's: another one is not the paper's scenario
    lifted = simulate_ssp_file(quadrotor_ssp, ["time_varying"], stop_time=0.01, overrides={"Plant.initial_Z": 2.05})
    assert lifted.fault_case == "fmu_time_varying" and lifted.scenario.initial_state[2] == 2.05
    np.testing.assert_allclose(paper.scenario.initial_state, paper_scenario("time_varying").initial_state, atol=1e-12)