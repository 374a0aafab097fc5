"""The plant of eq. (1), (5), (7): equilibria, free fall, gyroscopic signs, bad inputs, RK4 accuracy."""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from quav_ftc.core.params import PlantParameters
from quav_ftc.core.plant import Plant, total_disturbance

P = PlantParameters()
ONES = np.ones(6)
ZEROS6 = np.zeros(6)


@pytest.mark.parametrize("coupling", ["paper", "rigid_body"])
def test_hover_input_gives_zero_acceleration(coupling):
    plant = Plant(P, coupling)
    x = np.zeros(12)
    x[2] = 2.0
    assert np.allclose(plant.derivatives(x, plant.hover_input(), ONES, ZEROS6), 0.0, atol=1e-15)


def test_paper_hover_is_U_Z_equal_G_whatever_U1_and_rigid_body_is_U1_equal_MG():
    paper, rigid = Plant(P, "paper"), Plant(P, "rigid_body")
    u = np.zeros(7)
    u[3] = P.G
    u[0] = 123.0  # ignored by the paper coupling
    assert paper.accelerations(np.zeros(12), u, ONES, ZEROS6)[2] == pytest.approx(0.0, abs=1e-15)
    u = np.zeros(7)
    u[0] = P.M * P.G
    u[1:4] = 55.0  # ignored by the rigid-body coupling
    assert np.allclose(rigid.accelerations(np.zeros(12), u, ONES, ZEROS6)[:3], 0.0, atol=1e-15)


@pytest.mark.parametrize("coupling", ["paper", "rigid_body"])
def test_free_fall_with_drag_matches_the_closed_form(coupling):
    plant = Plant(P, coupling)
    x = np.zeros(12)
    x[2] = 100.0
    t = 2.0
    for _ in range(200):
        x = plant.advance(x, np.zeros(7), ONES, ZEROS6, 0.01)
    k = P.KF / P.M
    v_exact = -P.G / k * (1 - math.exp(-k * t))
    z_exact = 100.0 - P.G / k * (t - (1 - math.exp(-k * t)) / k)
    assert x[8] == pytest.approx(v_exact, rel=1e-12)
    assert x[2] == pytest.approx(z_exact, rel=1e-12)


def test_each_gyroscopic_term_has_the_sign_of_eq7():
    plant = Plant(P, "paper")
    u = plant.hover_input()
    for rates, channel, coefficient in (
        ((0.0, 1.0, 2.0), 3, (P.J3 - P.J1) / P.J2),  # theta'' gets (J3 - J1) phi' psi' / J2
        ((1.0, 0.0, 2.0), 4, (P.J2 - P.J3) / P.J1),  # phi'' gets (J2 - J3) theta' psi' / J1
        ((1.0, 2.0, 0.0), 5, (P.J1 - P.J2) / P.J3),  # psi'' gets (J1 - J2) theta' phi' / J3
    ):
        x = np.zeros(12)
        x[9:12] = rates
        acc = plant.accelerations(x, u, ONES, ZEROS6)
        other = [r for i, r in enumerate(rates) if i != channel - 3]
        drag = -P.KF * rates[channel - 3] / (P.J2, P.J1, P.J3)[channel - 3]
        assert acc[channel] == pytest.approx(coefficient * other[0] * other[1] + drag, rel=1e-14)
    # with Table 1's inertias: theta'' > 0 for phi' psi' > 0, phi'' < 0 for theta' psi' > 0, psi'' = 0
    x = np.zeros(12)
    x[9:12] = 1.0
    acc = plant.accelerations(x, u, ONES, ZEROS6) - plant.accelerations(np.zeros(12), u, ONES, ZEROS6)
    assert acc[3] + P.KF / P.J2 > 0 and acc[4] + P.KF / P.J1 < 0 and acc[5] + P.KF / P.J3 == pytest.approx(0.0, abs=1e-12)


