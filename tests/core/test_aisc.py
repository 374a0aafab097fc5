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


MASS = 2.0


def test_u_z_below_the_floor_is_replaced_by_it():
    ux, uy, psi, floor = 0.3, -0.2, 0.4, 0.98
    at_floor = attitude_inverse(ux, uy, floor, psi, MASS)
    for uz in (0.5, 0.0, -0.0, -3.0, float("nan"), floor):
        assert attitude_inverse(ux, uy, uz, psi, MASS, None, floor) == at_floor
    # above the floor it changes nothing, bit for bit
    assert attitude_inverse(ux, uy, 9.5, psi, MASS, None, floor) == attitude_inverse(ux, uy, 9.5, psi, MASS)
    theta_d, phi_d, U1 = at_floor
    assert thrust_vector(U1, theta_d, phi_d, psi, MASS)[2] == pytest.approx(floor, rel=1e-14)


def test_without_a_positive_floor_u_z_must_be_positive():
    for uz in (0.0, -0.5, float("nan")):
        with pytest.raises(ValueError, match="U_Z > 0"):
            attitude_inverse(1.0, 0.0, uz, 0.0, MASS, None, 0.0)
    with pytest.raises(ValueError, match="U_Z > 0"):
        attitude_inverse(1.0, 0.0, -0.5, 0.0, MASS, None, -1.0)


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_the_tilt_bound_clamps_pitch_and_roll_separately(sign):
    tan_max = math.tan(0.3)
    bound = math.atan(tan_max)
    psi, uz = 0.0, 9.8  # psi = 0: U_X acts on the pitch only, U_Y on the roll only
    theta_d, phi_d, U1 = attitude_inverse(sign * 20.0, 0.0, uz, psi, MASS, None, 0.0, tan_max)
    assert theta_d == sign * bound and phi_d == 0.0
    theta_d, phi_d, U1 = attitude_inverse(0.0, sign * 20.0, uz, psi, MASS, None, 0.0, tan_max)
    assert theta_d == 0.0 and phi_d == -sign * bound
    theta_d, phi_d, U1 = attitude_inverse(sign * 20.0, sign * 20.0, uz, psi, MASS, None, 0.0, tan_max)
    assert (theta_d, phi_d) == (sign * bound, -sign * bound)
    # the thrust still realises the vertical command; the horizontal one is what the bound allows
    ax, ay, az = thrust_vector(U1, theta_d, phi_d, psi, MASS)
    assert az == pytest.approx(uz, rel=1e-14) and abs(ax) < 20.0 and abs(ay) < 20.0


def test_bounds_that_are_not_reached_change_nothing_bit_for_bit():
    rng = np.random.default_rng(11)
    for _ in range(500):
        ux, uy = rng.uniform(-3.0, 3.0, size=2)
        uz = rng.uniform(5.0, 15.0)
        psi = rng.uniform(-math.pi, math.pi)
        free = attitude_inverse(ux, uy, uz, psi, MASS)
        assert attitude_inverse(ux, uy, uz, psi, MASS, None, 0.98, math.tan(1.2)) == free
        assert attitude_inverse(ux, uy, uz, psi, MASS, None, 0.0, math.inf) == free


def test_floor_and_bound_match_the_written_out_formula_bit_for_bit():
    # eq. (2)-(4) with U_Z* = max(U_Z, floor) and clip(tan) = min(max(tan, -b), b), as documented
    rng = np.random.default_rng(12)
    floor, tan_max = 0.98, math.tan(math.radians(60.0))

    def clip(t):
        return min(max(t, -tan_max), tan_max)

    hits = [0, 0]
    for _ in range(3000):
        ux, uy = rng.uniform(-30.0, 30.0, size=2)
        uz = rng.uniform(-5.0, 15.0)
        psi = rng.uniform(-math.pi, math.pi)
        uz_star = max(uz, floor)
        theta = math.atan(clip((ux * math.cos(psi) + uy * math.sin(psi)) / uz_star))
        phi = math.atan(clip(math.cos(theta) * (ux * math.sin(psi) - uy * math.cos(psi)) / uz_star))
        expected = (theta, phi, MASS * uz_star / (math.cos(phi) * math.cos(theta)))
        assert attitude_inverse(ux, uy, uz, psi, MASS, None, floor, tan_max) == expected
        hits[0] += uz < floor
        hits[1] += abs(theta) == math.atan(tan_max) or abs(phi) == math.atan(tan_max)
    assert min(hits) > 100  # both bounds were exercised
