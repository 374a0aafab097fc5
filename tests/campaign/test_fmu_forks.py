"""Forks of the campaign's fmu runs (quav_ftc.campaign.fmu_forks): a group's prefix co-simulated once, each run
continued from its snapshot, equals the unforked run bit for bit (FMI 2.0 and FMI 3.0 archives; a constant and a
time-varying fault, a run diverging after the fork, a group of 3); the groups follow quav_ftc.core.forks' rule;
the campaign plans fork groups as units of work, --no-fork turns them off, the table is unchanged and --resume
runs only the missing runs."""

import dataclasses
import json
import math

import numpy as np
import pytest

from quav_ftc.campaign.batches import Batching, execute_batch, plan_batches
from quav_ftc.campaign.execute import execute_run
from quav_ftc.campaign.fmu_forks import fmu_fork_groups, simulate_group
from quav_ftc.campaign.runner import build_tasks, run_campaign
from quav_ftc.campaign.spec import load_campaign, parse_campaign
from quav_ftc.campaign.table import COLUMNS, read_table
from quav_ftc.system.run import run_overrides, run_ssp

ONSET = 0.6
#: Three fmu runs of one prefix: a constant (step) fault, a time-varying (sine) one, and a total loss of Z thrust
#: (a free fall: the run leaves the envelope after the fork).
CAMPAIGN = {
    "version": 1, "name": "f", "base_scenario": "none", "preset": "paper",
    "duration_s": 1.2, "sample_time_s": 0.001, "samples": 1, "seed": 3,
    "metrics": {"transient_end_s": 0.2},
    "divergence": {"max_position_error_m": 1.0},
    "parameters": {
        "backend": "fmu", "controller": "cc2", "fault_onset_s": ONSET,
        "fault_profile": {"grid": ["step", "sine"]}, "rho_Z": {"grid": [0.7, 0.0]},
        "sine_amplitude": 0.2, "sine_rate_rad_s": 20.0,
    },
}
#: samples t_k < ONSET - 2e-9 at 1 ms (quav_ftc.core.forks)
K = 600
TIMING = {"wall_time_s"}


def _tasks(ssp, **changes):
    spec = parse_campaign({**CAMPAIGN, "parameters": {**CAMPAIGN["parameters"], **changes}})
    return build_tasks(spec, ssp=str(ssp))


def _group_of_three(ssp):
    tasks = _tasks(ssp)
    by_case = {(t.row["fault_profile"], t.row["rho_Z"]): t for t in tasks}
    return [by_case["step", 0.7], by_case["sine", 0.7], by_case["step", 0.0]]


def _unforked(task):
    return run_ssp(task.ssp, overrides=run_overrides(task.scenario, task.preset, task.row["controller"]),
                   stop_time=task.scenario.duration, step_size=task.scenario.sample_time).result


def _assert_results_equal(forked, unforked):
    for f in dataclasses.fields(unforked):
        a, b = getattr(forked, f.name), getattr(unforked, f.name)
        if isinstance(b, np.ndarray):
            np.testing.assert_array_equal(a, b, err_msg=f.name)
        elif f.name == "meta":
            ignored = {"cosim_wall_time_s", "cosim_resumed_at"}
            assert {k: v for k, v in a.items() if k not in ignored} == \
                   {k: v for k, v in b.items() if k not in ignored}
        else:
            assert a == b, f.name


def _assert_records_equal(a, b):
    for column in COLUMNS:
        if column in TIMING:
            continue
        x, y = a.get(column), b.get(column)
        if isinstance(x, float) and math.isnan(x):
            assert isinstance(y, float) and math.isnan(y), column
        else:
            assert x == y, (a["run_id"], column, x, y)


@pytest.mark.parametrize("archive", ["quadrotor_ssp", "fmi3_ssp"])
def test_forked_runs_are_the_unforked_runs_bit_for_bit(archive, request):
    ssp = request.getfixturevalue(archive)
    tasks = _group_of_three(ssp)
    assert fmu_fork_groups(tasks) == [([0, 1, 2], K)]
    outcomes = list(simulate_group(tasks, K))
    assert len(outcomes) == 3
    for task, (forked, wall) in zip(tasks, outcomes):
        assert forked.meta["cosim_resumed_at"] == K and wall > 0
        unforked = _unforked(task)
        assert "cosim_resumed_at" not in unforked.meta
        _assert_results_equal(forked, unforked)
    # the faults act after the fork: the runs differ there, and the free fall leaves the envelope
    states = [forked.state for forked, _ in outcomes]
    assert np.array_equal(states[0][:K + 1], states[2][:K + 1]) and not np.array_equal(states[0], states[2])
    records = execute_batch(tasks)
    assert [r["status"] for r in records] == ["ok", "ok", "diverged"]
    for task, record in zip(tasks, records):
        _assert_records_equal(record, execute_run(task))


