"""Ctrl-C: a KeyboardInterrupt inside the slave ends the FMI call with fmi2Error ("interrupted") and reaches a
Python host right after the call returns; a C host gets the error only. Also the wrapper's one-line messages for a
host's wrong arguments and a slave that cannot import a module."""

from __future__ import annotations

import ctypes
import math
import os
import signal
import subprocess
import sys
import threading
import time

import pytest
from fmpy import read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import fmi2LastSuccessfulTime, fmi2Terminated
from host_support import host_command
from pyfmu_test_support import Recorder, open_slave
from test_pyfmu_hosts import ENV_WITHOUT_PYTHON

HOW = {"raise": 1, "signal": 2, "spin": 3}


def _interruptible(unzipped, how: str, spin_s: float = 5.0):
    slave = open_slave(unzipped["Interruptible"])
    slave.setInteger([slave.vr["how"]], [HOW[how]])
    slave.setReal([slave.vr["spin_s"]], [spin_s])
    slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()
    slave.exitInitializationMode()
    slave.doStep(0.0, 0.1)
    return slave


def _assert_interrupted_and_recoverable(slave):
    messages = [(status, category, text) for status, category, text in slave.recorder.messages if status >= 3]
    assert messages == [(3, "logStatusError",
                         "Interruptible.step: interrupted (KeyboardInterrupt); the call did not complete")]
    assert slave.getInteger([slave.vr["count"]]) == [1]  # the interrupted step completed nothing
    with pytest.raises(FMICallException):
        slave.doStep(0.1, 0.1)  # the Error state
    slave.reset()
    slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()
    slave.exitInitializationMode()
    slave.doStep(0.0, 0.1)
    assert slave.getInteger([slave.vr["count"]]) == [1]
    slave.freeInstance()


@pytest.mark.parametrize("how", ["raise", "signal"])
def test_a_keyboard_interrupt_in_the_slave_reaches_the_python_host_after_the_call(unzipped, how):
    slave = _interruptible(unzipped, how)
    slave.setReal([slave.vr["u"]], [2.0])
    with pytest.raises(KeyboardInterrupt):
        slave.doStep(0.1, 0.1)
    _assert_interrupted_and_recoverable(slave)


def test_sigint_from_another_thread_during_a_long_step_stops_it_and_reaches_the_host(unzipped):
    slave = _interruptible(unzipped, "spin", spin_s=30.0)
    slave.setReal([slave.vr["u"]], [2.0])
    timer = threading.Timer(0.3, os.kill, (os.getpid(), signal.SIGINT))
    started = time.perf_counter()
    timer.start()
    try:
        with pytest.raises(KeyboardInterrupt):
            slave.doStep(0.1, 0.1)
    finally:
        timer.cancel()
    assert time.perf_counter() - started < 10.0  # the 30 s step was stopped
    _assert_interrupted_and_recoverable(slave)


def test_in_a_c_host_an_interrupt_is_just_the_error(c_host, unzipped):
    # the C host sets input u to ((step % 5) * 0.5): 2.0 at the fifth step, where the slave raises KeyboardInterrupt
    result = subprocess.run(host_command(c_host, unzipped["Interruptible"], 10, ["u"], []),
                            capture_output=True, text=True, env=ENV_WITHOUT_PYTHON, timeout=120)
    assert result.returncode == 1, (result.returncode, result.stderr)
    assert "Interruptible.step: interrupted (KeyboardInterrupt); the call did not complete" in result.stderr
    assert "fmi2DoStep" in result.stderr and "returned status 3" in result.stderr


def test_status_inquiries_with_a_wrong_kind_or_a_null_value_say_what_is_wrong(unzipped):
    slave = open_slave(unzipped["Lag"])
    slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()
    slave.exitInitializationMode()
    slave.doStep(0.0, 0.1)
    component = ctypes.c_void_p(slave.component)
    library = slave.dll
    library.fmi2GetRealStatus.argtypes = [ctypes.c_void_p, ctypes.c_int, ctypes.c_void_p]
    library.fmi2GetBooleanStatus.argtypes = [ctypes.c_void_p, ctypes.c_int, ctypes.c_void_p]
    assert library.fmi2GetRealStatus(component, fmi2LastSuccessfulTime, None) == 3
    assert library.fmi2GetRealStatus(component, fmi2Terminated, ctypes.byref(ctypes.c_double())) == 3
    assert library.fmi2GetBooleanStatus(component, fmi2Terminated, None) == 3
    text = slave.recorder.text()
    assert ("fmi2GetRealStatus(fmi2LastSuccessfulTime): the value argument is NULL; pass the address of the "
            "variable to receive the status") in text
    assert ("fmi2GetRealStatus: status kind 3 (fmi2Terminated) has no value of this type; FMI 2.0 defines only "
            "fmi2LastSuccessfulTime (2) for fmi2GetRealStatus") in text
    assert "fmi2GetBooleanStatus(fmi2Terminated): the value argument is NULL" in text
    assert "got kind" not in text
    assert slave.getRealStatus(fmi2LastSuccessfulTime) == pytest.approx(0.1)  # the good call still works
    slave.freeInstance()


@pytest.mark.parametrize("t, h, message", [
    (0.0, math.inf, "communicationStepSize must be positive and finite, got inf"),
    (0.0, math.nan, "communicationStepSize must be positive and finite, got nan"),
    (math.nan, 0.1, "currentCommunicationPoint must be finite, got nan"),
    (-math.inf, 0.1, "currentCommunicationPoint must be finite, got -inf"),
])
def test_a_non_finite_communication_point_or_step_is_refused(unzipped, t, h, message):
    slave = open_slave(unzipped["Lag"])
    slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()
    slave.exitInitializationMode()
    with pytest.raises(FMICallException):
        slave.doStep(t, h)
    assert message in slave.recorder.text()
    slave.doStep(0.0, 0.1)  # a host mistake: nothing changed
    slave.freeInstance()


def test_a_slave_that_cannot_import_a_module_logs_one_line(unzipped, monkeypatch):
    monkeypatch.setenv("PYFMU_TEST_MISSING_IMPORT", "1")  # the slave imports a module its FMU lacks
    unzipped_dir = unzipped["MissingImport"]
    library = ctypes.CDLL(str(unzipped_dir / "binaries" / "linux64" / "MissingImport.so"))
    library.fmi2Instantiate.restype = ctypes.c_void_p
    library.fmi2Instantiate.argtypes = [ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_char_p,
                                        ctypes.c_void_p, ctypes.c_int, ctypes.c_int]
    recorder = Recorder()
    guid = read_model_description(str(unzipped_dir)).guid.encode()
    component = library.fmi2Instantiate(b"raw", 1, guid, (unzipped_dir / "resources").as_uri().encode(),
                                        ctypes.addressof(recorder.callbacks), 0, 0)
    assert component is None
    (status, category, message), = recorder.messages
    assert (status, category) == (3, "logStatusError")
    assert message == ("loading the slave failed: the slave needs the module 'pyfmu_test_no_such_module', which this "
                       f"Python 3.{sys.version_info.minor} cannot import (it is not bundled); install it in this "
                       "Python or run the FMU in a host without Python")
