"""The same .ssp in FMPy's simulate_ssp, ecos (ecospy) and libcosim (libcosimpy), compared with our master.

- ecos is a Jacobi master with an initialisation pass: it equals our Jacobi run bit for bit.
- libcosim is Jacobi too; its clock counts integer nanoseconds and hands the FMUs times and steps
  converted to seconds, which agree with ours only up to the last digits: equal to our Jacobi run
  to 1e-9 (about 1e-10 measured over 0.3 s, 2e-10 over 50 s).
- FMPy's simulate_ssp is Jacobi without an initialisation pass: every connector starts at 0, so its
  first plant step sees U = 0 and rho = 0 and its first controller sample sees x = 0, r = 0.
"""

from __future__ import annotations

import numpy as np
import pytest

from quav_ftc.core.params import PlantParameters
from quav_ftc.core.plant import Plant
from quav_ftc.cosim.master import CoSimulation
from quav_ftc.system import engines

STOP, STEP = 0.3, 1e-3


@pytest.fixture(scope="module")
def ours(quadrotor_ssp):
    runs = {}
    for algorithm in ("gauss-seidel", "jacobi"):
        with CoSimulation(quadrotor_ssp, algorithm=algorithm) as cosim:
            runs[algorithm] = cosim.run(stop_time=STOP, step_size=STEP)
    return runs


def test_ecos_equals_our_jacobi_master(quadrotor_ssp, ours):
    pytest.importorskip("ecospy")
    ecos = engines.run_ecospy(quadrotor_ssp, STOP, STEP)
    assert ecos.states.shape == (301, 12)
    assert engines.difference(ecos, ours["jacobi"]) <= 1e-12
    # and it is not the sampled-data loop: the one-step delay shows
    assert engines.difference(ecos, ours["gauss-seidel"]) > 1e-3


def test_ecos_program_without_python_matches_to_its_csv_precision(quadrotor_ssp, ours, tmp_path):
    pytest.importorskip("ecospy")
    ecos = engines.run_ecos_cli(quadrotor_ssp, STOP, STEP, tmp_path)
    assert ecos.states.shape[0] >= 300
    # the CSV keeps 6 decimals: half a unit of the last one
    assert engines.difference(ecos, ours["jacobi"]) <= 5e-7 + 1e-12


def test_libcosim_equals_our_jacobi_master_up_to_its_nanosecond_clock(quadrotor_ssp, ours):
    pytest.importorskip("libcosimpy")
    libcosim = engines.run_libcosim(quadrotor_ssp, STOP, STEP)
    assert libcosim.states.shape == (300, 12)
    assert engines.difference(libcosim, ours["jacobi"]) <= 1e-9
    with pytest.raises(ValueError, match="whole nanoseconds"):
        engines.run_libcosim(quadrotor_ssp, STOP, 1.5e-10)


def test_fmpy_simulate_ssp_runs_without_initialisation(quadrotor_ssp, ours):
    fmpy_run = engines.run_fmpy_simulate_ssp(quadrotor_ssp, STOP, STEP)
    assert fmpy_run.states.shape[1] == 12 and fmpy_run.states.shape[0] in (300, 301)
    # its first row: the plant stepped from x0 with every input connector still 0
    plant = Plant(PlantParameters(), "paper")
    x0 = engines.plant_states(ours["jacobi"])[0]
    first = plant.advance_fast(tuple(x0), [0.0] * 7, [0.0] * 6, [0.0] * 6, STEP, 1)
    np.testing.assert_allclose(fmpy_run.states[0], first, rtol=0, atol=1e-15)
    # hence far from our runs at the start (the controller first samples x = 0)
    assert engines.difference(fmpy_run, ours["jacobi"]) > 1e-2
    assert engines.difference(fmpy_run, ours["gauss-seidel"]) > 1e-2


def test_fmpy_parameter_set_refuses_a_string_it_cannot_set(quadrotor_ssp, tmp_path):
    import zipfile

    parameters = engines.fmpy_parameter_set(quadrotor_ssp)
    by_name = {p.name: p for p in parameters.parameters}
    assert "Plant.max_substep" in by_name and "Controller.eso_M1_X" in by_name
    # the choices are Enumerations bound as ssv:Integer, which simulate_ssp sets (fmi2SetInteger)
    assert (by_name["Controller.controller"].type, by_name["Controller.controller"].value) == ("Integer", "3")
    assert by_name["Plant.coupling"].type == "Integer"
    # a String binding (as sets written before the choices were Enumerations have) it cannot set
    changed = tmp_path / "adrc_default.ssp"
    with zipfile.ZipFile(quadrotor_ssp) as source, zipfile.ZipFile(changed, "w") as target:
        for item in source.infolist():
            data = source.read(item)
            if item.filename == "resources/default.Controller.ssv":
                old = b'<ssv:Parameter name="controller"><ssv:Integer value="3"/>'
                assert old in data
                data = data.replace(old, b'<ssv:Parameter name="controller"><ssv:String value="adrc"/>')
            target.writestr(item, data)
    with pytest.raises(ValueError, match=r"Controller.controller = 'adrc' differs from the FMU's start value"):
        engines.fmpy_parameter_set(changed)
