"""FMUs inside FMPy (Python already running): simulate_fmu, FMU2Slave with all types, threads, isolation."""

from __future__ import annotations

import re
import shutil
import subprocess
import sys
import threading
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu
from fmpy.fmi2 import FMU2Slave
from pyfmu_test_support import SLAVE_FILES, Recorder, open_slave

from pyfmu_build.builder import load_slave_class


def _standalone_lag(k, u, steps, h):
    lag = load_slave_class(SLAVE_FILES["Lag"])()
    lag.k, lag.u = k, u
    lag.setup(0.0)
    for n in range(steps):
        lag.step(n * h, h)
    return lag.y


def test_simulate_fmu_with_start_values_of_all_types(fmus):
    result = simulate_fmu(str(fmus["Lag"]), stop_time=0.5, output_interval=0.01,
                          start_values={"k": 2.0, "u": 1.0, "frozen": False, "label": "renamed"},
                          output=["y", "steps", "frozen"])
    assert result["steps"][-1] == 50
    # simulate_fmu derives each step size from accumulated times, so allow rounding
    assert result["y"][-1] == pytest.approx(_standalone_lag(2.0, 1.0, 50, 0.01), rel=1e-12)
    assert not result["frozen"].any()


def test_fmu2slave_gets_and_sets_all_four_types(unzipped):
    slave = open_slave(unzipped["Lag"])
    vr = slave.vr
    slave.setupExperiment(startTime=0.0)
    slave.setString([vr["label"]], ["before init"])
    slave.enterInitializationMode()
    slave.setString([vr["label"]], ["während"])  # non-ASCII, UTF-8 both ways
    # setup() runs on demand in initialisation mode, so the echo of the label is current
    assert slave.getString([vr["echo"]]) == ["während".encode()]
    slave.setReal([vr["u"]], [1.0])
    slave.exitInitializationMode()
    time, h = 0.0, 0.001
    for _ in range(10):
        slave.doStep(time, h)
        time += h
    y_running = slave.getReal([vr["y"]])[0]
    slave.setBoolean([vr["frozen"]], [True])
    slave.setReal([vr["k"]], [5.0])  # tunable parameter: allowed while stepping
    for _ in range(5):
        slave.doStep(time, h)
        time += h
    assert slave.getReal([vr["y"]])[0] == y_running  # frozen
    assert slave.getInteger([vr["steps"]]) == [15]
    assert slave.getBoolean([vr["frozen"]]) == [True]
    assert slave.getReal([vr["k"], vr["tau"]]) == [5.0, 0.1]
    slave.setBoolean([vr["frozen"]], [False])
    slave.doStep(time, 0.002)  # a different communication step size
    expected = y_running + 0.002 * (5.0 * 1.0 - y_running) / 0.1
    assert slave.getReal([vr["y"]])[0] == expected
    slave.terminate()
    slave.freeInstance()


def test_calls_from_other_threads(unzipped):
    slave = open_slave(unzipped["Oscillators"])
    slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()
    slave.exitInitializationMode()
    errors = []

    def advance(start, count):
        try:
            for n in range(start, start + count):
                slave.doStep(n * 1e-3, 1e-3)
        except Exception as exc:  # reported in the main thread
            errors.append(exc)

    for start in (0, 100, 200):
        worker = threading.Thread(target=advance, args=(start, 100))
        worker.start()
        worker.join()
    advance(300, 100)
    assert not errors
    threaded = slave.getReal([slave.vr["x0"]])[0]
    slave.terminate()
    slave.freeInstance()
    reference = open_slave(unzipped["Oscillators"])
    reference.setupExperiment(startTime=0.0)
    reference.enterInitializationMode()
    reference.exitInitializationMode()
    for n in range(400):
        reference.doStep(n * 1e-3, 1e-3)
    assert reference.getReal([reference.vr["x0"]])[0] == threaded
    reference.terminate()
    reference.freeInstance()


