"""The ESO convergence-time measurement (quav_ftc.analysis.eso_convergence) and the fixed-time bounds
(quav_ftc.analysis.fixed_time_bounds) against answers known in closed form."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from quav_ftc.analysis import eso_convergence as ec
from quav_ftc.analysis.fixed_time_bounds import (
    first_row_bounds,
    least_scalar_bound,
    linear_eso_convergence_time,
    polyakov_bound,
    scalar_settling_time,
    tail_exponent,
    theorem_conditions,
)
from quav_ftc.core.observers import LinearESO
from quav_ftc.core.params import FixedTimeESOGains, LinearESOGains
from quav_ftc.core.presets import get_preset
from quav_ftc.core.scenario_file import paper_scenario


def test_convergence_time_of_an_exponential_is_its_log():
    t = np.arange(0, 5.0, 1e-3)
    error = np.stack([np.exp(-t), np.zeros_like(t), np.zeros_like(t)], axis=1)
    # |e| <= 0.1 from t = ln 10 on: the first sample at or after it.
    assert ec.convergence_time(t, error, [0.1, 1.0, 1.0]) == pytest.approx(math.log(10.0), abs=1e-3)
    # The slowest component decides.
    error[:, 2] = 2.0 * np.exp(-0.5 * t)
    assert ec.convergence_time(t, error, [0.1, 1.0, 0.2]) == pytest.approx(2.0 * math.log(10.0), abs=1e-3)


def test_a_run_that_never_enters_or_ends_early_has_no_time():
    t = np.arange(0, 1.0, 1e-3)
    error = np.ones((t.size, 3))
    assert ec.convergence_time(t, error, [0.5, 0.5, 0.5]) is None
    assert ec.converged_time(t, 0.1 * error, [0.5] * 3, t.size) == 0.0
    assert ec.converged_time(t, 0.1 * error, [0.5] * 3, t.size + 1) is None


@pytest.mark.parametrize("component", ["output", "rate", "disturbance"])
@pytest.mark.parametrize("e0", [1e-2, 1.0, 1e3])
def test_linear_eso_measured_time_equals_its_matrix_power_answer(component, e0):
    """On a zero channel the sampled linear ESO's error is exactly Ad^k E0: the measurement must match."""
    gains = LinearESOGains(wo=12.0, b0=0.09)
    observer = LinearESO(gains)
    quiet = ec.KnownChannel(amplitude=0.0, input_amplitude=0.0)
    t, error = ec.open_loop_errors(observer, quiet, e0, component, duration=5.0)
    bands = np.array([1e-6, 1e-5, 1e-4])
    initial = np.zeros(3)
    initial[ec.COMPONENTS.index(component)] = e0
    expected = linear_eso_convergence_time(LinearESO(gains), initial, bands, 1e-3, t.size)
    assert expected is not None and expected > 0.0
    assert ec.convergence_time(t, error, bands) == pytest.approx(expected, abs=1e-12)


def test_linear_eso_time_grows_by_about_ln10_over_wo_per_decade():
    observer = LinearESO(LinearESOGains(wo=12.0))
    bands = np.array([1e-4, 1e-3, 1e-2])
    times = [linear_eso_convergence_time(observer, [e0, 0.0, 0.0], bands, 1e-3, 20000) for e0 in (1e4, 1e5, 1e6)]
    slopes = np.diff(times)
    # ln(10)/12 = 0.192 s per decade, plus the slowly varying log of the polynomial factor.
    assert np.all((slopes > 0.19) & (slopes < 0.23))


def test_known_channel_truth_is_consistent():
    channel = ec.KnownChannel()
    t = np.linspace(0.0, 3.0, 3001)
    truth = channel.truth(t, 0.09)
    inner = slice(1, -1)  # np.gradient is one-sided (first order) at the ends
    assert np.allclose(np.gradient(truth[:, 0], t)[inner], truth[inner, 1], atol=1e-6)
    accel = np.gradient(truth[:, 1], t)
    assert np.allclose((accel - 0.09 * channel.input(t))[inner], truth[inner, 2], atol=1e-6)


def test_unperturbed_observers_stay_inside_their_bands():
    observers = ec.default_observers()
    channel = ec.KnownChannel()
    errors = [ec.open_loop_errors(o, channel, 0.0)[1] for o in observers.values()]
    bands = ec.steady_bands(errors)
    assert np.all(bands > 0)
    t = np.arange(errors[0].shape[0]) * 1e-3
    assert [ec.convergence_time(t, e, bands) for e in errors] == [0.0, 0.0]
    with pytest.raises(ValueError, match="band factor"):
        ec.steady_bands(errors, factor=0.5)


