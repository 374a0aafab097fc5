"""The slaves' lean per-step paths keep the behaviour of the checked ones: the Scenario's outputs, the
core scenario's table read by index, equal the core at grid times and fall back to the core off
the grid, and a non-finite value in or out of a step is still refused with the variable named."""

import math

import numpy as np
import pytest

from pyfmu_build.builder import load_slave_class
from quav_ftc.core.scenario_file import paper_scenario
from quav_ftc.fmus.build import slave_path
from quav_ftc.fmus.interface import DISTURBANCE_NAMES, EFFECTIVENESS_NAMES, REFERENCE_NAMES

OUTPUTS = REFERENCE_NAMES + EFFECTIVENESS_NAMES + DISTURBANCE_NAMES


def slave(name: str, **values):
    instance = load_slave_class(slave_path(name))()
    for key, value in values.items():
        setattr(instance, key, value)
    instance.setup(0.0)
    return instance


def core_values(scenario, t: float) -> list:
    return (scenario.reference(t).ravel().tolist() + scenario.effectiveness(t).tolist()
            + scenario.disturbance(t).tolist())


@pytest.mark.parametrize("case", ["constant", "time_varying"])
def test_scenario_steps_equal_the_core_on_and_off_the_grid(case):
    scenario = paper_scenario(case)
    fmu = slave("Scenario", fault_case=case)
    # on the grid (through the onset at 25 s), and at times that are not (a 0.37 ms step)
    for t, h in [(24.998, 1e-3), (24.999, 1e-3), (25.0, 1e-3), (12.3456, 0.00037), (49.9999, 0.0001)]:
        fmu.step(t, h)
        assert [getattr(fmu, n) for n in OUTPUTS] == core_values(scenario, t + h), (t, h)


def test_the_scenario_slave_reads_the_cores_own_table():
    fmu = slave("Scenario", fault_case="time_varying")
    core = fmu._scenario
    assert "_signal_table" in vars(core)          # filled at set-up, by the first lookup (the start time)
    assert not any(isinstance(value, np.ndarray) for value in vars(fmu).values())  # no table of its own
    fmu.step(0.0, 1e-3)
    np.testing.assert_array_equal([getattr(fmu, n) for n in OUTPUTS], core._signal_table[1])


@pytest.mark.parametrize("t", [0.0, 1e-3, 25.0, 25.0 + 1e-10, 12.3456, 49.9999, 50.0, 50.001, -1e-3])
def test_core_signals_are_the_three_per_sample_values_in_one_vector(t):
    scenario = paper_scenario("time_varying")
    values = scenario.signals(t)
    assert values.tolist() == core_values(scenario, t) and not values.flags.writeable
    on_grid = scenario.grid_index(t)
    assert on_grid == (round(t / 1e-3) if abs(round(t / 1e-3) * 1e-3 - t) <= 1e-9 and 0 <= t <= 50.0 else None)


def test_scenario_table_is_rebuilt_on_restore():
    fmu = slave("Scenario", fault_case="time_varying")
    saved = fmu.snapshot()
    fmu.restore(saved)
    fmu.step(30.0, 1e-3)
    assert [getattr(fmu, n) for n in OUTPUTS] == core_values(paper_scenario("time_varying"), 30.001)


@pytest.mark.parametrize("name, value", [("F_theta", math.nan), ("rho_psi", math.inf), ("U_X", -math.inf)])
def test_plant_step_names_a_non_finite_input(name, value):
    fmu = slave("QuadrotorPlant")
    setattr(fmu, name, value)
    with pytest.raises(ValueError, match=f"input {name} = {value!r} at t=0.5 is not finite; the step is refused"):
        fmu.step(0.5, 1e-3)


def test_plant_substeps_follow_the_step_size():
    fmu = slave("QuadrotorPlant", max_substep=1e-3)
    fmu.U_Z = 9.8
    fmu.step(0.0, 1e-3)
    assert fmu._substeps == 1
    fmu.step(1e-3, 2.5e-3)
    assert fmu._substeps == 3


def test_controller_refuses_a_non_finite_input_and_names_a_non_finite_output():
    fmu = slave("FaultTolerantController", controller="adrc", Z=2.0, Z_ref=2.0)
    fmu.step(0.0, 1e-3)
    fmu.theta_dot = math.nan
    with pytest.raises(ValueError, match="input theta_dot = nan at t=0.001 is not finite; the step is refused"):
        fmu.step(1e-3, 1e-3)
    fmu.theta_dot = 0.0
    fmu.X = fmu.Z = 1e307           # finite inputs whose products overflow
    with pytest.raises(ValueError, match=r"the controller produced a non-finite U1 \(nan\); the closed loop has diverged"):
        for k in range(1, 6):
            fmu.step(k * 1e-3, 1e-3)
    assert np.isfinite(fmu.U1)     # the refused sample published nothing
