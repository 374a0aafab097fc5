"""The campaign file: checking, expansion into runs, and the sampling's reproducibility."""

import json

import pytest

from quav_ftc.campaign.spec import PARAMETERS, load_campaign, parse_campaign


def _campaign(**changes):
    data = {"version": 1, "name": "t", "samples": 5, "seed": 11,
            "parameters": {"controller": {"grid": ["adrc", "cc2"]},
                           "b0_scale": {"grid": [1.0, 2.0, 4.0]},
                           "rho_X": {"uniform": [0.2, 0.9]},
                           "fault_profile": {"choice": ["step", "sine"]},
                           "initial_error_Z": {"normal": [0.0, 0.1]},
                           "fault_onset_s": 1.5}}
    data.update(changes)
    return parse_campaign(data, source="c.json")


def test_runs_are_samples_times_grid_points_with_every_parameter():
    spec = _campaign()
    rows = spec.rows()
    assert spec.run_count == len(rows) == 5 * 2 * 3
    assert [r.run_id for r in rows] == list(range(30))
    assert all(set(r.values) == {p.name for p in PARAMETERS} for r in rows)
    assert {(r["controller"], r["b0_scale"]) for r in rows[:6]} == {
        (c, b) for c in ("adrc", "cc2") for b in (1.0, 2.0, 4.0)}
    assert all(r["fault_onset_s"] == 1.5 and r["rho_Y"] == 1.0 for r in rows)
    assert all(0.2 <= r["rho_X"] <= 0.9 for r in rows)


def test_every_grid_point_meets_the_same_draws():
    rows = _campaign().rows()
    for sample in range(5):
        mine = [r for r in rows if r.sample == sample]
        assert len({(r["rho_X"], r["fault_profile"], r["initial_error_Z"], r.seed) for r in mine}) == 1
    assert len({r["rho_X"] for r in rows}) == 5


def test_sampling_is_reproducible_and_depends_on_the_seed():
    a, b = _campaign().rows(), _campaign().rows()
    assert [r.values for r in a] == [r.values for r in b]
    c = _campaign(seed=12).rows()
    assert [r["rho_X"] for r in a] != [r["rho_X"] for r in c]


def test_adding_a_grid_value_keeps_the_other_runs_draws():
    small = _campaign().rows()
    data = {"version": 1, "name": "t", "samples": 5, "seed": 11,
            "parameters": {"controller": {"grid": ["adrc", "cc1", "cc2"]},
                           "b0_scale": {"grid": [1.0, 2.0, 4.0]},
                           "rho_X": {"uniform": [0.2, 0.9]},
                           "fault_profile": {"choice": ["step", "sine"]},
                           "initial_error_Z": {"normal": [0.0, 0.1]},
                           "fault_onset_s": 1.5}}
    big = parse_campaign(data).rows()
    key = lambda r: (r.sample, r["controller"], r["b0_scale"])
    big_by_key = {key(r): r.values for r in big}
    assert all(big_by_key[key(r)] == r.values for r in small)


def test_row_lookup_and_fingerprint():
    spec = _campaign()
    assert spec.row(7).values == spec.rows()[7].values
    with pytest.raises(ValueError, match=r"c\.json: no run 30 \(the campaign has runs 0\.\.29\)"):
        spec.row(30)
    assert spec.fingerprint() == _campaign(name="other name").fingerprint()
    assert spec.fingerprint() != _campaign(samples=6).fingerprint()
    assert parse_campaign(spec.to_dict()).fingerprint() == spec.fingerprint()


def test_load_reads_a_file_and_resolves_against_its_folder(tmp_path):
    path = tmp_path / "c.json"
    path.write_text(json.dumps({"samples": 2, "seed": 0, "base_scenario": "base.json",
                                "metrics": {"transient_end_s": 0.5}}))
    spec = load_campaign(path)
    assert spec.base_dir == str(tmp_path) and spec.name == "c"
    assert spec.metric_settings.transient_end == 0.5
    assert spec.run_count == 2


