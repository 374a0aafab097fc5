"""Presets and the exact time-scaling of the ESO and eq. (15) gains."""

import dataclasses

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from quav_ftc.core.laws import fixed_time_feedback
from quav_ftc.core.observers import FixedTimeESO
from quav_ftc.core.params import FixedTimeESOGains, FixedTimeFeedbackGains
from quav_ftc.core.presets import PRESET_NAMES, Preset, get_preset, with_gains


def test_named_presets_exist_and_unknown_names_fail():
    assert {"paper", "rigid_body", "paper_explicit", "paper_input_gain", "paper_input_gain_explicit",
            "paper_unit_b0", "paper_unit_b0_explicit"} <= set(PRESET_NAMES)
    for name in PRESET_NAMES:
        assert get_preset(name).name == name
    with pytest.raises(ValueError, match="unknown preset 'papr'"):
        get_preset("papr")


def test_paper_preset_is_table1_with_the_documented_choices():
    p = get_preset("paper")
    assert p.coupling == "paper" and p.sample_time == 1e-3
    assert p.closure == "law_gain" and p.feedback_discretisation == "implicit"
    assert all(g == FixedTimeESOGains() for g in p.eso) and all(g == FixedTimeFeedbackGains() for g in p.feedback)
    assert all(g.wo == 12.0 for g in p.linear_eso)
    with pytest.raises(dataclasses.FrozenInstanceError):
        p.closure = "input_gain"


def test_literal_variants_differ_only_where_their_names_say():
    paper = get_preset("paper")
    literal = get_preset("paper_input_gain_explicit")
    assert (literal.closure, literal.feedback_discretisation) == ("input_gain", "explicit")
    assert literal.eso == paper.eso
    unit = get_preset("paper_unit_b0_explicit")
    assert all(g.B0 == 1.0 for g in unit.eso)
    assert dataclasses.replace(unit, name="paper", description=paper.description, closure="law_gain",
                               feedback_discretisation="implicit", eso=paper.eso) == paper


def test_rigid_body_is_the_paper_tuning_time_scaled():
    paper, rb = get_preset("paper"), get_preset("rigid_body")
    assert rb.coupling == "rigid_body" and rb.position_eso_input == "commanded"
    assert rb.eso[0] == paper.eso[0].time_scaled(4.0) and rb.eso[1].M3 == pytest.approx(1728 / 64)
    assert rb.eso[3] == paper.eso[3].time_scaled(0.25) and rb.eso[2] == paper.eso[2]
    assert rb.linear_eso[0].wo == 3.0 and rb.adrc_law[4].wc == 16.0


@pytest.mark.parametrize(
    "changes, message",
    [
        (dict(closure="both"), "closure"),
        (dict(coupling="quad"), "coupling"),
        (dict(sample_time=0.0), "sample_time"),
        (dict(plant_substeps=0), "plant_substeps"),
        (dict(max_tilt=2.0), "max_tilt"),
        (dict(eso=(FixedTimeESOGains(),) * 5), "eso"),
        (dict(input_limits=(1.0,) * 5 + (0.0,)), "input_limits"),
    ],
)
def test_bad_preset_fields_are_clear_errors(changes, message):
    with pytest.raises(ValueError, match=message):
        Preset(**changes)


def test_with_gains_changes_only_the_named_channels():
    p = with_gains(get_preset("paper"), "eso", ("Z",), B0=1.0)
    assert [g.B0 for g in p.eso] == [0.09, 0.09, 1.0, 0.09, 0.09, 0.09]


def _feedback_loop(gains, t_end, x0=(0.4, -0.3)):
    rhs = lambda t, x: [x[1], fixed_time_feedback(x[0], x[1], gains)]  # noqa: E731
    return solve_ivp(rhs, (0, t_end), x0, method="LSODA", rtol=1e-10, atol=1e-12).y[:, -1]


def test_feedback_time_scaling_is_exact():
    base = FixedTimeFeedbackGains().time_scaled(1.0, input_gain=0.09)  # the paper's loop in acceleration units
    c = 3.0
    x = _feedback_loop(base, 0.05)
    xs = _feedback_loop(base.time_scaled(c), 0.05 * c, x0=(0.4, -0.3 / c))
    assert xs[0] == pytest.approx(x[0], rel=1e-6) and xs[1] == pytest.approx(x[1] / c, rel=1e-6)


def test_eso_time_scaling_is_exact():
    c = 4.0
    slow = FixedTimeESO(FixedTimeESOGains().time_scaled(c))
    fast = FixedTimeESO(FixedTimeESOGains())

    def run(observer, t_end, z0):
        rhs = lambda t, z: observer.derivative(z[0], z[1], z[2], 0.0, 0.0)  # noqa: E731
        return solve_ivp(rhs, (0, t_end), z0, method="LSODA", rtol=1e-10, atol=1e-13).y[:, -1]

    z = run(fast, 0.1, [0.5, 0.2, -0.1])
    zs = run(slow, 0.1 * c, [0.5, 0.2 / c, -0.1 / c**2])
    assert np.allclose(zs, [z[0], z[1] / c, z[2] / c**2], rtol=1e-5, atol=1e-10)
    assert slow.gains.K == pytest.approx(0.5 / 64)
