"""The rotor-level plant: mixer and its inverse, hover thrust, saturation, motor lag, each rotor fault's
effect on thrust and torques at given times, equality with the rigid_body coupling when nothing saturates."""

import dataclasses
import math

import numpy as np
import pytest

from quav_ftc.core.params import PlantParameters
from quav_ftc.core.plant import Plant
from quav_ftc.core.presets import get_preset
from quav_ftc.core.rotor_faults import RotorFault, RotorFaults
from quav_ftc.core.rotors import (
    HEALTHY_ROTOR_INPUTS,
    RotorParameters,
    RotorPlant,
    inverse_mixer_matrix,
    mixer_matrix,
)
from quav_ftc.core.scenario import FaultProfile, HelixReference, InitialState, Scenario
from quav_ftc.core.simulator import simulate

P = PlantParameters()
R = RotorParameters()
L = R.arm_length / math.sqrt(2.0)
C = R.torque_ratio


def test_airframe_numbers_are_the_stated_ones():
    assert R.max_thrust == pytest.approx(1.105e-5 * 1006.6**2)
    assert R.max_thrust == pytest.approx(11.196, abs=1e-3)
    assert C == pytest.approx(1.779e-7 / 1.105e-5)
    assert 4 * R.max_thrust / (P.M * P.G) == pytest.approx(2.285, abs=1e-3)


def test_mixer_inverse_is_the_closed_form_and_inverts_the_mixer():
    b, inv = mixer_matrix(R), inverse_mixer_matrix(R)
    assert np.allclose(inv @ b, np.eye(4), atol=1e-13)
    assert np.allclose(b @ inv, np.eye(4), atol=1e-13)
    assert np.allclose(inv, np.linalg.inv(b), rtol=1e-12)
    # Each rotor's share of the wrench (T, tau_phi, tau_theta, tau_psi), PX4 quad-X numbering.
    assert np.allclose(inv[:, 0], 0.25)
    assert np.allclose(inv[:, 1] * 4 * L, [-1, 1, 1, -1])  # roll: left rotors (2, 3) push up
    assert np.allclose(inv[:, 2] * 4 * L, [-1, 1, -1, 1])  # pitch: rear rotors (2, 4) push up
    assert np.allclose(inv[:, 3] * 4 * C, [-1, -1, 1, 1])  # yaw: the clockwise rotors (3, 4)


def test_one_rotor_gives_its_thrust_and_its_lever_arm_torques():
    b = mixer_matrix(R)
    t, tau_phi, tau_theta, tau_psi = b @ np.array([2.0, 0.0, 0.0, 0.0])  # rotor 1, front right, CCW
    assert (t, tau_phi, tau_theta, tau_psi) == pytest.approx((2.0, -2.0 * L, -2.0 * L, -2.0 * C))


def test_hover_thrust_per_rotor_and_zero_acceleration_at_hover():
    plant = RotorPlant(P, R)
    assert plant.hover_thrust == pytest.approx(P.M * P.G / 4) == pytest.approx(4.9)
    u = [P.M * P.G, 0, 0, 0, 0, 0, 0]
    assert plant.allocate(u) == pytest.approx([4.9] * 4)
    x = [0, 0, 2, 0, 0, 0] + [0] * 6
    x_next, acc = plant.advance_fast_with_accelerations(x, u, HEALTHY_ROTOR_INPUTS, [0] * 6, 0.001)
    assert np.allclose(acc, 0.0, atol=1e-14) and np.allclose(x_next, x, atol=1e-15)


def test_allocation_without_saturation_realises_the_wanted_wrench():
    plant = RotorPlant(P, R)
    u = [P.M * P.G, 0.3, -0.2, 9.8, 2.0, -3.0, 0.5]  # U_X..U_Z ignored
    f = plant.allocate(u)
    assert all(0 < v < R.max_thrust for v in f)
    assert plant.wrench(f) == pytest.approx([u[0], P.J1 * u[5], P.J2 * u[4], P.J3 * u[6]], rel=1e-12)


