"""The six-channel controllers: construction, closures, state save/restore, input checks, and that
the AISC and the ADRC law they run are :func:`aisc.attitude_inverse` and :func:`laws.adrc_law`."""

import dataclasses
import math

import numpy as np
import pytest

from quav_ftc.core import aisc, controllers, laws
from quav_ftc.core.controllers import Controller, make_controller
from quav_ftc.core.presets import get_preset
from quav_ftc.core.scenario_file import paper_scenario
from quav_ftc.core.vocabulary import CONTROLLERS

SCENARIO = paper_scenario("constant")


def _run(controller, steps, x=None):
    x = SCENARIO.initial_state if x is None else x
    outputs = []
    for k in range(steps):
        t = k * 1e-3
        out = controller.update(t, x, SCENARIO.reference(t))
        outputs.append(out)
    return outputs


@pytest.mark.parametrize("name", CONTROLLERS)
def test_output_shapes_and_reference_columns(name):
    controller = make_controller(name, "paper")
    controller.reset(SCENARIO.initial_state)
    out = _run(controller, 3)[-1]
    assert out.u.shape == (7,) and out.eso.shape == (6, 3) and out.eso_input.shape == (6,)
    assert out.reference[0] == pytest.approx(0.5 * math.cos(0.5 * 0.002))
    assert out.reference[3] == out.theta_d and out.reference[4] == out.phi_d
    assert abs(out.theta_d) <= get_preset("paper").max_tilt + 1e-12


@pytest.mark.parametrize("preset", ["paper", "rigid_body"])
@pytest.mark.parametrize("name", CONTROLLERS)
def test_state_save_restore_is_bit_for_bit(name, preset):
    a = make_controller(name, preset)
    a.reset(SCENARIO.initial_state)
    _run(a, 50)
    saved = a.get_state()
    assert saved.shape == (Controller.STATE_SIZE,)
    first = _run(a, 30)
    b = make_controller(name, preset)
    b.set_state(saved)
    second = _run(b, 30)
    for p, q in zip(first, second):
        assert np.array_equal(p.u, q.u) and np.array_equal(p.eso, q.eso)
    with pytest.raises(ValueError, match="48 elements"):
        b.set_state(np.zeros(5))


def test_law_gain_closure_feeds_u_over_b0_and_input_gain_feeds_u():
    law = make_controller("cc2", "paper")
    law.reset(SCENARIO.initial_state)
    out = _run(law, 5)[-1]
    assert np.allclose(0.09 * out.eso_input, out.u[1:], rtol=1e-14)
    std = make_controller("cc2", "paper_input_gain")
    std.reset(SCENARIO.initial_state)
    out = _run(std, 5)[-1]
    assert np.array_equal(out.eso_input, out.u[1:])
    adrc = make_controller("adrc", "paper")
    adrc.reset(SCENARIO.initial_state)
    out = _run(adrc, 5)[-1]
    assert np.array_equal(out.eso_input, out.u[1:]) and np.all(adrc.eso_gains == 1.0)


def test_cc2_on_an_exact_estimate_applies_feedforward_minus_z3():
    # At rest on the reference with exact estimates the feedback is 0: u = r'' - Z3 (law-gain closure).
    controller = make_controller("cc2", "paper")
    x = np.zeros(12)
    x[0], x[2], x[5] = 0.5, 2.0, math.radians(60)
    x[7], x[8] = 0.25, 0.1  # the reference rates of eq. (38) at t = 0
    controller.reset(x)
    ref = SCENARIO.reference(0.0)
    out = controller.update(0.0, x, ref)
    g = get_preset("paper").plant.G
    assert out.u[1] == pytest.approx(ref[0, 2], abs=1e-12)  # X: r'' = -0.125, Z3 = 0
    assert out.u[3] == pytest.approx(ref[2, 2] + g, abs=1e-12)  # Z: Z3 starts at -G
    assert out.u[6] == pytest.approx(0.0, abs=1e-12)


def test_rigid_body_thrust_realises_the_vertical_command_at_the_desired_attitude():
    controller = make_controller("cc1", "rigid_body")
    controller.reset(SCENARIO.initial_state)
    out = _run(controller, 2)[-1]
    ux, uy, uz = out.u[1:4]
    m = get_preset("rigid_body").plant.M
    assert out.u[0] * math.cos(out.theta_d) * math.cos(out.phi_d) / m == pytest.approx(uz, rel=1e-12)


