"""control.linearize of the nonlinear fixed-time channel against the exact Jacobian and the core."""

import dataclasses

import numpy as np
import pytest

from quav_ftc.analysis.fixed_time import model_gain, tangent_design
from quav_ftc.analysis.loop import ChannelPlant, closed_loop
from quav_ftc.analysis.nonlinear import (
    OperatingPoint,
    eps_study,
    fixed_time_controller,
    linearize_closed_loop,
    linearize_controller,
)

# The closure lives in this private class of the core; the test pins the nlsys to it.
from quav_ftc.core.controllers import _Channel
from quav_ftc.core.presets import get_preset
from quav_ftc.core.vocabulary import CHANNELS

POINT = OperatingPoint(tracking_error=0.02, rate_error=-0.05, observer_error=2e-3, reference=0.3)
PRESETS = ("paper", "paper_input_gain", "paper_unit_b0")


@pytest.mark.parametrize("preset_name", PRESETS)
def test_nonlinear_model_matches_the_core_channel_law(preset_name):
    """Same u and same observer right-hand side as the core's cc2 channel (explicit eq. 15)."""
    # The explicit discretisation evaluates eq. (15) at the current estimate: the continuous law.
    preset = dataclasses.replace(get_preset(preset_name), feedback_discretisation="explicit")
    index = CHANNELS.index("psi")
    core = _Channel("cc2", preset, index)
    eso, law = preset.eso[index], preset.feedback[index]
    system = fixed_time_controller(eso, law, preset.closure)
    rng = np.random.default_rng(5)
    for _ in range(20):
        z = rng.normal(scale=[0.5, 1.0, 3.0])
        r, y = rng.normal(scale=0.5, size=2)
        core.observer.set_state(z)
        u_core, fed_core = core.law(r, 0.0, 0.0, 1e-3)
        u = system._out(0.0, z, np.array([r, y]))[0]
        dz = system._rhs(0.0, z, np.array([r, y]))
        assert u == pytest.approx(u_core, rel=1e-12, abs=1e-12)
        assert dz == pytest.approx(core.observer.derivative(*z, y, fed_core), rel=1e-12, abs=1e-12)


@pytest.mark.parametrize("closure", ["input_gain", "law_gain"])
def test_linearize_converges_to_the_exact_jacobian(closure):
    eso, law = get_preset("paper").eso[0], get_preset("paper").feedback[0]
    exact = POINT.tangent(eso, law, closure).state_space()
    lin = linearize_controller(POINT, 1e-9, eso, law, closure)
    for name in "ABCD":
        expected = getattr(exact, name)
        # Forward differences carry rounding of about 1e-16 |f| / eps, relative to the largest entry.
        scale = np.max(np.abs(expected))
        assert getattr(lin, name) == pytest.approx(expected, rel=1e-5, abs=1e-8 * scale)


def test_linearized_closed_loop_has_the_poles_of_the_tangent_design():
    eso, law = get_preset("paper").eso[0], get_preset("paper").feedback[0]
    plant = ChannelPlant(b=1.0, drag=0.006)
    poles = linearize_closed_loop(plant, POINT, 1e-9, eso, law, "law_gain").poles()
    expected = closed_loop(plant, POINT.tangent(eso, law, "law_gain").state_space()).poles()
    assert np.real(np.poly(poles)) == pytest.approx(np.real(np.poly(expected)), rel=1e-5)


def test_at_zero_error_the_result_is_set_by_eps():
    """Forward differences of [[e]]^a at e = 0 give exactly eps^(a-1)."""
    preset = get_preset("paper_input_gain")
    eso, law = preset.eso[0], preset.feedback[0]
    point = OperatingPoint(tracking_error=0.01, rate_error=0.0, observer_error=0.0)
    eps_values = [1e-10, 1e-6, 1e-3]
    study = eps_study(ChannelPlant(), point, eps_values, eso, law, "input_gain")
    assert study["exact"] is None and study["max_relative_gain_error"] is None
    (a1, a2, a3), (b1, b2, b3) = eso.exponents_A, eso.exponents_B
    for eps, gains in zip(eps_values, study["gains"]):
        assert gains["l1"] == pytest.approx(eso.M1 * eps ** (a1 - 1) + eso.N1 * eps ** (b1 - 1), rel=1e-6)
        assert gains["l2"] == pytest.approx(eso.M2 * eps ** (a2 - 1) + eso.N2 * eps ** (b2 - 1), rel=1e-6)
        tanh_secant = eso.robust_sign * eso.K * np.tanh(eps / eso.tanh_width) / eps
        assert gains["l3"] == pytest.approx(
            eso.M3 * eps ** (a3 - 1) + eso.N3 * eps ** (b3 - 1) - tanh_secant, rel=1e-6)
    assert study["gains"][0]["l3"] > 100.0 * study["gains"][-1]["l3"]


def test_eps_study_error_shrinks_then_grows():
    preset = get_preset("paper")
    study = eps_study(ChannelPlant(), POINT, [1e-1, 1e-5, 1e-9], preset.eso[0], preset.feedback[0], "law_gain")
    errors = study["max_relative_gain_error"]
    assert errors[0] > 1e-2 > errors[1] > 1e-5 > errors[2]
    assert len(study["closed_loop_poles"]) == 3 and study["exact"]["gains"]["l1"] > 0.0
    assert model_gain(preset.eso[0], "law_gain") == 1.0


@pytest.mark.parametrize("kwargs", [dict(observer_error=0.0, tracking_error=0.1, rate_error=0.1),
                                    dict(observer_error=0.1, tracking_error=0.1, rate_error=0.0)])
def test_tangent_needs_non_zero_errors(kwargs):
    preset = get_preset("paper")
    with pytest.raises(ValueError, match="non-zero"):
        tangent_design(preset.eso[0], preset.feedback[0], **kwargs)


def test_bad_eps_and_closure_raise():
    with pytest.raises(ValueError, match="eps"):
        linearize_controller(POINT, 0.0)
    with pytest.raises(ValueError, match="closure"):
        fixed_time_controller(closure="other")