@pytest.mark.parametrize("saturation", ["clip", "attitude_priority"])
def test_saturation_keeps_every_rotor_in_range(saturation):
    plant = RotorPlant(P, dataclasses.replace(R, saturation=saturation))
    rng = np.random.default_rng(3)
    for _ in range(500):
        u = [rng.uniform(0, 60), 0, 0, 0, *rng.normal(0, 200, 3)]
        f = plant.allocate(u)
        assert all(0.0 <= v <= R.max_thrust for v in f)


def test_attitude_priority_keeps_roll_pitch_and_sheds_yaw_first():
    plant = RotorPlant(P, dataclasses.replace(R, saturation="attitude_priority"))
    # Roll and pitch fit, hover collective fits, a yaw demand far beyond the rotors: roll/pitch and
    # collective kept exactly, yaw reduced.
    u = [P.M * P.G, 0, 0, 0, 20.0, -15.0, 400.0]
    f = plant.allocate(u)
    t, tau_phi, tau_theta, tau_psi = plant.wrench(f)
    assert (t, tau_phi, tau_theta) == pytest.approx((u[0], P.J1 * u[5], P.J2 * u[4]), rel=1e-12)
    assert 0 < tau_psi < P.J3 * u[6]
    # Clipping instead changes roll or pitch torque too.
    clipped = RotorPlant(P, R).wrench(RotorPlant(P, R).allocate(u))
    assert clipped[1:3] != pytest.approx([P.J1 * u[5], P.J2 * u[4]], rel=1e-6)
    # Roll/pitch beyond the rotors: their ratio kept, every rotor at 0 or T_max.
    u = [P.M * P.G, 0, 0, 0, 0.0, 500.0, 0.0]
    f = plant.allocate(u)
    assert sorted(f) == pytest.approx([0, 0, R.max_thrust, R.max_thrust])


def test_motor_lag_is_first_order_with_the_stated_time_constant():
    plant = RotorPlant(P, R)
    u = [P.M * P.G + 4.0, 0, 0, 0, 0, 0, 0]  # 1 N more on each rotor
    x = [0] * 12
    for _ in range(round(R.motor_time_constant / 1e-4)):  # one time constant
        plant.advance_fast_with_accelerations(x, u, HEALTHY_ROTOR_INPUTS, [0] * 6, 1e-4)
    expected = 4.9 + 1.0 * (1 - math.exp(-round(R.motor_time_constant / 1e-4) * 1e-4 / R.motor_time_constant))
    assert plant.motor == pytest.approx([expected] * 4, rel=1e-12)
    assert expected - 4.9 == pytest.approx(1 - math.exp(-1), rel=1e-2)


def test_each_rotor_fault_changes_thrust_and_torques_as_stated():
    faults = RotorFaults((
        RotorFault(1, "effectiveness", onset=1.0, end=2.0, profile=FaultProfile("step", value=0.6)),
        RotorFault(2, "effectiveness", onset=1.0, profile=FaultProfile("ramp", value=0.0, duration=2.0)),
        RotorFault(3, "stuck", onset=1.5, end=3.0, thrust=2.0),
        RotorFault(4, "float", onset=2.5),
        RotorFault(1, "loss", onset=4.0),
    ))
    t = np.array([0.5, 1.0, 1.5, 2.0, 2.5, 4.0])
    inputs = faults.trace(t)
    assert np.allclose(inputs[:, :4], [
        [1, 1, 1, 1], [0.6, 1, 1, 1], [0.6, 0.75, 1, 1], [0.6, 0.5, 1, 1], [1, 0.25, 1, 1], [0, 0, 1, 1]])
    assert inputs[:, 4:].tolist() == [
        [-1] * 4, [-1] * 4, [-1, -1, 2, -1], [-1, -1, 2, -1], [-1, -1, 2, 0], [-1, -1, -1, 0]]
    plant = RotorPlant(P, R)
    motor = [4.9] * 4
    b = mixer_matrix(R)
    for row, applied in zip(inputs, ([4.9] * 4, [2.94, 4.9, 4.9, 4.9], [2.94, 3.675, 2.0, 4.9],
                                     [2.94, 2.45, 2.0, 4.9], [4.9, 1.225, 2.0, 0.0], [0.0, 0.0, 4.9, 0.0])):
        f = plant.applied_thrust(motor, row.tolist())
        assert f == pytest.approx(applied)
        assert plant.wrench(f) == pytest.approx((b @ np.array(applied)).tolist())
    # Rotor 1 at 60 %: total thrust 19.6 - 1.96 N; roll and pitch torque +1.96 l, yaw +1.96 c.
    wrench = plant.wrench(plant.applied_thrust(motor, inputs[1].tolist()))
    assert wrench == pytest.approx([19.6 - 1.96, 1.96 * L, 1.96 * L, 1.96 * C])


