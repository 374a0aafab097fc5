"""Broken archives, FMUs and SSDs: each one line naming the file and the element, exit status 2, never a crash.

The toy system of tests/cosim/toy_system.py, with one member broken at a time: a truncated FMU in
the .ssp, an FMU without resources/, a run whose record does not fit in memory, an FMU without its
shared library, with another modelIdentifier, with a truncated shared library (loading it would
die by SIGBUS), an Integer connector, a negative stop time, a schema error.
"""

from __future__ import annotations

import functools
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest
from toy_system import make_toy_ssp

from quav_ftc.cli import main
from quav_ftc.cosim import components as components_module
from quav_ftc.cosim.components import Component, check_shared_object
from quav_ftc.cosim.master import CoSimulation
from quav_ftc.cosim.system import read_system


def rewrite_zip(source: Path, target: Path, edit) -> Path:
    """Copy a zip archive member by member; ``edit(name, data)`` returns the new data or None (dropped)."""
    with zipfile.ZipFile(source) as zin, zipfile.ZipFile(target, "w", zipfile.ZIP_DEFLATED) as zout:
        for info in zin.infolist():
            data = edit(info.filename, zin.read(info.filename))
            if data is not None:
                zout.writestr(info.filename, data)
    return target


@pytest.fixture()
def toy_ssp(toy_fmus, tmp_path) -> Path:
    return make_toy_ssp(tmp_path / "toy.ssp", toy_fmus)


def _one_line_error(capsys, argv) -> str:
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err, err
    return err


def _edit_ssd(toy_ssp: Path, tmp_path: Path, edit) -> Path:
    return rewrite_zip(toy_ssp, tmp_path / "edited.ssp",
                       lambda n, d: edit(d.decode()).encode() if n == "SystemStructure.ssd" else d)


