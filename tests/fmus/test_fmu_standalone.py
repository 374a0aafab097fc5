"""The three quadrotor FMUs as quav-ftc build makes them (standalone): on a machine without Python,
together in one host process, in FMPy, and as an .ssp in the other engines, with the results of
the linked FMUs and of our master."""

from __future__ import annotations

import re
import zipfile
from pathlib import Path

import pytest
from fmpy import read_model_description
from fmpy.validation import validate_fmu
from fmi_tools import run_tool
from host_support import fmpy_outputs, host_outputs, value_references
from rootfs_support import has_python, install_file, install_fmu, run_in

from quav_ftc.cosim.master import CoSimulation
from quav_ftc.system import engines

STEPS = 1000
#: FMU -> (driven inputs, compared outputs). Inputs follow the C host's pattern ((step + k) % 5) / 2.
DRIVEN = {
    "QuadrotorPlant": (["U1", "U_X", "U_Y", "U_Z", "U_theta", "U_phi", "U_psi"],
                       ["X", "Y", "Z", "theta", "phi", "psi", "Z_dot", "psi_dot"]),
    "FaultTolerantController": (["X", "Y", "Z", "theta", "phi", "psi"],
                                ["U1", "U_X", "U_Y", "U_Z", "U_theta", "U_phi", "U_psi", "theta_d", "Z3_Z"]),
    "Scenario": ([], ["X_ref", "Y_ref", "Z_ref", "psi_ref", "rho_Z", "F_X"]),
}


def test_standalone_fmus_are_valid_and_say_they_need_no_tool(standalone_fmus):
    for name, fmu in standalone_fmus.items():
        assert validate_fmu(str(fmu)) == [], name
        assert read_model_description(str(fmu)).coSimulation.needsExecutionTool is False
        with zipfile.ZipFile(fmu) as archive:
            names = set(archive.namelist())
        assert {"documentation/licenses/LICENSE", "documentation/licenses/CPython/LICENSE.txt"} <= names, name
        assert not any(n.startswith("resources/python/quav_ftc/campaign/") for n in names), "only the closure"


def test_the_three_fmus_run_together_in_a_c_host_without_python_as_in_fmpy(standalone_fmus, standalone_unzipped,
                                                                          c_host, bookworm_root):
    assert not has_python(bookworm_root)
    groups = []
    for name, (inputs, outputs) in DRIVEN.items():
        unzipped = standalone_unzipped[name]
        groups.append([install_fmu(bookworm_root, standalone_fmus[name], name), name,
                       read_model_description(str(unzipped)).guid, value_references(unzipped, inputs),
                       value_references(unzipped, outputs)])
    (first, *rest) = groups
    result = run_in(bookworm_root, install_file(bookworm_root, c_host), first[0], first[1], first[2], str(STEPS),
                    "0.001", first[3], first[4], "1", *[part for group in rest for part in group])
    assert result.returncode == 0, result.stderr[-3000:]
    got = host_outputs(result.stdout)
    for name, (inputs, outputs) in DRIVEN.items():
        assert got[name] == fmpy_outputs(standalone_unzipped[name], STEPS, inputs, outputs), name


@pytest.mark.parametrize("name", sorted(DRIVEN))
def test_standalone_and_linked_fmus_give_the_same_outputs(name, standalone_unzipped, unzipped_fmus):
    inputs, outputs = DRIVEN[name]
    assert (fmpy_outputs(standalone_unzipped[name], STEPS, inputs, outputs)
            == fmpy_outputs(unzipped_fmus[name], STEPS, inputs, outputs))


def test_the_standalone_archive_runs_in_ecos_and_libcosim_with_our_masters_results(standalone_ssp, quadrotor_ssp,
                                                                                 tmp_path):
    stop, step = 0.3, 1e-3
    with CoSimulation(standalone_ssp, algorithm="jacobi") as cosim:
        ours = cosim.run(stop_time=stop, step_size=step)
    with CoSimulation(quadrotor_ssp, algorithm="jacobi") as cosim:
        linked = cosim.run(stop_time=stop, step_size=step)
    assert (ours.values == linked.values).all()
    pytest.importorskip("ecospy")
    assert engines.difference(engines.run_ecos_cli(standalone_ssp, stop, step, tmp_path), ours) <= 5e-7 + 1e-12
    pytest.importorskip("libcosimpy")
    assert engines.difference(engines.run_libcosim(standalone_ssp, stop, step), ours) <= 1e-9


@pytest.mark.parametrize("name", sorted(DRIVEN))
def test_the_compliance_checker_and_fmusim_run_each_standalone_fmu_cleanly(name, standalone_fmus, tmp_path):
    checked = run_tool("fmuCheck.linux64", "-k", "cs", "-s", "1", "-h", "0.001", "-o", str(tmp_path / "check.csv"),
                       str(standalone_fmus[name]))
    assert checked.returncode == 0, checked.stdout[-2000:] + checked.stderr[-2000:]
    report = checked.stdout + checked.stderr
    assert "0 Warning(s)" in report and "0 Error(s)" in report
    simulated = run_tool("fmusim", "--interface-type", "cs", "--stop-time", "1", "--output-interval", "0.001",
                         "--output-file", str(tmp_path / "fmusim.csv"), str(standalone_fmus[name]))
    assert simulated.returncode == 0, simulated.stderr[-2000:]
    assert len((tmp_path / "fmusim.csv").read_text().splitlines()) == 1 + 1001


def test_in_another_python_the_quadrotor_fmus_fail_at_instantiation_naming_numpy(standalone_fmus, standalone_unzipped,
                                                                            trixie_python_root):
    # the quadrotor slaves import numpy through the core; Debian 13's Python has none, and the FMU's
    # own numpy is built for the build's Python: one clear line, no crash, nothing else refused
    host = install_file(trixie_python_root, Path(__file__).resolve().parents[1] / "pyfmu_build" / "ctypes_host.py")
    for name, (inputs, outputs) in DRIVEN.items():
        unzipped = standalone_unzipped[name]
        result = run_in(trixie_python_root, "python3", host, install_fmu(trixie_python_root, standalone_fmus[name], name),
                        name, read_model_description(str(unzipped)).guid, "10", "0.001",
                        value_references(unzipped, inputs), value_references(unzipped, outputs))
        assert result.returncode == 1, result.stdout + result.stderr
        assert re.search(r"the slave needs the module 'numpy', which this Python 3\.\d+ cannot import \(its own "
                         r"copy is built for Python 3\.\d+", result.stderr), (name, result.stderr[-2000:])
