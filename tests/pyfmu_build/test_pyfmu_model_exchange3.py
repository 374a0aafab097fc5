"""FMI 3.0 Model Exchange of a slave with continuous states (the Spring slave, as in test_pyfmu_model_exchange.py
for FMI 2.0, which also runs FMPy's CVode and fmusim on both versions): one archive with both interfaces, FMU3Model's
calls, the state machine and its errors, FMU states, several instances, and what FMI 3.0 refuses."""

from __future__ import annotations

import ctypes
import math
import subprocess
import textwrap
import zipfile
from pathlib import Path

import pytest
from fmi3_support import Recorder3, open_slave3
from fmpy import read_model_description
from fmpy.fmi3 import FMU3Model
from fmpy.validation import validate_fmu
from model_exchange_support import SPRING, V0, X0, C, K, M, derivatives_at, exact, refused, rk4, vector

from pyfmu_build import build_fmu
from pyfmu_build.builder import BuildError


@pytest.fixture(scope="module")
def spring3_fmu(tmp_path_factory) -> Path:
    return build_fmu(SPRING, tmp_path_factory.mktemp("spring3"), fmi_version=3)


@pytest.fixture(scope="module")
def spring3_dir(spring3_fmu, tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("spring3_unzipped")
    with zipfile.ZipFile(spring3_fmu) as archive:
        archive.extractall(root)
    return root


def open_model3(directory: Path, instance_name: str = "me3") -> FMU3Model:
    """An instantiated FMPy FMU3Model with ``.recorder`` (its log) and ``.vr``."""
    description = read_model_description(str(directory))
    model = FMU3Model(guid=description.guid, unzipDirectory=str(directory),
                      modelIdentifier=description.modelExchange.modelIdentifier, instanceName=instance_name)
    model.recorder = Recorder3()
    model.instantiate(logMessage=model.recorder.callback)
    model.vr = {variable.name: variable.valueReference for variable in description.modelVariables}
    return model


def to_continuous_time(model: FMU3Model, reals=None) -> None:
    for name, value in (reals or {}).items():
        model.setFloat64([model.vr[name]], [value])
    model.enterInitializationMode(startTime=0.0)
    model.exitInitializationMode()
    assert model.updateDiscreteStates() == (False, False, False, False, False, 0.0)
    model.enterContinuousTimeMode()


def test_one_fmi3_archive_offers_model_exchange_and_co_simulation(spring3_fmu):
    assert validate_fmu(str(spring3_fmu)) == []
    result = subprocess.run(["fmpy", "validate", str(spring3_fmu)], capture_output=True, text=True)
    assert "No problems found" in result.stdout, result.stdout + result.stderr
    description = read_model_description(str(spring3_fmu))
    assert description.fmiVersion == "3.0"
    assert description.modelExchange.modelIdentifier == description.coSimulation.modelIdentifier == "Spring"
    assert [(d.variable.name, d.variable.derivative.name) for d in description.derivatives] == [
        ("der(x)", "x"), ("der(v)", "v")]
    assert {u.variable.name for u in description.initialUnknowns} >= {"der(x)", "der(v)"}
    text = zipfile.ZipFile(spring3_fmu).read("modelDescription.xml").decode()
    assert '<ContinuousStateDerivative valueReference="6"/>' in text and 'derivative="4"' in text


def test_the_fmi3_calls_integrate_like_fmi2(spring3_dir):
    model = open_model3(spring3_dir)
    to_continuous_time(model)
    assert model.getNumberOfContinuousStates() == 2 and model.getNumberOfEventIndicators() == 0
    x = (ctypes.c_double * 2)()
    model.getContinuousStates(x, 2)
    assert list(x) == [X0, V0]
    assert derivatives_at(model, 0.1, [0.5, -2.0]) == [-2.0, (0.0 - K * 0.5 - C * -2.0) / M]
    assert model.getFloat64([model.vr["energy"]]) == [0.5 * (K * 0.25 + M * 4.0)]
    end = rk4(model, [X0, V0], 100, 0.01)
    assert abs(end[0] - exact([1.0])[0][0]) < 1e-8
    nominal = (ctypes.c_double * 2)()
    model.getNominalsOfContinuousStates(nominal, 2)
    assert list(nominal) == [1.0, 1.0]
    model.enterEventMode()
    model.setFloat64([model.vr["k"]], [9.0])
    model.updateDiscreteStates()
    model.enterContinuousTimeMode()
    assert derivatives_at(model, 1.0, [0.5, -2.0])[1] == (0.0 - 9.0 * 0.5 - C * -2.0) / M
    model.terminate()
    model.freeInstance()


def test_the_fmi3_state_machine_and_bad_arguments_are_refused_with_a_message(spring3_dir):
    model = open_model3(spring3_dir)
    x = (ctypes.c_double * 2)(1.0, 2.0)
    assert "fmi3SetTime is not allowed in state Instantiated" in refused(model, model.setTime, 0.0)
    model.enterInitializationMode(startTime=0.0)
    model.exitInitializationMode()  # Event Mode
    assert "fmi3SetContinuousStates is not allowed in state EventMode" in refused(
        model, model.setContinuousStates, x, 2)
    assert "a Model Exchange instance has no Step Mode" in refused(model, model.fmi3EnterStepMode, model.component)
    model.enterContinuousTimeMode()
    assert "fmi3UpdateDiscreteStates is not allowed in state ContinuousTimeMode" in refused(
        model, model.updateDiscreteStates)
    assert "the length of the state vector is 3, but this FMU has 2 continuous states" in refused(
        model, model.setContinuousStates, (ctypes.c_double * 3)(), 3)
    assert "x[0], the state x, is nan; a state must be finite (nothing was set)" in refused(
        model, model.setContinuousStates, vector([math.nan, 0.0]), 2)
    assert "but this FMU has none" in refused(model, model.getEventIndicators, x, 1)
    assert "the time must be finite, got inf" in refused(model, model.setTime, math.inf)
    model.setFloat64([model.vr["u"]], [math.inf])
    message = refused(model, model.getContinuousStateDerivatives, x, 2)
    assert "the slave's derivatives gave its variable 'der(v)' (value reference 7) the value inf" in message
    model.reset()
    to_continuous_time(model)
    assert derivatives_at(model, 0.0, [1.0, 0.0]) == [0.0, -K]
    model.terminate()
    model.freeInstance()


def test_fmi3_state_round_trips_and_instances_are_independent(spring3_dir):
    first, second = open_model3(spring3_dir, "first"), open_model3(spring3_dir, "second")
    to_continuous_time(first, reals={"k": 2.5})
    to_continuous_time(second)
    x = rk4(first, [X0, V0], 50, 0.01)
    assert derivatives_at(second, 0.0, [1.0, 0.0]) == [0.0, -K]  # its own k
    state = first.getFMUState()
    data = first.serializeFMUState(state)
    later = rk4(first, x, 30, 0.01)
    first.setFMUState(state)
    assert rk4(first, x, 30, 0.01) == later
    second.setFMUState(second.deserializeFMUState(data))
    assert second.getFloat64([second.vr["k"]]) == [2.5]
    assert rk4(second, x, 30, 0.01) == later
    first.freeFMUState(state)
    for model in (first, second):
        model.terminate()
        model.freeInstance()


def test_model_exchange_calls_refuse_an_fmi3_co_simulation_instance(spring3_dir):
    slave = open_slave3(spring3_dir, "cs3")
    slave.enterInitializationMode(startTime=0.0)
    get_states = slave.dll.fmi3GetContinuousStates
    get_states.argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_size_t]
    assert get_states(slave.component, (ctypes.c_double * 2)(), 2) == 3  # fmi3Error
    assert ("fmi3GetContinuousStates: this instance was instantiated for co-simulation (fmi3InstantiateCoSimulation)"
            in slave.recorder.text())
    slave.exitInitializationMode()
    slave.doStep(0.0, 0.01)
    slave.terminate()
    slave.freeInstance()


