"""Hosts without Python: the C host program (also under valgrind), the ecos engine; a missing Python."""

from __future__ import annotations

import csv
import os
import shutil
import stat
import subprocess
from pathlib import Path

import pytest
from host_support import fmpy_outputs, host_command, host_outputs
from pyfmu_test_support import HERE

ENV_WITHOUT_PYTHON = {key: value for key, value in os.environ.items()
                      if not key.startswith("PYTHON") and key not in ("LD_PRELOAD", "LD_LIBRARY_PATH")}


@pytest.mark.parametrize("name, inputs, outputs", [
    ("Lag", ["u"], ["y"]),
    ("Oscillators", ["u0", "u1", "u2"], ["x0", "x1", "x2", "energy"]),
])
def test_c_host_without_python_matches_fmpy_bit_for_bit(c_host, unzipped, name, inputs, outputs):
    result = subprocess.run(host_command(c_host, unzipped[name], 500, inputs, outputs),
                            capture_output=True, text=True, env=ENV_WITHOUT_PYTHON, timeout=120)
    assert result.returncode == 0, result.stderr
    assert host_outputs(result.stdout)[""] == fmpy_outputs(unzipped[name], 500, inputs, outputs)


def test_c_host_reports_a_missing_recorded_python(c_host, unzipped, tmp_path):
    broken = tmp_path / "Lag"
    shutil.copytree(unzipped["Lag"], broken)
    record = broken / "resources" / "pyfmu_record.txt"
    lines = [("libpython=/nonexistent/libpython3.so" if line.startswith("libpython=") else line)
             for line in record.read_text().splitlines()]
    record.write_text("\n".join(lines) + "\n")
    result = subprocess.run(host_command(c_host, broken, 10, ["u"], ["y"]), capture_output=True, text=True,
                            env=ENV_WITHOUT_PYTHON, timeout=60)
    assert result.returncode == 1
    assert "cannot load the Python this FMU was built with (/nonexistent/libpython3.so)" in result.stderr
    assert "rebuild the FMU with pyfmu-build" in result.stderr


def test_c_host_under_valgrind_has_no_invalid_access(c_host, unzipped):
    if shutil.which("valgrind") is None:
        pytest.skip("valgrind is not installed (tools/setup.sh installs it)")
    command = ["valgrind", "--error-exitcode=99", f"--suppressions={HERE / 'valgrind.supp'}",
               *host_command(c_host, unzipped["Oscillators"], 50, ["u0", "u1", "u2"], ["x0", "energy"])]
    result = subprocess.run(command, capture_output=True, text=True, env=ENV_WITHOUT_PYTHON, timeout=600)
    assert result.returncode == 0, result.stderr[-4000:]
    assert "Invalid read" not in result.stderr and "Invalid write" not in result.stderr
    assert "ERROR SUMMARY: 0 errors" in result.stderr


def _ecos_cli() -> Path:
    ecospy = pytest.importorskip("ecospy")
    binary = Path(ecospy.__file__).parent / "binaries" / "ecos"
    if not binary.is_file():
        pytest.skip("ecospy ships no ecos binary for this platform")
    if not os.access(binary, os.X_OK):  # the wheel installs it without the executable bit
        binary.chmod(binary.stat().st_mode | stat.S_IXUSR | stat.S_IXGRP | stat.S_IXOTH)
    return binary


def test_ecos_engine_without_python_runs_the_numpy_fmu(fmus, unzipped, tmp_path):
    ecos = _ecos_cli()
    result = subprocess.run([str(ecos), "simulate", "--path", str(fmus["Oscillators"]), "--stepSize", "0.001",
                             "--stopTime", "0.5", "--noParallel"], capture_output=True, text=True,
                            cwd=tmp_path, env=ENV_WITHOUT_PYTHON, timeout=300)
    assert result.returncode == 0, result.stdout[-2000:] + result.stderr[-2000:]
    with open(tmp_path / "Oscillators.csv") as handle:
        rows = list(csv.DictReader(handle, skipinitialspace=True))
    assert len(rows) >= 500
    last = rows[-1]
    expected = fmpy_outputs(unzipped["Oscillators"], int(last["iterations"]), [], ["x0", "energy"])
    assert float(last["instance::x0[REAL]"]) == pytest.approx(expected[0], abs=1e-6)  # CSV keeps 6 decimals
    assert float(last["instance::energy[REAL]"]) == pytest.approx(expected[1], abs=1e-6)


def test_ecospy_in_process_with_parameters_of_all_types(fmus):
    pytest.importorskip("ecospy")
    from ecospy.EcosSimulation import EcosSimulation
    from ecospy.EcosSimulationStructure import EcosSimulationStructure

    structure = EcosSimulationStructure()
    structure.add_model("lag", str(fmus["Lag"]))
    structure.add_model("osc", str(fmus["Oscillators"]))
    structure.add_parameter_set("init", {"lag::k": 2.0, "lag::u": 1.0, "lag::frozen": False, "osc::u0": 1.0})
    with EcosSimulation(structure=structure, step_size=0.01) as simulation:
        simulation.init(parameter_set="init")
        simulation.step(50)
        assert simulation.get_integer("lag::steps") == 50
        assert simulation.get_real("lag::y") == pytest.approx(2.0 * (1 - 0.9**50), rel=1e-12)
        simulation.terminate()


def test_libcosim_engine_runs_the_numpy_fmu(fmus, unzipped):
    pytest.importorskip("libcosimpy")
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave

    log_output_level(CosimLogLevel.WARNING)
    execution = CosimExecution.from_step_size(step_size=10_000_000)  # integer nanoseconds: 10 ms
    index = execution.add_local_slave(local_slave=CosimLocalSlave(fmu_path=str(fmus["Oscillators"]),
                                                                  instance_name="osc"))
    observer = CosimObserver.create_last_value()
    execution.add_observer(observer=observer)
    references = {variable.name.decode(): variable.reference for variable in execution.slave_variables(index)}
    execution.simulate_until(target_time=500_000_000)
    got = observer.last_real_values(slave_index=index, variable_references=[references["x0"], references["energy"]])
    assert got == pytest.approx(fmpy_outputs(unzipped["Oscillators"], 50, [], ["x0", "energy"], h=0.01), rel=1e-12)
