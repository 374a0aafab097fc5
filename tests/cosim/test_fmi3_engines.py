"""The FMI 3.0 archives in the other engines: what each runs, measured (docs/cosim.md, "FMI 3.0 archive").

- The all-FMI-3.0 archive with the Controller's clock as steps (``quav-ftc build --fmi-version 3 --clocks
  step``): our master's runs equal those of the clocked FMI 3.0 archive and of the FMI 2.0 archive bit for bit
  (Gauss-Seidel and Jacobi, h = the sample time, so every communication point is a sample point); ecos runs it
  with our Jacobi results (ecospy to 1e-12, the ``ecos`` program to its CSV's 6 decimals). OMSimulator 3.0.0
  finds an algebraic loop Plant-Controller at initialisation (it does for the FMI 3.0 Plant beside either
  Controller, never for the FMI 2.0 one) and, with this Controller, its KINSOL asks the Plant for directional
  derivatives, which it does not provide: initialisation fails. With ``--directionalDerivatives=false``
  (KINSOL's difference quotients) it runs the archive to our Jacobi run up to its clock (5.1e-12 relative over
  1 s, pinned at 1e-10 as below), no error line.

- ecos (ecospy 0.7.2) runs FMI 3.0 co-simulation FMUs, but instantiates every one with
  ``eventModeUsed = false`` and never calls ``fmi3SetClock`` or ``fmi3UpdateDiscreteStates``: it
  cannot tick a clock. The clocked Controller refuses that instantiation (FMI 3.0 requires event
  mode for an FMU with clocks) and the ``ecos`` program aborts. ecos does run the archive with the
  FMI 3.0 Scenario and Plant beside the FMI 2.0 Controller, equal to our Jacobi run bit for bit
  (tolerance 1e-12, as for the FMI 2.0 archive in test_other_engines.py), and our Jacobi run of that
  archive equals the FMI 2.0 archive's.
- OMSimulator 3.0.0 does not know ``<Clock>`` variables ("Unknown FMI3 base type") and then refuses
  the Controller's output dependencies on its clock: it aborts on the FMI 3.0 archive. It runs the
  archive with the FMI 2.0 Controller as it runs the FMI 2.0 archive: our Jacobi run up to its clock
  (5.1e-12 relative measured over 1 s, pinned at 1e-10 as in test_omsimulator.py), no error line.
- FMPy's ``simulate_ssp`` (0.3.32) hosts FMI 2.0 only (it loads ``binaries/linux64``); libcosim
  (libcosimpy 0.0.6) hosts FMI 1.0 and 2.0 only and cannot create the execution.
"""

from __future__ import annotations

import re
import subprocess

import numpy as np
import pytest
from fmi_tools import tool

from quav_ftc.cosim.master import CoSimulation
from quav_ftc.fmus.build import CONTROLLER_FMU, build_fmus
from quav_ftc.system import engines
from quav_ftc.system.archive import build_ssp

STOP, STEP = 0.3, 1e-3


@pytest.fixture(scope="module")
def unclocked_ssp(fmi3_fmus, quadrotor_fmus, tmp_path_factory):
    """The FMI 3.0 Scenario and Plant with the FMI 2.0 Controller: what ecos runs."""
    fmus = {**fmi3_fmus, CONTROLLER_FMU: quadrotor_fmus[CONTROLLER_FMU]}
    return build_ssp(tmp_path_factory.mktemp("fmi3_unclocked"), fmus)


@pytest.fixture(scope="module")
def step_ssp(tmp_path_factory):
    """Every FMU FMI 3.0, the Controller's clock as steps (clocks="step"): what ecos runs all of."""
    out = tmp_path_factory.mktemp("fmi3_step")
    return build_ssp(out, build_fmus(out / "fmus", fmi_version=3, clocks="step"))


def _jacobi(ssp, algorithm="jacobi"):
    with CoSimulation(ssp, algorithm=algorithm) as cosim:
        return cosim.run(stop_time=STOP, step_size=STEP)


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
def test_our_master_runs_the_step_archive_as_the_clocked_and_fmi2_ones(step_ssp, fmi3_ssp, quadrotor_ssp, algorithm):
    ours = _jacobi(step_ssp, algorithm)
    assert ours.meta["fmi_versions"] == {"Scenario": "3.0", "Controller": "3.0", "Plant": "3.0"}
    assert ours.status == "ok" and ours.values.shape[0] == 301
    assert "Controller" in ours.meta["sampled"]  # by the SSD's annotation: it has no clock to say so
    for other in (fmi3_ssp, quadrotor_ssp):
        assert ours.values.tobytes() == _jacobi(other, algorithm).values.tobytes(), other


#: The archives ecos runs (fixtures): FMI 3.0 Scenario and Plant with the FMI 2.0 Controller, and all FMI 3.0 with the
#: Controller's clock as steps.
ECOS_ARCHIVES = ("unclocked_ssp", "step_ssp")


