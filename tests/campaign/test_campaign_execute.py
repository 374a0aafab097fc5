"""One run as a worker executes it: statuses, reasons, metrics, success."""

import dataclasses
import math

import numpy as np
import pytest

from quav_ftc.campaign.execute import (
    BackendUnavailable,
    RunTask,
    envelope_violation,
    execute_run,
    is_success,
    require_backend,
)
from quav_ftc.campaign.rows import row_scenario
from quav_ftc.campaign.spec import DivergenceBounds, SuccessCriterion, parse_campaign
from quav_ftc.core.metrics import MetricSettings
from quav_ftc.core.params import PlantParameters
from quav_ftc.core.presets import get_preset
from quav_ftc.core.result import SimulationResult
from quav_ftc.core.scenario_file import paper_scenario


def _task(preset=None, **values):
    row = parse_campaign({"samples": 1, "seed": 0, "parameters": values}).rows()[0]
    base = dataclasses.replace(paper_scenario("none"), duration=2.0, sample_time=0.002)
    return RunTask(row=row, scenario=row_scenario(base, row), preset=preset or get_preset("paper"),
                   criterion=SuccessCriterion(max_recovery_time_s=0.5, channels=("Z",)),
                   metric_settings=MetricSettings(transient_end=0.5))


def test_a_finished_run_has_its_metrics_and_never_recovered_is_inf():
    record = execute_run(_task(controller="cc2", fault_onset_s=1.0, rho_Z=0.5))
    assert record["status"] == "ok" and record["reason"] == ""
    assert record["rmse_X"] > 0 and math.isfinite(record["chattering_index_psi"])
    assert record["recovery_time_s_Z"] is not None
    assert record["wall_time_s"] > 0
    no_fault = execute_run(_task(controller="cc2"))
    assert no_fault["recovery_time_s_Z"] is None and no_fault["rmse_post_fault_Z"] is None
    assert no_fault["success"] == 1


def test_a_channel_without_thrust_diverges_with_the_envelope_as_reason():
    # rho_Z = 0 from 0.5 s: nothing holds the altitude up, it falls freely (g t^2 / 2 > 5 m by
    # t = 1.5 s), whatever the controller does.
    for controller in ("adrc", "cc1", "cc2"):
        task = dataclasses.replace(_task(controller=controller, fault_onset_s=0.5, rho_Z=0.0),
                                   divergence=DivergenceBounds(max_position_error_m=5.0))
        record = execute_run(task)
        assert record["status"] == "diverged", controller
        assert record["reason"].startswith("|e_Z| > 5 m (tracking-error envelope) at t=1.")
        assert record["success"] == 0 and "rmse_X" not in record


def test_envelope_violation_names_the_first_channel_out():
    t = np.arange(5) * 0.1
    state = np.zeros((5, 12))
    state[3:, 5] = math.radians(100.0)        # psi out at t = 0.3
    state[4, 0] = 20.0                        # X out later
    result = SimulationResult(t=t, state=state, reference=np.zeros((5, 6)), control=np.zeros((5, 7)),
                              effectiveness=np.ones((5, 6)), disturbance=np.zeros((5, 6)),
                              eso=np.zeros((5, 6, 3)), total_disturbance=np.zeros((5, 6)))
    assert envelope_violation(result, DivergenceBounds()) == "|e_psi| > 90 deg (tracking-error envelope) at t=0.300 s"
    assert envelope_violation(result, DivergenceBounds(max_attitude_error_deg=120.0)).startswith("|e_X| > 10 m")
    assert envelope_violation(result, DivergenceBounds(30.0, 120.0)) == ""


def test_an_exception_becomes_a_failed_run():
    bad = dataclasses.replace(get_preset("paper"), plant=PlantParameters(M=-1.0))
    record = execute_run(_task(preset=bad))
    assert record["status"] == "failed" and record["reason"].startswith("ValueError: ")
    fmu = execute_run(_task(backend="fmu"))           # no archive given
    assert fmu["status"] == "failed" and "backend 'fmu' needs the .ssp archive" in fmu["reason"]


def test_backend_check():
    require_backend("core")
    require_backend("fmu")
    with pytest.raises(BackendUnavailable, match="unknown backend 'ode'"):
        require_backend("ode")


@pytest.mark.parametrize("record, expected", [
    ({"status": "ok", "recovery_time_s_Z": 0.5}, True),
    ({"status": "ok", "recovery_time_s_Z": 0.51}, False),
    ({"status": "ok", "recovery_time_s_Z": math.inf}, False),
    ({"status": "ok", "recovery_time_s_Z": None}, True),          # no fault: nothing to recover from
    ({"status": "diverged", "recovery_time_s_Z": None}, False),
    ({"status": "failed"}, False),
])
def test_success_criterion(record, expected):
    assert is_success(record, SuccessCriterion(max_recovery_time_s=0.5, channels=("Z",))) is expected


def test_relative_recovery_is_undefined_not_never_for_a_fault_at_the_start():
    record = execute_run(_task(controller="cc2", fault_onset_s=0.0, rho_X=0.5))
    assert record["status"] == "ok"
    assert all(record[f"recovery_time_relative_s_{c}"] is None for c in ("X", "Y", "Z", "theta", "phi", "psi"))
    assert record["recovery_time_s_X"] is not None
