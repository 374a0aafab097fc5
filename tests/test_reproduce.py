"""`quav-ftc reproduce`: user errors, the outputs of a --quick run, and the pinned quick-run metrics.

The pinned files are tests/data/reproduce_quick_<preset>.json; regenerate one after an intended
change of the numerics with the command stored in its "regenerate" field, e.g.

    quav-ftc reproduce --preset paper --quick --no-figures --out /tmp/quav-regression \
        --write-regression tests/data/reproduce_quick_paper.json
"""

import dataclasses
import json
import math
from pathlib import Path

import numpy as np
import pytest

from quav_ftc.cli import main
from quav_ftc.core.metrics import METRIC_NAMES, run_metrics
from quav_ftc.core.presets import get_preset
from quav_ftc.core.scenario_file import load_scenario, paper_scenario
from quav_ftc.core.simulator import simulate
from quav_ftc.core.vocabulary import CHANNELS, CONTROLLERS, FAULT_CASES
from quav_ftc.paper.plots import _envelope
from quav_ftc.paper.reproduce import DISCRETISATION_LABELS, QUICK_DURATION, reproduce

DATA = Path(__file__).parent / "data"
#: Relative tolerance of pinned metrics (numpy/libm differences are ~1e-15; a loop that amplifies
#: them by 1e10 would be a finding in itself) and the absolute one of times (2 samples).
RELATIVE_TOLERANCE = 1e-4
TIME_TOLERANCE_S = 2e-3
PAPER_FIGURE_FILES = (
    [f"fig{3 + i:02d}_disturbance_{c}.png" for i, c in enumerate(("X", "Y", "Z", "psi"))]
    + ["fig07_constant_trajectory.png", "fig16_time_varying_trajectory.png"]
    + [f"fig{8 + i:02d}_constant_response_{c}.png" for i, c in enumerate(("X", "Y", "Z", "psi"))]
    + [f"fig{12 + i:02d}_constant_error_{c}.png" for i, c in enumerate(("X", "Y", "Z", "psi"))]
    + [f"fig{17 + i:02d}_time_varying_response_{c}.png" for i, c in enumerate(("X", "Y", "Z", "psi"))]
    + [f"fig{21 + i:02d}_time_varying_error_{c}.png" for i, c in enumerate(("X", "Y", "Z", "psi"))]
)


def one_line_error(capsys, argv):
    status = main(argv)
    err = capsys.readouterr().err
    assert status == 2
    assert err.count("\n") == 1, err
    return err


def test_out_path_that_is_a_file(tmp_path, capsys):
    file = tmp_path / "taken"
    file.write_text("x")
    err = one_line_error(capsys, ["reproduce", "--quick", "--out", str(file)])
    assert err == f"quav-ftc reproduce: error: --out {file}: exists and is not a folder\n"


def test_unknown_preset(tmp_path, capsys):
    err = one_line_error(capsys, ["reproduce", "--quick", "--preset", "papr", "--out", str(tmp_path)])
    assert err.startswith("quav-ftc reproduce: error: unknown preset 'papr'")


def test_bad_scenario_dir_names_the_file(tmp_path, capsys):
    for case in FAULT_CASES:
        (tmp_path / f"paper_{case}.json").write_text(json.dumps(paper_scenario(case).to_dict()))
    broken = paper_scenario("constant").to_dict()
    broken["faults"]["profiles"]["theta"]["type"] = "stp"
    (tmp_path / "paper_constant.json").write_text(json.dumps(broken))
    err = one_line_error(capsys, ["reproduce", "--quick", "--scenario-dir", str(tmp_path), "--out", str(tmp_path)])
    assert f"{tmp_path / 'paper_constant.json'}: faults.profiles.theta.type: unknown profile 'stp'" in err


@pytest.fixture(scope="module")
def quick_paper(tmp_path_factory):
    out = tmp_path_factory.mktemp("reproduce")
    summary = reproduce(out, preset="paper", quick=True, jobs=2, progress=False)
    return out, summary


