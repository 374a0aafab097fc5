"""The builder: archive layout, modelDescription, fmpy validate, GUID stability, bad input."""

from __future__ import annotations

import shutil
import subprocess
import sys
import textwrap
import zipfile

import pytest
from fmpy import read_model_description
from fmpy.validation import validate_fmu
from pyfmu_test_support import SLAVE_FILES

from pyfmu_build import build_fmu
from pyfmu_build.builder import WRAPPER_DIR, WRAPPER_HEADERS, WRAPPER_SOURCES, BuildError, compile_wrapper
from pyfmu_build.cli import main as cli_main
from pyfmu_build.wrapper_files import FMI3_WRAPPER_SOURCES


def test_every_built_fmu_passes_fmpy_validate(fmus):
    for name, fmu in fmus.items():
        assert validate_fmu(str(fmu)) == [], name
        result = subprocess.run(["fmpy", "validate", str(fmu)], capture_output=True, text=True)
        assert "No problems found" in result.stdout, (name, result.stdout, result.stderr)


def test_archive_holds_binary_resources_and_sources(fmus):
    with zipfile.ZipFile(fmus["TwinA"]) as archive:
        names = set(archive.namelist())
        record = archive.read("resources/pyfmu_record.txt").decode()
    assert {"modelDescription.xml", "binaries/linux64/TwinA.so", "resources/python/model.py",
            "resources/python/helper.py", "resources/python/pyfmu_build/runtime.py",
            "sources/fmi2_functions.c", "sources/fmi2Functions.h", "sources/BUILD.txt"} <= names
    # every file of the wrapper is compiled or shipped (the FMI 3.0 entry points in FMI 3.0 FMUs only), and
    # sources/ holds all of them
    wrapper_files = {path.name for path in (*WRAPPER_SOURCES, *WRAPPER_HEADERS)}
    assert wrapper_files | {path.name for path in FMI3_WRAPPER_SOURCES} == {
        path.name for path in WRAPPER_DIR.iterdir() if path.suffix in (".c", ".h")}
    assert {f"sources/{name}" for name in wrapper_files} <= names
    # FMPy reads an FMI 2.0 <SourceFiles> as one build configuration
    (source_set,) = read_model_description(str(fmus["TwinA"])).buildConfigurations[0].sourceFileSets
    assert source_set.sourceFiles == [path.name for path in WRAPPER_SOURCES]
    assert all(name.endswith(".c") for name in source_set.sourceFiles)
    assert "slave_module=model" in record and "slave_class=Model" in record
    assert f"python_version={sys.version_info.major}.{sys.version_info.minor}" in record
    assert "libpython=" in record and "home=" in record


def test_model_description_declares_capabilities_and_structure(fmus):
    lag = read_model_description(str(fmus["Lag"]))
    cs = lag.coSimulation
    assert cs.canHandleVariableCommunicationStepSize and cs.canGetAndSetFMUstate and cs.canSerializeFMUstate
    assert not cs.canInterpolateInputs and not cs.providesDirectionalDerivative
    by_name = {v.name: v for v in lag.modelVariables}
    assert [by_name[n].type for n in ("k", "steps", "frozen", "label")] == ["Real", "Integer", "Boolean", "String"]
    assert [u.variable.name for u in lag.outputs] == ["y", "steps", "echo"]
    assert [u.variable.name for u in lag.initialUnknowns] == ["y"]  # the only calculated output
    # Lag.output_dependencies: y and steps depend on no input, echo declares nothing (= on all)
    assert [u.dependencies for u in lag.outputs] == [[], [], None]
    # in initialisation y depends on what output_dependencies says of it (no input), and on the Knowns
    # that are not inputs: the variables with initial="exact"
    assert [v.name for v in lag.initialUnknowns[0].dependencies] == ["k", "tau", "steps", "label", "echo"]
    assert lag.initialUnknowns[0].dependenciesKind == ["dependent"] * 5
    assert by_name["tau"].unit == "s" and by_name["k"].start == "1.0"
    faulty = read_model_description(str(fmus["Faulty"]))
    assert not faulty.coSimulation.canGetAndSetFMUstate and not faulty.coSimulation.canSerializeFMUstate


def test_declared_output_dependencies_reach_model_structure_and_pass_validation(tmp_path):
    slave = _write_slave(tmp_path, """
        from pyfmu_build import Slave, Real
        class Mixer(Slave):
            gain = Real(1.0, causality="parameter")
            a = Real(causality="input")
            b = Real(causality="input")
            fed = Real(causality="output")
            held = Real(causality="output")
            free = Real(causality="output")
            output_dependencies = {"fed": ("b", "a", "b"), "held": ()}
            def step(self, time, step_size):
                self.fed = self.held = self.free = self.gain * (self.a + self.b)
        """)
    fmu = build_fmu(slave, tmp_path / "out")
    with zipfile.ZipFile(fmu) as archive:
        xml = archive.read("modelDescription.xml").decode()
    # ScalarVariable indices count from 1: a is 2, b is 3; ascending and without repeats
    assert '<Unknown index="4" dependencies="2 3"/>' in xml
    assert '<Unknown index="5" dependencies=""/>' in xml
    assert '<Unknown index="6"/>' in xml
    description = read_model_description(str(fmu))
    assert [[v.name for v in u.dependencies] if u.dependencies is not None else None
            for u in description.outputs] == [["a", "b"], [], None]
    assert validate_fmu(str(fmu)) == []
    result = subprocess.run(["fmpy", "validate", str(fmu)], capture_output=True, text=True)
    assert "No problems found" in result.stdout, result.stdout


