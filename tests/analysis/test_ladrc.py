"""Bandwidth-parameterised linear ADRC against its closed forms."""

import control
import numpy as np
import pytest

from quav_ftc.analysis.ladrc import LinearADRC, closed_form_controller_tf
from quav_ftc.analysis.loop import ChannelPlant, analyse_loop, channel_plant, closed_loop

FREQS = 1j * np.logspace(-2, 4, 61)


@pytest.mark.parametrize("wo, wc, b0", [(30.0, 10.0, 1.0), (12.0, 4.0, 0.09), (100.0, 7.0, 2.5)])
def test_closed_loop_poles_are_triple_wo_and_double_wc(wo, wc, b0):
    design = LinearADRC.from_bandwidths(wo, wc, b0)
    poles = closed_loop(ChannelPlant(b=b0), design.state_space()).poles()
    # Compare characteristic polynomials: a triple root is only accurate to eps^(1/3).
    expected = np.polymul(np.poly([-wo] * 3), np.poly([-wc] * 2))
    assert np.real(np.poly(poles)) == pytest.approx(expected, rel=1e-9)


@pytest.mark.parametrize("wo, wc", [(30.0, 10.0), (12.0, 4.0)])
def test_reference_response_is_wc_squared_over_s_plus_wc_squared(wo, wc):
    design = LinearADRC.from_bandwidths(wo, wc, 1.0)
    y_from_r = closed_loop(ChannelPlant(b=1.0), design.state_space())[0, 0]
    expected = wc**2 / (FREQS + wc) ** 2
    assert np.array([y_from_r(s) for s in FREQS]).ravel() == pytest.approx(expected, rel=1e-8)


def test_controller_matches_published_closed_form_and_has_an_integrator():
    design = LinearADRC(l1=72.0, l2=864.0, l3=3455.5, kp=6500.0, kd=2725.0, b0=0.09)
    c_state_space = design.controller_tf()
    c_closed_form = closed_form_controller_tf(design)
    assert c_state_space(FREQS) == pytest.approx(c_closed_form(FREQS), rel=1e-9)
    assert np.min(np.abs(c_state_space.poles())) < 1e-9
    # 2-DOF identity: C (H r - y) reproduces u from (r, y).
    u_from_r = control.ss2tf(design.state_space()[0, 0])
    assert (c_state_space * design.prefilter_tf())(FREQS) == pytest.approx(u_from_r(FREQS), rel=1e-8)


def test_loop_of_b0_over_s2_has_a_triple_integrator():
    design = LinearADRC.from_bandwidths(30.0, 10.0, 1.0)
    analysis = analyse_loop(ChannelPlant(b=1.0), design)
    w = np.array([1e-3, 1e-4])
    ratio = np.abs(analysis.loop(1j * w[1]) / analysis.loop(1j * w[0]))
    assert ratio == pytest.approx(1e3, rel=1e-3)  # -60 dB/decade


def test_equivalent_bandwidths_are_exact_for_a_bandwidth_design():
    assert LinearADRC.from_bandwidths(25.0, 7.5, 1.0).equivalent_bandwidths() == pytest.approx((25.0, 7.5))


def test_analysis_figures_of_a_known_design():
    analysis = analyse_loop(ChannelPlant(b=1.0), LinearADRC.from_bandwidths(30.0, 10.0, 1.0))
    assert analysis.stable
    # |wc^2/(jw + wc)^2| = 10^(-3/20) (python-control's -3 dB) at w = wc sqrt(10^(3/20) - 1).
    assert analysis.bandwidth_rad_s == pytest.approx(10.0 * np.sqrt(10.0**0.15 - 1.0), rel=1e-6)
    assert analysis.step["overshoot_pct"] == pytest.approx(0.0, abs=1e-6)
    assert analysis.step["disturbance_dc_gain"] == pytest.approx(0.0, abs=1e-12)
    assert 1.0 < analysis.peak_sensitivity < 1.0 / (1.0 - 1.0 / analysis.gain_margin) + 1.0


def test_unstable_loop_reports_nan_margins():
    # A model gain 100 times too small makes this loop unstable.
    analysis = analyse_loop(ChannelPlant(b=100.0), LinearADRC.from_bandwidths(30.0, 10.0, 1.0))
    assert not analysis.stable
    assert analysis.summary()["gain_margin"] is None


def test_channel_plant_drag_from_table1():
    assert channel_plant("X").drag == pytest.approx(0.012 / 2.0)
    assert channel_plant("theta").drag == pytest.approx(0.012 / 0.0552)
    assert channel_plant("psi").drag == pytest.approx(0.012 / 0.11)
    assert channel_plant("Z", with_drag=False).drag == 0.0


@pytest.mark.parametrize("bad", [dict(wo=0.0, wc=1.0, b0=1.0), dict(wo=1.0, wc=-1.0, b0=1.0),
                                 dict(wo=1.0, wc=1.0, b0=0.0)])
def test_bad_design_raises(bad):
    with pytest.raises(ValueError):
        LinearADRC.from_bandwidths(**bad)


def test_bad_channel_and_plant_raise():
    with pytest.raises(ValueError, match="unknown channel"):
        channel_plant("W")
    with pytest.raises(ValueError, match="drag"):
        ChannelPlant(drag=-1.0)


def test_sampled_loop_tends_to_the_continuous_one_and_fails_for_fast_observers():
    from quav_ftc.analysis.loop import sampled_spectral_radius

    design = LinearADRC.from_bandwidths(30.0, 10.0, 1.0)
    plant = ChannelPlant(b=1.0)
    dt = 1e-5
    slowest = np.max(closed_loop(plant, design.state_space()).poles().real)
    # Compare rates log(rho)/dt: the double pole at -wc splits by O(sqrt(dt)) when sampled.
    rate = np.log(sampled_spectral_radius(plant, design.state_space(), dt)) / dt
    assert rate == pytest.approx(slowest, rel=0.03)
    # Forward Euler of an observer pole at -3000 rad/s: |1 - 3000 dt| = 2 at dt = 1 ms.
    fast = LinearADRC.from_bandwidths(3000.0, 10.0, 1.0)
    assert sampled_spectral_radius(plant, fast.state_space(), 1e-3) > 1.0
    with pytest.raises(ValueError, match="sample time"):
        sampled_spectral_radius(plant, design.state_space(), 0.0)


def test_peak_gains_of_a_known_design():
    # The reported peaks against a direct evaluation on the same frequency grid.
    design = LinearADRC.from_bandwidths(30.0, 10.0, 1.0)
    analysis = analyse_loop(ChannelPlant(b=1.0), design)
    w = np.logspace(-3, 5, 2000)
    y_from_f = control.ss2tf(analysis.disturbance_to_output)
    assert analysis.disturbance_peak_gain == pytest.approx(np.max(np.abs(y_from_f(1j * w))))
    assert analysis.peak_complementary_sensitivity == pytest.approx(
        np.max(np.abs(analysis.complementary(1j * w))))
    # |S - T| <= |S| + |T| and S + T = 1: the peaks bound each other.
    assert abs(analysis.peak_sensitivity - analysis.peak_complementary_sensitivity) <= 1.0 + 1e-9
