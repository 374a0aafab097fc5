"""A small campaign on a 2-worker Dask LocalCluster: the table, resume after a partial run, the
deliberately diverging runs, the summary, the worst-case export, and replaying a row."""

import json
import math

import pytest

from quav_ftc.campaign.runner import run_campaign
from quav_ftc.campaign.spec import load_campaign
from quav_ftc.campaign.table import read_table
from quav_ftc.cli import main
from quav_ftc.core.scenario_file import load_scenario

CAMPAIGN = {
    "version": 1, "name": "t", "base_scenario": "none", "preset": "paper",
    "duration_s": 3.0, "sample_time_s": 0.002, "samples": 5, "seed": 5,
    "metrics": {"transient_end_s": 1.0},
    "divergence": {"max_position_error_m": 5.0},
    "parameters": {
        "controller": {"grid": ["adrc", "cc1", "cc2"]},
        # 0.0: no thrust on Z from the onset, a free fall: every such run must end "diverged".
        "rho_Z": {"grid": [0.0, 0.6]},
        "rho_X": {"uniform": [0.3, 1.0]},
        "fault_onset_s": {"uniform": [0.8, 1.2]},
        "fault_profile": {"choice": ["step", "ramp", "sine", "intermittent"]},
        "loss_channel": {"choice": ["none", "psi"]}, "loss_start_s": 2.0, "loss_duration_s": 0.2,
        "disturbance_scale": {"uniform": [0.0, 2.0]},
    },
}
RUNS = 5 * 3 * 2
FIRST_PART = 11


@pytest.fixture(scope="module")
def campaign(tmp_path_factory):
    folder = tmp_path_factory.mktemp("campaign")
    path = folder / "t.json"
    path.write_text(json.dumps(CAMPAIGN))
    out = folder / "out"
    # The first part stands for an interrupted campaign: only some runs reach the table.
    first = run_campaign(load_campaign(path), out, workers=2, limit=FIRST_PART, progress=False)
    partial = (out / "results.csv").read_text()
    code = main(["campaign", str(path), "--out", str(out), "--resume", "--workers", "2", "--quiet"])
    return {"path": path, "out": out, "first": first, "partial": partial, "code": code}


def test_the_first_part_recorded_exactly_its_runs(campaign):
    first = campaign["first"]
    assert (first.total, first.skipped, first.done, first.remaining) == (RUNS, 0, FIRST_PART, RUNS - FIRST_PART)
    assert campaign["partial"].count("\n") == FIRST_PART + 1


def test_resume_completes_without_redoing_or_losing_a_run(campaign):
    assert campaign["code"] == 0
    text = (campaign["out"] / "results.csv").read_text()
    assert text.startswith(campaign["partial"])          # the first part's rows untouched
    rows = read_table(campaign["out"] / "results.csv")
    ids = [row["run_id"] for row in rows]
    assert sorted(ids) == list(range(RUNS))                # each run exactly once
    first_ids = {row["run_id"] for row in rows[:FIRST_PART]}
    assert first_ids == set(range(FIRST_PART))             # limit takes the missing runs in id order


def test_the_table_holds_every_parameter_and_status(campaign):
    rows = read_table(campaign["out"] / "results.csv")
    spec_rows = load_campaign(campaign["path"]).rows()
    for row in rows:
        expected = spec_rows[row["run_id"]].values
        assert {k: row[k] for k in expected} == expected
        assert row["status"] in ("ok", "diverged")         # nothing raised
        assert row["wall_time_s"] > 0
    free_fall = [row for row in rows if row["rho_Z"] == 0.0]
    assert len(free_fall) == RUNS // 2
    for row in free_fall:
        assert row["status"] == "diverged" and row["success"] == 0
        assert row["reason"].startswith("|e_Z| > 5 m (tracking-error envelope) at t=")
        assert math.isnan(row["rmse_X"])
    finished = [row for row in rows if row["status"] == "ok"]
    assert finished and all(row["rmse_X"] >= 0 for row in finished)


