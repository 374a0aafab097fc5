"""Scenario files: values at given times (eq. 37-42), derivatives, round trip, bad files."""

import copy
import json
import math
import warnings

import numpy as np
import pytest

from quav_ftc.core.scenario_file import (
    ScenarioWarning,
    load_scenario,
    paper_scenario,
    save_scenario,
    scenario_from_dict,
)
from quav_ftc.core.vocabulary import CHANNELS, FAULT_CASES

CONSTANT_RHO = {"X": 0.5, "Y": 0.4, "Z": 0.6, "theta": 0.7, "phi": 0.8, "psi": 0.8}
# eq. (42): rho = base + amplitude sin(t)
TIME_VARYING_RHO = {
    "X": (0.5, 0.1), "Y": (0.4, 0.2), "Z": (0.5, 0.2), "theta": (0.6, 0.1), "phi": (0.3, 0.3), "psi": (0.4, 0.2)
}


def eq37(t):
    """The paper's disturbances written out independently of the scenario code."""
    sgn = np.sign
    return np.array([
        0.5 * sgn(math.sin(0.9 * t)),
        0.5 * sgn(math.sin(0.9 * t)) + math.cos(0.3 * t),
        0.5 * sgn(math.sin(0.5 * t)) + math.cos(0.3 * t) + 2 * math.cos(0.9 * t),
        0.0,
        0.0,
        sgn(math.sin(0.9 * t)),
    ])


@pytest.fixture(scope="module")
def paper_dict():
    return paper_scenario("constant").to_dict()


def test_paper_initial_state_and_timing():
    for case in FAULT_CASES:
        scenario = paper_scenario(case)
        assert scenario.duration == 50.0
        assert scenario.sample_time == 0.001
        expected = np.zeros(12)
        expected[:6] = [0, 0, 2, math.radians(-3), math.radians(-3), math.radians(59)]
        np.testing.assert_allclose(scenario.initial_state, expected, atol=1e-15)


@pytest.mark.parametrize("t, active", [(9.99, False), (10.0, True), (15.3, True), (20.0, True), (20.01, False)])
def test_disturbance_window(t, active):
    scenario = paper_scenario("none")
    expected = eq37(t) if active else np.zeros(6)
    np.testing.assert_allclose(scenario.disturbance(t), expected, atol=1e-15)
    # The window edges give a nonzero value in every disturbed channel, so "active" is observable.
    if active:
        assert np.all(scenario.disturbance(t)[[0, 1, 2, 5]] != 0)


def test_disturbance_on_the_sample_grid_matches_direct_evaluation():
    scenario = paper_scenario("none")
    for k in (0, 9999, 10000, 12345, 20000, 20001, 49999, 50000):
        t = k * 0.001
        np.testing.assert_allclose(scenario.disturbance(t), scenario.disturbance_trace(t)[0], atol=0)
        expected = eq37(t) if 10.0 <= t <= 20.0 else np.zeros(6)
        np.testing.assert_allclose(scenario.disturbance(t), expected, atol=1e-15)


def test_accumulated_time_still_hits_the_window_edge():
    # t accumulated as t += dt lands a little off 10.0; the edge tolerance still counts it as active.
    t = sum([0.001] * 10000)
    assert t != 10.0
    assert paper_scenario("none").disturbance(t)[0] == 0.5 * np.sign(math.sin(0.9 * 10.0))


@pytest.mark.parametrize("case", FAULT_CASES)
def test_no_fault_before_onset(case):
    scenario = paper_scenario(case)
    for t in (0.0, 10.0, 24.0, 24.999):
        np.testing.assert_array_equal(scenario.effectiveness(t), np.ones(6))


def test_constant_fault_from_onset():
    scenario = paper_scenario("constant")
    expected = np.array([CONSTANT_RHO[c] for c in CHANNELS])
    for t in (25.0, 25.001, 40.0, 50.0):
        np.testing.assert_array_equal(scenario.effectiveness(t), expected)


def test_no_fault_case_stays_healthy():
    scenario = paper_scenario("none")
    assert math.isinf(scenario.fault_onset)
    np.testing.assert_array_equal(scenario.effectiveness_trace(np.linspace(0, 50, 501)), 1.0)


