"""Sensor faults and noise, the Dryden wind, and the new scenario-file parts (rotor faults, sensors, wind)."""

import dataclasses
import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.signal import welch

from quav_ftc.core.rotor_faults import RotorFault, RotorFaults
from quav_ftc.core.scenario import FaultProfile, Scenario
from quav_ftc.core.scenario_file import load_scenario, paper_scenario, save_scenario, scenario_from_dict
from quav_ftc.core.sensors import Measurement, SensorFault, Sensors
from quav_ftc.core.simulator import simulate
from quav_ftc.core.wind import DrydenWind

DT = 0.001


def _measure_all(sensors, x_of_k, n):
    t = np.arange(n) * DT
    m = Measurement(sensors, t, DT)
    return np.array([m.measure(k, x_of_k(k)) for k in range(n)])


def test_white_noise_has_the_stated_per_sample_std_and_psd():
    density = 0.002  # m/sqrt(Hz)
    sensors = Sensors(seed=5, faults=(SensorFault("Z", "noise", density),))
    noise = sensors.additive_trace(np.arange(400_000) * DT, DT)[:, 2]
    sigma = density / math.sqrt(DT)
    assert np.mean(noise) == pytest.approx(0.0, abs=4 * sigma / math.sqrt(noise.size))
    assert np.std(noise) == pytest.approx(sigma, rel=0.01)
    f, pxx = welch(noise, fs=1 / DT, nperseg=4096)
    band = (f > 1) & (f < 400)
    assert np.mean(pxx[band]) == pytest.approx(2 * density**2, rel=0.02)  # one-sided PSD
    # White: neighbouring samples uncorrelated.
    assert abs(np.corrcoef(noise[:-1], noise[1:])[0, 1]) < 0.01


def test_noise_is_reproducible_and_each_term_has_its_own_stream():
    one = Sensors(seed=1, faults=(SensorFault("X", "noise", 0.01),))
    two = Sensors(seed=1, faults=(SensorFault("X", "noise", 0.01), SensorFault("Y", "noise", 0.01)))
    t = np.arange(1000) * DT
    a, b = one.additive_trace(t, DT), two.additive_trace(t, DT)
    assert np.array_equal(a[:, 0], b[:, 0])  # adding a term does not change the first
    assert not np.allclose(b[:, 0], b[:, 1])
    assert np.array_equal(a, one.additive_trace(t, DT))
    assert not np.array_equal(a, Sensors(seed=2, faults=one.faults).additive_trace(t, DT))


def test_bias_drift_frozen_and_delay_at_given_times():
    sensors = Sensors(faults=(
        SensorFault("X", "bias", 0.1, start=0.002, end=0.004),
        SensorFault("Y", "drift", 2.0, start=0.003),
        SensorFault("Z", "frozen", start=0.003, end=0.005),
        SensorFault("theta", "delay", 2, start=0.002),
    ))
    y = _measure_all(sensors, lambda k: [float(k)] * 12, 8)
    assert y[:, 0].tolist() == pytest.approx([0, 1, 2.1, 3.1, 4.1, 5, 6, 7])
    assert y[:, 1].tolist() == pytest.approx([0, 1, 2, 3, 4.002, 5.004, 6.006, 7.008])
    assert y[:, 2].tolist() == [0, 1, 2, 2, 2, 2, 6, 7]  # holds the sample before the fault
    assert y[:, 3].tolist() == [0, 1, 0, 1, 2, 3, 4, 5]
    assert y[:, 4].tolist() == list(range(8))  # untouched


def test_measurement_state_round_trips_bit_for_bit():
    sensors = Sensors(faults=(SensorFault("theta", "delay", 3), SensorFault("Z", "frozen", start=0.004)))
    t = np.arange(20) * DT
    rng = np.random.default_rng(0)
    xs = rng.normal(size=(20, 12)).tolist()
    a = Measurement(sensors, t, DT)
    for k in range(10):
        a.measure(k, xs[k])
    b = Measurement(sensors, t, DT)
    b.set_state(a.get_state())
    assert [a.measure(k, xs[k]) for k in range(10, 20)] == [b.measure(k, xs[k]) for k in range(10, 20)]
    with pytest.raises(ValueError, match="wrong layout"):
        b.set_state([5.0, 1.0])