def test_a_second_resume_has_nothing_to_do(campaign, capsys):
    before = (campaign["out"] / "results.csv").read_text()
    assert main(["campaign", str(campaign["path"]), "--out", str(campaign["out"]), "--resume", "--quiet",
                 "--no-plots"]) == 0
    assert "0 runs done now, 30 were already recorded, 0 remain" in capsys.readouterr().out
    assert (campaign["out"] / "results.csv").read_text() == before


def test_without_resume_or_with_another_campaign_the_folder_is_refused(campaign, capsys, tmp_path):
    assert main(["campaign", str(campaign["path"]), "--out", str(campaign["out"]), "--quiet"]) == 2
    assert "already holds 30 runs; pass --resume" in capsys.readouterr().err
    other = tmp_path / "other.json"
    other.write_text(json.dumps({**CAMPAIGN, "seed": 6}))
    assert main(["campaign", str(other), "--out", str(campaign["out"]), "--resume", "--quiet"]) == 2
    assert "are from a different campaign" in capsys.readouterr().err


def test_summary_worst_cases_and_plots(campaign):
    out = campaign["out"]
    summary = json.loads((out / "summary.json").read_text())
    assert set(summary["controllers"]) == {"adrc", "cc1", "cc2"}
    rows = read_table(out / "results.csv")
    for controller, entry in summary["controllers"].items():
        mine = [row for row in rows if row["controller"] == controller]
        assert entry["runs"] == len(mine) == 10
        assert entry["status_counts"]["diverged"] >= 5
        assert entry["success_rate"] == sum(row["success"] for row in mine) / 10
        worst = entry["worst_case"]
        assert worst["status"] == "diverged"               # diverged ranks worst
        scenario = load_scenario(out / worst["scenario_file"])
        assert scenario.faults.profiles["Z"].value == 0.0
    assert "| cc2 |" in (out / "summary.md").read_text()
    for name in ("recovery_vs_effectiveness.png", "recovery_boxplots.png", "success_map.png"):
        assert (out / name).stat().st_size > 1000


def test_replaying_a_row_reproduces_its_table_entry(campaign, tmp_path):
    rows = {row["run_id"]: row for row in read_table(campaign["out"] / "results.csv")}
    ok_id = min(i for i, row in rows.items() if row["status"] == "ok")
    for run_id in (ok_id, 0):
        assert main(["campaign", str(campaign["path"]), "--replay", str(run_id), "--out", str(tmp_path)]) in (0, 1)
        outcome = json.loads((tmp_path / f"t_run{run_id}.metrics.json").read_text())
        assert outcome["status"] == rows[run_id]["status"] and outcome["reason"] == rows[run_id]["reason"]
        if outcome["status"] == "ok":
            for channel, metrics in outcome["metrics"].items():
                assert metrics["rmse"] == rows[run_id][f"rmse_{channel}"]
                assert metrics["chattering_index"] == rows[run_id][f"chattering_index_{channel}"]
    # the exported run file replays on its own, too
    assert main(["campaign", str(tmp_path / f"t_run{ok_id}.run.json"), "--out", str(tmp_path / "again")]) == 0


