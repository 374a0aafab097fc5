"""Metrics on synthetic signals whose values are known in closed form."""

import math

import numpy as np
import pytest

from quav_ftc.core.metrics import (
    METRIC_NAMES,
    MetricSettings,
    channel_metrics,
    integral_abs,
    overshoot,
    rms,
    run_metrics,
    time_to_stay_within,
    total_variation_rate,
)
from quav_ftc.core.result import SimulationResult
from quav_ftc.core.scenario_file import paper_scenario
from quav_ftc.core.vocabulary import CHANNELS

DT = 1e-3


def synthetic_result(t, errors=None, controls=None, eso_error=None, status="ok"):
    """A run whose reference follows a helix and whose state is reference + the given errors."""
    n = t.size
    reference = np.column_stack([np.cos(t), np.sin(t), 2 + 0.1 * t, np.zeros(n), np.zeros(n), np.full(n, 1.0)])
    error = np.zeros((n, 6))
    for channel, signal in (errors or {}).items():
        error[:, CHANNELS.index(channel)] = signal
    control = np.zeros((n, 7))
    for channel, signal in (controls or {}).items():
        control[:, 1 + CHANNELS.index(channel)] = signal
    total = np.sin(3 * t)[:, None] * np.ones((1, 6))
    eso = np.zeros((n, 6, 3))
    eso[:, :, 2] = total + (0.0 if eso_error is None else eso_error[:, None])
    return SimulationResult(
        t=t,
        state=np.hstack([reference + error, np.zeros((n, 6))]),
        reference=reference,
        control=control,
        effectiveness=np.ones((n, 6)),
        disturbance=np.zeros((n, 6)),
        eso=eso,
        total_disturbance=total,
        status=status,
    )


def test_rms_iae_of_a_sine_over_whole_periods():
    amplitude, w = 0.3, 2 * math.pi / 4.0
    t = np.arange(0, 8 + DT / 2, DT)
    e = amplitude * np.sin(w * t)
    assert rms(e) == pytest.approx(amplitude / math.sqrt(2), rel=1e-3)
    # each half period of |A sin(w t)| contributes 2A/w; two periods hold four halves
    assert integral_abs(t, e) == pytest.approx(4 * 2 * amplitude / w, rel=1e-5)


def test_total_variation_rate_of_a_sine():
    # A sine of amplitude A goes up and down by 2A twice per period: TV = 4A per period.
    amplitude, period = 2.0, 0.5
    t = np.arange(0, 10 + DT / 2, DT)
    u = amplitude * np.sin(2 * math.pi * t / period)
    assert total_variation_rate(t, u) == pytest.approx(4 * amplitude / period, rel=1e-4)
    # a period-2 sampled oscillation +-a has TV 2a per sample
    square = 5.0 * (-1.0) ** np.arange(t.size)
    assert total_variation_rate(t, square) == pytest.approx(2 * 5.0 / DT, rel=1e-9)


def test_recovery_time_of_an_exponential_decay():
    tau, e0, band, onset = 0.4, 0.3, 0.05, 25.0
    t = np.arange(0, 40 + DT / 2, DT)
    e = np.where(t >= onset, e0 * np.exp(-(t - onset) / tau), 0.01)
    assert time_to_stay_within(t, e, band, onset) == pytest.approx(tau * math.log(e0 / band), abs=DT)
    # never outside the band after the onset
    assert time_to_stay_within(t, np.full(t.size, 0.01), band, onset) == 0.0
    # still outside at the end
    assert time_to_stay_within(t, np.where(t > 39, 1.0, 0.0), band, onset) is None
    # leaving the band again late counts: the last exit decides
    bump = e + np.where((t > 33) & (t < 34), 0.2, 0.0)
    assert time_to_stay_within(t, bump, band, onset) == pytest.approx(34 - onset, abs=DT)


