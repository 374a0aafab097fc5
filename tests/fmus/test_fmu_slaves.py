"""The built FMUs' descriptions, and the slaves' own rules tested in Python (no FMU needed)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.validation import validate_fmu

from pyfmu_build.builder import load_slave_class
from quav_ftc.core.plant import Plant
from quav_ftc.core.presets import PRESET_NAMES, get_preset
from quav_ftc.core.scenario import FaultProfile, TotalLoss
from quav_ftc.core.scenario_file import paper_scenario
from quav_ftc.core.vocabulary import STATE_NAMES
from quav_ftc.cosim.regression import communication_steps
from quav_ftc.fmus.build import FMU_SLAVES, slave_path
from quav_ftc.fmus.interface import REFERENCE_NAMES
from quav_ftc.fmus.parameters import (
    SCENARIO_START,
    SELECTORS,
    choice_name,
    controller_parameter_values,
    plant_parameter_values,
    resolve_preset,
    scenario_document,
    scenario_json_parameters,
    scenario_parameter_values,
)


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


def test_every_choice_is_an_enumeration_of_its_vocabulary_and_only_the_json_documents_are_strings(quadrotor_fmus):
    seen = set()
    for name, fmu in quadrotor_fmus.items():
        for variable in read_model_description(str(fmu)).modelVariables:
            if variable.name in SELECTORS:
                selector = SELECTORS[variable.name]
                assert variable.type == "Enumeration" and variable.declaredType.name == selector.type_name
                assert [(item.name, item.value) for item in variable.declaredType.items] == [
                    (item, str(value)) for value, item in enumerate(selector.items, start=1)]
                assert 1 <= int(variable.start) <= len(selector.items)
                seen.add(variable.name)
            elif variable.type == "String":
                assert (name, variable.name) in {("Scenario", "scenario_json"), ("QuadrotorPlant", "sensors_json")}
    assert seen == set(SELECTORS)


def test_the_value_mappings_give_each_choice_as_its_items_value():
    controller = controller_parameter_values("paper_input_gain_explicit")
    assert controller["preset"] == SELECTORS["preset"].value("paper_input_gain_explicit") == 4
    assert controller["closure"] == 1 and controller["feedback_discretisation"] == 1  # input_gain, explicit
    assert {name for name, value in controller.items() if isinstance(value, str)} == set()
    scenario = scenario_parameter_values(paper_scenario("time_varying"))
    assert scenario["fault_case"] == 3 and scenario["fault_time_origin"] == 1  # time_varying, absolute
    assert choice_name("fault_case", 3) == choice_name("fault_case", "time_varying") == "time_varying"
    with pytest.raises(ValueError, match=r"parameter fault_case = 4: choose one of \('none', 'constant', "
                                         r"'time_varying'\) \(or its value 1..3\)"):
        choice_name("fault_case", 4)
    # the readers take names and values alike
    assert resolve_preset(4, {"closure": 2}) == resolve_preset("paper_input_gain_explicit", {"closure": "law_gain"})
    named = {**SCENARIO_START, "fault_case": "constant", "fault_time_origin": "absolute"}
    assert scenario_document(named.__getitem__) == scenario_document(SCENARIO_START.__getitem__)


def test_initial_unknowns_declare_which_inputs_set_up_reads(quadrotor_fmus):
    """No input reaches the plant's initial states or the scenario's values; the controller's initial
    outputs (its probe) read every input. Each lists the parameters (FMI 2.0's Knowns) besides."""
    expected_inputs = {"QuadrotorPlant": set(), "Scenario": set(),
                       "FaultTolerantController": set(STATE_NAMES + REFERENCE_NAMES)}
    for name, fmu in quadrotor_fmus.items():
        model = read_model_description(str(fmu))
        parameters = {v.name for v in model.modelVariables if v.causality == "parameter"}
        unknowns = model.initialUnknowns
        # the plant's state derivatives (Model Exchange) are initial unknowns too, each depending on every Known
        derivatives = {d.variable.name for d in model.derivatives}
        assert [u.variable.name for u in unknowns] == [v.name for v in model.modelVariables
                                                       if v.causality == "output" or v.name in derivatives], name
        for unknown in unknowns:
            if unknown.variable.name in derivatives:
                assert unknown.dependencies is None, (name, unknown.variable.name)
                continue
            names = [v.name for v in unknown.dependencies]
            assert {n for n in names if n not in parameters} == expected_inputs[name], (name, unknown.variable.name)
            assert parameters <= set(names) and unknown.dependenciesKind == ["dependent"] * len(names)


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


def test_controller_parameters_the_host_did_not_set_take_the_presets_values():
    slave = _slave("FaultTolerantController")
    slave.apply_host_values(preset="rigid_body")
    assert slave.resolved_preset() == get_preset("rigid_body")
    slave.apply_host_values(eso_K_X=0.25, closure="input_gain")
    resolved = slave.resolved_preset()
    expected = get_preset("rigid_body")
    eso = list(expected.eso)
    eso[0] = dataclasses.replace(eso[0], K=0.25)
    assert resolved.eso == tuple(eso) and resolved.closure == "input_gain"
    assert resolved.feedback == expected.feedback


def test_a_controller_parameter_the_host_set_counts_even_at_its_start_value():
    """closure's start value is the paper preset's law_gain; paper_input_gain's is input_gain."""
    assert get_preset("paper").closure == "law_gain" and get_preset("paper_input_gain").closure == "input_gain"
    slave = _slave("FaultTolerantController")
    slave.apply_host_values(preset="paper_input_gain")
    assert slave.resolved_preset() == get_preset("paper_input_gain")
    slave.closure = "law_gain"  # assigned, not set by a host: the preset's value stays
    assert slave.resolved_preset().closure == "input_gain"
    slave.apply_host_values(closure="law_gain")
    assert slave.set_preset_parameters() == {"closure": "law_gain"}
    resolved = slave.resolved_preset()
    assert resolved == dataclasses.replace(get_preset("paper_input_gain"), closure="law_gain",
                                           name="paper_input_gain+fmu_parameters")


def test_resolve_preset_applies_every_set_parameter_and_ignores_other_names():
    paper = get_preset("paper")
    assert resolve_preset("paper", {}) == paper
    # the preset's own values change nothing: the preset itself, under its own name
    assert resolve_preset("paper", controller_parameter_values("paper")) == paper
    assert resolve_preset("rigid_body", controller_parameter_values("rigid_body")) == get_preset("rigid_body")
    assert resolve_preset("rigid_body", {"controller": "adrc", "X": 1.0, "preset": "paper"}) == get_preset("rigid_body")
    with pytest.raises(ValueError, match="parameter eso_K_X = nan is not finite"):
        resolve_preset("paper", {"eso_K_X": float("nan")})
    with pytest.raises(ValueError, match="choose one of"):
        resolve_preset("fast", {})


def test_controller_parameters_cover_every_gain_of_every_channel():
    description_names = set(vars(type(_slave("FaultTolerantController"))))
    preset = get_preset("paper")
    for field, prefix in (("eso", "eso"), ("feedback", "feedback"), ("linear_eso", "leso"), ("adrc_law", "adrc")):
        for gains, channel in zip(getattr(preset, field), ("X", "Y", "Z", "theta", "phi", "psi")):
            for gain in dataclasses.fields(gains):
                assert f"{prefix}_{gain.name}_{channel}" in description_names


@pytest.mark.parametrize("case", ["none", "constant", "time_varying"])
def test_scenario_parameter_values_reproduce_the_paper_scenario(case):
    slave = _slave("Scenario")
    paper = paper_scenario(case)
    for name, value in scenario_parameter_values(paper).items():
        setattr(slave, name, value)
    slave.setup(0.0)
    t = np.linspace(0.0, 50.0, 1001)
    np.testing.assert_array_equal(slave._scenario.reference_trace(t), paper.reference_trace(t))
    np.testing.assert_array_equal(slave._scenario.effectiveness_trace(t), paper.effectiveness_trace(t))
    np.testing.assert_array_equal(slave._scenario.disturbance_trace(t), paper.disturbance_trace(t))


def test_scenario_start_values_are_the_constant_fault_case():
    values = {**scenario_parameter_values(paper_scenario("constant")), "scenario_json": ""}
    assert values == SCENARIO_START
    assert _slave("Scenario").scenario_document() == scenario_document(values.__getitem__)


def test_scenarios_outside_the_paper_family_are_refused():
    paper = paper_scenario("constant")
    ramp = dataclasses.replace(paper, faults=dataclasses.replace(
        paper.faults, profiles={"X": FaultProfile(type="ramp", value=0.5, duration=2.0)}))
    with pytest.raises(ValueError, match="are neither none, steps nor sines"):
        scenario_parameter_values(ramp)


def test_a_fault_on_some_channels_keeps_the_others_healthy():
    paper = paper_scenario("time_varying")
    partial = dataclasses.replace(paper, faults=dataclasses.replace(
        paper.faults, profiles={"Y": paper.faults.profiles["Y"]}))
    slave = _slave("Scenario")
    for name, value in scenario_parameter_values(partial).items():
        setattr(slave, name, value)
    slave.setup(0.0)
    t = np.linspace(0.0, 50.0, 1001)
    np.testing.assert_array_equal(slave._scenario.effectiveness_trace(t), partial.effectiveness_trace(t))


def test_scenario_json_carries_any_scenario_whole():
    paper = paper_scenario("constant")
    ramp = dataclasses.replace(paper, faults=dataclasses.replace(
        paper.faults, profiles={"X": FaultProfile(type="ramp", value=0.5, duration=2.0)},
        losses=(TotalLoss(channel="psi", start=30.0, end=31.0),)))
    slave = _slave("Scenario")
    slave.scenario_json = scenario_json_parameters(ramp)["scenario_json"]
    slave.setup(0.0)
    t = np.linspace(0.0, 50.0, 1001)
    np.testing.assert_array_equal(slave._scenario.effectiveness_trace(t), ramp.effectiveness_trace(t))
    slave.step(30.0, 0.5)
    assert slave.rho_psi == 0.0 and slave.rho_X == 0.5


def test_scenario_json_with_other_parameters_or_bad_text_is_refused():
    slave = _slave("Scenario")
    slave.scenario_json = scenario_json_parameters(paper_scenario("none"))["scenario_json"]
    slave.fault_onset = 5.0
    with pytest.raises(ValueError, match="defines the whole scenario, but fault_onset was set too"):
        slave.setup(0.0)
    slave.fault_onset = SCENARIO_START["fault_onset"]
    slave.scenario_json = '{"version": 1, "faults": {"onset": 1, "profiles": {"X": {"type": "stp"}}}}'
    with pytest.raises(ValueError, match="parameter scenario_json: faults.profiles.X.type: unknown profile 'stp'"):
        slave.setup(0.0)
    slave.scenario_json = "{not json"
    with pytest.raises(ValueError, match="parameter scenario_json is not valid JSON"):
        slave.setup(0.0)


@pytest.mark.parametrize("preset", PRESET_NAMES)
def test_controller_parameter_values_reproduce_each_preset(preset):
    slave = _slave("FaultTolerantController")
    slave.apply_host_values(**controller_parameter_values(preset))
    assert slave.preset == preset  # the slave reads a choice by its item's name
    assert slave.resolved_preset() == get_preset(preset)


def test_plant_parameter_values_follow_the_preset():
    values = plant_parameter_values("rigid_body", paper_scenario("none").initial_state)
    assert values["coupling"] == SELECTORS["coupling"].value("rigid_body") == 2 and values["max_substep"] == 0.0
    assert values["initial_psi"] == pytest.approx(np.radians(59.0))


def test_communication_steps_recover_the_grid_step():
    t = np.arange(11) * 1e-3
    assert np.all(communication_steps(t) == 1e-3)
    irregular = np.array([0.0, 0.1, 0.25])
    np.testing.assert_allclose(communication_steps(irregular), [0.1, 0.15])
