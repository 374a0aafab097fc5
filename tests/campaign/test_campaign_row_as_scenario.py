"""Any single row of a campaign runs as a scenario with `quav-ftc reproduce --scenario`
(the core simulator) and `quav-ftc simulate SSP --scenario` (the FMUs), and both reproduce the
metrics the campaign recorded for the row."""

import json
import math

import pytest

from quav_ftc.campaign.execute import execute_run
from quav_ftc.campaign.runner import build_tasks
from quav_ftc.campaign.spec import load_campaign
from quav_ftc.campaign.summary import export_run
from quav_ftc.campaign.table import METRICS, metric_column
from quav_ftc.cli import main
from quav_ftc.core.vocabulary import CHANNELS

#: One run with what only a run file carries: B0 mismatch, an initial error, the campaign's metric
#: settings; the fault forms are the scenario format's (intermittent, a total loss).
CAMPAIGN = {
    "version": 1, "name": "row", "base_scenario": "none", "preset": "paper",
    "duration_s": 3.0, "sample_time_s": 0.001, "samples": 1, "seed": 11,
    "metrics": {"transient_end_s": 0.5, "position_band_m": 0.02},
    "parameters": {
        "controller": "cc1", "fault_onset_s": 1.0, "fault_profile": "intermittent", "intermittent_period_s": 0.4,
        "rho_Z": 0.6, "rho_X": {"uniform": [0.3, 0.9]}, "loss_channel": "psi", "loss_start_s": 2.0,
        "loss_duration_s": 0.2, "b0_scale": 1.4, "initial_error_Z": 0.05, "disturbance_scale": 0.5,
    },
}


@pytest.fixture(scope="module")
def recorded_row(tmp_path_factory):
    """The row's run file (as the campaign exports it) and the record a campaign worker wrote for it."""
    folder = tmp_path_factory.mktemp("row")
    path = folder / "row.json"
    path.write_text(json.dumps(CAMPAIGN))
    spec = load_campaign(path)
    (task,) = build_tasks(spec)
    record = execute_run(task)
    assert record["status"] == "ok", record["reason"]
    _, run_file = export_run(spec, spec.rows()[0], folder / "export")
    return run_file, record


def assert_matches_record(metrics: dict, record: dict, rel: float) -> None:
    for metric in METRICS:
        for channel in CHANNELS:
            recorded = record[metric_column(metric, channel)]
            value = metrics[channel][metric]
            if recorded is None or math.isinf(recorded):   # undefined, or never recovered: null in metrics.json
                assert value is None, (metric, channel, value)
            else:
                assert value == pytest.approx(recorded, rel=rel, abs=1e-12), (metric, channel)


def test_reproduce_runs_the_row_file_and_gives_the_recorded_metrics(recorded_row, tmp_path):
    run_file, record = recorded_row
    assert main(["reproduce", "--scenario", str(run_file), "--controller", "cc1", "--out", str(tmp_path),
                 "--no-figures", "--no-progress", "--jobs", "1"]) == 0
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    assert list(metrics) == ["row_run0"] and list(metrics["row_run0"]) == ["cc1"]
    assert_matches_record(metrics["row_run0"]["cc1"], record, rel=0.0)     # the same simulator: exactly
    runs = json.loads((tmp_path / "runs.json").read_text())
    assert runs["row_run0/cc1"]["preset"].startswith("paper") and runs["row_run0/cc1"]["status"] == "ok"
    md = (tmp_path / "metrics.md").read_text()
    # headers from the run file's metric settings and the scenario's disturbance window
    assert "max abs U_Z (t >= 0.5 s)" in md and "max err Z 10-20 s" in md


def test_simulate_runs_the_row_file_on_the_fmus_and_gives_the_recorded_metrics(recorded_row, tmp_path):
    from quav_ftc.system.archive import build_ssp

    run_file, record = recorded_row
    ssp = build_ssp(tmp_path / "build")
    # --parameter-set rigid_body would change everything: the run file's preset and controller win
    assert main(["simulate", str(ssp), "--parameter-set", "adrc", "--scenario", str(run_file),
                 "--out", str(tmp_path / "sim"), "--no-figures", "--no-progress"]) == 0
    metrics = json.loads((tmp_path / "sim" / "metrics.json").read_text())
    assert list(metrics) == ["row_run0"] and list(metrics["row_run0"]) == ["cc1"]
    # the FMU loop is the reference simulator's sampled-data loop (docs/cosim.md: bit for bit)
    assert_matches_record(metrics["row_run0"]["cc1"], record, rel=1e-9)
    assert json.loads((tmp_path / "sim" / "run.json").read_text())["scenario_file"] == str(run_file)


def test_the_three_controllers_fly_a_plain_scenario_file(recorded_row, tmp_path):
    run_file, _ = recorded_row
    scenario_file = run_file.with_name(run_file.name.replace(".run.json", ".scenario.json"))
    assert main(["reproduce", "--scenario", str(scenario_file), "--out", str(tmp_path), "--quick",
                 "--no-figures", "--no-progress", "--jobs", "1"]) == 0
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    assert list(metrics["row_run0"]) == ["adrc", "cc1", "cc2"]


def test_reproduce_scenario_mistakes_are_one_line(recorded_row, tmp_path, capsys):
    run_file, _ = recorded_row
    assert main(["reproduce", "--scenario", str(run_file), "--preset", "rigid_body", "--out", str(tmp_path / "o")]) == 2
    assert "a run file names its preset (paper); --preset rigid_body does not go with it" in capsys.readouterr().err
    missing = tmp_path / "missing.json"
    assert main(["reproduce", "--scenario", str(missing), "--out", str(tmp_path / "o")]) == 2
    assert str(missing) in capsys.readouterr().err
    assert main(["reproduce", "--controller", "cc2", "--out", str(tmp_path / "o")]) == 2
    assert "--controller needs --scenario" in capsys.readouterr().err
