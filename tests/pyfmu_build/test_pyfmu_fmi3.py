"""FMI 3.0 co-simulation FMUs from the same slaves (build_fmu(..., fmi_version=3)): the modelDescription, FMPy's
FMU3Slave and simulate_fmu, a C host without Python, fmusim, FMU state round trips, error paths, several instances."""

from __future__ import annotations

import math
import subprocess
import zipfile

import fmpy
import numpy as np
import pytest
from fmi3_support import FMI3_SLAVE_FILES, Recorder3, compile_c_host3, fmpy3_outputs, open_slave3, unzip
from fmi_tools import run_tool
from fmpy import read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave
from fmpy.fmi3 import FMU3Slave
from fmpy.validation import validate_fmu
from pyfmu_test_support import SLAVE_FILES

from pyfmu_build import build_fmu
from pyfmu_build.cli import main as pyfmu_build_main


def started(unzipped_dir, **options):
    """An FMU3Slave past initialisation (Step Mode), start time 0."""
    slave = open_slave3(unzipped_dir, **options)
    slave.enterInitializationMode(startTime=0.0)
    slave.exitInitializationMode()
    return slave


def refused(slave, call, *args):
    """Run slave.<call>(*args), which must fail with fmi3Error; the recorder's last message."""
    with pytest.raises(FMICallException) as caught:
        getattr(slave, call)(*args)
    assert caught.value.status == 3, caught.value
    return slave.recorder.messages[-1][2]


# ---------------------------------------------------------------------------- the FMU and its description
def test_every_fmi3_fmu_passes_fmpy_validate(fmus3):
    for name, fmu in fmus3.items():
        assert validate_fmu(str(fmu)) == [], name
        result = subprocess.run(["fmpy", "validate", str(fmu)], capture_output=True, text=True)
        assert "No problems found" in result.stdout, (name, result.stdout, result.stderr)


def test_fmi3_model_description_types_units_and_structure(fmus3):
    lag = read_model_description(str(fmus3["Lag"]))
    assert lag.fmiVersion == "3.0" and lag.guid.startswith("{")
    cs = lag.coSimulation
    assert cs.canHandleVariableCommunicationStepSize and cs.canGetAndSetFMUstate and cs.canSerializeFMUstate
    assert cs.hasEventMode and not cs.providesDirectionalDerivative
    by_name = {v.name: v for v in lag.modelVariables}
    assert [by_name[n].type for n in ("k", "steps", "frozen", "label")] == ["Float64", "Int32", "Boolean", "String"]
    assert by_name["label"].start == "lag" and by_name["tau"].unit == "s"
    assert by_name["time"].causality == "independent"
    assert [u.variable.name for u in lag.outputs] == ["y", "steps", "echo"]
    assert [u.dependencies for u in lag.outputs] == [[], [], None]
    assert [u.variable.name for u in lag.initialUnknowns] == ["y"]
    # FMI 3.0 addresses dependencies by value reference: the exact-initial variables k, tau, steps, label, echo
    assert [v.valueReference for v in lag.initialUnknowns[0].dependencies] == [0, 1, 4, 6, 7]
    modes = read_model_description(str(fmus3["Modes"]))
    assert [(t.name, [item.name for item in t.items]) for t in modes.typeDefinitions] == [
        ("Mode", ["slow", "fast", "off"]), ("Shape", ["square", "round"])]
    mode = {v.name: v for v in modes.modelVariables}["mode"]
    assert mode.type == "Enumeration" and mode.declaredType.name == "Mode" and mode.start == "2"
    with zipfile.ZipFile(fmus3["Lag"]) as archive:
        names = set(archive.namelist())
    assert {"binaries/x86_64-linux/Lag.so", "sources/fmi3_functions.c", "sources/fmi3Functions.h"} <= names
    assert "sources/fmi2_functions.c" not in names


