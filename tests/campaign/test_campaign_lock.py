"""One campaign run per output folder: a second run is refused with a clear message while the first
holds the folder, and a lock left behind by a killed run does not block the next one."""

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
