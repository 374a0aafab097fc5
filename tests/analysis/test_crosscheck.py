"""Part 4: linear predictions against the core simulator."""

import dataclasses

import numpy as np
import pytest

from quav_ftc.analysis.crosscheck import StepScenario, agreement, crosscheck, predict
from quav_ftc.analysis.designs import DesignSettings, Reading
from quav_ftc.analysis.fixed_time import equivalent_design, linear_limit
from quav_ftc.core.presets import get_preset
from quav_ftc.core.simulator import simulate


@pytest.fixture(scope="module")
def check():
    traces = {}
    result = crosscheck(DesignSettings(readings=("paper",)), steps=(0.01,), traces=traces)
    return result, traces


def test_the_adrc_baseline_follows_its_linear_model(check):
    """The harness itself: a linear controller in the sampled simulator matches python-control."""
    result, _ = check
    adrc = next(run for run in result["runs"] if run["controller"] == "adrc")
    assert adrc["status"] == "ok"
    a = adrc["predictions"]["ladrc_baseline"]
    assert a["step_error"] < 0.05 and a["disturbance_error"] < 0.01
    assert a["simulated_disturbance_peak"] == pytest.approx(a["predicted_disturbance_peak"], rel=0.01)


def test_fixed_time_response_lies_between_its_linear_limit_and_its_describing_function(check):
    _, traces = check
    t, y, predicted = traces[("cc2", "paper", 0.01)]

    def time_to(fraction, signal):
        return t[np.argmax(signal >= fraction * 0.01)]

    simulated = time_to(0.63, y)
    assert time_to(0.63, predicted["ft_describing@paper"]) < simulated
    assert simulated < time_to(0.63, predicted["ft_linear_limit@paper"])


def test_fixed_time_rejects_a_small_disturbance_better_than_its_linearisations(check):
    result, _ = check
    cc2 = next(run for run in result["runs"] if run["controller"] == "cc2")
    for a in cc2["predictions"].values():
        assert a["simulated_disturbance_peak"] < 0.5 * a["predicted_disturbance_peak"]


def test_prediction_of_a_linear_design_is_superposition_of_step_and_disturbance():
    reading = Reading.from_preset(get_preset("paper"), "X")
    design = linear_limit(reading.eso, reading.law, reading.closure)
    t = np.linspace(0.0, 5.0, 2001)
    both = predict(design, StepScenario(step=0.02, disturbance_step=0.3), t)
    step_only = predict(design, StepScenario(step=0.02, disturbance_step=0.0), t)
    dist_only = predict(design, StepScenario(step=0.0, disturbance_step=0.3), t)
    assert both == pytest.approx(step_only + dist_only, abs=1e-12)


def test_agreement_is_zero_for_a_perfect_prediction():
    scenario = StepScenario(step=0.1, disturbance_step=0.1)
    reading = Reading.from_preset(get_preset("paper_unit_b0"), "X")
    t = np.linspace(0.0, scenario.duration, 1001)
    y = predict(equivalent_design(reading.eso, reading.law, 0.1, reading.closure), scenario, t)
    a = agreement(y, y, t, scenario)
    assert a["step_error"] == 0.0 and a["disturbance_error"] == 0.0


def test_step_scenario_runs_in_the_core_simulator_for_a_rotational_channel():
    scenario = StepScenario(channel="psi", step=0.01, disturbance_step=0.0, duration=1.0,
                            disturbance_time=0.5)
    result = simulate(scenario, dataclasses.replace(get_preset("paper"), adrc_rate_reference="none"), "adrc")
    assert result.status == "ok"
    assert result.reference[0, 5] == pytest.approx(0.01)


def test_agreement_without_disturbance_and_with_a_zero_step():
    t = np.linspace(0.0, 5.0, 501)
    y = np.full(t.shape, 0.1)
    assert agreement(y, y, t, StepScenario(step=0.1, disturbance_step=0.0))["disturbance_error"] is None
    with pytest.raises(ValueError, match="non-zero"):
        agreement(y, y, t, StepScenario(step=0.0))


@pytest.mark.parametrize("kwargs", [dict(channel="Z"), dict(channel="W"), dict(disturbance_time=9.0)])
def test_bad_step_scenarios_raise(kwargs):
    with pytest.raises(ValueError):
        StepScenario(**kwargs)