@pytest.mark.parametrize("changes, message", [
    ({"samples": 0}, "samples: 0 is not an integer >= 1"),
    ({"seed": "x"}, "seed: 'x' is not an integer >= 0"),
    ({"colour": 1}, "colour: unknown key"),
    ({"version": 2}, "version: unsupported version 2"),
    ({"duration_s": -1}, r"duration_s: -1 is outside \(0.0, inf\]"),
    ({"parameters": {"rho_Q": 0.5}}, "parameters.rho_Q: unknown parameter"),
    ({"parameters": {"rho_X": 1.5}}, r"parameters.rho_X: 1.5 is outside \[0.0, 1.0\]"),
    ({"parameters": {"rho_X": {"uniform": [0.5, 1.2]}}}, r"parameters.rho_X: uniform: bound 1.2 is outside"),
    ({"parameters": {"rho_X": {"uniform": [0.9, 0.5]}}}, "parameters.rho_X: uniform: low 0.9 is above high 0.5"),
    ({"parameters": {"rho_X": {"uniform": [0.5]}}}, r"parameters.rho_X: uniform: expected \[low, high\]"),
    ({"parameters": {"rho_X": {"normal": [0.5, -1]}}}, "parameters.rho_X: normal: std -1 is negative"),
    ({"parameters": {"rho_X": {"between": [0, 1]}}}, "parameters.rho_X: .* expected a value or exactly one of"),
    ({"parameters": {"controller": {"grid": ["adrc", "pid"]}}}, "parameters.controller: grid: 'pid' is not one of adrc, cc1, cc2"),
    ({"parameters": {"controller": {"grid": []}}}, "parameters.controller: grid: expected a non-empty list"),
    ({"parameters": {"fault_profile": {"uniform": [0, 1]}}}, "parameters.fault_profile: uniform: a text parameter"),
    ({"parameters": {"backend": "ode"}}, "parameters.backend: 'ode' is not one of core, fmu"),
    ({"parameters": {"loss_channel": "W"}}, "parameters.loss_channel: 'W' is not one of none, X"),
    ({"parameters": {"b0_scale": 0}}, r"parameters.b0_scale: 0 is outside \(0.0, inf\]"),
    ({"success": {"channels": ["Q"]}}, r"success.channels: \['Q'\]: expected a non-empty list"),
    ({"metrics": {"band": 1}}, "metrics: expected an object with some of"),
    ({"metrics": {"position_band_m": 0}}, r"metrics.position_band_m: 0 is outside \(0.0, inf\]"),
])
def test_bad_campaigns_name_the_file_and_element(changes, message):
    data = {"samples": 3, "seed": 1, **changes}
    with pytest.raises(ValueError, match=r"^c\.json: " + message):
        parse_campaign(data, source="c.json")


def test_a_normal_draw_outside_the_range_is_reported_when_drawn():
    spec = parse_campaign({"samples": 50, "seed": 1, "parameters": {"rho_X": {"normal": [0.99, 0.5]}}},
                          source="c.json")
    with pytest.raises(ValueError, match=r"c\.json: parameters\.rho_X: sample \d+ drew .* outside"):
        spec.rows()


def test_unreadable_files(tmp_path):
    with pytest.raises(ValueError, match="cannot read campaign file"):
        load_campaign(tmp_path / "missing.json")
    bad = tmp_path / "bad.json"
    bad.write_text("{")
    with pytest.raises(ValueError, match=r"bad\.json: campaign file is not valid JSON \(line 1"):
        load_campaign(bad)


def test_the_shipped_example_campaign_builds_all_its_runs():
    from quav_ftc.campaign.runner import EXAMPLE_CAMPAIGN, build_tasks

    tasks = build_tasks(load_campaign(EXAMPLE_CAMPAIGN))
    assert len(tasks) == 60
    assert {t.row["controller"] for t in tasks} == {"adrc", "cc1", "cc2"}
    assert all(t.scenario.duration == 14.0 and t.scenario.disturbances.start == 2.0 for t in tasks)
    assert {t.row["fault_profile"] for t in tasks} == {"step", "ramp", "sine", "intermittent"}