def test_fmi3_binary_exports_the_fmi3_functions_only(unzipped3):
    binary = unzipped3["Lag"] / "binaries" / "x86_64-linux" / "Lag.so"
    exported = subprocess.run(["nm", "-D", "--defined-only", str(binary)], capture_output=True, text=True).stdout
    names = [line.split()[-1] for line in exported.splitlines() if line.split()[-2:-1] == ["T"]]
    assert len(names) == 75 and all(name.startswith("fmi3") for name in names), names
    undefined = subprocess.run(["nm", "-D", "--undefined-only", str(binary)], capture_output=True, text=True).stdout
    assert "Py" not in undefined


def test_pyfmu_build_cli_writes_fmi3(tmp_path):
    assert pyfmu_build_main([str(SLAVE_FILES["Lag"]), "--out", str(tmp_path), "--fmi-version", "3"]) == 0
    assert read_model_description(str(tmp_path / "Lag.fmu")).fmiVersion == "3.0"
    with pytest.raises(SystemExit):
        pyfmu_build_main([str(SLAVE_FILES["Lag"]), "--out", str(tmp_path), "--fmi-version", "4"])


# ---------------------------------------------------------------------------- hosts
def test_fmu3slave_steps_like_the_fmi2_build(unzipped, unzipped3):
    """The same slave, the same calls: FMI 3.0 and FMI 2.0 outputs bit for bit."""
    fmi3 = started(unzipped3["Lag"])
    description = read_model_description(str(unzipped["Lag"]))
    fmi2 = FMU2Slave(guid=description.guid, unzipDirectory=str(unzipped["Lag"]), modelIdentifier="Lag",
                     instanceName="two")
    fmi2.instantiate()
    fmi2.setupExperiment(startTime=0.0)
    fmi2.enterInitializationMode()
    fmi2.exitInitializationMode()
    vr = fmi3.vr
    for step in range(50):
        u = math.sin(0.1 * step)
        fmi3.setFloat64([vr["u"]], [u])
        fmi2.setReal([vr["u"]], [u])
        fmi3.setBoolean([vr["frozen"]], [step % 7 == 3])
        fmi2.setBoolean([vr["frozen"]], [step % 7 == 3])
        event, terminate, early, last = fmi3.doStep(step * 1e-3, 1e-3)
        assert (event, terminate, early) == (False, False, False) and last == step * 1e-3 + 1e-3
        fmi2.doStep(step * 1e-3, 1e-3)
        assert fmi3.getFloat64([vr["y"]]) == fmi2.getReal([vr["y"]])
        assert fmi3.getInt32([vr["steps"]]) == fmi2.getInteger([vr["steps"]]) == [step + 1]
    assert fmi3.getString([vr["echo"]]) == ["lag"]
    fmi3.terminate()
    fmi3.freeInstance()
    fmi2.terminate()
    fmi2.freeInstance()


def test_simulate_fmu_runs_an_fmi3_fmu(fmus3):
    result = fmpy.simulate_fmu(str(fmus3["Lag"]), stop_time=0.5, output_interval=0.01, start_values={"u": 1.0},
                               output=["y", "steps"])
    assert result["steps"][-1] == 50
    # Euler steps of y' = (u - y) / 0.1 from 0 with h = 0.01: y_n = 1 - 0.9^n
    assert result["y"][-1] == pytest.approx(1 - 0.9 ** 50, rel=1e-12)


def test_c_host_without_python_matches_fmpy_and_replays_a_state(unzipped3, tmp_path):
    host = compile_c_host3(tmp_path)
    lag = read_model_description(str(unzipped3["Lag"]))
    result = subprocess.run([str(host), str(unzipped3["Lag"]), "Lag", lag.guid, "40", "0.01", "2", "3"],
                            capture_output=True, text=True, env={"PATH": "/usr/bin:/bin"}, timeout=120)
    assert result.returncode == 0, result.stderr
    assert "replay identical" in result.stdout
    value = float(result.stdout.split("output 3 ")[1].split()[0])
    assert value == fmpy3_outputs(unzipped3["Lag"], 40, ["u"], ["y"], 0.01)[0]