def test_closed_loop_sees_the_measurement_and_the_result_keeps_the_true_state():
    base = dataclasses.replace(paper_scenario("none"), duration=6.0)
    biased = dataclasses.replace(base, sensors=Sensors(faults=(SensorFault("Z", "bias", 0.2, start=1.0),)))
    clean, faulty = simulate(base, "paper", "cc2"), simulate(biased, "paper", "cc2")
    # The controller holds the measured Z on the reference, so the true Z settles 0.2 m below it.
    error = faulty.state[-1000:, 2] - faulty.reference[-1000:, 2]
    assert np.mean(error) == pytest.approx(-0.2, abs=0.01)
    assert np.array_equal(clean.state[:1000], faulty.state[:1000])  # before the fault: the same run
    assert simulate(biased, "paper", "cc2").state.tobytes() == faulty.state.tobytes()


def test_no_sensor_fault_leaves_runs_bit_identical():
    base = dataclasses.replace(paper_scenario("constant"), duration=2.0)
    a = simulate(base, "paper", "adrc")
    b = simulate(dataclasses.replace(base, sensors=Sensors(seed=3)), "paper", "adrc")
    assert a.state.tobytes() == b.state.tobytes()


def test_dryden_scales_follow_mil_f_8785c():
    wind = DrydenWind(w20=7.716, altitude_m=10.0)
    (su, sv, sw), (lu, lv, lw) = wind.scales
    h_ft = 10.0 / 0.3048
    assert sw == pytest.approx(0.7716)
    assert su == sv == pytest.approx(0.7716 / (0.177 + 0.000823 * h_ft) ** 0.4)
    assert lu == lv == pytest.approx(10.0 / (0.177 + 0.000823 * h_ft) ** 1.2)
    assert lw == 10.0
    # The PSD integrates to the variance (a check of the filter gains).
    f = np.linspace(0, 2000, 2_000_001)
    area = np.trapezoid(wind.psd(f), f, axis=0)
    assert area == pytest.approx([su**2, sv**2, sw**2], rel=0.01)


def test_dryden_record_matches_its_spectrum_and_variance():
    wind = DrydenWind(seed=11, w20=7.716, altitude_m=10.0, airspeed_m_s=5.0)
    dt = 0.01
    v = wind.velocity_grid(400_000, dt)  # 4000 s
    (su, sv, sw), _ = wind.scales
    assert np.std(v, axis=0) == pytest.approx([su, sv, sw], rel=0.1)
    f, pxx = welch(v, fs=1 / dt, nperseg=8192, axis=0)
    model = wind.psd(f)
    # Band 0.05-5 Hz (well inside Nyquist 50 Hz, where the bilinear transform is exact to < 1 %),
    # compared in ten log-spaced bins: every bin within 15 % of the model.
    edges = np.logspace(np.log10(0.05), np.log10(5.0), 11)
    for lo, hi in zip(edges[:-1], edges[1:]):
        band = (f >= lo) & (f < hi)
        ratio = np.mean(pxx[band], axis=0) / np.mean(model[band], axis=0)
        assert np.all(np.abs(ratio - 1) < 0.15), (lo, hi, ratio)


def test_wind_enters_the_disturbance_seeded_and_within_its_window():
    wind = DrydenWind(seed=2, start=1.0, end=3.0, drag_rate=0.1, mean_m_s=(2.0, 0.0, 0.0))
    base = Scenario(duration=4.0)
    scenario = dataclasses.replace(base, wind=wind)
    t = scenario.times()
    d = scenario.disturbance_trace(t) - base.disturbance_trace(t)
    assert np.all(d[(t < 1.0) | (t > 3.0)] == 0.0) and np.all(d[:, 3:] == 0.0)
    inside = (t >= 1.0) & (t <= 3.0)
    calm = dataclasses.replace(scenario, wind=dataclasses.replace(wind, w20=0.0))  # the mean wind alone
    assert np.allclose((calm.disturbance_trace(t) - base.disturbance_trace(t))[inside, :3], [0.2, 0.0, 0.0])
    assert np.std(d[inside, 0]) > 0.001
    assert np.array_equal(d, dataclasses.replace(scenario).disturbance_trace(t) - base.disturbance_trace(t))
    assert not np.array_equal(d, dataclasses.replace(scenario, wind=dataclasses.replace(wind, seed=3))
                              .disturbance_trace(t) - base.disturbance_trace(t))


