"""The fault benchmark: its intervals, per-run numbers, campaign rows, a pinned short seeded Monte Carlo
run, and the ``quav-ftc benchmark`` command (outputs, bad input, Ctrl-C)."""

import csv
import json
import math

import numpy as np
import pytest

from quav_ftc.campaign import benchmark
from quav_ftc.campaign.benchmark import (
    BENCHMARK_DIR,
    bootstrap_mean_interval,
    load_benchmark,
    shipped_campaigns,
    summarise,
    wilson_interval,
)
from quav_ftc.campaign.execute import BackendUnavailable, RunTask, execute_run, simulate_task
from quav_ftc.campaign.fault_metrics import fault_columns
from quav_ftc.campaign.rows import HOVER_THRUST, base_scenario, row_scenario
from quav_ftc.campaign.runner import build_tasks
from quav_ftc.campaign.spec import SuccessCriterion, parse_campaign
from quav_ftc.cli import main
from quav_ftc.core.metrics import MetricSettings
from quav_ftc.core.result import SimulationResult

PINNED = {"version": 1, "name": "pinned", "base_scenario": "../../scenarios/benchmark_helix.json", "preset": "rotors",
          "duration_s": 8.0, "samples": 3, "seed": 4,
          "metrics": {"transient_end_s": 1.0}, "success": {"channels": ["Z"], "max_recovery_time_s": 3.0},
          "parameters": {"controller": {"grid": ["adrc", "cc2"]}, "rotor_fault": "effectiveness",
                         "rotor": {"choice": [1, 2, 3, 4]}, "rotor_severity": {"uniform": [0.3, 1.0]},
                         "fault_onset_s": 2.0, "wind_w20_m_s": 5.0, "wind_drag_rate": 0.1,
                         "noise_position_density": 3e-5, "noise_attitude_density": 5e-5}}


def _spec(data=PINNED):
    return parse_campaign(json.loads(json.dumps(data)), source="pinned.json", base_dir=str(BENCHMARK_DIR))


def test_wilson_interval_matches_the_textbook_values():
    assert wilson_interval(0, 10) == pytest.approx((0.0, 0.2775), abs=1e-4)
    assert wilson_interval(5, 10) == pytest.approx((0.2366, 0.7634), abs=1e-4)
    assert wilson_interval(10, 10) == pytest.approx((0.7225, 1.0), abs=1e-4)
    assert all(math.isnan(v) for v in wilson_interval(0, 0))


def test_bootstrap_interval_is_seeded_and_close_to_the_t_interval_for_normal_data():
    data = np.random.default_rng(1).normal(3.0, 2.0, 400)
    mean, low, high = bootstrap_mean_interval(data)
    assert (mean, low, high) == bootstrap_mean_interval(data)
    half = 1.966 * data.std(ddof=1) / math.sqrt(data.size)
    assert low == pytest.approx(mean - half, abs=0.05) and high == pytest.approx(mean + half, abs=0.05)


def _result(z, theta=None, status="ok", dt=0.1):
    n = len(z)
    state = np.zeros((n, 12))
    state[:, 2] = z
    if theta is not None:
        state[:, 3] = theta
    reference = np.zeros((n, 6))
    reference[:, 2] = 2.0
    empty = np.zeros((n, 6))
    return SimulationResult(t=np.arange(n) * dt, state=state, reference=reference, control=np.zeros((n, 7)),
                            effectiveness=empty, disturbance=empty, eso=np.zeros((n, 6, 3)),
                            total_disturbance=empty, status=status)


