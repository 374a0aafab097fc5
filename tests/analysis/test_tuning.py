"""The rigid_body tuning (quav_ftc.analysis.tuning): the parameterisation, the cost function, the bounded
search, and that the shipped tuned gains (.ssv files written by tools/tune_rigid_body.py) reproduce the
RMSE the tool reported for a short run."""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import pytest

from quav_ftc.analysis import tuning
from quav_ftc.core.metrics import run_metrics
from quav_ftc.core.presets import get_preset
from quav_ftc.core.scenario_file import paper_scenario
from quav_ftc.core.simulator import simulate

DATA = Path(__file__).parent / "data" / "tuning"


def _short(duration=7.0):
    return dataclasses.replace(paper_scenario("constant"), duration=duration)


def test_the_rigid_body_point_is_the_shipped_preset():
    scaled, shipped = tuning.scaled_preset(tuning.RIGID_BODY_SCALES), get_preset("rigid_body")
    assert dataclasses.replace(scaled, name=shipped.name, description=shipped.description) == shipped


def test_scales_act_on_their_loops_only():
    paper = get_preset("paper")
    preset = tuning.scaled_preset((2.0, 3.0, 0.5, 1.0))
    x, theta, z = 0, 3, 2
    assert preset.eso[x] == paper.eso[x].time_scaled(2.0)
    assert preset.feedback[x] == paper.feedback[x].time_scaled(3.0)
    assert preset.linear_eso[x].wo == paper.linear_eso[x].wo / 2.0
    assert preset.adrc_law[x].wc == paper.adrc_law[x].wc / 3.0 and preset.adrc_law[x].R == paper.adrc_law[x].R / 9.0
    assert preset.eso[theta] == paper.eso[theta].time_scaled(0.5) and preset.feedback[theta] == paper.feedback[theta]
    assert preset.eso[z] == paper.eso[z] and preset.feedback[z] == paper.feedback[z]
    assert preset.coupling == "rigid_body"
    for bad in ((1.0, 1.0, 1.0), (1.0, 1.0, 1.0, 0.0), (1.0, math.nan, 1.0, 1.0)):
        with pytest.raises(ValueError, match="time scales"):
            tuning.scaled_preset(bad)


def test_cost_is_the_x_and_y_rmse_inside_the_guard():
    scenarios = (_short(), dataclasses.replace(paper_scenario("none"), duration=6.0))
    evaluation = tuning.evaluate(tuning.RIGID_BODY_SCALES, "cc2", scenarios)
    assert evaluation.status == "ok"
    sums, chatter = [], []
    for scenario in scenarios:
        result = simulate(scenario, "rigid_body", "cc2")
        metrics = run_metrics(result, scenario)
        sums.append(metrics["X"]["rmse"] + metrics["Y"]["rmse"])
        chatter.append(tuning.attitude_chatter(result, 5.0))
    # The worst scenario decides.
    assert evaluation.cost == max(sums) and sums[0] != sums[1]
    assert evaluation.rmse_xy[0][0] + evaluation.rmse_xy[0][1] == sums[0]
    assert evaluation.chatter == max(chatter) > 0.0
    guarded = tuning.evaluate(tuning.RIGID_BODY_SCALES, "cc2", scenarios, chatter_limit=evaluation.chatter / 4.0)
    assert guarded.cost == pytest.approx(tuning.PENALTY + math.log(4.0))


def test_a_run_that_flies_away_costs_more_than_any_guard():
    # X/Y loops 4 times faster than Table 1 and attitude loops 4 times slower: no time-scale separation.
    evaluation = tuning.evaluate((0.25, 0.25, 4.0, 4.0), "cc2", [_short()])
    assert evaluation.cost > tuning.evaluate(tuning.RIGID_BODY_SCALES, "cc2", [_short()]).cost
    if evaluation.status != "ok":
        assert evaluation.cost == 2.0 * tuning.PENALTY


def test_search_is_bounded_and_never_worse_than_its_start():
    search = tuning.tune("adrc", [_short()], max_evaluations=4)
    assert len(search["evaluations"]) <= 4
    assert search["best"].cost <= search["baseline"].cost
    assert search["baseline"].scales == tuning.RIGID_BODY_SCALES
    for e in search["evaluations"]:
        logs = [math.log2(s) for s in e.scales]
        assert all(lo - 1e-12 <= v <= hi + 1e-12 for v, (lo, hi) in zip(logs, tuning.LOG2_BOUNDS))
    with pytest.raises(ValueError, match="max_evaluations"):
        tuning.tune("adrc", [_short()], max_evaluations=10**6)


@pytest.mark.parametrize("controller", ["adrc", "cc1", "cc2"])
def test_shipped_tuned_gains_reproduce_the_reported_rmse(controller):
    """The .ssv, applied as the Controller FMU applies it, gives the RMSE tools/tune_rigid_body.py reported."""
    pinned = json.loads((DATA / "pinned.json").read_text())[controller]
    scenario = dataclasses.replace(paper_scenario(pinned["case"]), duration=pinned["duration_s"])
    preset = tuning.preset_from_ssv(tuning.TUNED_PARAMETER_SETS / pinned["ssv"])
    row = tuning.rmse_row(scenario, preset, controller)
    assert row["status"] == "ok"
    for channel, value in pinned["rmse"].items():
        if channel != "status":
            assert row[channel] == pytest.approx(value, rel=1e-9), channel
    shipped = tuning.rmse_row(scenario, get_preset("rigid_body"), controller)
    assert row["X"] + row["Y"] < shipped["X"] + shipped["Y"]
