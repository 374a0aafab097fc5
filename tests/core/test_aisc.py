"""The AISC of eq. (2)-(4) as the exact inverse of the thrust-vector relations."""

import math

import numpy as np
import pytest

from quav_ftc.core.aisc import attitude_inverse, thrust_vector


def test_aisc_inverts_the_thrust_vector_at_random_attitudes():
    rng = np.random.default_rng(3)
    mass = 2.0
    for _ in range(2000):
        theta, phi = rng.uniform(-1.4, 1.4, size=2)
        psi = rng.uniform(-math.pi, math.pi)
        U1 = rng.uniform(0.1, 80.0)
        ux, uy, uz = thrust_vector(U1, theta, phi, psi, mass)
        theta_d, phi_d, U1_d = attitude_inverse(ux, uy, uz, psi, mass)
        assert theta_d == pytest.approx(theta, abs=1e-11)
        assert phi_d == pytest.approx(phi, abs=1e-11)
        assert U1_d == pytest.approx(U1, rel=1e-11)


def test_aisc_with_the_measured_pitch_is_the_paper_formula():
    ux, uy, uz, psi, theta_meas = 0.3, -0.2, 9.5, 0.4, 0.05
    _, phi_d, _ = attitude_inverse(ux, uy, uz, psi, 2.0, theta_for_roll=theta_meas)
    assert phi_d == pytest.approx(math.atan(math.cos(theta_meas) * (ux * math.sin(psi) - uy * math.cos(psi)) / uz))


def test_level_hover_and_bad_vertical_input():
    theta_d, phi_d, U1 = attitude_inverse(0.0, 0.0, 9.8, 1.0, 2.0)
    assert (theta_d, phi_d, U1) == (0.0, 0.0, pytest.approx(19.6))
    with pytest.raises(ValueError, match="U_Z > 0"):
        attitude_inverse(1.0, 0.0, -0.5, 0.0, 2.0)