def test_fault_columns_recovery_time_crash_and_final_mae():
    z = np.full(101, 2.0)  # 10 s at 0.1 s
    z[30:42] = 1.2  # 0.8 m low from 3 s to 4.1 s
    columns = fault_columns(_result(z), onset=2.0)
    assert columns["time_to_recover_s"] == pytest.approx(4.2 - 2.0)
    assert columns["altitude_mae_final_m"] == 0.0 and columns["crashed"] == 0
    z[-1] = 1.0
    assert fault_columns(_result(z), onset=2.0)["time_to_recover_s"] == math.inf
    assert fault_columns(_result(np.full(101, 2.0)), onset=2.0)["time_to_recover_s"] == 0.0
    below = np.full(101, 2.0)
    below[60] = -0.1
    assert fault_columns(_result(below), 2.0) == {"altitude_mae_final_m": None, "crashed": 1, "time_to_recover_s": None}
    tipped = np.zeros(101)
    tipped[70] = 1.6
    assert fault_columns(_result(np.full(101, 2.0), tipped), 2.0)["crashed"] == 1
    assert fault_columns(_result(np.full(101, 2.0), status="diverged"), 2.0)["crashed"] == 1
    assert fault_columns(_result(np.full(101, 2.0)), 2.0, envelope_exit="|e_Z| > 10 m")["crashed"] == 1


def test_campaign_rows_make_rotor_sensor_noise_and_wind_faults():
    data = json.loads(json.dumps(PINNED))
    data["parameters"].update({"rotor_fault": "stuck", "rotor": 3, "rotor_severity": 0.25,
                               "rotor_fault_duration_s": 1.5,
                               "sensor_fault": "delay", "sensor_state": "phi", "sensor_value": 7})
    spec = _spec(data)
    row = spec.rows()[0]
    scenario = row_scenario(base_scenario(spec), row)
    (fault,) = scenario.rotor_faults.faults
    assert (fault.rotor, fault.type, fault.onset, fault.end) == (3, "stuck", 2.0, 3.5)
    assert fault.thrust == pytest.approx(0.75 * HOVER_THRUST)
    kinds = [(f.state, f.type, f.value) for f in scenario.sensors.faults]
    assert kinds[0] == ("phi", "delay", 7)
    assert [k[0] for k in kinds[1:]] == ["X", "Y", "Z", "theta", "phi", "psi"]
    assert scenario.sensors.seed == row.seed and scenario.wind.seed == row.seed
    assert scenario.wind.w20 == 5.0 and scenario.wind.drag_rate == 0.1
    # The default row: no rotor fault, no sensors, no wind (an ordinary campaign is unchanged).
    plain = row_scenario(base_scenario(spec), spec.rows()[0].__class__(0, 0, 0, {**row.values, "rotor_fault": "none",
                                                                                "sensor_fault": "none",
                                                                                "noise_position_density": 0.0,
                                                                                "noise_attitude_density": 0.0,
                                                                                "wind_w20_m_s": 0.0}))
    assert not plain.rotor_faults.faults and not plain.sensors.faults and plain.wind is None


def test_the_fmu_backend_takes_benchmark_rows_and_needs_only_the_archive():
    # the FMUs model the rotors coupling, rotor and sensor faults, noise and wind (tests/fmus/test_fmu_rotors.py
    # runs such a row on them against the core); without the .ssp the backend refuses in one line
    spec = _spec()
    task = build_tasks(spec)[0]
    fmu = RunTask(row=task.row.__class__(0, 0, 0, {**task.row.values, "backend": "fmu"}), scenario=task.scenario,
                  preset=task.preset, criterion=SuccessCriterion(), metric_settings=MetricSettings())
    with pytest.raises(BackendUnavailable, match="backend 'fmu' needs the .ssp archive of the FMU system"):
        simulate_task(fmu)