def test_a_standalone_fmi3_fmu_runs_in_a_c_host_with_its_own_runtime(tmp_path):
    fmu = build_fmu(FMI3_SLAVE_FILES["Sampler"], tmp_path, standalone=True, fmi_version=3)
    directory = unzip(fmu, tmp_path / "u")
    assert "libpython=$RESOURCES/" in (directory / "resources" / "pyfmu_record.txt").read_text()
    description = read_model_description(str(directory))
    vr = {v.name: v.valueReference for v in description.modelVariables}
    result = subprocess.run([str(compile_c_host3(tmp_path)), str(directory), "Sampler", description.guid, "20", "0.01",
                             str(vr["u"]), str(vr["y"]), str(vr["tick"])], capture_output=True, text=True,
                            env={"PATH": "/usr/bin:/bin"}, timeout=300)
    assert result.returncode == 0, result.stderr
    value = float(result.stdout.split(f"output {vr['y']} ")[1].split()[0])
    assert value == 2 * ((19 % 5) * 0.5) + 0.01  # the last tick's sample: 2 u + the interval


def test_fmusim_runs_an_fmi3_fmu(fmus3, tmp_path):
    out = tmp_path / "lag.csv"
    result = run_tool("fmusim", "--interface-type", "cs", "--stop-time", "0.5", "--output-interval", "0.01",
                      "--start-value", "u", "1", "--output-file", str(out), str(fmus3["Lag"]))
    assert result.returncode == 0, result.stdout + result.stderr
    rows = [line.split(",") for line in out.read_text().splitlines()]
    header, last = [name.strip('"') for name in rows[0]], rows[-1]
    assert float(last[0]) == pytest.approx(0.5)
    assert float(last[header.index("y")]) == pytest.approx(1 - 0.9 ** 50, rel=1e-9)


def test_instances_in_one_process_are_independent(unzipped3):
    a, b = started(unzipped3["Lag"], instance_name="a"), started(unzipped3["Lag"], instance_name="b")
    twin_a, twin_b = started(unzipped3["TwinA"]), started(unzipped3["TwinB"])
    a.setFloat64([a.vr["u"]], [1.0])
    b.setFloat64([b.vr["u"]], [-1.0])
    for step in range(10):
        for slave in (a, b, twin_a, twin_b):
            slave.doStep(step * 0.01, 0.01)
    assert a.getFloat64([a.vr["y"]])[0] == pytest.approx(1 - 0.9 ** 10) == -b.getFloat64([b.vr["y"]])[0]
    # the twins' helper modules share a name but differ in content (tests/pyfmu_build/slaves/twin_*)
    assert twin_a.getFloat64([twin_a.vr["y"]]) != twin_b.getFloat64([twin_b.vr["y"]])
    for slave in (a, b, twin_a, twin_b):
        slave.terminate()
        slave.freeInstance()


# ---------------------------------------------------------------------------- FMU state
def trajectory(slave, steps, start):
    values = []
    for step in range(steps):
        slave.setFloat64([slave.vr["u"]], [math.cos(step)])
        slave.doStep((start + step) * 0.01, 0.01)
        values.append(slave.getFloat64([slave.vr["y"]])[0])
    return np.array(values).tobytes()