def test_overshoot_of_an_underdamped_step_response():
    # e(t) = -E exp(-z w t) cos(w_d t): crosses zero and peaks at E exp(-pi z / sqrt(1 - z^2)).
    big, zeta, wn = 0.5, 0.3, 4.0
    wd = wn * math.sqrt(1 - zeta**2)
    t = np.arange(0, 5, DT)
    e = -big * np.exp(-zeta * wn * t) * (np.cos(wd * t) + zeta / math.sqrt(1 - zeta**2) * np.sin(wd * t))
    assert overshoot(e, 0.05) == pytest.approx(big * math.exp(-math.pi * zeta / math.sqrt(1 - zeta**2)), rel=1e-4)
    assert overshoot(np.abs(e) * -1, 0.05) == 0.0  # never crosses zero
    assert overshoot(e, 1.0) is None  # initial error below the minimum: nothing to overshoot


def test_channel_metrics_on_a_synthetic_run():
    t = np.arange(0, 50 + DT / 2, DT)
    onset, tau = 25.0, 0.5
    x_error = np.where(t >= onset, 0.2 * np.exp(-(t - onset) / tau), 0.0) + 0.5 * np.exp(-t / 0.2) * (t < 5)
    u_x = np.where((t >= 10) & (t <= 20), 3.0, 1.0)
    eso_error = np.full(t.size, 0.02)
    result = synthetic_result(t, errors={"X": x_error}, controls={"X": u_x}, eso_error=eso_error)
    m = channel_metrics(result, "X", fault_onset=onset, disturbance_window=(10.0, 20.0))
    assert set(m) == set(METRIC_NAMES)
    evaluation = t >= 5
    assert m["rmse"] == pytest.approx(math.sqrt(np.mean(x_error[evaluation] ** 2)), rel=1e-12)
    # the decay after the onset dominates: 0.2^2 tau / 2 integrated, over 45 s
    assert m["rmse"] == pytest.approx(math.sqrt(0.04 * tau / 2 / 45), rel=1e-3)
    # the trapezoid spreads the jump at the onset over one sample: + 0.2 DT / 2
    assert m["iae"] == pytest.approx(0.2 * tau, abs=0.2 * DT)
    assert m["max_abs_error"] == pytest.approx(0.2)
    assert m["max_abs_error_post_fault"] == pytest.approx(0.2)
    assert m["recovery_time_s"] == pytest.approx(tau * math.log(0.2 / 0.05), abs=DT)
    # 5 % settling of e(0) = 0.5, judged before the first event (the disturbance at 10 s):
    # 0.5 exp(-t/0.2) = 0.025
    assert m["settling_time_s"] == pytest.approx(0.2 * math.log(1 / 0.05), abs=DT)
    without_events = channel_metrics(result, "X")  # no fault, no disturbance: the whole run counts
    assert without_events["settling_time_s"] == pytest.approx(onset + tau * math.log(0.2 / 0.025), abs=DT)
    # a channel that starts on its reference has no initial offset to settle
    assert channel_metrics(result, "Y")["settling_time_s"] is None
    assert m["overshoot"] == 0.0
    assert m["rmse_disturbed"] == 0.0
    assert m["max_abs_error_disturbed"] == 0.0
    assert m["control_effort"] == pytest.approx(math.sqrt((10 * 9 + 35 * 1) / 45), rel=1e-3)
    assert m["max_abs_control"] == 3.0
    assert m["chattering_index"] == pytest.approx(4.0 / 45.0, rel=1e-9)  # two jumps of 2
    assert m["chattering_index_post_fault"] == 0.0  # u_x is constant after 20 s
    assert m["eso_estimation_error"] == pytest.approx(0.02)


def test_attitude_band_is_in_degrees():
    t = np.arange(0, 30 + DT / 2, DT)
    onset = 25.0
    # 2 deg for 1 s after the onset, then 0.5 deg: outside 1 deg band for 1 s, inside a 3 deg band throughout
    psi_error = np.radians(np.where((t >= onset) & (t < onset + 1.0), 2.0, 0.5))
    result = synthetic_result(t, errors={"psi": psi_error})
    assert channel_metrics(result, "psi", fault_onset=onset)["recovery_time_s"] == pytest.approx(1.0, abs=DT)
    wide = MetricSettings(attitude_band_deg=3.0)
    assert channel_metrics(result, "psi", fault_onset=onset, settings=wide)["recovery_time_s"] == 0.0


