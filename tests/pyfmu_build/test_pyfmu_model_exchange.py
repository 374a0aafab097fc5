"""Model Exchange (FMI 2.0) of a slave with continuous states: the Spring slave (tests/pyfmu_build/slaves/spring.py)
as one archive with both interfaces, run by FMPy (simulate_fmu with CVode, and its low-level calls), by fmusim and
by a C host without Python; the state machine and its errors; FMU states and several instances in ME."""

from __future__ import annotations

import ctypes
import math
import shutil
import subprocess
import zipfile
from pathlib import Path

import fmpy
import numpy as np
import pytest
from fmi_tools import run_tool
from fmpy import read_model_description
from fmpy.fmi2 import FMU2Model, FMU2Slave, fmi2EventInfo
from fmpy.validation import validate_fmu
from model_exchange_support import SPRING, V0, X0, C, K, M, derivatives_at, exact, refused, rk4, vector
from pyfmu_test_support import SLAVES, Recorder

from pyfmu_build import build_fmu

HERE = Path(__file__).parent


@pytest.fixture(scope="module")
def spring_fmu(tmp_path_factory) -> Path:
    return build_fmu(SPRING, tmp_path_factory.mktemp("spring"))


@pytest.fixture(scope="module", params=[2, 3], ids=["fmi2", "fmi3"])
def spring_fmu_of_each_version(request, spring_fmu, tmp_path_factory) -> Path:
    """The Spring FMU as FMI 2.0 and as FMI 3.0 (test_pyfmu_model_exchange3.py has the FMI 3.0 calls)."""
    return spring_fmu if request.param == 2 else build_fmu(SPRING, tmp_path_factory.mktemp("spring3"), fmi_version=3)


