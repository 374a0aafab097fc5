"""A row made concrete: its scenario (faults, disturbances, initial state) and its preset (B0)."""

import dataclasses
import json
import math

import numpy as np
import pytest

from quav_ftc.campaign.rows import base_scenario, row_scenario, scale_input_gains
from quav_ftc.campaign.spec import parse_campaign
from quav_ftc.core.presets import get_preset
from quav_ftc.core.scenario_file import paper_scenario


def _row(**values):
    spec = parse_campaign({"samples": 1, "seed": 0, "parameters": values})
    return spec.rows()[0]


def test_base_scenario_with_timing_overrides_and_a_relative_file(tmp_path):
    spec = parse_campaign({"samples": 1, "seed": 0, "duration_s": 3.0, "sample_time_s": 0.002})
    base = base_scenario(spec)
    assert (base.duration, base.sample_time) == (3.0, 0.002)
    assert base.disturbances == paper_scenario("none").disturbances
    (tmp_path / "b.json").write_text(json.dumps({"version": 1, "duration": 7.0}))
    spec = parse_campaign({"samples": 1, "seed": 0, "base_scenario": "b.json"}, base_dir=str(tmp_path))
    assert base_scenario(spec).duration == 7.0
    spec = parse_campaign({"samples": 1, "seed": 0, "base_scenario": "nope.json"}, base_dir=str(tmp_path))
    with pytest.raises(ValueError, match="nope.json: cannot read scenario file"):
        base_scenario(spec)


def test_profiles_levels_and_onset():
    base = paper_scenario("constant")
    for profile, t, expected in [("step", 2.0, 0.4), ("ramp", 2.5, 0.7), ("sine", 2.0 + math.pi / 2, 0.5),
                                 ("intermittent", 2.6, 1.0), ("intermittent", 3.1, 0.4)]:
        row = _row(fault_profile=profile, fault_onset_s=2.0, rho_Z=0.4, ramp_time_s=1.0,
                   sine_amplitude=0.1, sine_rate_rad_s=1.0, intermittent_period_s=1.0, intermittent_duty=0.5)
        s = row_scenario(base, row)
        rho = s.effectiveness(t)
        assert rho[2] == pytest.approx(expected), profile
        assert np.all(rho[[0, 1, 3, 4, 5]] == 1.0)      # the base's constant fault is replaced
        assert np.all(s.effectiveness(1.99) == 1.0)
    assert row_scenario(base, _row()).fault_onset == math.inf


def test_total_loss_interval():
    s = row_scenario(paper_scenario("none"), _row(loss_channel="psi", loss_start_s=3.0, loss_duration_s=0.5))
    assert s.effectiveness(2.99)[5] == 1.0 and s.effectiveness(3.25)[5] == 0.0 and s.effectiveness(3.51)[5] == 1.0
    assert s.fault_onset == 3.0


def test_disturbance_scale_and_initial_errors():
    base = paper_scenario("none")
    s = row_scenario(base, _row(disturbance_scale=0.5, initial_error_X=0.2, initial_error_psi=-4.0))
    t = np.array([12.3, 15.0])
    assert np.allclose(s.disturbance_trace(t), 0.5 * base.disturbance_trace(t))
    assert s.initial.position_m == (0.2, 0.0, 2.0)
    assert s.initial.attitude_deg == (-3.0, -3.0, 55.0)
    assert s.name == "campaign_run0" and "b0_scale 1.0" in s.description


def test_b0_scale_multiplies_every_controller_input_gain_and_nothing_else():
    preset = get_preset("paper")
    assert scale_input_gains(preset, 1.0) is preset
    scaled = scale_input_gains(preset, 2.5)
    assert [g.B0 for g in scaled.eso] == [2.5 * g.B0 for g in preset.eso]
    assert [g.b0 for g in scaled.linear_eso] == [2.5 * g.b0 for g in preset.linear_eso]
    assert [g.b0 for g in scaled.adrc_law] == [2.5 * g.b0 for g in preset.adrc_law]
    assert scaled.plant == preset.plant
    restore = dataclasses.replace(scaled, eso=preset.eso, linear_eso=preset.linear_eso, adrc_law=preset.adrc_law)
    assert restore == preset
