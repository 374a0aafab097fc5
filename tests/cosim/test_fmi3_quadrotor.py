"""The quadrotor closed loop with FMI 3.0 FMUs (the controller ticked by its input clock) equals the FMI 2.0 run bit
for bit: every output trajectory of every component, for every controller, both fault cases, both presets and both
master algorithms, at the presets' 1 ms sample time (the clock's interval: the controller's preset's sample time).

Short runs with the fault onset and the disturbance window moved into them (as test_equivalence.py).
"""

from __future__ import annotations

import numpy as np
import pytest

from quav_ftc.cosim.master import CoSimulation

DURATION, ONSET, WINDOW = 0.6, 0.3, (0.1, 0.45)


def _run(ssp, sets, step, algorithm="gauss-seidel"):
    overrides = {"Scenario.fault_onset": ONSET, "Scenario.disturbance_start": WINDOW[0],
                 "Scenario.disturbance_end": WINDOW[1], "Scenario.duration": DURATION, "Scenario.sample_time": step}
    with CoSimulation(ssp, sets, overrides=overrides, algorithm=algorithm) as cosim:
        return cosim.run(stop_time=DURATION, step_size=step)


@pytest.mark.parametrize("preset_set, controller, case, step, algorithm", [
    ("table1", "adrc", "constant", 1e-3, "gauss-seidel"),
    ("table1", "cc1", "constant", 1e-3, "gauss-seidel"),
    ("table1", "cc2", "constant", 1e-3, "gauss-seidel"),
    ("table1", "cc2", "time_varying", 1e-3, "gauss-seidel"),
    ("rigid_body", "adrc", "time_varying", 1e-3, "gauss-seidel"),
    ("table1", "adrc", "constant", 1e-3, "jacobi"),
])
def test_fmi3_closed_loop_equals_the_fmi2_run_bit_for_bit(quadrotor_ssp, fmi3_ssp, preset_set, controller, case, step,
                                                          algorithm):
    sets = [preset_set, controller, case]
    fmi2, fmi3 = _run(quadrotor_ssp, sets, step, algorithm), _run(fmi3_ssp, sets, step, algorithm)
    assert fmi2.status == fmi3.status == "ok", fmi3.message
    assert fmi3.meta["fmi_versions"] == {"Scenario": "3.0", "Controller": "3.0", "Plant": "3.0"}
    assert fmi3.meta["clocks"] == {"Controller": {"interval": step, "shift": 0.0}}
    assert fmi3.meta["order"] == fmi2.meta["order"]
    assert fmi3.names == fmi2.names and len(fmi2.names) > 60
    np.testing.assert_array_equal(fmi3.t, fmi2.t)
    for column, name in enumerate(fmi2.names):
        np.testing.assert_array_equal(fmi3.values[:, column], fmi2.values[:, column], err_msg=name)
    # the run crossed the disturbance window and the fault, and the controller acted
    for name in ("Scenario.rho_Z", "Scenario.F_Z", "Controller.U_Z"):
        assert np.ptp(fmi2.column(name)) > 0, name


def test_clocked_controller_holds_its_outputs_between_ticks(fmi3_ssp):
    # the 1 ms sample on a 0.5 ms grid: the controller's outputs change only at even rows; the plant moves every row
    with CoSimulation(fmi3_ssp, ["table1", "cc2", "constant"], overrides={"Scenario.sample_time": 5e-4}) as cosim:
        run = cosim.run(stop_time=0.1, step_size=5e-4)
    assert run.status == "ok", run.message
    assert run.meta["clocks"]["Controller"]["interval"] == 1e-3
    u = run.column("Controller.U_Z")
    changed = np.flatnonzero(np.diff(u) != 0) + 1
    assert changed.size > 10 and np.all(changed % 2 == 0), changed
    assert np.all(np.diff(run.column("Plant.Z")) != 0)
