"""Describing function of [[x]]^a against python-control's quadrature and the core's ESO."""

import math

import numpy as np
import pytest

from quav_ftc.analysis.describing import numerical_describing_function, power_describing_function, signed_power

AMPLITUDES = np.array([1e-4, 1e-2, 0.3, 1.0, 7.0])


@pytest.mark.parametrize("exponent", [0.7, 0.8, 0.9, 2.0 / 3.0, 1.0, 1.2, 4.0 / 3.0, 1.6, 3.0])
def test_closed_form_matches_python_control(exponent):
    closed = power_describing_function(exponent, AMPLITUDES)
    numeric = numerical_describing_function(signed_power(exponent), AMPLITUDES)
    assert closed == pytest.approx(numeric, rel=1e-6)


def test_known_values():
    assert power_describing_function(1.0, AMPLITUDES) == pytest.approx(1.0)
    # Cubic: N = 3 X^2 / 4; sign (a = 0): N = 4 / (pi X).
    assert power_describing_function(3.0, AMPLITUDES) == pytest.approx(0.75 * AMPLITUDES**2)
    assert power_describing_function(0.0, AMPLITUDES) == pytest.approx(4.0 / (math.pi * AMPLITUDES))


def test_small_amplitude_gain_grows_for_exponents_below_one():
    gains = power_describing_function(0.7, AMPLITUDES)
    assert np.all(np.diff(gains) < 0.0)
    assert gains[0] / gains[1] == pytest.approx(100.0**0.3)


@pytest.mark.parametrize("exponent, amplitude", [(-1.0, 1.0), (0.5, 0.0), (0.5, -2.0), (0.5, np.nan)])
def test_bad_arguments_raise(exponent, amplitude):
    with pytest.raises(ValueError):
        power_describing_function(exponent, amplitude)