def test_state_get_set_and_serialize_round_trips_are_bit_identical(unzipped3):
    slave = started(unzipped3["Lag"])
    trajectory(slave, 5, 0)
    state = slave.getFMUState()
    data = slave.serializeFMUState(state)
    after = trajectory(slave, 20, 5)
    slave.setFMUState(state)
    assert trajectory(slave, 20, 5) == after
    slave.setFMUState(slave.deserializeFMUState(data))
    assert trajectory(slave, 20, 5) == after
    # into a fresh instance, from the bytes
    fresh = started(unzipped3["Lag"], instance_name="fresh")
    fresh.setFMUState(fresh.deserializeFMUState(data))
    assert trajectory(fresh, 20, 5) == after
    assert fresh.getInt32([fresh.vr["steps"]]) == [25]
    # every byte is checked: a flipped bit is refused with one line, the instance untouched
    spoiled = bytearray(data)
    spoiled[len(spoiled) // 2] ^= 0x10
    message = refused(fresh, "deserializeFMUState", bytes(spoiled))
    assert message.startswith("fmi3DeserializeFMUState: the state's SHA-256 checksum does not match its bytes")
    slave.freeFMUState(state)
    for instance in (slave, fresh):
        instance.terminate()
        instance.freeInstance()


def test_state_functions_of_a_slave_without_states_say_so(unzipped3):
    slave = started(unzipped3["Faulty"])
    message = refused(slave, "getFMUState")
    assert message == "fmi3GetFMUState is not supported: the slave sets can_get_and_set_state = False"
    slave.freeInstance()


# ---------------------------------------------------------------------------- error paths
def test_calls_in_the_wrong_state_are_errors_that_leave_the_state(unzipped3):
    slave = open_slave3(unzipped3["Lag"])
    assert refused(slave, "doStep", 0.0, 0.01) == "fmi3DoStep is not allowed in state Instantiated"
    assert refused(slave, "enterStepMode") == "fmi3EnterStepMode is not allowed in state Instantiated"
    slave.enterInitializationMode(startTime=0.0)
    slave.exitInitializationMode()
    assert refused(slave, "exitInitializationMode") == "fmi3ExitInitializationMode is not allowed in state StepMode"
    # without event mode the host stays in Step Mode
    assert "eventModeUsed = false" in refused(slave, "enterEventMode")
    assert refused(slave, "updateDiscreteStates") == "fmi3UpdateDiscreteStates is not allowed in state StepMode"
    slave.doStep(0.0, 0.01)  # still in Step Mode
    slave.terminate()
    assert refused(slave, "doStep", 0.01, 0.01) == "fmi3DoStep is not allowed in state Terminated"
    slave.freeInstance()


def test_bad_arguments_are_errors_with_the_reason(unzipped3):
    slave = started(unzipped3["Lag"])
    assert "unknown value reference 99" in refused(slave, "getFloat64", [99])
    assert "unknown value reference 0" in refused(slave, "getInt32", [0])  # a Float64
    assert refused(slave, "getFloat32", [0]) == ("fmi3GetFloat32: unknown value reference 0: this FMU has no Float32 "
                                                 "variables (its types are Float64, Int32, Enumeration (as Int64), "
                                                 "Boolean and String)")
    assert "not an Enumeration" in refused(slave, "getInt64", [4])
    assert "nValues is 2" in refused(slave, "getFloat64", [3], 2)
    assert "cannot be set in state StepMode" in refused(slave, "setFloat64", [1], [0.5])  # tau, fixed
    assert "communicationStepSize must be positive and finite" in refused(slave, "doStep", 0.0, math.inf)
    assert "unknown log category 'logNothing'" in refused(slave, "setDebugLogging", True, ["logNothing"])
    # none of it changed the state: the instance steps on
    slave.doStep(0.0, 0.01)
    slave.terminate()
    slave.freeInstance()


def test_a_non_finite_output_is_an_error_and_error_allows_reset_only(unzipped3):
    slave = started(unzipped3["Lag"])
    slave.setFloat64([slave.vr["u"]], [1.0])
    slave.setFloat64([slave.vr["k"]], [math.inf])  # tunable: the next step's y is infinite
    message = refused(slave, "doStep", 0.0, 0.01)
    assert message == ("the slave's step gave its variable 'y' (value reference 3) the value inf; a variable computed "
                       "by the slave must be finite, so the call is an error")
    assert refused(slave, "doStep", 0.0, 0.01) == "fmi3DoStep is not allowed in state Error"
    assert refused(slave, "terminate") == "fmi3Terminate is not allowed in state Error"
    assert slave.getFloat64([slave.vr["y"]]) == [math.inf]  # readable, to see what went wrong
    slave.reset()
    slave.enterInitializationMode(startTime=0.0)
    slave.exitInitializationMode()
    slave.doStep(0.0, 0.01)
    assert slave.getFloat64([slave.vr["y"]]) == [0.0]  # u back at its start value
    slave.terminate()
    slave.freeInstance()


def test_log_categories_and_a_slave_exception(unzipped3):
    slave = open_slave3(unzipped3["Faulty"], logging_on=True)
    slave.setDebugLogging(True, ["logInfo", "logStatusError"])
    slave.setInt32([slave.vr["raise_at_step"]], [1])
    slave.enterInitializationMode(startTime=0.0)
    slave.exitInitializationMode()
    assert (0, "logInfo", "setup ran") in slave.recorder.messages
    slave.doStep(0.0, 0.1)
    message = refused(slave, "doStep", 0.1, 0.1)
    assert message.startswith("Faulty.step raised:\nTraceback")
    assert "ZeroDivisionError: step 1 failed on purpose" in message
    assert slave.recorder.messages[-1][1] == "logStatusError"
    assert refused(slave, "doStep", 0.1, 0.1) == "fmi3DoStep is not allowed in state Error"
    slave.reset()
    slave.setDebugLogging(False, [])  # info off; warnings and errors are always reported
    slave.enterInitializationMode(startTime=0.0)
    slave.exitInitializationMode()
    count = len(slave.recorder.messages)
    for k in range(3):
        slave.doStep(k * 0.1, 0.1)
    assert slave.recorder.messages[count:] == [(1, "logStatusWarning", "third step is warned about")]
    slave.terminate()
    slave.freeInstance()


def test_enumerations_are_int64_and_refuse_values_of_no_item(unzipped3):
    slave = open_slave3(unzipped3["Modes"])
    vr = slave.vr
    slave.setInt64([vr["mode"]], [1])  # slow: gain 0.5
    slave.enterInitializationMode(startTime=0.0)
    slave.setFloat64([vr["u"]], [4.0])
    slave.exitInitializationMode()
    slave.doStep(0.0, 0.1)
    assert slave.getFloat64([vr["y"]]) == [2.0] and slave.getInt64([vr["mode"]]) == [1]
    assert "is an Enumeration; FMI 3.0 gets and sets it with fmi3GetInt64/fmi3SetInt64" in refused(
        slave, "getInt32", [vr["mode"]])
    assert "3 is not a value of the Enumeration Shape" in refused(slave, "setInt64", [vr["shape"]], [3])
    assert "is not a value of the Enumeration" in refused(slave, "setInt64", [vr["shape"]], [1 << 40])
    slave.setInt64([vr["shape"]], [2])
    slave.doStep(0.1, 0.1)
    assert slave.getInt64([vr["echoed"]]) == [2] and slave.getString([vr["picked"]]) == ["slow/off/round"]
    slave.terminate()
    slave.freeInstance()


def test_instantiation_refusals_are_logged(unzipped3):
    description = read_model_description(str(unzipped3["Lag"]))
    slave = FMU3Slave(guid="{not-this-one}", unzipDirectory=str(unzipped3["Lag"]), modelIdentifier="Lag",
                      instanceName="x")
    recorder = Recorder3()
    with pytest.raises(Exception, match="Failed to instantiate"):
        slave.instantiate(logMessage=recorder.callback)
    assert f"wrong instantiationToken '{{not-this-one}}'; this FMU is {description.guid}" in recorder.text()
    slave.freeLibrary()


def test_a_variable_named_time_is_refused_for_fmi3(tmp_path):
    slave = tmp_path / "timed.py"
    slave.write_text("from pyfmu_build import Real, Slave\n\n\nclass Timed(Slave):\n"
                     "    time = Real(causality='output')\n\n    def step(self, t, h):\n        pass\n")
    with pytest.raises(ValueError, match=r"Timed.time is named 'time', the name of FMI 3.0's independent variable"):
        build_fmu(slave, tmp_path, fmi_version=3)
    assert build_fmu(slave, tmp_path).is_file()  # FMI 2.0 has no such variable
