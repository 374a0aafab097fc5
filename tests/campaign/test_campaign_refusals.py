"""What a campaign refuses before its first run, in one line: a folder another run holds (a lock
left behind by a killed run does not count), a broken FMU archive, metric windows after the runs end."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time

import pytest

from quav_ftc.campaign.lock import LOCK_NAME, OutputBusy, output_lock
from quav_ftc.campaign.runner import run_campaign
from quav_ftc.campaign.spec import load_campaign
from quav_ftc.cli import main

CAMPAIGN = {"version": 1, "name": "lock", "base_scenario": "none", "preset": "paper", "duration_s": 0.2,
            "sample_time_s": 0.002, "samples": 1, "seed": 1, "metrics": {"transient_end_s": 0.1},
            "parameters": {"controller": {"grid": ["adrc"]}}}
HOLDER = ("import sys, time\nfrom quav_ftc.campaign.lock import output_lock\n"
          "with output_lock(sys.argv[1]):\n    print('held', flush=True)\n    time.sleep(600)\n")


@pytest.fixture
def campaign_file(tmp_path):
    path = tmp_path / "lock.json"
    path.write_text(json.dumps(CAMPAIGN))
    return path


def _holder(out):
    process = subprocess.Popen([sys.executable, "-c", HOLDER, str(out)], stdout=subprocess.PIPE, text=True)
    assert process.stdout.readline().strip() == "held"
    return process


def test_a_second_run_into_a_held_folder_is_refused_naming_the_holder(campaign_file, tmp_path, capsys):
    out = tmp_path / "out"
    holder = _holder(out)
    try:
        with pytest.raises(OutputBusy, match=rf"a campaign is running into this folder \(host .*, pid {holder.pid},"):
            run_campaign(load_campaign(campaign_file), out, workers=1, progress=False)
        assert main(["campaign", str(campaign_file), "--out", str(out), "--resume", "--quiet", "--no-plots"]) == 2
        error = capsys.readouterr().err.strip().splitlines()
        assert len(error) == 1 and "a campaign is running into this folder" in error[0]
        assert not (out / "results.csv").exists(), "nothing was run or written"
    finally:
        holder.kill()
        holder.wait()


def test_the_lock_of_a_killed_run_is_stale_and_taken_over(campaign_file, tmp_path):
    out = tmp_path / "out"
    holder = _holder(out)
    holder.send_signal(signal.SIGKILL)
    holder.wait()
    assert (out / LOCK_NAME).read_text().startswith("host ")  # left behind by kill -9
    progress = run_campaign(load_campaign(campaign_file), out, workers=1, progress=False)
    assert progress.done == 1
    with output_lock(out):  # released again after the run
        pass


def test_the_lock_is_released_when_a_run_fails(campaign_file, tmp_path):
    out = tmp_path / "out"
    spec = load_campaign(campaign_file)
    run_campaign(spec, out, workers=1, progress=False)
    with pytest.raises(ValueError, match="pass --resume"):  # refused after the lock was taken
        run_campaign(spec, out, workers=1, progress=False)
    started = time.monotonic()
    with output_lock(out):
        assert time.monotonic() - started < 1.0


def test_a_broken_archive_for_the_fmu_backend_stops_the_campaign_before_any_run(tmp_path, capsys):
    broken = tmp_path / "broken.ssp"
    broken.write_bytes(b"PK\x03\x04 not really a zip")
    path = tmp_path / "fmu.json"
    path.write_text(json.dumps({**CAMPAIGN, "ssp": "broken.ssp", "parameters": {"backend": {"grid": ["fmu"]}}}))
    assert main(["campaign", str(path), "--out", str(tmp_path / "out"), "--quiet", "--no-plots"]) == 2
    error = capsys.readouterr().err.strip().splitlines()
    assert len(error) == 1 and f"{broken}: the FMU system cannot run" in error[0]
    assert not (tmp_path / "out" / "results.csv").exists()


def test_metric_windows_after_the_end_of_the_runs_are_refused(tmp_path, capsys):
    path = tmp_path / "late.json"
    path.write_text(json.dumps({**CAMPAIGN, "metrics": {"transient_end_s": 5.0}}))
    assert main(["campaign", str(path), "--out", str(tmp_path / "out"), "--quiet", "--no-plots"]) == 2
    error = capsys.readouterr().err.strip()
    assert "metrics.transient_end_s = 5 is not before the end of the runs (0.2 s)" in error