def _omsimulator_matches_our_jacobi_run(ssp, workdir, options=()):
    """OMSimulator over 1 s against our Jacobi run: every step, 1e-10 relative (measured 5.1e-12), no error line."""
    stop = 1.0
    oms = engines.run_omsimulator(ssp, stop, STEP, workdir, executable=tool("OMSimulator"), options=options)
    with CoSimulation(ssp, algorithm="jacobi") as cosim:
        ours = engines.plant_states(cosim.run(stop_time=stop, step_size=STEP))
    k = np.rint(oms.t / STEP).astype(int)
    assert k.tolist() == list(range(int(round(stop / STEP)) + 1))
    relative = (np.abs(oms.states - ours[k]).max(axis=0) / np.abs(ours).max(axis=0)).max()
    assert relative <= 1e-10
    assert "error:" not in oms.log


def test_omsimulator_needs_difference_quotients_for_the_step_archive(step_ssp, tmp_path):
    with pytest.raises(RuntimeError) as failure:  # OMSimulator exits with 0 here, writing no result
        engines.run_omsimulator(step_ssp, 0.01, STEP, tmp_path, executable=tool("OMSimulator"))
    message = str(failure.value)
    assert re.search(r"Alg\. loop \(size \d+/\d+\)", message)  # 19/187 when measured (docs/cosim.md)
    assert 'FMU "QuadrotorFTC.QuadrotorFTC.Plant" doesn\'t support directional derivatives' in message
    _omsimulator_matches_our_jacobi_run(step_ssp, tmp_path, options=["--directionalDerivatives=false"])


def test_our_master_runs_the_unclocked_archive_as_the_fmi2_one(unclocked_ssp, quadrotor_ssp):
    ours = _jacobi(unclocked_ssp)
    assert ours.meta["fmi_versions"] == {"Scenario": "3.0", "Controller": "2.0", "Plant": "3.0"}
    np.testing.assert_array_equal(ours.values, _jacobi(quadrotor_ssp).values)


@pytest.mark.parametrize("archive", ECOS_ARCHIVES)
def test_ecos_runs_the_archive_with_our_results(archive, request):
    pytest.importorskip("ecospy")
    ssp = request.getfixturevalue(archive)
    ecos = engines.run_ecospy(ssp, STOP, STEP)
    assert ecos.states.shape == (301, 12)
    assert engines.difference(ecos, _jacobi(ssp)) <= 1e-12


@pytest.mark.parametrize("archive", ECOS_ARCHIVES)
def test_ecos_program_runs_the_archive_to_its_csv_precision(archive, request, tmp_path):
    pytest.importorskip("ecospy")
    ssp = request.getfixturevalue(archive)
    ecos = engines.run_ecos_cli(ssp, STOP, STEP, tmp_path)
    assert ecos.states.shape[0] >= 300
    assert engines.difference(ecos, _jacobi(ssp)) <= 5e-7 + 1e-12  # 6 decimals, as test_other_engines.py


def test_ecos_cannot_tick_the_controllers_clock(fmi3_ssp, tmp_path):
    pytest.importorskip("ecospy")
    command = [str(engines.ecos_cli()), "simulate", "--path", str(fmi3_ssp), "--stepSize", repr(STEP),
               "--stopTime", "0.01", "--parameterSet", engines.BOUND_SET, "--noParallel", "-l", "debug"]
    done = subprocess.run(command, cwd=tmp_path, capture_output=True, text=True, timeout=600)
    log = done.stdout + done.stderr
    assert done.returncode != 0
    # the Controller's refusal, as ecos logs it
    assert "[Controller] Error fmi3InstantiateCoSimulation: this FMU has the input clock 'sample_clock'" in log
    assert "FMI 3.0 requires eventModeUsed = true for an FMU with clocks" in log


def test_fmpy_simulate_ssp_and_libcosim_host_fmi2_only(fmi3_ssp):
    with pytest.raises(Exception, match=r"Cannot find shared library .*binaries/linux64/"):
        engines.run_fmpy_simulate_ssp(fmi3_ssp, STOP, STEP)
    pytest.importorskip("libcosimpy")
    with pytest.raises(AssertionError, match="Unable to create execution"):
        engines.run_libcosim(fmi3_ssp, STOP, STEP)


def test_omsimulator_does_not_know_clocks(fmi3_ssp, tmp_path):
    with pytest.raises(RuntimeError) as failure:
        engines.run_omsimulator(fmi3_ssp, STOP, STEP, tmp_path, executable=tool("OMSimulator"))
    message = str(failure.value)
    assert "Unknown FMI3 base type for var : sample_clock" in message
    assert "Controller: erroneous dependencies detected in modelDescription.xml" in message


def test_omsimulator_runs_the_fmi3_plant_and_scenario_as_the_fmi2_archive(unclocked_ssp, tmp_path):
    _omsimulator_matches_our_jacobi_run(unclocked_ssp, tmp_path)
