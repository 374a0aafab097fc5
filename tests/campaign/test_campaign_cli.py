"""User mistakes at the `quav-ftc campaign` command line: one line, exit status 2, nothing run."""

import json
from pathlib import Path

import pytest

from quav_ftc.campaign.spec import PARAMETERS
from quav_ftc.cli import main

DOCS = Path(__file__).resolve().parents[2] / "docs" / "campaign.md"


@pytest.mark.parametrize("content, args, message", [
    (None, [], "cannot read campaign file"),
    ({"samples": 2, "seed": 0, "preset": "papr"}, [], "c.json: preset: unknown preset 'papr'"),
    ({"samples": 2, "seed": 0, "base_scenario": "missing.json"}, [], "missing.json: cannot read scenario file"),
    ({"samples": 2, "seed": 0}, ["--map", "rho_X", "colour"], "--map: unknown parameter 'colour'"),
    ({"samples": 2, "seed": 0}, ["--replay", "5"], "c.json: no run 5 (the campaign has runs 0..1)"),
    ({"samples": 2, "seed": 0}, ["--workers", "0"], "workers must be at least 1"),
])
def test_mistakes_are_one_line(tmp_path, capsys, content, args, message):
    path = tmp_path / "c.json"
    if content is not None:
        path.write_text(json.dumps(content))
    assert main(["campaign", str(path), "--out", str(tmp_path / "out"), "--quiet", *args]) == 2
    err = capsys.readouterr().err
    assert err.startswith("quav-ftc campaign: error: ") and message in err and err.count("\n") == 1


def test_a_bad_run_file_is_one_line(tmp_path, capsys):
    path = tmp_path / "x.run.json"
    path.write_text(json.dumps({"scenario": "s.json", "preset": "paper", "controller": "pid"}))
    assert main(["campaign", str(path)]) == 2
    assert "x.run.json: controller: 'pid' is not one of adrc, cc1, cc2" in capsys.readouterr().err


def test_the_docs_describe_every_parameter():
    text = DOCS.read_text()
    missing = [p.name for p in PARAMETERS if f"`{p.name}`" not in text]
    assert not missing