def test_quick_run_writes_every_output(quick_paper):
    out, summary = quick_paper
    metrics = json.loads((out / "metrics.json").read_text())
    assert list(metrics) == list(FAULT_CASES)
    for case in FAULT_CASES:
        assert list(metrics[case]) == list(CONTROLLERS)
        for controller in CONTROLLERS:
            assert list(metrics[case][controller]) == list(CHANNELS)
            for channel in CHANNELS:
                assert list(metrics[case][controller][channel]) == list(METRIC_NAMES)
    assert metrics == summary["metrics"]
    discretisation = json.loads((out / "discretisation.json").read_text())
    assert list(discretisation) == list(DISCRETISATION_LABELS.values())
    table = (out / "metrics.md").read_text()
    for case in FAULT_CASES:
        assert f"### Fault case `{case}`" in table
        assert f"| {case} | cc2 |" in table  # the summary
    assert table.count("| psi | cc2 |") == 3
    figures = {p.name for p in (out / "figures").glob("*.png")}
    assert set(PAPER_FIGURE_FILES) <= figures
    assert "discretisation_cc2_U.png" in figures
    for case in FAULT_CASES:
        used = load_scenario(out / "scenarios" / f"paper_{case}.json")
        assert used.duration == QUICK_DURATION
        assert used.faults == paper_scenario(case).faults


def test_quick_runs_finish_and_post_fault_metrics_exist(quick_paper):
    _, summary = quick_paper
    for key, info in summary["runs"].items():
        assert info["status"] == "ok", (key, info["message"])
        assert info["end_time"] == pytest.approx(QUICK_DURATION)
    for controller in CONTROLLERS:
        assert summary["metrics"]["none"][controller]["X"]["recovery_time_s"] is None
        assert summary["metrics"]["constant"][controller]["X"]["rmse_post_fault"] is not None


def test_each_key_holds_its_own_run(quick_paper):
    # The time-varying cc1 run simulated directly gives exactly the metrics filed under that key.
    _, summary = quick_paper
    scenario = dataclasses.replace(paper_scenario("time_varying"), duration=QUICK_DURATION)
    direct = run_metrics(simulate(scenario, get_preset("paper"), "cc1"), scenario)
    assert json.loads(json.dumps(direct)) == summary["metrics"]["time_varying"]["cc1"]
    assert summary["metrics"]["time_varying"]["cc1"] != summary["metrics"]["constant"]["cc1"]


def assert_metrics_match(actual, pinned, where=""):
    if isinstance(pinned, dict):
        assert set(actual) == set(pinned), where
        for key in pinned:
            assert_metrics_match(actual[key], pinned[key], f"{where}/{key}")
        return
    if pinned is None or actual is None:
        assert actual == pinned, where
        return
    tolerance = TIME_TOLERANCE_S if where.endswith("_s") else 0.0
    assert math.isclose(actual, pinned, rel_tol=RELATIVE_TOLERANCE, abs_tol=max(tolerance, 1e-12)), (
        f"{where}: {actual!r} vs pinned {pinned!r}"
    )


def pinned(preset):
    path = DATA / f"reproduce_quick_{preset}.json"
    assert path.exists(), f"{path} is missing; see this module's docstring to generate it"
    return json.loads(path.read_text())


def test_quick_paper_metrics_match_the_pinned_values(quick_paper):
    _, summary = quick_paper
    record = pinned("paper")
    assert record["status"] == {key: info["status"] for key, info in summary["runs"].items()}
    assert_metrics_match(summary["metrics"], record["metrics"])
    assert_metrics_match(summary["discretisation"], record["discretisation"])


def test_quick_rigid_body_metrics_match_the_pinned_values(tmp_path):
    summary = reproduce(tmp_path, preset="rigid_body", quick=True, jobs=2, figures=False, progress=False)
    record = pinned("rigid_body")
    assert record["status"] == {key: info["status"] for key, info in summary["runs"].items()}
    assert_metrics_match(summary["metrics"], record["metrics"])
    assert_metrics_match(summary["discretisation"], record["discretisation"])


def test_plot_envelope_keeps_every_extreme():
    t = np.arange(50001) * 1e-3
    chatter = 1e4 * (-1.0) ** np.arange(t.size) * (t > 25) + np.sin(t)
    times, values = _envelope(t, chatter, bins=1000)
    assert times.size == 2000 and np.all(np.diff(times) >= 0)
    assert values.max() == chatter.max() and values.min() == chatter.min()
    # before the chattering starts the envelope follows the sine within one bin's variation (50 ms)
    quiet = times < 24
    np.testing.assert_allclose(values[quiet], np.sin(times[quiet]), atol=0.05)
    short_t, short_y = _envelope(t[:100], chatter[:100], bins=1000)  # short series are drawn as they are
    assert np.array_equal(short_t, t[:100]) and np.array_equal(short_y, chatter[:100])
