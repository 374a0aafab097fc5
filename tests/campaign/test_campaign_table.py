"""The results table: append, read back exactly, survive a kill mid-row."""

import math

import pytest

from quav_ftc.campaign.spec import parse_campaign
from quav_ftc.campaign.table import COLUMNS, ResultsTable, read_table, recorded_ids


def _record(run_id, status="ok", **metrics):
    row = parse_campaign({"samples": 3, "seed": 4, "parameters": {"rho_X": {"uniform": [0, 1]}}}).rows()[run_id]
    return {"run_id": run_id, "sample": row.sample, "seed": row.seed, **row.values, "status": status,
            "reason": "" if status == "ok" else "|angle| > 1000 rad at t=0.2 s", "success": int(status == "ok"),
            "wall_time_s": 0.25, **metrics}


def test_rows_read_back_with_every_digit(tmp_path):
    path = tmp_path / "r.csv"
    with ResultsTable(path) as table:
        table.append(_record(0, recovery_time_s_X=0.1 + 0.2, rmse_Z=1e-17))
        table.append(_record(2, "diverged"))
        table.append(_record(1, recovery_time_s_X=math.inf))
    rows = read_table(path)
    assert [r["run_id"] for r in rows] == [0, 2, 1]
    assert rows[0]["recovery_time_s_X"] == 0.1 + 0.2 and rows[0]["rmse_Z"] == 1e-17
    assert rows[0]["rho_X"] == _record(0)["rho_X"]
    assert math.isnan(rows[0]["rmse_X"])            # not given = not defined
    assert rows[1]["status"] == "diverged" and rows[1]["reason"].startswith("|angle|")
    assert math.isinf(rows[2]["recovery_time_s_X"])
    assert rows[0]["fault_profile"] == "step" and rows[0]["success"] == 1
    assert recorded_ids(rows) == {0, 1, 2}
    assert path.read_text().count("run_id") == 1     # the header once


def test_reopening_appends_and_drops_a_row_cut_by_a_kill(tmp_path):
    path = tmp_path / "r.csv"
    with ResultsTable(path) as table:
        table.append(_record(0))
        table.append(_record(1))
    text = path.read_text()
    path.write_text(text[: text.rfind("\n", 0, -1) + 1] + "1,0,12345,cc2,co")   # run 1 half written
    assert recorded_ids(read_table(path)) == {0}
    with ResultsTable(path) as table:
        table.append(_record(1))
    assert [r["run_id"] for r in read_table(path)] == [0, 1]
    assert path.read_text().count("\n") == 3


def test_a_foreign_file_is_refused(tmp_path):
    path = tmp_path / "r.csv"
    path.write_text("a,b\n1,2\n")
    with pytest.raises(ValueError, match=r"r\.csv: not a campaign results table"):
        ResultsTable(path)
    with pytest.raises(ValueError, match=r"r\.csv: not a campaign results table"):
        read_table(path)
    with pytest.raises(ValueError, match="no results table here"):
        read_table(tmp_path / "none.csv")


def test_a_multi_line_reason_is_kept_on_one_line(tmp_path):
    path = tmp_path / "r.csv"
    with ResultsTable(path) as table:
        table.append({**_record(0, "failed"), "reason": "ValueError: first\nsecond, \"quoted\""})
    assert path.read_text().count("\n") == 2
    assert read_table(path)[0]["reason"] == 'ValueError: first second, "quoted"'


def test_unknown_columns_are_refused(tmp_path):
    with ResultsTable(tmp_path / "r.csv") as table:
        with pytest.raises(ValueError, match="unknown result columns"):
            table.append({"run_id": 0, "colour": "red"})
    assert len(COLUMNS) == len(set(COLUMNS))
