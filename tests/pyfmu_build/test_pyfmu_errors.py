"""Every error path: slave exceptions, refused steps, wrong states, bad value references and arguments."""

from __future__ import annotations

import ctypes

import pytest
from fmpy import read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import fmi2DoStepStatus, fmi2LastSuccessfulTime, fmi2Terminated
from pyfmu_test_support import Recorder, open_slave

ERROR, FATAL, DISCARD = 3, 4, 2


def _faulty(unzipped, logging_on=False, **integers):
    slave = open_slave(unzipped["Faulty"], logging_on=logging_on)
    slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()
    for name, value in integers.items():
        slave.setInteger([slave.vr[name]], [value])
    return slave


def _raw(unzipped_dir):
    description = read_model_description(str(unzipped_dir))
    identifier = description.coSimulation.modelIdentifier
    library = ctypes.CDLL(str(unzipped_dir / "binaries" / "linux64" / f"{identifier}.so"))
    library.fmi2Instantiate.restype = ctypes.c_void_p
    library.fmi2Instantiate.argtypes = [ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_char_p,
                                        ctypes.c_void_p, ctypes.c_int, ctypes.c_int]
    library.fmi2FreeInstance.argtypes = [ctypes.c_void_p]
    return library, description.guid.encode(), (unzipped_dir / "resources").as_uri().encode()


def test_exception_in_step_is_an_error_with_traceback_even_without_logging(unzipped):
    slave = _faulty(unzipped, raise_at_step=3)
    slave.exitInitializationMode()
    for n in range(3):
        slave.doStep(n * 0.1, 0.1)
    with pytest.raises(FMICallException, match="status 3"):
        slave.doStep(0.3, 0.1)
    text = slave.recorder.text()
    assert "Faulty.step raised" in text and "ZeroDivisionError: step 3 failed on purpose" in text
    assert 'faulty.py", line' in text  # the traceback points into the slave file
    assert (ERROR, "logStatusError") in [(s, c) for s, c, _ in slave.recorder.messages]
    with pytest.raises(FMICallException):  # the instance is in the Error state now
        slave.doStep(0.4, 0.1)
    assert "fmi2DoStep is not allowed in state Error" in slave.recorder.text()
    assert slave.getInteger([slave.vr["count"]]) == [3]  # values stay readable in Error
    slave.reset()  # and Reset makes it usable again
    slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()
    slave.exitInitializationMode()
    slave.doStep(0.0, 0.1)
    assert slave.getInteger([slave.vr["count"]]) == [1]
    slave.terminate()
    slave.freeInstance()


def test_exception_in_setup_fails_exit_initialization(unzipped):
    slave = open_slave(unzipped["Faulty"])
    slave.setupExperiment(startTime=0.0)
    slave.setBoolean([slave.vr["fail_setup"]], [True])
    slave.enterInitializationMode()
    with pytest.raises(FMICallException):
        slave.exitInitializationMode()
    assert "RuntimeError: setup failed on purpose" in slave.recorder.text()
    slave.freeInstance()


def test_refused_step_is_a_discard_with_terminated_status(unzipped):
    slave = _faulty(unzipped, refuse_at_step=2)
    slave.exitInitializationMode()
    slave.doStep(0.0, 0.25)
    slave.doStep(0.25, 0.25)
    with pytest.raises(FMICallException, match=f"status {DISCARD}"):
        slave.doStep(0.5, 0.25)
    assert slave.getBooleanStatus(fmi2Terminated)
    assert slave.getRealStatus(fmi2LastSuccessfulTime) == 0.5
    assert "refused the step from t=0.5" in slave.recorder.text()
    with pytest.raises(FMICallException):
        slave.doStep(0.5, 0.25)  # StepFailed: no further steps
    slave.terminate()
    slave.freeInstance()


def test_a_variable_of_the_wrong_type_is_an_error_naming_it(unzipped):
    slave = _faulty(unzipped, wrong_type_at_step=1)
    slave.exitInitializationMode()
    slave.doStep(0.0, 0.1)
    with pytest.raises(FMICallException, match="status 3"):
        slave.doStep(0.1, 0.1)
    assert "the slave's variable 'y' holds 'not a number', not a number" in slave.recorder.text()
    slave.freeInstance()


def test_info_messages_need_logging_but_warnings_do_not(unzipped):
    quiet = _faulty(unzipped)
    quiet.exitInitializationMode()
    for n in range(3):
        quiet.doStep(n * 0.1, 0.1)  # the third step logs a warning: status 1, no exception
    assert [(s, m) for s, _, m in quiet.recorder.messages] == [(1, "third step is warned about")]
    quiet.terminate()
    quiet.freeInstance()
    verbose = _faulty(unzipped, logging_on=True)
    verbose.exitInitializationMode()
    assert (0, "logInfo", "setup ran") in verbose.recorder.messages
    verbose.setDebugLogging(True, ["logStatusWarning"])
    with pytest.raises(FMICallException):
        verbose.setDebugLogging(True, ["noSuchCategory"])
    assert "unknown log category 'noSuchCategory'" in verbose.recorder.text()
    verbose.terminate()
    verbose.freeInstance()