def test_bad_arguments():
    with pytest.raises(ValueError, match="controller must be one of"):
        make_controller("pid", "paper")
    with pytest.raises(ValueError, match="unknown preset"):
        make_controller("cc2", "nope")
    controller = make_controller("cc2", "paper")
    with pytest.raises(ValueError, match=r"\(12,\) state"):
        controller.update(0.0, np.zeros(11), np.zeros((4, 3)))
    with pytest.raises(ValueError, match="non-finite"):
        controller.update(0.0, np.full(12, np.nan), np.zeros((4, 3)))
    with pytest.raises(ValueError, match="12 finite"):
        controller.reset(np.zeros(3))


#: paper with bounds the helix keeps hitting: U_Z floored on most samples, the tilt often clamped.
TIGHT = dataclasses.replace(get_preset("paper"), name="tight", min_vertical_accel=9.9, max_tilt=0.02)


def _wandering_run(controller, steps, seed):
    """``(x, out)`` per sample on measurements that wander about the initial state."""
    rng = np.random.default_rng(seed)
    x0 = SCENARIO.initial_state
    controller.reset(x0)
    scale = np.array([0.3, 0.3, 0.3, 0.05, 0.05, 0.2] * 2)
    for k in range(steps):
        x = x0 + scale * rng.standard_normal(12) * min(1.0, k / 50)
        yield x, controller.update(k * 1e-3, x, SCENARIO.reference(k * 1e-3))


@pytest.mark.parametrize("preset", [get_preset("paper"), get_preset("rigid_body"), TIGHT])
@pytest.mark.parametrize("name", CONTROLLERS)
def test_the_controllers_aisc_is_attitude_inverse_bit_for_bit(name, preset):
    floor, tan_max = preset.min_vertical_accel, math.tan(preset.max_tilt)
    floored = clamped = 0
    for x, out in _wandering_run(make_controller(name, preset), 300, seed=1):
        U1, ux, uy, uz = out.u[:4]
        expected = aisc.attitude_inverse(ux, uy, uz, x[5], preset.plant.M, None, floor, tan_max)
        assert (out.theta_d, out.phi_d, U1) == expected
        floored += uz < floor
        clamped += max(abs(out.theta_d), abs(out.phi_d)) == math.atan(tan_max)
    if preset is TIGHT:
        assert floored > 50 and clamped > 50


@pytest.mark.parametrize("preset", [
    get_preset("paper"),
    get_preset("paper_input_gain"),
    dataclasses.replace(get_preset("paper"), adrc_rate_reference="none", input_limits=(0.5, 0.5, 12.0, 2.0, 2.0, 1.0)),
])
@pytest.mark.parametrize("name", ["adrc", "cc1"])
def test_the_adrc_and_cc1_channels_apply_adrc_law_bit_for_bit(name, preset):
    controller = make_controller(name, preset)
    limited = 0
    for x, out in _wandering_run(controller, 300, seed=2):
        for i, channel in enumerate(controller.channels):
            td = channel.td  # after the sample: v1, v2 are the values this sample's law used
            v2 = td.v2 if preset.adrc_rate_reference == "td" else 0.0
            z1, z2, z3 = out.eso[i]
            gains = preset.adrc_law[i]
            # law-gain closure (cc1 only): the law's output is already an acceleration, fed as u / B0
            law_gain = name == "cc1" and preset.closure == "law_gain"
            u = laws.adrc_law(td.v1, v2, z1, z2, z3, gains.K1, gains.K2, 1.0 if law_gain else channel.b)
            lim = preset.input_limits[i]
            limited += abs(u) > lim
            u = min(max(u, -lim), lim)
            assert out.u[1 + i] == u
            assert out.eso_input[i] == (u / channel.b if law_gain else u)
    if math.isfinite(preset.input_limits[0]):
        assert limited > 0


@pytest.mark.parametrize("name", CONTROLLERS)
def test_each_sample_calls_attitude_inverse_once_and_adrc_law_per_channel(name, monkeypatch):
    calls = {"aisc": 0, "adrc_law": 0}

    def counting(key, function):
        def wrapper(*args):
            calls[key] += 1
            return function(*args)
        return wrapper

    monkeypatch.setattr(controllers, "attitude_inverse", counting("aisc", aisc.attitude_inverse))
    monkeypatch.setattr(controllers, "adrc_law", counting("adrc_law", laws.adrc_law))
    _run(make_controller(name, "paper"), 4)
    assert calls == {"aisc": 4, "adrc_law": 0 if name == "cc2" else 24}