def test_guid_is_stable_and_follows_the_source(tmp_path):
    first = build_fmu(SLAVE_FILES["Lag"], tmp_path / "one")
    second = build_fmu(SLAVE_FILES["Lag"], tmp_path / "two")
    assert first.read_bytes() == second.read_bytes()
    changed = tmp_path / "lag.py"
    changed.write_text(SLAVE_FILES["Lag"].read_text().replace("self.steps += 1", "self.steps += 2"))
    third = build_fmu(changed, tmp_path / "three")
    guids = [read_model_description(str(path)).guid for path in (first, second, third)]
    assert guids[0] == guids[1] != guids[2]


def test_wrapper_compiles_without_warnings_and_links_no_python(tmp_path):
    binary = tmp_path / "wrapper.so"
    command = compile_wrapper(binary, use_cache=False)
    assert "-Wall" in command and "-Wextra" in command and all(str(path) in command for path in WRAPPER_SOURCES)
    if shutil.which("nm"):
        undefined = subprocess.run(["nm", "-D", "--undefined-only", str(binary)], capture_output=True, text=True).stdout
        assert "Py" not in undefined, undefined
        exported = subprocess.run(["nm", "-D", "--defined-only", str(binary)], capture_output=True, text=True).stdout
        # the 34 functions of co-simulation and the 10 of Model Exchange only (FMI 2.0 has 44 in all)
        assert sum(" fmi2" in line for line in exported.splitlines()) == 44


def _write_slave(tmp_path, body: str):
    path = tmp_path / "bad_slave.py"
    path.write_text(textwrap.dedent(body))
    return path


@pytest.mark.parametrize("body, message", [
    ("x = 1\n", "expected exactly one Slave subclass"),
    ("""
     from pyfmu_build import Slave, Real
     class A(Slave):
         y = Real(1.0, causality="output", initial="calculated")
     """, "a start value is not allowed"),
    ("""
     from pyfmu_build import Slave, Integer
     class A(Slave):
         n = Integer(causality="input", variability="continuous")
     """, "only Real variables can be continuous"),
    ("""
     from pyfmu_build import Slave, Real
     class A(Slave):
         a = Real(causality="output", name="y")
         b = Real(causality="output", name="y")
     """, "FMI name 'y' is declared twice"),
    ("""
     from pyfmu_build import Slave, Real
     class A(Slave):
         bundle = ("no_such_module_anywhere",)
         y = Real(causality="output")
     """, "bundle entry 'no_such_module_anywhere'"),
    ("import no_such_module_anywhere\n", "importing the slave failed"),
    ("""
     from pyfmu_build import Slave, Real
     class A(Slave):
         u = Real(causality="input")
         y = Real(causality="output")
         output_dependencies = {"u": ()}
     """, r"output_dependencies: key 'u' must be an output attribute \(causality 'input'\)"),
    ("""
     from pyfmu_build import Slave, Real
     class A(Slave):
         k = Real(1.0, causality="parameter")
         y = Real(causality="output")
         output_dependencies = {"y": ("k",)}
     """, r"output_dependencies\['y'\]: 'k' must be an input attribute \(causality 'parameter'\)"),
    ("""
     from pyfmu_build import Slave, Real
     class A(Slave):
         u = Real(causality="input")
         y = Real(causality="output")
         output_dependencies = {"y": "u"}
     """, r"output_dependencies\['y'\] must be a tuple of input attribute names"),
])
def test_bad_slaves_are_rejected_with_the_reason(tmp_path, body, message):
    with pytest.raises(BuildError, match=message):
        build_fmu(_write_slave(tmp_path, body), tmp_path / "out")


def test_cli_builds_and_reports_errors(tmp_path, capsys):
    assert cli_main([str(SLAVE_FILES["Lag"]), "--out", str(tmp_path)]) == 0
    assert (tmp_path / "Lag.fmu").is_file()
    assert cli_main([str(tmp_path / "missing.py"), "--out", str(tmp_path)]) == 2
    assert "missing.py: not a Python file" in capsys.readouterr().err


def test_sources_rebuild_the_binary(unzipped, tmp_path):
    sources = tmp_path / "sources"
    shutil.copytree(unzipped["Lag"] / "sources", sources)
    command = (sources / "BUILD.txt").read_text().strip().splitlines()[-1]
    result = subprocess.run(command, shell=True, cwd=sources, capture_output=True, text=True)
    assert result.returncode == 0 and not result.stderr, result.stderr
    rebuilt = (sources / "Lag.so").read_bytes()
    assert rebuilt == (unzipped["Lag"] / "binaries" / "linux64" / "Lag.so").read_bytes()