def test_instances_of_one_fmu_are_independent(unzipped):
    slaves = [open_slave(unzipped["Lag"], instance_name=f"lag{i}") for i in range(3)]
    for i, slave in enumerate(slaves):
        slave.setupExperiment(startTime=0.0)
        slave.enterInitializationMode()
        slave.setReal([slave.vr["u"]], [float(i)])
        slave.exitInitializationMode()
    for n in range(20):
        for slave in slaves:
            slave.doStep(n * 0.01, 0.01)
    finals = [slave.getReal([slave.vr["y"]])[0] for slave in slaves]
    assert finals == [_standalone_lag(1.0, float(i), 20, 0.01) for i in range(3)]
    for slave in slaves:
        slave.terminate()
        slave.freeInstance()


def test_fmus_whose_modules_share_names_do_not_collide(unzipped):
    values = {}
    opened = []
    for name in ("TwinA", "TwinB", "TwinA"):
        slave = open_slave(unzipped[name], instance_name=name)
        slave.setupExperiment(startTime=0.0)
        slave.enterInitializationMode()
        slave.exitInitializationMode()
        slave.doStep(0.0, 0.5)
        values.setdefault(name, []).append(slave.getReal([slave.vr["y"]])[0])
        opened.append(slave)
    assert values == {"TwinA": [1.5, 1.5], "TwinB": [100.5]}
    assert "helper" not in sys.modules and "model" not in sys.modules
    for slave in opened:
        slave.terminate()
        slave.freeInstance()


def test_bundled_package_is_imported_privately(unzipped, fmus):
    with zipfile.ZipFile(fmus["PackageUser"]) as archive:
        assert "resources/python/gadgets/core.py" in archive.namelist()
    slave = open_slave(unzipped["PackageUser"])
    slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()
    slave.setReal([slave.vr["u"]], [2.0])
    assert slave.getReal([slave.vr["y"]]) == [6.0]  # setup() ran on demand
    slave.exitInitializationMode()
    slave.setReal([slave.vr["u"]], [-1.5])
    slave.doStep(0.0, 0.1)
    assert slave.getReal([slave.vr["y"]]) == [-4.5]
    assert "gadgets" not in sys.modules
    slave.terminate()
    slave.freeInstance()


def test_python_host_of_another_version_is_refused(unzipped, tmp_path):
    other = tmp_path / "Lag"
    shutil.copytree(unzipped["Lag"], other)
    record = other / "resources" / "pyfmu_record.txt"
    record.write_text(re.sub(r"python_version=.*", "python_version=3.99", record.read_text()))
    description = read_model_description(str(other))
    slave = FMU2Slave(guid=description.guid, unzipDirectory=str(other), modelIdentifier="Lag", instanceName="x")
    recorder = Recorder()
    with pytest.raises(Exception, match="Failed to instantiate"):
        slave.instantiate(callbacks=recorder.callbacks)
    running = ".".join(map(str, sys.version_info[:3]))
    # the release number and nothing after it (not the build date of sys.version)
    expected = f"this FMU was built for Python 3.99 but the process runs Python {running}"
    assert re.search(re.escape(expected) + r"$", recorder.text(), re.MULTILINE), recorder.text()
    slave.freeLibrary()


def test_numpy_slave_matches_its_standalone_run(unzipped):
    slave = open_slave(unzipped["Oscillators"])
    slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()
    slave.exitInitializationMode()
    standalone = load_slave_class(SLAVE_FILES["Oscillators"])()
    standalone.setup(0.0)
    for n in range(200):
        u = [(n % 5) * 0.5, 1.0, -1.0]
        slave.setReal([slave.vr["u0"], slave.vr["u1"], slave.vr["u2"]], u)
        standalone.u0, standalone.u1, standalone.u2 = u
        slave.doStep(n * 1e-3, 1e-3)
        standalone.step(n * 1e-3, 1e-3)
    got = slave.getReal([slave.vr[name] for name in ("x0", "x1", "x2", "energy")])
    assert got == [standalone.x0, standalone.x1, standalone.x2, standalone.energy]
    assert np.isfinite(got).all() and got[3] > 0
    slave.terminate()
    slave.freeInstance()


@pytest.mark.parametrize("name", ["Lag", "Oscillators"])
def test_simulate_fmu_runs_to_the_end(fmus, name):
    result = simulate_fmu(str(fmus[name]), stop_time=0.2, output_interval=0.001)
    assert len(result) == 201


