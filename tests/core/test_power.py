"""The signed power [[x]]^a of Notation 1 and the exponent relations of eq. (11) and (15)."""

import math

import numpy as np
import pytest

from quav_ftc.core.params import FixedTimeESOGains, FixedTimeFeedbackGains
from quav_ftc.core.power import power


@pytest.mark.parametrize("a", [0.2, 0.7, 0.9, 1.0, 1.2, 1.6, 2.5])
def test_power_is_odd_and_recovers_magnitude(a):
    for x in (1e-9, 0.3, 1.0, 7.5):
        assert power(-x, a) == -power(x, a)
        assert abs(power(x, a)) ** (1.0 / a) == pytest.approx(x, rel=1e-12)


def test_power_special_exponents_and_zero():
    assert power(-2.5, 1.0) == -2.5
    assert power(-2.5, 0.0) == -1.0 and power(3.0, 0.0) == 1.0
    assert power(0.0, 0.7) == 0.0
    assert power(4.0, 0.5) == 2.0 and power(-4.0, 0.5) == -2.0


def test_power_products_add_exponents():
    x = -0.37
    assert power(x, 0.8) * abs(x) ** 0.4 == pytest.approx(power(x, 1.2), rel=1e-14)


def test_power_array_path_matches_scalar_path():
    xs = np.array([-3.0, -1e-6, 0.0, 0.5, 2.0])
    for a in (0.7, 1.4):
        assert np.allclose(power(xs, a), [power(float(x), a) for x in xs], rtol=1e-15, atol=0)


def test_power_derivative_is_a_abs_x_to_a_minus_1():
    a, x, h = 0.8, 0.3, 1e-7
    numeric = (power(x + h, a) - power(x - h, a)) / (2 * h)
    assert numeric == pytest.approx(a * abs(x) ** (a - 1), rel=1e-7)


def test_eso_exponents_follow_A_and_B():
    g = FixedTimeESOGains(A=0.8, B=1.1)
    assert g.exponents_A == pytest.approx((0.8, 0.6, 0.4))
    assert g.exponents_B == pytest.approx((1.1, 1.2, 1.3))


def test_feedback_exponents_make_eq15_homogeneous():
    # The pair (h1, h2) of eq. (15) is the classic homogeneous pair of a double integrator:
    # with weights (2 - h2, 1) the terms [[x1]]^h1 and [[x2]]^h2 have the same degree, i.e.
    # h1 = h2 / (2 - h2); likewise (h1', h2') with degree taken about the other limit.
    for eta in (0.6, 0.8, 0.95):
        g = FixedTimeFeedbackGains(eta=eta)
        assert g.h1 == pytest.approx(g.h2 / (2 - g.h2))
        assert 0 < g.h1 < g.h2 < 1 < g.h2p < g.h1p
        # h1' = h2' / (2 - h2') is the same relation on the "fast" side.
        assert g.h1p == pytest.approx(g.h2p / (2 - g.h2p))
        assert math.isclose(g.h1p, (4 - 3 * eta) / (2 - eta))