@pytest.fixture(scope="module")
def spring_dir(spring_fmu, tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("spring_unzipped")
    with zipfile.ZipFile(spring_fmu) as archive:
        archive.extractall(root)
    return root


def open_model(directory: Path, instance_name: str = "me") -> FMU2Model:
    """An instantiated FMPy FMU2Model (Model Exchange) with a recording logger, ``.vr`` and ``.nx``."""
    description = read_model_description(str(directory))
    model = FMU2Model(guid=description.guid, unzipDirectory=str(directory),
                      modelIdentifier=description.modelExchange.modelIdentifier, instanceName=instance_name)
    model.recorder = Recorder()
    model.instantiate(callbacks=model.recorder.callbacks)
    model.vr = {variable.name: variable.valueReference for variable in description.modelVariables}
    model.nx = len(description.derivatives)
    return model


def to_continuous_time(model: FMU2Model, reals=None) -> None:
    for name, value in (reals or {}).items():
        model.setReal([model.vr[name]], [value])
    model.setupExperiment(startTime=0.0)
    model.enterInitializationMode()
    model.exitInitializationMode()
    assert model.newDiscreteStates() == (False, False, False, False, False, 0.0)
    model.enterContinuousTimeMode()


# ---------------------------------------------------------------------------- the archive


def test_one_archive_offers_model_exchange_and_co_simulation_and_validates(spring_fmu):
    assert validate_fmu(str(spring_fmu)) == []
    result = subprocess.run(["fmpy", "validate", str(spring_fmu)], capture_output=True, text=True)
    assert "No problems found" in result.stdout, result.stdout + result.stderr
    description = read_model_description(str(spring_fmu))
    assert description.modelExchange.modelIdentifier == description.coSimulation.modelIdentifier == "Spring"
    assert description.numberOfEventIndicators == 0
    assert description.modelExchange.providesDirectionalDerivative is False
    by_name = {variable.name: variable for variable in description.modelVariables}
    assert [(d.variable.name, d.variable.derivative.name) for d in description.derivatives] == [
        ("der(x)", "x"), ("der(v)", "v")]
    assert {u.variable.name for u in description.initialUnknowns} == {"der(x)", "der(v)", "energy"}
    # an output computed from the states depends on them in Model Exchange; the states themselves on nothing
    outputs = {u.variable.name: [v.name for v in u.dependencies] for u in description.outputs}
    assert outputs == {"x": [], "v": [], "energy": ["x", "v"]}
    assert by_name["der(v)"].causality == "local" and by_name["der(v)"].initial == "calculated"
    text = zipfile.ZipFile(spring_fmu).read("modelDescription.xml").decode()
    assert text.index("<ModelExchange") < text.index("<CoSimulation")


def test_co_simulation_of_the_same_archive_still_steps(spring_fmu):
    result = fmpy.simulate_fmu(str(spring_fmu), fmi_type="CoSimulation", stop_time=2.0, output_interval=0.01)
    truth = exact(result["time"])
    # four RK4 sub-steps of 2.5 ms: far below 1e-8 from the exact solution
    assert np.max(np.abs(result["x"] - truth[0])) < 1e-8


# ---------------------------------------------------------------------------- hosts integrating it


@pytest.mark.parametrize("rtol", [1e-6, 1e-9])
def test_fmpy_cvode_matches_solve_ivp_within_its_tolerance(spring_fmu_of_each_version, rtol):
    result = fmpy.simulate_fmu(str(spring_fmu_of_each_version), fmi_type="ModelExchange", solver="CVode", stop_time=2.0,
                               output_interval=0.01, relative_tolerance=rtol, output=["x", "v", "energy"])
    truth = exact(result["time"])
    error = max(np.max(np.abs(result["x"] - truth[0])), np.max(np.abs(result["v"] - truth[1])))
    # FMPy's CVode (BDF), absolute tolerance rtol * nominal (1.0): its global error over the 2 s, a few hundred
    # rtol (docs/pyfmu_build.md has the measured values), stays below 1000 rtol
    assert error < 1e3 * rtol, error
    energy = 0.5 * (K * truth[0] ** 2 + M * truth[1] ** 2)
    assert np.max(np.abs(result["energy"] - energy)) < 1e4 * rtol


def test_fmusim_cvode_matches_solve_ivp(spring_fmu_of_each_version, tmp_path):
    out = tmp_path / "out.csv"
    result = run_tool("fmusim", "--interface-type", "me", "--solver", "cvode", "--tolerance", "1e-8",
                      "--stop-time", "2", "--output-interval", "0.01", "--output-file", str(out),
                      str(spring_fmu_of_each_version))
    assert result.returncode == 0, result.stdout + result.stderr
    data = np.genfromtxt(out, delimiter=",", names=True)
    truth = exact(data["time"])
    assert np.max(np.abs(data["x"] - truth[0])) < 1e-5


def test_an_input_reaches_the_derivatives(spring_fmu):
    result = fmpy.simulate_fmu(str(spring_fmu), fmi_type="ModelExchange", solver="CVode", stop_time=2.0,
                               output_interval=0.01, relative_tolerance=1e-9, start_values={"u": 2.0})
    assert np.max(np.abs(result["x"] - exact(result["time"], u=2.0)[0])) < 1e-6


def test_c_host_without_python_integrates_bit_for_bit_like_fmpy(spring_dir, c_host_me):
    description = read_model_description(str(spring_dir))
    command = [str(c_host_me), str(spring_dir), "Spring", description.guid, "2", "500", "0.002", "1", "3"]
    result = subprocess.run(command, capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    states = [float(line.split()[-1]) for line in result.stdout.splitlines() if line.startswith("state ")]
    model = open_model(spring_dir)
    to_continuous_time(model)
    expected = rk4(model, [X0, V0], 500, 0.002)
    model.terminate()
    model.freeInstance()
    assert states == expected * 3  # three instances in one process, each as FMPy's run
    assert abs(expected[0] - exact([1.0])[0][0]) < 1e-9


def test_c_host_under_valgrind_has_no_invalid_access(spring_dir, c_host_me):
    if shutil.which("valgrind") is None:
        pytest.skip("valgrind is not installed (tools/setup.sh installs it)")
    description = read_model_description(str(spring_dir))
    command = ["valgrind", "--error-exitcode=99", f"--suppressions={HERE / 'valgrind.supp'}", str(c_host_me),
               str(spring_dir), "Spring", description.guid, "2", "50", "0.01", "1", "2"]
    result = subprocess.run(command, capture_output=True, text=True, timeout=600)
    assert result.returncode == 0, result.stderr[-4000:]
    assert "ERROR SUMMARY: 0 errors" in result.stderr


# ---------------------------------------------------------------------------- the calls


def test_derivatives_and_outputs_follow_the_states_time_and_inputs(spring_dir):
    model = open_model(spring_dir)
    to_continuous_time(model)
    x = (ctypes.c_double * 2)()
    model.getContinuousStates(x, 2)
    assert list(x) == [X0, V0]
    assert derivatives_at(model, 0.1, [0.5, -2.0]) == [-2.0, (0.0 - K * 0.5 - C * -2.0) / M]
    # outputs computed from the states are current after a set, without a step
    assert model.getReal([model.vr["x"], model.vr["energy"]]) == [0.5, 0.5 * (K * 0.25 + M * 4.0)]
    model.setReal([model.vr["u"]], [3.0])
    assert derivatives_at(model, 0.1, [0.5, -2.0])[1] == (3.0 - K * 0.5 - C * -2.0) / M
    model.enterEventMode()
    model.setReal([model.vr["k"]], [9.0])  # a tunable parameter, in Event Mode
    model.newDiscreteStates()
    model.enterContinuousTimeMode()
    dx = (ctypes.c_double * 2)()
    model.getDerivatives(dx, 2)
    assert dx[1] == (3.0 - 9.0 * 0.5 - C * -2.0) / M
    nominal = (ctypes.c_double * 2)()
    model.getNominalsOfContinuousStates(nominal, 2)
    assert list(nominal) == [1.0, 1.0]
    model.getEventIndicators(None, 0)
    model.terminate()
    model.freeInstance()


def test_the_state_machine_refuses_calls_out_of_their_mode(spring_dir):
    model = open_model(spring_dir)
    x = (ctypes.c_double * 2)(1.0, 2.0)
    assert "fmi2SetTime is not allowed in state Instantiated" in refused(model, model.setTime, 0.0)
    model.setupExperiment(startTime=0.0)
    model.enterInitializationMode()
    assert "fmi2GetDerivatives is not allowed in state InitializationMode" in refused(
        model, model.getDerivatives, x, 2)
    model.exitInitializationMode()  # Event Mode
    assert "fmi2SetContinuousStates is not allowed in state EventMode" in refused(
        model, model.setContinuousStates, x, 2)
    assert "fmi2CompletedIntegratorStep is not allowed in state EventMode" in refused(
        model, model.completedIntegratorStep)
    do_step = model.dll.fmi2DoStep  # FMPy's FMU2Model has no co-simulation calls
    do_step.argtypes = [ctypes.c_void_p, ctypes.c_double, ctypes.c_double, ctypes.c_int]
    assert do_step(model.component, 0.0, 0.1, 1) == 3  # fmi2Error
    assert "fmi2DoStep is not allowed in state EventMode" in model.recorder.text()
    model.enterContinuousTimeMode()
    assert "fmi2NewDiscreteStates is not allowed in state ContinuousTimeMode" in refused(
        model, model.fmi2NewDiscreteStates, model.component, ctypes.byref(fmi2EventInfo()))
    assert "fmi2EnterContinuousTimeMode is not allowed in state ContinuousTimeMode" in refused(
        model, model.enterContinuousTimeMode)
    # every refusal above left the instance usable
    assert derivatives_at(model, 0.0, [1.0, 0.0]) == [0.0, -K]
    model.terminate()
    assert "fmi2SetTime is not allowed in state Terminated" in refused(model, model.setTime, 1.0)
    model.freeInstance()


def test_bad_arguments_are_errors_with_a_message_and_change_nothing(spring_dir):
    model = open_model(spring_dir)
    to_continuous_time(model)
    x = (ctypes.c_double * 3)(1.0, 2.0, 3.0)
    assert "the length of the state vector is 3, but this FMU has 2 continuous states" in refused(
        model, model.setContinuousStates, x, 3)
    assert "the length of the derivative vector is 1, but this FMU has 2 continuous states" in refused(
        model, model.getDerivatives, x, 1)
    assert "fmi2GetContinuousStates: the state vector is NULL" in refused(model, model.getContinuousStates, None, 2)
    assert "is 1, but this FMU has none (numberOfEventIndicators=\"0\")" in refused(
        model, model.getEventIndicators, x, 1)
    assert "the time must be finite, got nan" in refused(model, model.setTime, math.nan)
    message = refused(model, model.setContinuousStates, vector([0.25, math.inf]), 2)
    assert "x[1], the state v, is inf; a state must be finite (nothing was set)" in message
    assert "enterEventMode is NULL" in refused(
        model, model.fmi2CompletedIntegratorStep, model.component, 1, None, None)
    states = (ctypes.c_double * 2)()
    model.getContinuousStates(states, 2)
    assert list(states) == [X0, V0]
    model.terminate()
    model.freeInstance()


def test_a_non_finite_derivative_is_an_error_naming_it(spring_dir):
    model = open_model(spring_dir)
    to_continuous_time(model)
    model.setReal([model.vr["u"]], [math.inf])
    dx = (ctypes.c_double * 2)()
    message = refused(model, model.getDerivatives, dx, 2)
    assert "the slave's derivatives gave its variable 'der(v)' (value reference 7) the value inf" in message
    # the instance is in Error: it can still be read and reset, then used again
    model.reset()
    to_continuous_time(model)
    assert derivatives_at(model, 0.0, [1.0, 0.0]) == [0.0, -K]
    model.terminate()
    model.freeInstance()


def test_model_exchange_calls_refuse_a_co_simulation_instance_and_back(spring_dir, tmp_path):
    description = read_model_description(str(spring_dir))
    slave = FMU2Slave(guid=description.guid, unzipDirectory=str(spring_dir), modelIdentifier="Spring",
                      instanceName="cs")
    recorder = Recorder()
    slave.instantiate(callbacks=recorder.callbacks)
    get_states = slave.dll.fmi2GetContinuousStates  # FMPy's FMU2Slave has no Model Exchange calls
    get_states.argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_size_t]
    x = (ctypes.c_double * 2)()
    slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()
    assert get_states(slave.component, x, 2) == 3  # fmi2Error
    assert ("fmi2GetContinuousStates: this instance was instantiated for co-simulation (fmuType fmi2CoSimulation); "
            "the Model Exchange functions need fmuType fmi2ModelExchange") in recorder.text()
    slave.exitInitializationMode()
    assert get_states(slave.component, x, 2) == 3
    assert "fmi2GetContinuousStates is not allowed in state StepComplete" in recorder.text()
    slave.doStep(0.0, 0.01)
    cs_state = slave.getFMUstate()
    model = open_model(spring_dir)
    to_continuous_time(model)
    message = refused(model, model.setFMUstate, cs_state)
    assert ("the state was taken in StepComplete, a co-simulation state, but this instance was instantiated for "
            "Model Exchange; nothing was changed") in message
    slave.freeFMUstate(cs_state)
    slave.terminate()
    slave.freeInstance()
    model.terminate()
    model.freeInstance()


def test_a_co_simulation_only_fmu_refuses_model_exchange(tmp_path):
    fmu = build_fmu(SLAVES / "lag.py", tmp_path)
    recorder = Recorder()
    directory = tmp_path / "lag"
    with zipfile.ZipFile(fmu) as archive:
        archive.extractall(directory)
    description = read_model_description(str(directory))
    assert description.modelExchange is None
    model = FMU2Model(guid=description.guid, unzipDirectory=str(directory), modelIdentifier="Lag", instanceName="x")
    with pytest.raises(Exception, match="Failed to instantiate"):
        model.instantiate(callbacks=recorder.callbacks)
    assert "supports co-simulation only: its slave declares no continuous states" in recorder.text()
    model.freeLibrary()


# ---------------------------------------------------------------------------- FMU states and instances


def test_fmu_state_round_trips_in_continuous_time_mode(spring_dir):
    model = open_model(spring_dir)
    to_continuous_time(model)
    x = rk4(model, [X0, V0], 100, 0.01)
    state = model.getFMUstate()
    serialized = model.serializeFMUstate(state)
    later = rk4(model, x, 50, 0.01)
    derivatives_then = derivatives_at(model, 1.0, x)
    model.setFMUstate(state)
    states = (ctypes.c_double * 2)()
    model.getContinuousStates(states, 2)
    assert list(states) == x  # the states as they were, and the mode: still Continuous-Time
    dx = (ctypes.c_double * 2)()
    model.getDerivatives(dx, 2)
    assert list(dx) == derivatives_then
    assert rk4(model, x, 50, 0.01) == later
    restored = model.deSerializeFMUstate(serialized)
    model.setFMUstate(restored)
    model.getContinuousStates(states, 2)
    assert list(states) == x
    model.freeFMUstate(restored)
    model.freeFMUstate(state)
    model.terminate()
    model.freeInstance()


def test_a_serialized_state_restores_into_another_instance(spring_dir):
    first = open_model(spring_dir, "first")
    to_continuous_time(first, reals={"k": 2.5})
    x = rk4(first, [X0, V0], 80, 0.01)
    data = first.serializeFMUstate(first.getFMUstate())
    second = open_model(spring_dir, "second")
    to_continuous_time(second)
    second.setFMUstate(second.deSerializeFMUstate(data))
    assert second.getReal([second.vr["k"]]) == [2.5]
    assert rk4(second, x, 20, 0.01) == rk4(first, x, 20, 0.01)
    for model in (first, second):
        model.terminate()
        model.freeInstance()


def test_instances_are_independent(spring_dir):
    stiff = open_model(spring_dir, "stiff")
    soft = open_model(spring_dir, "soft")
    to_continuous_time(stiff, reals={"k": 16.0})
    to_continuous_time(soft, reals={"k": 1.0})
    # interleaved evaluations: each instance keeps its own parameters, states and cached derivatives
    assert derivatives_at(stiff, 0.0, [1.0, 0.0]) == [0.0, -16.0]
    assert derivatives_at(soft, 0.0, [1.0, 0.0]) == [0.0, -1.0]
    x_stiff, x_soft = rk4(stiff, [X0, V0], 100, 0.01), rk4(soft, [X0, V0], 100, 0.01)
    assert abs(x_stiff[0] - exact([1.0], k=16.0)[0][0]) < 1e-6
    assert abs(x_soft[0] - exact([1.0], k=1.0)[0][0]) < 1e-6
    for model in (stiff, soft):
        model.terminate()
        model.freeInstance()


@pytest.fixture(scope="module")
def c_host_me(tmp_path_factory) -> Path:
    """tests/pyfmu_build/c_host_me.c compiled (no warnings allowed)."""
    compiler = shutil.which("cc") or shutil.which("gcc")
    if compiler is None:
        pytest.skip("no C compiler")
    binary = tmp_path_factory.mktemp("c_host_me") / "c_host_me"
    headers = Path(fmpy.__file__).parent / "c-code"
    result = subprocess.run([compiler, "-std=c11", "-O2", "-Wall", "-Wextra", f"-I{headers}", str(HERE / "c_host_me.c"),
                             "-o", str(binary), "-ldl"], capture_output=True, text=True)
    assert result.returncode == 0 and not result.stderr, result.stderr
    return binary