def test_the_fmu_backend_flies_the_same_runs_as_the_core(tmp_path):
    # Paired on the grid: the same draws on both backends, with the fault forms only the core
    # scenario format has (intermittent, total loss), handed to the Scenario FMU whole; the FMU
    # system is built into the output folder. The co-simulation is the reference simulator's
    # sampled-data loop, so every metric must agree.
    path = tmp_path / "pair.json"
    path.write_text(json.dumps({**CAMPAIGN, "samples": 1, "duration_s": 2.0, "parameters": {
        "backend": {"grid": ["core", "fmu"]}, "controller": {"grid": ["adrc", "cc2"]},
        "fault_profile": {"grid": ["sine", "intermittent"]}, "rho_Z": {"uniform": [0.4, 0.9]},
        "rho_psi": 0.6, "fault_onset_s": 1.0, "intermittent_period_s": 0.4,
        "loss_channel": "X", "loss_start_s": 1.5, "loss_duration_s": 0.2,
        "disturbance_scale": 0.5, "initial_error_Z": 0.05, "b0_scale": 1.5}}))
    out = tmp_path / "out"
    progress = run_campaign(load_campaign(path), out, workers=2, progress=False)
    assert progress.ssp == str((out / "fmu" / "quav_ftc.ssp").resolve())
    rows = read_table(progress.table)
    assert len(rows) == 8 and all(row["status"] == "ok" for row in rows)
    by_key = {(row["backend"], row["controller"], row["fault_profile"]): row for row in rows}
    metric_columns = [c for c in rows[0] if c.startswith(("rmse", "max_abs", "recovery", "chattering"))]
    for (backend, controller, profile), row in by_key.items():
        if backend == "fmu":
            core = by_key[("core", controller, profile)]
            assert {c: row[c] for c in metric_columns} == pytest.approx(
                {c: core[c] for c in metric_columns}, rel=1e-9, abs=1e-12, nan_ok=True)


def test_ctrl_c_mid_campaign_keeps_every_finished_run(tmp_path):
    # A real interruption: SIGINT to `quav-ftc campaign` while runs are in flight.
    import signal
    import subprocess
    import sys
    import time

    path = tmp_path / "long.json"
    path.write_text(json.dumps({**CAMPAIGN, "samples": 20}))      # 120 runs: far from done when interrupted
    out = tmp_path / "out"
    table = out / "results.csv"
    process = subprocess.Popen([sys.executable, "-m", "quav_ftc.cli", "campaign", str(path), "--out", str(out),
                                "--quiet", "--no-plots"], stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    try:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and (not table.exists() or table.read_text().count("\n") < 5):
            time.sleep(0.2)
        process.send_signal(signal.SIGINT)
        _, err = process.communicate(timeout=60)
    finally:
        if process.poll() is None:
            process.kill()
    assert process.returncode == 130, err.decode()[-500:]
    kept = read_table(table)
    assert 4 <= len(kept) < 120 and len({row["run_id"] for row in kept}) == len(kept)
    before = table.read_text()
    assert main(["campaign", str(path), "--out", str(out), "--resume", "--limit", "4", "--quiet", "--no-plots"]) == 0
    assert table.read_text().startswith(before)
    rows = read_table(table)
    assert len(rows) == len(kept) + 4 and len({row["run_id"] for row in rows}) == len(rows)


def test_one_rho_policy_a_sine_fault_beyond_one_is_clipped_alike_on_both_backends(tmp_path):
    # the draw: level 0.968 with amplitude 0.2 asks for rho up to 1.168; the core clips it
    # to [0, 1] (docs/campaign.md) and so does the Scenario FMU now, so both backends fly it alike
    path = tmp_path / "clip.json"
    path.write_text(json.dumps({**CAMPAIGN, "samples": 1, "duration_s": 2.0, "parameters": {
        "backend": {"grid": ["core", "fmu"]}, "controller": "cc2", "fault_profile": "sine", "rho_Z": 0.968,
        "sine_amplitude": 0.2, "fault_onset_s": 1.0}}))
    rows = read_table(run_campaign(load_campaign(path), tmp_path / "out", workers=2, progress=False).table)
    assert [row["status"] for row in rows] == ["ok", "ok"]
    core, fmu = sorted(rows, key=lambda row: row["backend"])
    metric_columns = [c for c in rows[0] if c.startswith(("rmse", "max_abs", "recovery", "chattering"))]
    assert {c: fmu[c] for c in metric_columns} == pytest.approx({c: core[c] for c in metric_columns}, rel=1e-9,
                                                                abs=1e-12, nan_ok=True)