@pytest.mark.parametrize("free", [True, False])
def test_python_host_exits_cleanly_with_numpy_slave(unzipped, free):
    script = f"""
import sys
sys.path.insert(0, {str(Path(__file__).parent)!r})
from pyfmu_test_support import open_slave
slave = open_slave(__import__("pathlib").Path({str(unzipped["Oscillators"])!r}))
slave.setupExperiment(startTime=0.0)
slave.enterInitializationMode()
slave.exitInitializationMode()
for n in range(100):
    slave.doStep(n * 1e-3, 1e-3)
if {free}:
    slave.terminate()
    slave.freeInstance()
    slave.freeLibrary()
print("done")
"""
    result = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120)
    assert result.returncode == 0 and result.stdout.strip() == "done", result.stderr


def test_calls_with_the_gil_held_by_the_caller(unzipped):
    """ctypes.PyDLL keeps the GIL during the call (FMPy's CDLL releases it): both must work."""
    import ctypes

    directory = unzipped["Lag"]
    description = read_model_description(str(directory))
    library = ctypes.PyDLL(str(directory / "binaries" / "linux64" / "Lag.so"))
    library.fmi2Instantiate.restype = ctypes.c_void_p
    library.fmi2Instantiate.argtypes = [ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_char_p,
                                        ctypes.c_void_p, ctypes.c_int, ctypes.c_int]
    for name in ("fmi2EnterInitializationMode", "fmi2ExitInitializationMode", "fmi2Terminate"):
        getattr(library, name).argtypes = [ctypes.c_void_p]
    library.fmi2FreeInstance.argtypes = [ctypes.c_void_p]
    library.fmi2DoStep.argtypes = [ctypes.c_void_p, ctypes.c_double, ctypes.c_double, ctypes.c_int]
    library.fmi2SetReal.argtypes = library.fmi2GetReal.argtypes = [
        ctypes.c_void_p, ctypes.POINTER(ctypes.c_uint), ctypes.c_size_t, ctypes.POINTER(ctypes.c_double)]
    recorder = Recorder()
    component = library.fmi2Instantiate(b"held", 1, description.guid.encode(),
                                        (directory / "resources").as_uri().encode(),
                                        ctypes.addressof(recorder.callbacks), 0, 0)
    assert component
    vr_u, vr_y = (ctypes.c_uint * 1)(2), (ctypes.c_uint * 1)(3)
    assert library.fmi2EnterInitializationMode(component) == 0
    assert library.fmi2SetReal(component, vr_u, 1, (ctypes.c_double * 1)(1.0)) == 0
    assert library.fmi2ExitInitializationMode(component) == 0
    for n in range(10):
        assert library.fmi2DoStep(component, n * 0.01, 0.01, 1) == 0
    y = (ctypes.c_double * 1)()
    assert library.fmi2GetReal(component, vr_y, 1, y) == 0
    assert y[0] == _standalone_lag(1.0, 1.0, 10, 0.01)
    assert library.fmi2Terminate(component) == 0
    library.fmi2FreeInstance(component)
    assert recorder.messages == []


def test_two_instances_stepped_concurrently_from_two_threads(unzipped):
    slaves = [open_slave(unzipped["Oscillators"], instance_name=f"osc{i}") for i in range(2)]
    for slave in slaves:
        slave.setupExperiment(startTime=0.0)
        slave.enterInitializationMode()
        slave.exitInitializationMode()
    errors = []

    def advance(slave):
        try:
            for n in range(300):
                slave.doStep(n * 1e-3, 1e-3)
        except Exception as exc:
            errors.append(exc)

    workers = [threading.Thread(target=advance, args=(slave,)) for slave in slaves]
    for worker in workers:
        worker.start()
    for worker in workers:
        worker.join()
    assert not errors
    finals = [slave.getReal([slave.vr["x0"], slave.vr["energy"]]) for slave in slaves]
    assert finals[0] == finals[1]
    for slave in slaves:
        slave.terminate()
        slave.freeInstance()
