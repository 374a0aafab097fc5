"""Batched campaigns: the table of a campaign simulated in lockstep batches with forks equals the table of
the same campaign simulated run by run, bit for bit (forked and unforked batches alike, whatever numpy's CPU
dispatch: quav_ftc.core.jit), on a LocalCluster and on an existing Dask scheduler; --resume after a partly
recorded batch runs only the missing runs; the batches are planned as documented."""

import dataclasses
import json
import math

import pytest
from distributed import LocalCluster

from quav_ftc.campaign.batches import Batching, plan_batches
from quav_ftc.campaign.fmu_forks import fmu_fork_groups
from quav_ftc.campaign.runner import build_tasks, run_campaign
from quav_ftc.campaign.spec import load_campaign, parse_campaign
from quav_ftc.campaign.table import COLUMNS, read_table
from quav_ftc.cli import main

CAMPAIGN = {
    "version": 1, "name": "b", "base_scenario": "none", "preset": "paper",
    "duration_s": 2.5, "sample_time_s": 0.002, "samples": 3, "seed": 11,
    "metrics": {"transient_end_s": 0.5},
    "divergence": {"max_position_error_m": 5.0},
    "parameters": {
        "controller": {"grid": ["adrc", "cc1", "cc2"]},
        # 0.0: no thrust on Z from the onset, a free fall: those runs end "diverged".
        "rho_Z": {"grid": [0.0, 0.6]},
        "rho_X": {"uniform": [0.3, 1.0]},
        "fault_onset_s": {"uniform": [1.0, 1.4]},
        "fault_profile": {"choice": ["step", "ramp", "sine", "intermittent"]},
        "loss_channel": {"choice": ["none", "psi"]}, "loss_start_s": 1.8, "loss_duration_s": 0.2,
        "b0_scale": {"choice": [1.0, 1.0, 0.8]},
    },
}
RUNS = 3 * 3 * 2
#: Batches of any size: this campaign's groups (6 runs per controller) are below the default minimum.
SMALL = Batching(minimum=1)
#: Columns that differ between two runs of one campaign by construction.
TIMING = {"wall_time_s"}


def by_id(path):
    return {row["run_id"]: row for row in read_table(path)}


def assert_tables_agree(a, b, rtol=1e-9):
    assert sorted(a) == sorted(b) == list(range(RUNS))
    for run_id, row in a.items():
        other = b[run_id]
        for column in COLUMNS:
            if column in TIMING:
                continue
            x, y = row[column], other[column]
            if isinstance(x, float) and not (math.isnan(x) and math.isnan(y)):
                assert x == pytest.approx(y, rel=rtol, abs=1e-300), (run_id, column)
            elif not isinstance(x, float):
                assert x == y, (run_id, column)


@pytest.fixture(scope="module")
def tables(tmp_path_factory):
    folder = tmp_path_factory.mktemp("batched")
    path = folder / "b.json"
    path.write_text(json.dumps(CAMPAIGN))
    spec = load_campaign(path)
    scalar = run_campaign(spec, folder / "scalar", workers=2, progress=False, batching=None).table
    # batched with forks (batches of any size, so that this small campaign has some), interrupted after 7 runs
    # (a batch recorded in part) and resumed
    partial = run_campaign(spec, folder / "batched", workers=2, limit=7, progress=False, batching=SMALL)
    resumed = run_campaign(spec, folder / "batched", workers=2, resume=True, progress=False, batching=SMALL)
    run_campaign(spec, folder / "unforked", workers=2, progress=False, batching=dataclasses.replace(SMALL, fork=False))
    # the command's options
    code = main(["campaign", str(path), "--out", str(folder / "cli"), "--no-fork", "--batch-size", "4", "--quiet",
                 "--no-plots"])
    return {"path": path, "folder": folder, "scalar": by_id(scalar), "partial": partial, "resumed": resumed,
            "batched": by_id(folder / "batched" / "results.csv"), "code": code,
            "unforked": by_id(folder / "unforked" / "results.csv"), "cli": by_id(folder / "cli" / "results.csv")}


def test_the_batched_table_equals_the_scalar_table(tables):
    assert tables["resumed"].done == RUNS - 7
    assert_tables_agree(tables["scalar"], tables["batched"], rtol=0.0)  # bit for bit
    statuses = {row["status"] for row in tables["batched"].values()}
    assert statuses == {"ok", "diverged"}


def test_forked_and_unforked_batches_give_the_same_table_bit_for_bit(tables):
    assert_tables_agree(tables["batched"], tables["unforked"], rtol=0.0)
    assert tables["code"] == 0
    assert_tables_agree(tables["batched"], tables["cli"], rtol=0.0)


def test_resume_after_a_partly_recorded_batch_runs_only_the_missing_runs(tables):
    partial = tables["partial"]
    assert (partial.done, partial.remaining) == (7, RUNS - 7)
    text = (tables["folder"] / "batched" / "results.csv").read_text()
    assert text.count("\n") == RUNS + 1  # every run exactly once


def test_on_an_existing_dask_scheduler(tables, tmp_path):
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True, dashboard_address=":0") as cluster:
        run_campaign(load_campaign(tables["path"]), tmp_path / "remote", scheduler=cluster.scheduler_address,
                     progress=False, batching=SMALL)
    assert_tables_agree(tables["batched"], by_id(tmp_path / "remote" / "results.csv"), rtol=0.0)


def test_batches_are_planned_by_controller_within_size_and_spread_over_the_workers():
    spec = parse_campaign({**CAMPAIGN, "samples": 10, "parameters": {
        **CAMPAIGN["parameters"], "backend": {"grid": ["core", "fmu"]}}})
    tasks = build_tasks(spec, ssp="unused.ssp")
    units = plan_batches(tasks, Batching(size=4, minimum=1), workers=2)
    assert sorted(t.row.run_id for unit in units for t in unit) == list(range(len(tasks)))
    for unit in units:
        assert len({(t.row["controller"], t.row["backend"]) for t in unit}) == 1 and len(unit) <= 4
        if unit[0].row["backend"] == "fmu":  # a fork group (tests/campaign/test_fmu_forks.py); alone without forks
            assert [members for members, _ in fmu_fork_groups(unit)] == [list(range(len(unit)))]
    assert all(len(unit) == 1 for unit in plan_batches(tasks, Batching(size=4, minimum=1, fork=False), workers=2)
               if unit[0].row["backend"] == "fmu")
    assert all(len(unit) == 1 for unit in plan_batches(tasks, Batching(size=1), workers=2))
    # 20 core runs of one controller on 2 workers and no size limit: two batches of 10
    core = [t for t in tasks if t.row["backend"] == "core"]
    assert sorted(len(u) for u in plan_batches(core, Batching(size=1000, minimum=1), workers=2)) == [10] * 6
    # not below the minimum: one batch of 20 per controller; remainders below it (4 runs) run alone
    assert sorted(len(u) for u in plan_batches(core, Batching(size=1000, minimum=20), workers=2)) == [20] * 3
    assert sorted(len(u) for u in plan_batches(core, Batching(size=8, minimum=5), workers=2)) == [1] * 12 + [8] * 6


def test_a_bad_batch_size_is_one_line(tables, capsys):
    assert main(["campaign", str(tables["path"]), "--batch-size", "0"]) == 2
    err = capsys.readouterr().err
    assert "--batch-size" in err and len(err.strip().splitlines()) == 1