@pytest.mark.parametrize("t", [25.0, 25 + math.pi / 2, 31.0, 49.9])
def test_time_varying_fault_uses_absolute_time(t):
    scenario = paper_scenario("time_varying")
    expected = np.array([TIME_VARYING_RHO[c][0] + TIME_VARYING_RHO[c][1] * math.sin(t) for c in CHANNELS])
    np.testing.assert_allclose(scenario.effectiveness(t), expected, atol=1e-15)


def test_time_varying_fault_since_onset_option(paper_dict):
    data = copy.deepcopy(paper_dict)
    for channel, (base, amplitude) in TIME_VARYING_RHO.items():
        data["faults"]["profiles"][channel] = {
            "type": "sine", "base": base, "amplitude": amplitude, "frequency": 1.0, "time": "since_onset"
        }
    scenario = scenario_from_dict(data)
    # sin(t - 25) = 1 at t = 25 + pi/2: rho = base + amplitude
    expected = np.array([sum(TIME_VARYING_RHO[c]) for c in CHANNELS])
    np.testing.assert_allclose(scenario.effectiveness(25 + math.pi / 2), expected, atol=1e-15)
    np.testing.assert_allclose(scenario.effectiveness(25.0), [TIME_VARYING_RHO[c][0] for c in CHANNELS])


def test_ramp_profile_and_per_channel_onset(paper_dict):
    data = copy.deepcopy(paper_dict)
    data["faults"]["profiles"] = {
        "Z": {"type": "ramp", "value": 0.4, "duration": 2.0},
        "psi": {"type": "step", "value": 0.3, "onset": 30.0},
    }
    scenario = scenario_from_dict(data)
    rho = lambda t: scenario.effectiveness(t)  # noqa: E731
    assert rho(24.999)[2] == 1.0
    assert rho(25.0)[2] == pytest.approx(1.0)
    assert rho(26.0)[2] == pytest.approx(0.7)
    assert rho(27.0)[2] == pytest.approx(0.4)
    assert rho(40.0)[2] == pytest.approx(0.4)
    assert rho(29.999)[5] == 1.0 and rho(30.0)[5] == 0.3
    assert scenario.fault_onset == 25.0


def test_out_of_range_profile_is_reported_and_clipped(paper_dict):
    data = copy.deepcopy(paper_dict)
    data["faults"]["profiles"] = {"phi": {"type": "sine", "base": 0.1, "amplitude": 0.3, "frequency": 1.0}}
    with pytest.warns(ScenarioWarning, match=r"faults\.profiles\.phi: asks for rho in \[-0\.2, 0\.4\]"):
        scenario = scenario_from_dict(data, "my.json")
    trace = scenario.effectiveness_trace(np.linspace(25, 35, 1001))
    assert trace[:, 4].min() == 0.0
    assert trace[:, 4].max() == pytest.approx(0.4, abs=1e-4)


def test_paper_scenarios_load_without_warnings():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for case in FAULT_CASES:
            paper_scenario(case)


def test_reference_values_match_eq38():
    scenario = paper_scenario("none")
    for t in (0.0, 3.3, 17.0):
        ref = scenario.reference(t)
        assert ref.shape == (4, 3)
        np.testing.assert_allclose(
            ref[:, 0], [0.5 * math.cos(0.5 * t), 0.5 * math.sin(0.5 * t), 2 + 0.1 * t, math.radians(60)], atol=1e-15
        )


def test_reference_derivatives_against_finite_differences():
    scenario = paper_scenario("none")
    t = np.linspace(0.5, 49.5, 97)
    h = 1e-4
    ahead, here, behind = (scenario.reference_trace(t + d) for d in (h, 0.0, -h))
    value_rate = (ahead[:, :, 0] - behind[:, :, 0]) / (2 * h)
    rate_rate = (ahead[:, :, 1] - behind[:, :, 1]) / (2 * h)
    np.testing.assert_allclose(here[:, :, 1], value_rate, atol=1e-8)
    np.testing.assert_allclose(here[:, :, 2], rate_rate, atol=1e-8)
    second = (ahead[:, :, 0] - 2 * here[:, :, 0] + behind[:, :, 0]) / h**2
    np.testing.assert_allclose(here[:, :, 2], second, atol=1e-4)


