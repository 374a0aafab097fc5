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
from quav_ftc.core.scenario_file import paper_scenario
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
    assert_same_metrics(metrics["constant"]["adrc"], expected)
    assert metrics["constant"]["adrc"]["Z"]["rmse"] > 0
    # the true total disturbance from the Controller's eso_input outputs: the ESO error is defined
    assert metrics["constant"]["adrc"]["Z"]["eso_estimation_error"] > 0
    record = json.loads((out / "run.json").read_text())
    assert record["parameter_sets"] == ["adrc"] and record["algorithm"] == "gauss-seidel" and record["status"] == "ok"
    assert "constant" in (out / "metrics.md").read_text()
    written = np.loadtxt(out / "results.csv", delimiter=",", skiprows=1)
    assert written.shape == (6001, len(rows[0]))


def assert_same_metrics(metrics: dict, expected: dict) -> None:
    """Every metric of every channel equal (JSON null where the reference's is None or not finite)."""
    assert set(metrics) == set(expected)
    for channel, values in metrics.items():
        assert set(values) == set(expected[channel]), channel
        for name, value in values.items():
            reference = expected[channel][name]
            if value is None:
                assert reference is None or not math.isfinite(reference), (channel, name, reference)
            else:
                assert value == pytest.approx(reference, rel=1e-12, abs=1e-15), (channel, name)


def short_custom_scenario(duration=4.0):
    """A scenario outside the Scenario FMU's numeric parameters: a ramp on Z and an intermittent
    fault on X from 2 s, a total loss of psi, the disturbance window at 1-2 s."""
    from quav_ftc.core.scenario_file import scenario_from_dict

    document = paper_scenario("constant").to_dict()
    document.update(name="custom_ramp", duration=duration)
    document["disturbances"].update(start=1.0, end=2.0)
    document["faults"] = {"onset": 2.0, "profiles": {
        "Z": {"type": "ramp", "value": 0.6, "duration": 0.5},
        "X": {"type": "intermittent", "value": 0.5, "period": 0.4, "duty": 0.5}},
        "losses": [{"channel": "psi", "start": 3.0, "end": 3.2}]}
    return scenario_from_dict(document, "test")


def test_a_scenario_json_run_is_measured_on_its_own_scenario(quadrotor_ssp, tmp_path):
    # The bug: a scenario_json run was filed as paper_constant with the 25 s onset, so its
    # post-fault metrics were null in a short run. The metrics must use the scenario that ran.
    from quav_ftc.fmus.parameters import scenario_json_parameters
    from quav_ftc.paper.simulate import simulate_ssp_file, write_outputs

    scenario = short_custom_scenario()
    overrides = {f"Scenario.{k}": v for k, v in scenario_json_parameters(scenario).items()}
    outcome = simulate_ssp_file(quadrotor_ssp, ["cc1"], stop_time=scenario.duration, overrides=overrides)
    assert outcome.fault_case == "custom_ramp" and outcome.scenario.fault_onset == 2.0
    write_outputs(tmp_path, outcome, figures=False)
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    assert list(metrics) == ["custom_ramp"]
    expected = run_metrics(simulate(scenario, "paper", "cc1"), scenario)
    assert_same_metrics(metrics["custom_ramp"]["cc1"], expected)
    assert metrics["custom_ramp"]["cc1"]["Z"]["max_abs_error_post_fault"] > 0


def test_simulate_metrics_equal_reproduce_metrics_for_the_same_run(quadrotor_ssp, tmp_path, capsys):
    # Every metric, eso_estimation_error included, as `quav-ftc reproduce --scenario` computes it
    # on the core reference simulator.
    path = tmp_path / "custom.json"
    from quav_ftc.core.scenario_file import save_scenario

    save_scenario(short_custom_scenario(6.0), path)
    assert main(["simulate", str(quadrotor_ssp), "--scenario", str(path), "--parameter-set", "adrc",
                 "--out", str(tmp_path / "sim"), "--no-progress"]) == 0
    assert main(["reproduce", "--scenario", str(path), "--controller", "adrc", "--out", str(tmp_path / "rep"),
                 "--no-figures", "--no-progress", "--jobs", "1"]) == 0
    simulated = json.loads((tmp_path / "sim" / "metrics.json").read_text())
    reproduced = json.loads((tmp_path / "rep" / "metrics.json").read_text())
    assert list(simulated) == list(reproduced) == ["custom_ramp"]
    assert_same_metrics(simulated["custom_ramp"]["adrc"], reproduced["custom_ramp"]["adrc"])
    assert simulated["custom_ramp"]["adrc"]["Z"]["eso_estimation_error"] > 0
    assert simulated["custom_ramp"]["adrc"]["Z"]["recovery_time_s"] is not None
    # the figures of the run, the ESO error and the fault's effectiveness included
    figures = {p.name for p in (tmp_path / "sim" / "figures").iterdir()}
    assert {"custom_ramp_eso_error.png", "custom_ramp_effectiveness.png", "custom_ramp_response_Z.png"} <= figures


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
