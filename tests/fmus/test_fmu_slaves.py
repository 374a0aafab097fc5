"""The built FMUs' descriptions, and the slaves' own rules tested in Python (no FMU needed)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.validation import validate_fmu

from pyfmu_build.builder import load_slave_class
from quav_ftc.core.plant import Plant
from quav_ftc.core.presets import get_preset
from quav_ftc.fmu_test import communication_steps
from quav_ftc.fmus import FMU_SLAVES, slave_path


def _slave(name):
    return load_slave_class(slave_path(name))()


@pytest.mark.parametrize("name", list(FMU_SLAVES))
def test_built_fmu_validates_and_documents_every_variable(quadrotor_fmus, name):
    assert validate_fmu(str(quadrotor_fmus[name])) == []
    description = read_model_description(str(quadrotor_fmus[name]))
    for variable in description.modelVariables:
        assert variable.description, variable.name
        if variable.type == "Real":
            assert variable.unit, variable.name


def test_plant_substep_count_bounds_the_substep_length():
    plant = _slave("QuadrotorPlant")
    assert plant.substep_count(1e-3) == 1
    assert plant.substep_count(0.01) == 10
    assert plant.substep_count(0.0105) == 11
    plant.substeps = 3
    assert plant.substep_count(1e-3) == 3
    plant.max_substep = 0.0
    assert plant.substep_count(1.0) == 3


def test_plant_long_communication_step_equals_the_cores_substepped_rk4():
    slave = _slave("QuadrotorPlant")
    slave.coupling = "rigid_body"
    slave.setup(0.0)
    slave.U1, slave.U_theta, slave.rho_Z = 21.0, 0.3, 0.8
    x0 = [getattr(slave, f"initial_{n}") for n in ("X", "Y", "Z", "theta", "phi", "psi")] + [0.0] * 6
    slave.step(0.0, 0.05)
    expected = Plant(coupling="rigid_body").advance(x0, [21.0, 0, 0, 0, 0.3, 0, 0], [1, 1, 0.8, 1, 1, 1],
                                                    [0] * 6, 0.05, 50)
    assert [slave.X, slave.Z, slave.theta, slave.Z_dot] == [expected[0], expected[2], expected[3], expected[8]]


def test_controller_parameters_left_at_start_take_the_presets_values():
    slave = _slave("FaultTolerantController")
    slave.preset = "rigid_body"
    assert slave.resolved_preset() == get_preset("rigid_body")
    slave.eso_K_X = 0.25
    slave.closure = "input_gain"
    resolved = slave.resolved_preset()
    expected = get_preset("rigid_body")
    eso = list(expected.eso)
    eso[0] = dataclasses.replace(eso[0], K=0.25)
    assert resolved.eso == tuple(eso) and resolved.closure == "input_gain"
    assert resolved.feedback == expected.feedback


def test_controller_parameters_cover_every_gain_of_every_channel():
    description_names = set(vars(type(_slave("FaultTolerantController"))))
    preset = get_preset("paper")
    for field, prefix in (("eso", "eso"), ("feedback", "feedback"), ("linear_eso", "leso"), ("adrc_law", "adrc")):
        for gains, channel in zip(getattr(preset, field), ("X", "Y", "Z", "theta", "phi", "psi")):
            for gain in dataclasses.fields(gains):
                assert f"{prefix}_{gain.name}_{channel}" in description_names


def test_scenario_document_of_the_defaults_is_the_paper_scenario():
    from quav_ftc.core.scenario import paper_scenario

    slave = _slave("Scenario")
    for case in ("none", "constant", "time_varying"):
        slave.fault_case = case
        slave.setup(0.0)
        paper = paper_scenario(case)
        t = np.linspace(0.0, 50.0, 1001)
        np.testing.assert_array_equal(slave._scenario.reference_trace(t), paper.reference_trace(t))
        np.testing.assert_array_equal(slave._scenario.effectiveness_trace(t), paper.effectiveness_trace(t))
        np.testing.assert_array_equal(slave._scenario.disturbance_trace(t), paper.disturbance_trace(t))


def test_communication_steps_recover_the_grid_step():
    t = np.arange(11) * 1e-3
    assert np.all(communication_steps(t) == 1e-3)
    irregular = np.array([0.0, 0.1, 0.25])
    np.testing.assert_allclose(communication_steps(irregular), [0.1, 0.15])