# ---------------------------------------------------------------------------- simulate / the master
def test_truncated_fmu_in_the_archive_is_one_line(toy_ssp, tmp_path, capsys):
    broken = rewrite_zip(toy_ssp, tmp_path / "broken.ssp",
                         lambda n, d: d[:len(d) // 2] if n == "resources/Integrator.fmu" else d)
    with pytest.raises(ValueError, match=r"broken\.ssp:resources/Integrator\.fmu: not a readable zip archive"):
        CoSimulation(broken)
    err = _one_line_error(capsys, ["simulate", str(broken), "--out", str(tmp_path / "out"), "--no-progress"])
    assert "broken.ssp:resources/Integrator.fmu" in err


def test_fmu_without_resources_is_one_line(toy_ssp, toy_fmus, tmp_path, capsys):
    bare = rewrite_zip(toy_fmus["Integrator"], tmp_path / "Integrator.fmu",
                       lambda n, d: None if n.startswith("resources/") else d)
    broken = make_toy_ssp(tmp_path / "bare.ssp", toy_fmus, resources={"resources/Integrator.fmu": bare})
    with pytest.raises(ValueError, match=r"bare\.ssp:resources/Integrator\.fmu: component Plant: fmi2Instantiate failed"):
        CoSimulation(broken)
    err = _one_line_error(capsys, ["simulate", str(broken), "--out", str(tmp_path / "out"), "--no-progress"])
    assert "bare.ssp:resources/Integrator.fmu: component Plant" in err


def test_a_record_larger_than_memory_is_refused_before_any_work(toy_ssp):
    with CoSimulation(toy_ssp) as cosim:
        calls = []
        cosim.initialise = lambda: calls.append(1)  # must not be reached
        with pytest.raises(ValueError, match=r"toy\.ssp: stop time 10000000\.0 s .* GiB, more than the .* GiB of "
                                             r"memory available"):
            cosim.run(stop_time=1e7, step_size=1e-3)
        assert not calls


def test_the_memory_check_uses_the_one_available_memory():
    from quav_ftc.core import simulator
    from quav_ftc.cosim import master
    from quav_ftc.limits import available_memory

    assert master.available_memory is available_memory is simulator.available_memory


# ---------------------------------------------------------------------------- the SSD
def test_an_integer_connector_is_refused(toy_ssp, tmp_path):
    edited = _edit_ssd(toy_ssp, tmp_path, lambda t: t.replace('kind="input"><ssc:Real/>',
                                                              'kind="input"><ssc:Integer/>', 1))
    with pytest.raises(ValueError, match=r"edited\.ssp:SystemStructure\.ssd: line \d+: <Connector> Plant\.u: type "
                                         r"Integer is not supported"):
        read_system(edited)


@pytest.mark.parametrize("stop", ["-1", "0.0", "INF", "NaN"])
def test_a_bad_stop_time_names_the_file(toy_ssp, tmp_path, stop):
    edited = _edit_ssd(toy_ssp, tmp_path, lambda t: t.replace('stopTime="1.0"', f'stopTime="{stop}"'))
    with pytest.raises(ValueError, match=r"edited\.ssp:SystemStructure\.ssd: line \d+: <DefaultExperiment>: stopTime"):
        read_system(edited)


def test_a_stop_time_off_the_grid_names_the_file(toy_ssp):
    with CoSimulation(toy_ssp) as cosim, pytest.raises(ValueError, match=r"toy\.ssp: stop time 1\.05 must be"):
        cosim.run(stop_time=1.05, step_size=0.1)


def test_a_schema_error_is_one_line(toy_ssp, tmp_path):
    edited = _edit_ssd(toy_ssp, tmp_path, lambda t: t.replace('kind="input"', 'kind="inpt"'))
    with pytest.raises(ValueError) as caught:
        read_system(edited)
    message = str(caught.value)
    assert "\n" not in message
    assert message.startswith(f"{edited}:SystemStructure.ssd: not valid against the SSP 1.0 schema")
    assert "line " in message and "'inpt'" in message and "more schema errors" in message


# ---------------------------------------------------------------------------- fmu-test
@pytest.fixture()
def toy_traces(tmp_path):
    inputs, reference = tmp_path / "in.csv", tmp_path / "ref.csv"
    inputs.write_text("time,u,d\n0,1,0\n0.1,1,0\n0.2,1,0\n")
    reference.write_text("time,x\n0,1\n0.1,1.1\n0.2,1.2\n")
    return inputs, reference


def _fmu_test(fmu, traces) -> subprocess.CompletedProcess:
    # a subprocess: a crash (SIGBUS) must show as its exit status, not kill the test run
    return subprocess.run([sys.executable, "-m", "quav_ftc.cli", "fmu-test", str(fmu), "--inputs", str(traces[0]),
                           "--reference", str(traces[1])], capture_output=True, text=True, timeout=120)


def _edit_model_description(fmu, target, old, new):
    return rewrite_zip(fmu, target, lambda n, d: d.replace(old, new) if n == "modelDescription.xml" else d)


@pytest.mark.parametrize("case", ["no binary", "other modelIdentifier", "truncated .so", "cut ELF header", "not ELF"])
def test_fmu_test_refuses_a_broken_shared_library_in_one_line(toy_fmus, tmp_path, toy_traces, case):
    fmu = toy_fmus["Integrator"]
    target = tmp_path / "Broken.fmu"
    so = "binaries/linux64/Integrator.so"
    if case == "no binary":
        rewrite_zip(fmu, target, lambda n, d: None if n.startswith("binaries/") else d)
        expected = f"no {so} in the FMU"
    elif case == "other modelIdentifier":
        _edit_model_description(fmu, target, b'modelIdentifier="Integrator"', b'modelIdentifier="Integrator2"')
        expected = "no binaries/linux64/Integrator2.so in the FMU"
    else:
        cut = {"truncated .so": lambda d: d[:len(d) // 3], "cut ELF header": lambda d: d[:40],
               "not ELF": lambda d: b"#!/bin/sh\n" + d[10:]}[case]
        rewrite_zip(fmu, target, lambda n, d: cut(d) if n == so else d)
        expected = f"{so}: " + {"truncated .so": "truncated: loadable segment", "cut ELF header": "truncated ELF header",
                                "not ELF": "not an ELF shared library"}[case]
    done = _fmu_test(target, toy_traces)
    assert done.returncode == 2, (done.returncode, done.stderr)
    assert done.stderr.count("\n") == 1 and "Traceback" not in done.stderr, done.stderr
    assert "Broken.fmu" in done.stderr and expected in done.stderr, done.stderr


def test_check_shared_object_accepts_the_built_library(toy_fmus, tmp_path):
    with zipfile.ZipFile(toy_fmus["Integrator"]) as zf:
        path = Path(zf.extract("binaries/linux64/Integrator.so", tmp_path))
    check_shared_object(path, "Integrator.so")
    check_shared_object(sys.executable, "python")  # an executable is ELF with PT_LOAD segments too


def test_a_failed_instantiation_never_terminates_or_frees_the_null_instance(toy_fmus, tmp_path, monkeypatch):
    bare = rewrite_zip(toy_fmus["Integrator"], tmp_path / "Bare.fmu",
                       lambda n, d: None if n.startswith("resources/") else d)
    calls = []
    logged = functools.partial(components_module.FMU2Slave, fmiCallLogger=calls.append)
    monkeypatch.setattr(components_module, "FMU2Slave", logged)
    with pytest.raises(RuntimeError, match="fmi2Instantiate failed"):
        Component("Bare", bare)
    assert any("fmi2Instantiate" in c for c in calls), calls
    assert not any("fmi2Terminate" in c or "fmi2FreeInstance" in c for c in calls), calls


def test_fmu_test_on_an_fmu_that_fails_to_instantiate_is_one_line(toy_fmus, tmp_path, toy_traces):
    bare = rewrite_zip(toy_fmus["Integrator"], tmp_path / "Bare.fmu",
                       lambda n, d: None if n.startswith("resources/") else d)
    done = _fmu_test(bare, toy_traces)
    assert done.returncode == 2 and done.stderr.count("\n") == 1 and "fmi2Instantiate failed" in done.stderr, done.stderr