def test_scenario_file_round_trips_the_new_parts(tmp_path):
    scenario = dataclasses.replace(
        paper_scenario("none"),
        rotor_faults=RotorFaults((RotorFault(1, "effectiveness", 5.0, profile=FaultProfile("step", value=0.5)),
                                  RotorFault(2, "stuck", 5.0, end=8.0, thrust=3.0), RotorFault(3, "float", 6.0),
                                  RotorFault(4, "loss", 7.0, end=7.5))),
        sensors=Sensors(seed=4, faults=(SensorFault("Z", "noise", 0.001), SensorFault("psi", "delay", 5, 1.0, 2.0),
                                        SensorFault("X", "frozen", start=3.0))),
        wind=DrydenWind(seed=9, w20=10.0, mean_m_s=(1.0, 2.0, 0.0)),
    )
    path = save_scenario(scenario, tmp_path / "s.json")
    assert load_scenario(path) == scenario
    assert "rotor_faults" not in paper_scenario("none").to_dict()


@pytest.mark.parametrize("part, message", [
    ({"rotor_faults": [{"rotor": 5, "type": "float", "onset": 1}]},
     "rotor_faults[0].rotor: expected an integer in [1, 4]"),
    ({"rotor_faults": [{"rotor": 1, "type": "stuk", "onset": 1}]}, "rotor_faults[0].type: unknown rotor fault type"),
    ({"rotor_faults": [{"rotor": 1, "type": "effectiveness", "onset": 1}]}, "rotor_faults[0]: missing key 'profile'"),
    ({"rotor_faults": [{"rotor": 1, "type": "float", "onset": 1, "thrust": 2}]},
     "rotor_faults[0].thrust: a float fault"),
    ({"rotor_faults": [{"rotor": 1, "type": "stuck", "onset": 2, "end": 1, "thrust": 1}]}, "rotor_faults[0].end"),
    ({"rotor_faults": [{"rotor": 1, "type": "effectiveness", "onset": 1, "profile": {"type": "step", "value": 0.5,
                                                                                   "onset": 2}}]},
     "rotor_faults[0].profile.onset: a rotor fault's profile starts at the fault's onset"),
    ({"sensors": {"faults": [{"state": "Q", "type": "bias", "value": 1}]}}, "sensors.faults[0].state: unknown state"),
    ({"sensors": {"faults": [{"state": "X", "type": "delay", "value": 1.5}]}}, "sensors.faults[0].value: a delay"),
    ({"sensors": {"faults": [{"state": "X", "type": "noise"}]}}, "sensors.faults[0]: missing key 'value'"),
    ({"sensors": {"seed": -1}}, "sensors.seed: expected an integer"),
    ({"wind": {"altitude_m": 1e4}}, "wind: altitude_m must be in"),
    ({"wind": {"mean_m_s": [1, 2]}}, "wind.mean_m_s: expected a list of 3 numbers"),
    ({"wind": {"gust": 1}}, "wind: unknown key 'gust'"),
])
def test_bad_new_parts_name_the_file_and_the_element(part, message):
    with pytest.raises(ValueError) as info:
        scenario_from_dict(json.loads(json.dumps({"version": 1, **part})), "f.json")
    assert str(info.value).startswith("f.json: ") and message in str(info.value)


_JSON = st.recursive(st.none() | st.booleans() | st.integers(-10**20, 10**20) | st.floats() | st.text(max_size=5),
                     lambda inner: (st.lists(inner, max_size=4)
                                    | st.dictionaries(st.text(max_size=8), inner, max_size=4)),
                     max_leaves=12)
_KEYS = {"rotor_faults": ("rotor", "type", "onset", "end", "profile", "thrust"),
         "sensors": ("seed", "faults", "state", "type", "value", "start", "end"),
         "wind": tuple(DrydenWind.__dataclass_fields__)}


@settings(max_examples=150, deadline=None)
@given(part=st.sampled_from(sorted(_KEYS)), data=st.data())
def test_any_new_part_loads_or_is_one_value_error(part, data):
    keys = st.sampled_from(_KEYS[part])
    item = data.draw(st.dictionaries(keys, _JSON, max_size=6))
    sensors = {"faults": [item], **({"seed": item["seed"]} if "seed" in item else {})}
    value = {"rotor_faults": [item], "sensors": sensors, "wind": item}[part]
    try:
        scenario_from_dict({"version": 1, "duration": 1.0, part: value}, "f.json")
    except ValueError as exc:
        assert str(exc).startswith("f.json: ") and "\n" not in str(exc)