def test_fork_groups_follow_the_core_rule(quadrotor_ssp):
    tasks = _tasks(quadrotor_ssp, fault_onset_s={"grid": [0.6, 0.9]}, controller={"grid": ["cc2", "adrc"]},
                   initial_error_Z={"grid": [0.0, 0.01]})
    groups = fmu_fork_groups(tasks)
    assert sorted(i for members, _ in groups for i in members) == list(range(len(tasks)))
    for members, shared in groups:
        keys = {(tasks[i].row["controller"], tasks[i].row["initial_error_Z"]) for i in members}
        assert len(keys) == 1 and len(members) == 8  # 2 onsets x 2 profiles x 2 levels of Z
        assert shared == K  # the earlier onset
    # another archive shares nothing; a group of one does not fork
    other = [dataclasses.replace(tasks[0], ssp="another.ssp"), *tasks[1:]]
    assert ([0], 0) in fmu_fork_groups(other)
    # runs that differ in their labels only share every sample: they fork before the last step
    twins = _tasks(quadrotor_ssp, fault_profile="step", rho_Z=0.7, initial_error_X={"grid": [0.0, 0.0]})
    assert fmu_fork_groups(twins) == [([0, 1], twins[0].scenario.sample_count - 2)]


def test_fork_groups_are_units_of_work_cut_over_the_workers(quadrotor_ssp):
    tasks = _tasks(quadrotor_ssp, fault_onset_s={"grid": [0.6, 0.9]}, controller={"grid": ["cc2", "adrc"]})
    core = build_tasks(parse_campaign({**CAMPAIGN, "parameters": {**CAMPAIGN["parameters"], "backend": "core"}}))
    mixed = tasks + core
    units = plan_batches(mixed, Batching(minimum=1), workers=2)
    assert sorted(t.row.run_id for u in units for t in u) == sorted(t.row.run_id for t in mixed)
    fmu = [u for u in units if u[0].row["backend"] == "fmu"]
    assert sorted(len(u) for u in fmu) == [4] * 4  # two groups of 8 runs, each in halves for 2 workers
    assert all(len({t.row["controller"] for t in u}) == 1 for u in fmu)
    # the core units are what they were without the fmu runs
    core_units = [[t.row.run_id for t in u] for u in units if u[0].row["backend"] == "core"]
    assert core_units == [[t.row.run_id for t in u] for u in plan_batches(core, Batching(minimum=1), workers=2)]
    assert sorted(len(u) for u in plan_batches(tasks, Batching(), workers=1)) == [8, 8]
    assert sorted(len(u) for u in plan_batches(tasks, Batching(size=3), workers=1)) == [2, 2, 3, 3, 3, 3]
    # --no-fork, and batches of one: every fmu run alone
    for batching in (Batching(fork=False), Batching(size=1)):
        assert all(len(u) == 1 for u in plan_batches(tasks, batching, workers=2))


def test_the_campaign_table_is_the_unforked_one_and_resumes(quadrotor_ssp, tmp_path):
    path = tmp_path / "f.json"
    path.write_text(json.dumps({**CAMPAIGN, "ssp": str(quadrotor_ssp), "parameters": {
        **CAMPAIGN["parameters"], "initial_error_Z": {"grid": [0.0, 0.01]}}}))
    spec = load_campaign(path)
    partial = run_campaign(spec, tmp_path / "forked", workers=2, limit=3, progress=False)
    resumed = run_campaign(spec, tmp_path / "forked", workers=2, resume=True, progress=False)
    run_campaign(spec, tmp_path / "unforked", workers=2, progress=False, batching=Batching(fork=False))
    assert (partial.done, resumed.skipped, resumed.done) == (3, 3, 5)
    forked = {row["run_id"]: row for row in read_table(tmp_path / "forked" / "results.csv")}
    unforked = {row["run_id"]: row for row in read_table(tmp_path / "unforked" / "results.csv")}
    assert sorted(forked) == sorted(unforked) == list(range(8))
    for run_id, row in forked.items():
        _assert_records_equal(row, unforked[run_id])
    assert {row["status"] for row in forked.values()} == {"ok", "diverged"}