def test_calls_in_the_wrong_state_are_errors(unzipped):
    slave = open_slave(unzipped["Lag"])
    with pytest.raises(FMICallException):
        slave.doStep(0.0, 0.1)
    with pytest.raises(FMICallException):
        slave.getReal([slave.vr["y"]])
    with pytest.raises(FMICallException):
        slave.exitInitializationMode()
    slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()
    with pytest.raises(FMICallException):
        slave.setupExperiment(startTime=0.0)
    slave.exitInitializationMode()
    with pytest.raises(FMICallException):
        slave.doStep(0.0, 0.0)
    text = slave.recorder.text()
    for expected in ("fmi2DoStep is not allowed in state Instantiated",
                     "fmi2GetReal is not allowed in state Instantiated",
                     "fmi2ExitInitializationMode is not allowed in state Instantiated",
                     "fmi2SetupExperiment is not allowed in state InitializationMode",
                     "communicationStepSize must be positive"):
        assert expected in text
    slave.terminate()
    with pytest.raises(FMICallException):
        slave.doStep(0.0, 0.1)
    slave.freeInstance()


def test_unknown_and_unsettable_value_references_are_errors(unzipped):
    slave = open_slave(unzipped["Lag"])
    vr = slave.vr
    slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()
    slave.exitInitializationMode()
    with pytest.raises(FMICallException):
        slave.getReal([99])
    with pytest.raises(FMICallException):
        slave.getReal([vr["steps"]])  # an Integer's value reference
    with pytest.raises(FMICallException):
        slave.setReal([vr["tau"]], [1.0])  # fixed parameter while stepping
    with pytest.raises(FMICallException):
        slave.setReal([vr["y"]], [1.0])  # calculated output
    with pytest.raises(FMICallException):
        slave.setString([vr["label"]], ["x"])  # fixed String parameter
    text = slave.recorder.text()
    assert "unknown value reference 99 (this FMU's Real variables have value references 0..3)" in text
    assert "unknown value reference 4" in text
    assert "variable 'tau' (value reference 1) cannot be set in state StepComplete" in text
    assert "variable 'y' (value reference 3) cannot be set" in text
    assert "variable 'label' (value reference 6) cannot be set" in text
    assert slave.getReal([vr["tau"]]) == [0.1]  # nothing was written
    slave.terminate()
    slave.freeInstance()


def test_unsupported_functions_are_errors_with_a_reason(unzipped):
    slave = open_slave(unzipped["Lag"])
    slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()
    slave.exitInitializationMode()
    slave.doStep(0.0, 0.1)
    with pytest.raises(FMICallException):
        slave.cancelStep()
    with pytest.raises(FMICallException):
        slave.getStatus(fmi2DoStepStatus)
    with pytest.raises(FMICallException):
        slave.getDirectionalDerivative([slave.vr["y"]], [slave.vr["u"]], [1.0])
    with pytest.raises(FMICallException):
        slave.setRealInputDerivatives([slave.vr["u"]], [1], [0.0])
    with pytest.raises(FMICallException):
        slave.deSerializeFMUstate(b"not a state at all, but long enough to hold a header.....")
    text = slave.recorder.text()
    for expected in ("fmi2CancelStep is not supported", "there is no asynchronous status",
                     "fmi2GetDirectionalDerivative is not supported", "canInterpolateInputs=false",
                     "are not a serialized state of a pyfmu_build FMU"):
        assert expected in text
    slave.terminate()
    slave.freeInstance()


def test_state_functions_refused_when_the_slave_opts_out(unzipped):
    slave = open_slave(unzipped["Faulty"])
    with pytest.raises(FMICallException):
        slave.getFMUstate()
    assert "can_get_and_set_state = False" in slave.recorder.text()
    slave.freeInstance()


def test_serialized_state_of_another_fmu_is_rejected(unzipped):
    lag = open_slave(unzipped["Lag"])
    state = lag.getFMUstate()
    data = lag.serializeFMUstate(state)
    lag.freeFMUstate(state)
    lag.freeInstance()
    twin = open_slave(unzipped["TwinA"])
    with pytest.raises(FMICallException):
        twin.deSerializeFMUstate(data)
    assert "belongs to the FMU with GUID" in twin.recorder.text()
    twin.freeInstance()


def test_instantiate_rejects_null_callbacks_wrong_guid_type_and_location(unzipped, capfd):
    library, guid, resources = _raw(unzipped["Lag"])
    assert library.fmi2Instantiate(b"a", 1, guid, resources, None, 0, 0) is None
    assert "callback functions structure is NULL" in capfd.readouterr().err
    recorder = Recorder()
    callbacks = ctypes.addressof(recorder.callbacks)
    assert library.fmi2Instantiate(b"b", 1, b"{not-the-guid}", resources, callbacks, 0, 0) is None
    assert library.fmi2Instantiate(b"c", 0, guid, resources, callbacks, 0, 0) is None
    assert library.fmi2Instantiate(b"d", 1, guid, b"http://example.com/resources", callbacks, 0, 0) is None
    assert library.fmi2Instantiate(b"e", 1, guid, b"file:///no/such/dir", callbacks, 0, 0) is None
    text = recorder.text()
    assert "wrong GUID '{not-the-guid}'" in text
    assert "supports co-simulation only" in text
    assert "cannot use the resource location 'http://example.com/resources'" in text
    assert "cannot open /no/such/dir/pyfmu_record.txt" in text
    # no resource location: the resources directory beside the binary is used
    component = library.fmi2Instantiate(b"f", 1, guid, None, callbacks, 0, 0)
    assert component is not None
    library.fmi2FreeInstance(component)
