"""Linear limit and describing-function equivalents of the fixed-time design."""

import math
from dataclasses import replace

import numpy as np
import pytest

from quav_ftc.analysis.fixed_time import (
    equivalent_design,
    equivalent_feedback_gains,
    equivalent_observer_gains,
    linear_limit,
    matched_ladrc,
)
from quav_ftc.core.observers import FixedTimeESO
from quav_ftc.core.params import FixedTimeESOGains, FixedTimeFeedbackGains

ESO = FixedTimeESOGains()
LAW = FixedTimeFeedbackGains()


def test_linear_limit_gains_of_table1():
    design = linear_limit(ESO, LAW)
    # M + N; the K tanh(E1) term's slope K = 0.5 enters l3 with the printed + sign.
    assert (design.l1, design.l2, design.l3) == pytest.approx((72.0, 864.0, 3456.0 - 0.5))
    assert (design.kp, design.kd) == pytest.approx((3000.0 + 3000.0 + 500.0, 2500.0 + 125.0 + 100.0))
    assert design.b0 == ESO.B0
    without_k = linear_limit(replace(ESO, K=0.0), LAW)
    assert (without_k.l1, without_k.l2, without_k.l3) == (ESO.M1 + ESO.N1, ESO.M2 + ESO.N2,
                                                          ESO.M3 + ESO.N3)


def test_linear_limit_observer_poles_are_not_a_triple_pole_at_12():
    poles = np.sort_complex(linear_limit(replace(ESO, K=0.0), LAW).observer_poles())
    assert poles[0].real == pytest.approx(-58.17, abs=0.01)
    assert abs(poles[1]) == pytest.approx(abs(-6.916 + 3.402j), abs=0.01)


@pytest.mark.parametrize("amplitude", [1e-4, 1e-2, 1.0])
def test_equivalent_gains_reduce_to_linear_limit_at_unit_exponents(amplitude):
    linear_eso, linear_law = replace(ESO, A=1.0, B=1.0, K=0.0), replace(LAW, eta=1.0)
    l = equivalent_observer_gains(linear_eso, amplitude)
    k = equivalent_feedback_gains(linear_law, amplitude)
    limit = linear_limit(linear_eso, linear_law)
    assert l == pytest.approx([limit.l1, limit.l2, limit.l3])
    assert k == pytest.approx([limit.kp, limit.kd])


@pytest.mark.parametrize("amplitude", [1e-3, 0.05, 2.0])
def test_equivalent_observer_gains_are_the_first_harmonic_of_the_core_eso(amplitude):
    """Fourier-analyse the core's eq. (11) right-hand side for E1 = X sin(theta)."""
    eso = FixedTimeESO(ESO)
    theta = np.linspace(0.0, 2.0 * math.pi, 4001)[:-1]
    e1 = amplitude * np.sin(theta)
    # z2 = z3 = u = 0, z1 = 0 and y = -E1: each derivative is then minus the i-th nonlinearity.
    rhs = np.array([eso.derivative(0.0, 0.0, 0.0, -e, 0.0) for e in e1])
    first_harmonic = -2.0 * np.mean(rhs * np.sin(theta)[:, None], axis=0) / amplitude
    assert first_harmonic == pytest.approx(equivalent_observer_gains(ESO, amplitude), rel=1e-5)


def test_equivalent_gains_grow_as_the_amplitude_shrinks():
    small, large = equivalent_design(ESO, LAW, 1e-4), equivalent_design(ESO, LAW, 1e-1)
    assert small.l3 > large.l3 and small.kp > large.kp
    wo_small, wc_small = small.equivalent_bandwidths()
    wo_large, wc_large = large.equivalent_bandwidths()
    assert wo_small > wo_large and wc_small > wc_large


def test_matched_ladrc_has_the_equivalent_bandwidths():
    matched = matched_ladrc(ESO, LAW, 0.01)
    assert matched.equivalent_bandwidths() == pytest.approx(
        equivalent_design(ESO, LAW, 0.01).equivalent_bandwidths())
    assert matched.b0 == ESO.B0
    # law_gain closure: the ESO model gain is 1 and kp, kd scale by B0, so wc is unchanged.
    law_gain = matched_ladrc(ESO, LAW, 0.01, "law_gain")
    assert law_gain.b0 == 1.0
    assert law_gain.equivalent_bandwidths() == pytest.approx(matched.equivalent_bandwidths())


def test_law_gain_closure_scales_the_feedback_gains_by_b0():
    input_gain, law_gain = linear_limit(ESO, LAW, "input_gain"), linear_limit(ESO, LAW, "law_gain")
    assert (law_gain.kp, law_gain.kd) == pytest.approx((ESO.B0 * input_gain.kp, ESO.B0 * input_gain.kd))
    assert (law_gain.l1, law_gain.l2, law_gain.l3, law_gain.b0) == (input_gain.l1, input_gain.l2,
                                                                    input_gain.l3, 1.0)
    with pytest.raises(ValueError, match="closure"):
        linear_limit(ESO, LAW, "neither")


@pytest.mark.parametrize("amplitude", [0.0, -1.0, np.array([0.1, 0.2])])
def test_equivalent_design_needs_a_positive_scalar_amplitude(amplitude):
    with pytest.raises(ValueError, match="amplitude"):
        equivalent_design(ESO, LAW, amplitude)