def test_a_co_simulation_only_fmi3_fmu_refuses_model_exchange(tmp_path):
    directory = tmp_path / "lag"
    with zipfile.ZipFile(build_fmu(SPRING.parent / "lag.py", tmp_path, fmi_version=3)) as archive:
        archive.extractall(directory)
    description = read_model_description(str(directory))
    assert description.modelExchange is None
    model = FMU3Model(guid=description.guid, unzipDirectory=str(directory), modelIdentifier="Lag", instanceName="x")
    recorder = Recorder3()
    with pytest.raises(Exception, match="Failed to instantiate"):
        model.instantiate(logMessage=recorder.callback)
    assert "provides co-simulation only: its slave declares no continuous states" in recorder.text()
    model.freeLibrary()


def test_fmi3_refuses_continuous_states_beside_a_clock_and_fmi2_builds_them(tmp_path):
    source = tmp_path / "clocked_states.py"
    source.write_text(textwrap.dedent('''
        from pyfmu_build import Clock, Real, Slave


        class ClockedStates(Slave):
            tick = Clock(0.01, fmi2="step")
            x = Real(0.0, causality="output", initial="exact")
            der_x = Real(causality="local")
            state_derivatives = {"x": "der_x"}

            def derivatives(self, time):
                self.der_x = 1.0

            def step(self, time, step_size):
                self.x += step_size
    '''))
    with pytest.raises(BuildError, match="declares continuous states .* and the clock 'tick': its FMI 3.0 Model "
                                         "Exchange would have to tick the clock"):
        build_fmu(source, tmp_path / "three", fmi_version=3)
    fmu = build_fmu(source, tmp_path / "two", fmi_version=2)
    assert read_model_description(str(fmu)).modelExchange is not None