def test_no_fault_and_no_disturbance_leave_window_metrics_undefined():
    t = np.arange(0, 10 + DT / 2, DT)
    metrics = run_metrics(synthetic_result(t))
    assert set(metrics) == set(CHANNELS)
    for values in metrics.values():
        assert values["rmse"] == 0.0
        assert values["recovery_time_s"] is None and values["rmse_post_fault"] is None
        assert values["rmse_disturbed"] is None


def test_run_metrics_takes_windows_from_the_scenario():
    scenario = paper_scenario("constant")
    t = np.arange(0, 30 + DT / 2, DT)
    z_error = np.where((t >= 10) & (t <= 20), 0.1, 0.0) + np.where(t >= 25, 0.3, 0.0)
    metrics = run_metrics(synthetic_result(t, errors={"Z": z_error}), scenario)
    assert metrics["Z"]["rmse_disturbed"] == pytest.approx(0.1)
    assert metrics["Z"]["max_abs_error_disturbed"] == pytest.approx(0.1)
    assert metrics["Z"]["rmse_post_fault"] == pytest.approx(0.3)
    assert metrics["Z"]["recovery_time_s"] is None  # 0.3 m until the end


def test_diverged_run_has_no_metrics():
    t = np.arange(0, 1, DT)
    metrics = run_metrics(synthetic_result(t, status="diverged"))
    assert all(value is None for values in metrics.values() for value in values.values())


def test_unknown_channel():
    t = np.arange(0, 1, DT)
    with pytest.raises(ValueError, match="unknown channel 'roll'"):
        channel_metrics(synthetic_result(t), "roll")


def test_relative_recovery_returns_to_the_pre_fault_level():
    # pre-fault |e| = 0.002 (inside the fixed 0.05 m band); the fault adds 0.04 exp(-(t - 25)/tau):
    # fixed band never left (0), relative band 2 * 0.002 reached when 0.04 exp(-s/tau) = 0.002.
    t = np.arange(0, 40 + DT / 2, DT)
    onset, tau = 25.0, 0.3
    base = 0.002 * np.cos(2 * math.pi * t)
    e = base + np.where(t >= onset, 0.04 * np.exp(-(t - onset) / tau), 0.0)
    m = channel_metrics(synthetic_result(t, errors={"Y": e}), "Y", fault_onset=onset)
    assert m["recovery_time_s"] == 0.0
    # |e| <= 0.004 needs 0.04 exp(-s/tau) <= 0.004 - base(s); base(s) = 0.002 cos(2 pi s) ~ tells
    # the exact crossing: solve on a fine grid independently
    s = np.arange(0, 5, 1e-6)
    outside = np.abs(0.002 * np.cos(2 * math.pi * (onset + s)) + 0.04 * np.exp(-s / tau)) > 0.004
    assert m["recovery_time_relative_s"] == pytest.approx(s[np.flatnonzero(outside)[-1]], abs=DT)
    # a pre-fault error of exactly zero uses the floor: 1e-3 of 0.05 m
    exact = np.where(t >= onset, 0.04 * np.exp(-(t - onset) / tau), 0.0)
    m = channel_metrics(synthetic_result(t, errors={"Y": exact}), "Y", fault_onset=onset)
    assert m["recovery_time_relative_s"] == pytest.approx(tau * math.log(0.04 / 5e-5), abs=DT)


def test_chattering_after_the_fault_only():
    # U_psi = 0 before the onset, a +-0.5 period-2 oscillation after it: TV per second = 1.0 / DT after,
    # and over the whole evaluation window [5, 30] the same total spread over 25 s.
    t = np.arange(0, 30 + DT / 2, DT)
    onset = 25.0
    k = np.arange(t.size)
    u = np.where(t >= onset, 0.5 * (-1.0) ** k, 0.0)
    m = channel_metrics(synthetic_result(t, controls={"psi": u}), "psi", fault_onset=onset)
    assert m["chattering_index_post_fault"] == pytest.approx(1.0 / DT, rel=1e-9)
    steps_after = np.count_nonzero(t >= onset)  # jumps of 1.0 between consecutive post-fault samples, plus the entry 0.5
    assert m["chattering_index"] == pytest.approx(((steps_after - 1) * 1.0 + 0.5) / 25.0, rel=1e-9)