def test_a_stuck_thrust_beyond_the_rotor_is_refused():
    scenario = Scenario(duration=0.1, rotor_faults=RotorFaults((RotorFault(2, "stuck", onset=0.0, thrust=50.0),)))
    with pytest.raises(ValueError, match="stuck thrust 50 N exceeds"):
        simulate(scenario, "rotors", "adrc")


def test_rotors_equals_rigid_body_when_nothing_saturates_and_without_lag():
    # A gentle start 5 cm off the helix (adrc: cc2's first samples ask for more torque than the rotors
    # have even from the reference): no rotor leaves (0, T_max), no lag: the two couplings coincide.
    scenario = Scenario(duration=3.0, initial=InitialState(position_m=(0.45, 0.0, 2.0), attitude_deg=(0, 0, 60),
                                                           velocity_m_s=(0.0, 0.25, 0.1)),
                        reference_spec=HelixReference())
    rigid = simulate(scenario, "rigid_body", "adrc")
    preset = dataclasses.replace(get_preset("rotors"), rotors=dataclasses.replace(R, motor_time_constant=0.0))
    rotors = simulate(scenario, preset, "adrc")
    assert rotors.status == rigid.status == "ok"
    assert 0.0 < rotors.rotor_thrust.min() and rotors.rotor_thrust.max() < R.max_thrust
    assert np.max(np.abs(rotors.state - rigid.state)) < 1e-9
    assert np.max(np.abs(rotors.rotor_thrust.sum(axis=1) - rigid.control[:, 0])) < 1e-8


def test_rotors_and_rigid_body_agree_with_lag_to_the_lag_size():
    scenario = Scenario(duration=3.0, initial=InitialState(position_m=(0.45, 0.0, 2.0), attitude_deg=(0, 0, 60),
                                                           velocity_m_s=(0.0, 0.25, 0.1)))
    rigid = simulate(scenario, "rigid_body", "adrc")
    rotors = simulate(scenario, "rotors", "adrc")
    error = np.max(np.abs(rotors.state[:, :3] - rigid.state[:, :3]))
    assert 1e-7 < error < 5e-3  # the 13.6 ms lag is felt but small


def test_rk4_of_the_rotor_plant_converges_at_fourth_order():
    # Constant command away from the motor state: the lag acts inside the step.
    u = [P.M * P.G + 2.0, 0, 0, 0, 1.0, -2.0, 0.5]
    x0 = [0, 0, 2, 0.05, -0.03, 1.0] + [0.1, 0, 0, 0.2, 0, 0]

    def run(substeps):
        plant = RotorPlant(P, R)
        plant.reset([3.0, 5.0, 4.0, 6.0])
        return np.array(plant.advance_fast_with_accelerations(x0, u, HEALTHY_ROTOR_INPUTS, [0] * 6, 0.05,
                                                              substeps)[0])

    reference = run(256)
    e1, e2 = np.max(np.abs(run(4) - reference)), np.max(np.abs(run(8) - reference))
    assert 12 < e1 / e2 < 20


def test_rigid_body_acceleration_path_is_the_plant_one():
    plant = RotorPlant(P, dataclasses.replace(R, motor_time_constant=0.0))
    x = [0.1, 0.2, 2.0, 0.05, -0.04, 1.0, 0.3, -0.1, 0.2, 0.1, -0.2, 0.3]
    u = [21.0, 0, 0, 0, 1.5, -2.5, 0.7]
    _, acc = plant.advance_fast_with_accelerations(x, u, HEALTHY_ROTOR_INPUTS, [0.1] * 6, 0.001)
    expected = Plant(P, "rigid_body").accelerations(x, u, np.ones(6), [0.1] * 6)
    assert np.allclose(acc, expected, rtol=1e-12, atol=1e-13)
