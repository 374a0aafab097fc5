"""Work a machine cannot do is refused before it starts; a run that cannot fly still files its outputs."""

from __future__ import annotations

import dataclasses
import json

import pytest

from quav_ftc.cli import main
from quav_ftc.core.scenario_file import paper_scenario
from quav_ftc.core.simulator import BYTES_PER_SAMPLE, available_memory, check_memory, run_memory, simulate


def _scenario_file(tmp_path, **changes):
    document = paper_scenario("constant").to_dict()
    document.update(changes)
    path = tmp_path / "scenario.json"
    path.write_text(json.dumps(document))
    return path


def test_the_memory_of_a_run_is_estimated_from_its_samples():
    scenario = paper_scenario("constant")
    assert run_memory(scenario, "paper") == (50.0 / 1e-3 + 1) * BYTES_PER_SAMPLE
    assert 0 < available_memory()
    with pytest.raises(ValueError, match="do not fit in the .* GiB of memory"):
        check_memory(2.0 * available_memory(), "a run")


@pytest.mark.parametrize("changes", [{"duration": 1e7}, {"sample_time": 1e-300}])
def test_a_run_too_large_for_the_machine_is_refused_before_any_work(tmp_path, capsys, changes):
    path = _scenario_file(tmp_path, **changes)
    assert main(["reproduce", "--scenario", str(path), "--out", str(tmp_path / "out"), "--no-progress"]) == 2
    error = capsys.readouterr().err.strip().splitlines()
    assert len(error) == 1 and f"{path}: duration" in error[0] and "do not fit" in error[0]
    assert not (tmp_path / "out").exists()
    scenario = dataclasses.replace(paper_scenario("constant"), **changes)
    with pytest.raises(ValueError, match="do not fit"):
        simulate(scenario, "paper", "cc2")


def test_runs_that_diverge_at_their_first_sample_still_file_metrics_and_figures(tmp_path, capsys):
    path = _scenario_file(tmp_path, initial_state={"position_m": {"X": 1e6, "Y": 0, "Z": 2}})
    out = tmp_path / "out"
    assert main(["reproduce", "--scenario", str(path), "--out", str(out), "--quick", "--no-progress", "--jobs", "1"]) == 0
    runs = json.loads((out / "runs.json").read_text())
    assert {info["status"] for info in runs.values()} == {"diverged"}
    assert any((out / "figures").glob("*trajectory*.png"))
    assert "3 run(s) did not finish" in capsys.readouterr().out