def test_rigid_body_thrust_components_are_scaled_by_rho_x_y_z():
    plant = Plant(P, "rigid_body")
    x = np.zeros(12)
    x[3], x[4], x[5] = 0.2, -0.1, 0.7
    u = np.zeros(7)
    u[0] = 30.0
    full = plant.accelerations(x, u, ONES, ZEROS6)
    rho = np.array([0.5, 0.4, 0.6, 1.0, 1.0, 1.0])
    faulty = plant.accelerations(x, u, rho, ZEROS6)
    assert np.allclose(faulty[:2], 0.5 * full[:2] * [1.0, 0.8])
    assert faulty[2] + P.G == pytest.approx(0.6 * (full[2] + P.G))


@pytest.mark.parametrize(
    "kwargs, message",
    [
        (dict(rho=[1.1, 1, 1, 1, 1, 1]), r"rho\[0\] = 1.1 is outside \[0, 1\]"),
        (dict(rho=[1, 1, 1, 1, 1, -0.1]), r"rho\[5\]"),
        (dict(u=[0, 0, float("nan"), 0, 0, 0, 0]), r"u\[2\] is not finite"),
        (dict(F=[0, 0, 0, float("inf"), 0, 0]), r"F\[3\] is not finite"),
        (dict(x=np.zeros(11)), "must have 12 elements"),
    ],
)
def test_bad_inputs_are_clear_errors(kwargs, message):
    plant = Plant(P, "paper")
    args = dict(x=np.zeros(12), u=np.zeros(7), rho=ONES, F=ZEROS6)
    args.update(kwargs)
    with pytest.raises(ValueError, match=message):
        plant.derivatives(**args)


@pytest.mark.parametrize("name, value", [("M", 0.0), ("J1", -1.0), ("J3", float("nan")), ("KF", -0.1)])
def test_non_physical_parameters_are_rejected(name, value):
    import dataclasses

    with pytest.raises(ValueError, match=name):
        Plant(dataclasses.replace(P, **{name: value}))
    with pytest.raises(ValueError, match="coupling"):
        Plant(P, "thrust")
    with pytest.raises(ValueError, match="dt"):
        Plant(P).advance(np.zeros(12), np.zeros(7), ONES, ZEROS6, 0.0)


def _tumbling_case():
    plant = Plant(P, "rigid_body")
    x0 = np.array([0, 0, 2, 0.3, -0.2, 1.0, 0.5, -0.3, 0.1, 2.0, -3.0, 4.0])
    u = np.array([25.0, 0, 0, 0, 3.0, -2.0, 1.0])
    rho = np.array([0.9, 0.8, 0.7, 0.6, 0.5, 0.4])
    F = np.array([0.1, -0.2, 0.3, 0.4, -0.5, 0.6])
    return plant, x0, u, rho, F


def test_rk4_integration_error_against_solve_ivp():
    plant, x0, u, rho, F = _tumbling_case()
    ref = solve_ivp(lambda t, y: plant.derivatives(y, u, rho, F), (0, 1.0), x0, method="DOP853", rtol=1e-12, atol=1e-12).y[:, -1]
    x = x0
    for _ in range(1000):
        x = plant.advance(x, u, rho, F, 1e-3)
    # measured 2.7e-11 at 1 ms (one RK4 step per sample) on this tumbling case
    assert np.max(np.abs(x - ref)) < 1e-9


def test_rk4_converges_with_order_four():
    plant, x0, u, rho, F = _tumbling_case()
    ref = solve_ivp(lambda t, y: plant.derivatives(y, u, rho, F), (0, 1.0), x0, method="DOP853", rtol=1e-13, atol=1e-13).y[:, -1]
    errors = []
    for substeps in (1, 2, 4, 8):
        x = x0
        for _ in range(20):
            x = plant.advance(x, u, rho, F, 0.05, substeps)
        errors.append(np.max(np.abs(x - ref)))
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    # measured orders 4.07, 4.04, 4.02 (dt = 0.05, 0.025, 0.0125, 0.00625)
    assert np.all((orders > 3.7) & (orders < 4.3)), orders


def test_total_disturbance_is_acceleration_minus_modelled_input():
    plant, x0, u, rho, F = _tumbling_case()
    fed = np.array([1.0, 2.0, 3.0, 4.0, 5.0, 6.0])
    b0 = np.full(6, 0.09)
    truth = total_disturbance(plant, x0, u, rho, F, fed, b0)
    assert np.allclose(truth, plant.accelerations(x0, u, rho, F) - 0.09 * fed, rtol=1e-15)
