"""``quav-ftc build`` and ``quav-ftc simulate`` from the command line."""

from __future__ import annotations

import csv
import dataclasses
import json
import math

import numpy as np
import pytest

from quav_ftc.cli import main
from quav_ftc.core.metrics import run_metrics
from quav_ftc.core.scenario import paper_scenario
from quav_ftc.core.simulator import simulate


def test_simulate_writes_results_metrics_and_run_record(quadrotor_ssp, tmp_path, capsys):
    out = tmp_path / "run"
    status = main(["simulate", str(quadrotor_ssp), "--parameter-set", "adrc", "--stop-time", "6", "--out", str(out),
                   "--no-figures", "--no-progress"])
    assert status == 0
    assert "ok: 6000 steps of 0.001 s (gauss-seidel, order Scenario -> Controller -> Plant)" in capsys.readouterr().out
    with open(out / "results.csv") as handle:
        rows = list(csv.reader(handle))
    assert rows[0][:2] == ["time", "Scenario.X_ref"] and "Plant.psi_dot" in rows[0] and "Controller.Z3_psi" in rows[0]
    assert len(rows) == 6002 and float(rows[-1][0]) == 6.0
    metrics = json.loads((out / "metrics.json").read_text())
    assert set(metrics) == {"constant"} and set(metrics["constant"]) == {"adrc"}
    # the metrics of reproduce, from the reference simulator's run of the same scenario
    scenario = dataclasses.replace(paper_scenario("constant"), duration=6.0)
    expected = run_metrics(simulate(scenario, "paper", "adrc"), scenario)
    for channel, values in metrics["constant"]["adrc"].items():
        for name, value in values.items():
            if name == "eso_estimation_error":
                assert value is None  # the FMUs do not give the ESO inputs the true Z3 needs
            elif value is None:
                assert expected[channel][name] is None or not math.isfinite(expected[channel][name])
            else:
                assert value == pytest.approx(expected[channel][name], rel=1e-12, abs=1e-15), (channel, name)
    assert metrics["constant"]["adrc"]["Z"]["rmse"] > 0
    record = json.loads((out / "run.json").read_text())
    assert record["parameter_sets"] == ["adrc"] and record["algorithm"] == "gauss-seidel" and record["status"] == "ok"
    assert "constant" in (out / "metrics.md").read_text()
    written = np.loadtxt(out / "results.csv", delimiter=",", skiprows=1)
    assert written.shape == (6001, len(rows[0]))


def test_simulate_reports_user_mistakes_on_one_line(quadrotor_ssp, tmp_path, capsys):
    assert main(["simulate", str(quadrotor_ssp), "--parameter-set", "cc3", "--out", str(tmp_path)]) == 2
    error = capsys.readouterr().err
    assert "quav-ftc simulate: error:" in error and "no parameter set 'cc3'" in error and "time_varying" in error
    assert main(["simulate", str(tmp_path / "none.ssp"), "--out", str(tmp_path)]) == 2
    assert "none.ssp: no such file" in capsys.readouterr().err
    assert main(["simulate", str(quadrotor_ssp), "--step", "-1", "--out", str(tmp_path)]) == 2
    assert "--step must be a positive number" in capsys.readouterr().err
    assert main(["simulate", str(quadrotor_ssp), "--stop-time", "0.0105", "--out", str(tmp_path), "--no-progress"]) == 2
    assert "whole number of steps" in capsys.readouterr().err


def test_build_refuses_a_file_as_output_folder(tmp_path, capsys):
    target = tmp_path / "file"
    target.write_text("x")
    assert main(["build", "--out", str(target)]) == 2
    assert "exists and is not a folder" in capsys.readouterr().err


def test_build_writes_fmus_and_archive(tmp_path, capsys):
    assert main(["build", "--out", str(tmp_path / "b")]) == 0
    assert (tmp_path / "b" / "quav_ftc.ssp").is_file()
    assert sorted(p.name for p in (tmp_path / "b" / "fmus").iterdir()) == [
        "FaultTolerantController.fmu", "QuadrotorPlant.fmu", "Scenario.fmu"]