def test_fixed_time_eso_converges_faster_than_the_linear_one_open_loop():
    observers = ec.default_observers()
    channel = ec.KnownChannel()

    def run(name, e0, component):
        return ec.open_loop_errors(observers[name], channel, e0, component, duration=4.0)
    result = ec.sweep(run, tuple(observers), [1e-1, 1e1], components=("output",))["output"]
    ft, lin = result["times_s"]["fixed_time"], result["times_s"]["linear"]
    assert all(v is not None for v in ft + lin)
    assert ft[0] < lin[0] and ft[1] < lin[1]
    assert ft[0] < ft[1]


def test_closed_loop_measurement_truth_matches_the_simulator_definition():
    """With no initial error, the closed-loop ESO error is that of the simulator's own records."""
    from quav_ftc.core.simulator import simulate  # lazy: only this test needs the simulator

    preset = get_preset("paper")
    scenario = dataclasses.replace(paper_scenario("none"), duration=0.5)
    t, error = ec.closed_loop_errors("cc1", preset, scenario, "X", 0.0)
    result = simulate(scenario, preset, "cc1")
    z = result.eso[: t.size, 0]
    recorded = np.stack([z[:, 0] - result.state[: t.size, 0], z[:, 1] - result.state[: t.size, 6],
                         z[:, 2] - result.total_disturbance[: t.size, 0]], axis=1)
    assert np.allclose(error, recorded, rtol=0, atol=1e-9)
    with pytest.raises(ValueError, match="channel"):
        ec.closed_loop_errors("cc1", preset, scenario, "W", 0.0)


def test_bad_inputs_are_refused():
    observer = LinearESO()
    with pytest.raises(ValueError, match="component"):
        ec.open_loop_errors(observer, ec.KnownChannel(), 1.0, "speed")
    with pytest.raises(ValueError, match="finite"):
        ec.open_loop_errors(observer, ec.KnownChannel(), math.inf)
    with pytest.raises(ValueError, match="exceed"):
        ec.open_loop_errors(observer, ec.KnownChannel(), 1.0, duration=1e7)
    with pytest.raises(ValueError, match="kind"):
        ec.make_observer("kalman", None)
    with pytest.raises(ValueError, match="decades"):
        ec.initial_errors(0, 40)


def test_scalar_bounds_against_hand_values():
    # Table 1's first row: M1 = N1 = 36, A = 0.9, B = 1.2.
    assert polyakov_bound(36.0, 36.0, 0.9, 1.2) == pytest.approx(1 / 3.6 + 1 / 7.2, rel=1e-14)  # 0.41667 s
    # m_p = 1/3, m_q = 2/3: Gamma(1/3) Gamma(2/3) = 2 pi / sqrt(3), over alpha (q - p) = 10.8.
    assert least_scalar_bound(36.0, 36.0, 0.9, 1.2) == pytest.approx(2 * math.pi / math.sqrt(3) / 10.8, rel=1e-12)
    assert first_row_bounds() == {"polyakov_s": pytest.approx(0.416667, rel=1e-5),
                                  "least_s": pytest.approx(0.335889, rel=1e-5)}
    # Unequal gains: least bound = the settling time from infinity, below Polyakov's.
    least = least_scalar_bound(2.0, 5.0, 0.5, 2.0)
    assert scalar_settling_time(1e12, 0.0, 2.0, 5.0, 0.5, 2.0) == pytest.approx(least, rel=1e-5)
    assert least < polyakov_bound(2.0, 5.0, 0.5, 2.0)
    assert scalar_settling_time(0.5, 1.0, 2.0, 5.0, 0.5, 2.0) == 0.0
    with pytest.raises(ValueError, match="scalar fixed-time"):
        polyakov_bound(1.0, 1.0, 1.2, 1.5)


def test_theorem_conditions_and_tail_exponents():
    table1 = theorem_conditions()
    assert table1["M_hurwitz"] and table1["N_hurwitz"] and table1["exponents_ordered"]
    assert table1["robust_term_vanishes"] is False and table1["epsilon_quantified"] is False
    # s^3 + 1 s^2 + 1 s + 2: c1 c2 = 1 < 2, not Hurwitz.
    assert theorem_conditions(FixedTimeESOGains(M1=1.0, M2=1.0, M3=2.0))["M_hurwitz"] is False
    assert theorem_conditions(FixedTimeESOGains(A=0.6))["exponents_positive"] is False
    eso = FixedTimeESOGains()
    assert [tail_exponent(eso, i) for i in range(3)] == pytest.approx([0.2, 0.2 / 1.2, 0.2 / 1.4])
