"""``quav-ftc analyze``: outputs, the regression table, bad input.

The pinned table is tests/analysis/data/analysis_table.json. Regenerate it (after a deliberate
change of a design or of the analysis) with::

    quav-ftc analyze --out /tmp/analysis --no-plots
    cp /tmp/analysis/analysis_table.json tests/analysis/data/analysis_table.json
"""

import json
from pathlib import Path

import pytest

from quav_ftc.analysis.plots import PLOTTED_CHANNELS
from quav_ftc.analysis.report import TABLE_COLUMNS
from quav_ftc.cli import main
from quav_ftc.core.vocabulary import CHANNELS

PINNED = Path(__file__).parent / "data" / "analysis_table.json"


@pytest.fixture(scope="module")
def report_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("analysis")
    assert main(["analyze", "--out", str(out)]) == 0
    return out


def _close(actual, expected, path):
    if expected is None or isinstance(expected, (str, bool)):
        assert actual == expected, path
    elif isinstance(expected, list):
        assert len(actual) == len(expected), path
        for i, (a, e) in enumerate(zip(actual, expected)):
            _close(a, e, f"{path}[{i}]")
    else:
        # 1e-4: multiple poles (the LADRC's triple -wo) split by about 1e-5 relative under
        # rounding, which a different LAPACK may do differently.
        assert actual == pytest.approx(expected, rel=1e-4, abs=1e-7), path


def test_table_matches_the_pinned_values(report_dir):
    table = json.loads((report_dir / "analysis_table.json").read_text())
    pinned = json.loads(PINNED.read_text())
    assert [(r["channel"], r["design"]) for r in table] == [(r["channel"], r["design"]) for r in pinned]
    for row, expected in zip(table, pinned):
        assert tuple(row) == TABLE_COLUMNS
        for column in TABLE_COLUMNS:
            _close(row[column], expected[column], f"{row['channel']}/{row['design']}/{column}")


def test_analysis_json_has_every_field_per_channel_and_design(report_dir):
    result = json.loads((report_dir / "analysis.json").read_text())
    assert set(result["channels"]) == set(CHANNELS)
    for channel, data in result["channels"].items():
        assert "ladrc_baseline" in data["designs"]
        for name, design in data["designs"].items():
            for key in ("poles", "gain_margin", "phase_margin_deg", "disk_margin", "bandwidth_rad_s"):
                assert key in design, (channel, name, key)
            if "gains" in design:
                # C(s) = [...] / [b0 s (...)]: one integrator, a denominator of degree 3.
                assert len(design["controller_tf"]["den"]) == 4
                assert design["controller_tf"]["den"][-1] == pytest.approx(0.0, abs=1e-9)
        sweep = data["equivalent_vs_amplitude"]
        assert len(sweep["wo_eq"]) == len(sweep["amplitude"]) == len(sweep["wc_eq"])
        for reading in result["settings"]["readings"]:
            assert len(sweep[reading]["disk_margin"]) == len(sweep["amplitude"])
    assert result["eps_study"]["zero_error"]["exact"] is None
    runs = result["time_domain"]["runs"]
    assert {run["controller"] for run in runs} == {"adrc", "cc2"}
    assert all(run["status"] == "ok" and run["predictions"] for run in runs)


def test_markdown_and_plots_are_written(report_dir):
    text = (report_dir / "analysis.md").read_text()
    assert "| X | ladrc_baseline |" in text and "control.linearize" in text
    assert "against the core simulator" in text
    pngs = sorted(p.name for p in report_dir.glob("*.png"))
    expected = {f"bode_{c}.png" for c in PLOTTED_CHANNELS} | {f"nyquist_{c}.png" for c in PLOTTED_CHANNELS} | {
        "equivalent_bandwidth_vs_amplitude.png", "margins_vs_amplitude.png", "linearize_eps.png",
        "time_domain_X.png"}
    assert set(pngs) == expected
    for name in pngs:
        assert (report_dir / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize("option, value", [("--amplitude", "-1"), ("--eps", "0"), ("--amplitude", "nan")])
def test_bad_option_is_a_one_line_user_error(option, value, tmp_path, capsys):
    assert main(["analyze", "--out", str(tmp_path), option, value]) == 2
    err = capsys.readouterr().err
    assert err.startswith("quav-ftc analyze: error:") and option in err and err.count("\n") == 1


def test_unwritable_output_is_a_user_error(tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    assert main(["analyze", "--out", str(blocker / "sub"), "--no-plots"]) == 2
    assert str(blocker) in capsys.readouterr().err