def test_off_grid_times_and_traces_agree_with_per_sample_calls():
    scenario = paper_scenario("time_varying")
    for t in (0.0005, 12.3456789, 26.00001):
        np.testing.assert_array_equal(scenario.effectiveness(t), scenario.effectiveness_trace([t])[0])
        np.testing.assert_array_equal(scenario.reference(t), scenario.reference_trace(t)[0])
    # the returned arrays are copies: mutating one does not change the scenario
    scenario.disturbance(12.0)[0] = 99.0
    assert scenario.disturbance(12.0)[0] != 99.0


@pytest.mark.parametrize("case", FAULT_CASES)
def test_round_trip(tmp_path, case):
    scenario = paper_scenario(case)
    path = save_scenario(scenario, tmp_path / "s.json")
    again = load_scenario(path)
    assert again == scenario
    assert json.loads(path.read_text()) == scenario.to_dict()
    np.testing.assert_array_equal(again.effectiveness_trace(scenario.times()[::97]),
                                  scenario.effectiveness_trace(scenario.times()[::97]))


def test_minimal_file_uses_documented_defaults(tmp_path):
    path = tmp_path / "minimal.json"
    path.write_text('{"version": 1}')
    scenario = load_scenario(path)
    assert scenario.name == "minimal"
    assert (scenario.duration, scenario.sample_time) == (50.0, 0.001)
    np.testing.assert_array_equal(scenario.effectiveness(30.0), np.ones(6))


def _edited(base, path, value):
    data = copy.deepcopy(base)
    node = data
    for key in path[:-1]:
        node = node[key]
    node[path[-1]] = value
    return data


@pytest.mark.parametrize(
    "path, value, message",
    [
        (("faults", "profiles", "theta", "type"), "stp",
         "s.json: faults.profiles.theta.type: unknown profile 'stp' (expected step, ramp, sine, intermittent)"),
        (("faults", "profiles", "theta", "value"), "half",
         "s.json: faults.profiles.theta.value: expected a finite number, got 'half'"),
        (("faults", "profiles", "theta", "valeu"), 0.5, "s.json: faults.profiles.theta: unknown key 'valeu'"),
        (("faults", "profiles", "rho"), {"type": "step", "value": 0.5}, "s.json: faults.profiles: unknown key 'rho'"),
        (("faults", "profiles", "theta"), {"type": "ramp", "value": 0.5},
         "s.json: faults.profiles.theta: missing key 'duration'"),
        (("version",), 2, "s.json: version: unsupported scenario version 2"),
        (("duration",), -1, "s.json: duration: must be positive"),
        (("sample_time",), 0.0, "s.json: sample_time: must be in (0, duration]"),
        (("disturbances", "channels", "X", 0, "type"), "square",
         "s.json: disturbances.channels.X[0].type: unknown disturbance term 'square'"),
        (("disturbances", "channels", "Y"), {"type": "cos"}, "s.json: disturbances.channels.Y: expected a list"),
        (("disturbances", "end"), 5.0, "s.json: disturbances.end: must not be before start"),
        (("reference", "type"), "circle", "s.json: reference.type: unknown reference type 'circle'"),
        (("reference", "radius"), float("nan"), "s.json: reference.radius: expected a finite number"),
        (("initial_state", "attitude_deg", "yaw"), 3.0, "s.json: initial_state.attitude_deg: unknown key 'yaw'"),
        (("faults", "profiles", "psi", "time"), "relative",
         "s.json: faults.profiles.psi.time: unknown sine time origin 'relative'"),
    ],
)
def test_bad_files_name_the_file_and_element(tmp_path, path, value, message):
    # the time-varying file has sine profiles (key "time"), the constant one step profiles (key "value")
    base = paper_scenario("time_varying" if path[-1] == "time" else "constant").to_dict()
    file = tmp_path / "s.json"
    file.write_text(json.dumps(_edited(base, path, value)))
    with pytest.raises(ValueError) as caught:
        load_scenario(file)
    assert str(caught.value).startswith(f"{tmp_path}/{message}")


def test_unreadable_and_invalid_json(tmp_path):
    with pytest.raises(ValueError, match="missing.json: cannot read scenario file"):
        load_scenario(tmp_path / "missing.json")
    broken = tmp_path / "broken.json"
    broken.write_text('{"version": 1,,}')
    with pytest.raises(ValueError, match=r"broken.json: scenario file is not valid JSON \(line 1"):
        load_scenario(broken)


def test_unknown_fault_case():
    with pytest.raises(ValueError, match="unknown fault case 'sudden'"):
        paper_scenario("sudden")