def test_pinned_short_seeded_monte_carlo_run():
    records = [execute_run(task) for task in build_tasks(_spec())]
    got = [(r["controller"], r["rotor"], r["status"], r["crashed"], r["altitude_mae_final_m"], r["time_to_recover_s"])
           for r in records]
    expected = [
        ("adrc", 1, "ok", 0, 0.003487800731734622, 0.0),
        ("cc2", 1, "ok", 0, 0.0010696520540010813, 0.0),
        ("adrc", 4, "diverged", 1, None, None),
        ("cc2", 4, "ok", 1, None, None),
        ("adrc", 1, "diverged", 1, None, None),
        ("cc2", 1, "diverged", 1, None, None),
    ]
    assert [g[:4] for g in got] == [e[:4] for e in expected]
    for g, e in zip(got, expected):
        assert g[4] == (None if e[4] is None else pytest.approx(e[4], rel=1e-6))
        assert g[5] == e[5]
    assert [r["rotor_severity"] for r in records[::2]] == pytest.approx([0.48237606901917907, 0.571961213900623,
                                                                          0.9186563094044531])
    rows = [{**r, "altitude_mae_final_m": math.nan if r["altitude_mae_final_m"] is None else r["altitude_mae_final_m"],
             "time_to_recover_s": math.nan if r["time_to_recover_s"] is None else r["time_to_recover_s"]}
            for r in records]
    summary = {s["controller"]: s for s in summarise({"pinned": rows})}
    assert (summary["adrc"]["runs"], summary["adrc"]["recovered"], summary["adrc"]["crashed"]) == (3, 1, 2)
    assert summary["cc2"]["recovery_rate"] == pytest.approx(1 / 3)
    assert summary["cc2"]["mae_m"] == pytest.approx(0.0010696520540010813, rel=1e-6)


def test_the_shipped_benchmark_loads_and_names_its_campaigns():
    specs = load_benchmark(None)
    assert [s.name for s in specs] == ["rotors", "sensor_bias", "sensor_delay", "sensor_frozen"]
    assert [p.name for p in shipped_campaigns()] == [f"{s.name}.json" for s in specs]
    assert all(s.preset == "rotors" for s in specs)
    assert [s.samples for s in load_benchmark(None, samples=2)] == [2] * 4
    with pytest.raises(ValueError, match="samples must be at least 1"):
        load_benchmark(None, samples=0)


def test_benchmark_command_writes_its_table_and_plot(tmp_path, capsys):
    data = json.loads(json.dumps(PINNED))
    data.update(name="tiny", duration_s=6.0, samples=2)
    data["base_scenario"] = str(BENCHMARK_DIR.parent.parent / "scenarios" / "benchmark_helix.json")
    data["parameters"]["controller"] = {"grid": ["adrc", "cc1", "cc2"]}
    path = tmp_path / "tiny.json"
    path.write_text(json.dumps(data))
    out = tmp_path / "out"
    assert main(["benchmark", str(path), "--out", str(out), "--workers", "1", "--quiet"]) == 0
    text = capsys.readouterr().out
    assert "tiny / rotor effectiveness / cc2: 2 runs" in text
    with (out / "benchmark.csv").open() as f:
        rows = list(csv.DictReader(f))
    assert [r["controller"] for r in rows] == ["adrc", "cc1", "cc2"] and all(r["runs"] == "2" for r in rows)
    assert "recovery rate [95 % CI]" in (out / "benchmark.md").read_text()
    assert (out / "recovery_vs_severity.png").stat().st_size > 10_000
    assert len((out / "tiny" / "results.csv").read_text().splitlines()) == 7
    # A second call without --resume is refused in one line (the campaign machinery's rule).
    assert main(["benchmark", str(path), "--out", str(out), "--workers", "1", "--quiet"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("quav-ftc benchmark: error: ") and "--resume" in err and err.count("\n") == 1


def test_a_bad_benchmark_file_is_one_line(tmp_path, capsys):
    path = tmp_path / "bad.json"
    path.write_text(json.dumps({**PINNED, "parameters": {"rotor_fault": "wobble"}}))
    assert main(["benchmark", str(path), "--out", str(tmp_path / "o"), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "bad.json: parameters.rotor_fault: 'wobble' is not one of" in err and err.count("\n") == 1


def test_ctrl_c_is_interrupted_exit_130(monkeypatch, capsys):
    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(benchmark, "run_campaign", interrupted)
    assert main(["benchmark", "--samples", "1", "--quiet"]) == 130
    assert capsys.readouterr().err == "quav-ftc benchmark: interrupted\n"
