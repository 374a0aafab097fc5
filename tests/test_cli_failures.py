"""The commands' two failures that are nobody's mistake, each one line: a Ctrl-C ("interrupted",
exit status 130; sent to the whole process group as a terminal does, while the workers of Dask or
reproduce's process pool are busy) and a full disk (exit 2, saying what was kept)."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

CAMPAIGN = {"version": 1, "name": "interrupt", "base_scenario": "none", "preset": "paper", "duration_s": 50.0,
            "sample_time_s": 0.001, "samples": 10, "seed": 1, "parameters": {"controller": {"grid": ["adrc", "cc2"]}}}


def _interrupt_when(argv, cwd: Path, ready, timeout: float = 120.0) -> subprocess.CompletedProcess:
    quav = Path(sys.executable).parent / "quav-ftc"
    process = subprocess.Popen([str(quav), *argv], cwd=cwd, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                               text=True, start_new_session=True)
    deadline = time.monotonic() + timeout
    while not ready() and process.poll() is None and time.monotonic() < deadline:
        time.sleep(0.2)
    assert process.poll() is None, "the command ended before it could be interrupted"
    os.killpg(process.pid, signal.SIGINT)
    out, err = process.communicate(timeout=120)
    return subprocess.CompletedProcess(argv, process.returncode, out, err)


def test_ctrl_c_during_a_campaign_is_one_line_and_loses_no_recorded_run(tmp_path):
    (tmp_path / "c.json").write_text(json.dumps(CAMPAIGN))
    table = tmp_path / "out" / "results.csv"
    result = _interrupt_when(["campaign", "c.json", "--out", "out", "--quiet", "--no-plots"], tmp_path,
                             lambda: table.is_file() and len(table.read_text().splitlines()) >= 2)
    assert result.returncode == 130
    assert result.stderr.strip().splitlines() == ["quav-ftc campaign: interrupted"]
    rows = table.read_text().splitlines()[1:]
    assert rows and len({row.split(",")[0] for row in rows}) == len(rows)


def test_ctrl_c_during_reproduce_is_one_line(tmp_path):
    started = time.monotonic()
    result = _interrupt_when(["reproduce", "--quick", "--out", "out", "--no-progress", "--no-figures"], tmp_path,
                             lambda: time.monotonic() - started > 4.0)
    if result.returncode == 0:
        pytest.skip("reproduce --quick finished within 4 s on this machine; nothing was left to interrupt")
    assert result.returncode == 130
    assert result.stderr.strip().splitlines() == ["quav-ftc reproduce: interrupted"]


@pytest.mark.parametrize("command", ["reproduce", "campaign"])
def test_a_full_disk_is_one_line_saying_what_was_kept(command, tmp_path, capsys, monkeypatch):
    from quav_ftc import cli

    def no_space(*args, **kwargs):
        raise OSError(28, "No space left on device", str(tmp_path / "out" / "results.csv"))

    module = cli.importlib.import_module(f"quav_ftc.cli.{command}")
    monkeypatch.setattr(module, "run", no_space)
    (tmp_path / "c.json").write_text(json.dumps(CAMPAIGN))
    argv = {"reproduce": ["reproduce", "--quick", "--out", str(tmp_path / "out")],
            "campaign": ["campaign", str(tmp_path / "c.json"), "--out", str(tmp_path / "out")]}[command]
    assert cli.main(argv) == 2
    error = capsys.readouterr().err.strip().splitlines()
    assert len(error) == 1 and error[0].startswith(f"quav-ftc {command}: error: no space left on the device writing ")
    assert ("--resume" in error[0]) == (command == "campaign")


@pytest.mark.parametrize("delay", [0.2, 4.0])
def test_ctrl_c_during_simulate_files_no_result(delay, quadrotor_ssp, tmp_path):
    # 0.2 s: while the command starts (imports, extraction); 4 s: while the FMUs step. A slave's
    # KeyboardInterrupt comes back to the master as one, not as a failed step filed "diverged"
    started = time.monotonic()
    result = _interrupt_when(["simulate", str(quadrotor_ssp), "--stop-time", "50", "--out", "sim", "--no-progress"],
                             tmp_path, lambda: time.monotonic() - started > delay)
    assert result.returncode == 130, result.stderr[-2000:]
    assert result.stderr.strip().splitlines() == ["quav-ftc simulate: interrupted"]
    assert not (tmp_path / "sim" / "run.json").exists()
