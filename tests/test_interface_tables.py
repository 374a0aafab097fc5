"""The FMU interface tables: folding, the markers, and the section of docs/fmus.md against the built FMUs."""

from __future__ import annotations

from pathlib import Path

import pytest
from fmpy import read_model_description
from interface_tables import (
    BEGIN_MARKER,
    DOC,
    END_MARKER,
    current_section,
    interfaces_markdown,
    main,
    project_fmus,
    replace_section,
)

from quav_ftc.core.vocabulary import CHANNELS
from quav_ftc.fmus.build import FMU_SLAVES, build_fmus
from quav_ftc.fmus.tables import CHANNEL_PLACEHOLDER, Row, fold_channels, interface_rows


@pytest.fixture(scope="module")
def fmu_dir(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("interface_fmus")
    build_fmus(out)
    return out


def _row(name, unit="1", start="1.0", description=None):
    channel = name.rsplit("_", 1)[-1]
    return Row(name, "input", "continuous", "Real", unit, start, description or f"effectiveness of {channel}")


def test_six_consistent_channel_copies_fold_into_one_row_in_place_of_the_first():
    rows = [_row("U1")] + [_row(f"rho_{c}") for c in CHANNELS] + [_row("after")]
    folded = fold_channels(rows)
    assert [r.variable for r in folded] == ["U1", f"rho_{CHANNEL_PLACEHOLDER}", "after"]
    assert folded[1].description == f"effectiveness of {CHANNEL_PLACEHOLDER}"
    assert folded[1].start == "1.0"


def test_per_channel_units_and_starts_are_listed_by_channel():
    units = {"X": "m", "Y": "m", "Z": "m", "theta": "rad", "phi": "rad", "psi": "rad"}
    rows = [_row(f"F_{c}", unit=units[c], start="0.5" if c == "psi" else "0.0") for c in CHANNELS]
    (row,) = fold_channels(rows)
    assert row.unit == "X, Y, Z: m; theta, phi, psi: rad"
    assert row.start == "X, Y, Z, theta, phi: 0.0; psi: 0.5"


def test_incomplete_or_inconsistent_channel_sets_stay_unfolded():
    partial = [_row(f"a_{c}") for c in CHANNELS[:5]]
    differing = [_row(f"b_{c}", description="same text") for c in CHANNELS[:5]] + [_row("b_psi", description="other")]
    assert fold_channels(partial) == partial
    assert fold_channels(differing) == differing


def test_the_channel_name_is_replaced_only_as_a_whole_word():
    rows = [_row(f"Z3_{c}", description=f"estimate Z3 of channel {c}") for c in CHANNELS]
    (row,) = fold_channels(rows)
    assert row.description == f"estimate Z3 of channel {CHANNEL_PLACEHOLDER}"


@pytest.mark.parametrize("text, message", [
    ("no markers", "exactly once, found it 0 times"),
    (f"{BEGIN_MARKER}\n{BEGIN_MARKER}\n{END_MARKER}", "exactly once, found it 2 times"),
    (f"{END_MARKER}\nx\n{BEGIN_MARKER}", "comes before"),
])
def test_bad_markers_are_reported_with_the_file(text, message):
    with pytest.raises(ValueError, match=message) as info:
        replace_section(text, "table", "docs/fmus.md")
    assert str(info.value).startswith("docs/fmus.md: ")


def test_replace_section_keeps_the_rest_of_the_file_and_round_trips():
    text = f"head\n{BEGIN_MARKER}\nold\n{END_MARKER}\ntail\n"
    updated = replace_section(text, "new table\n", "x")
    assert updated == f"head\n{BEGIN_MARKER}\nnew table\n{END_MARKER}\ntail\n"
    assert current_section(updated) == "new table"
    assert replace_section(updated, "new table", "x") == updated


def test_every_variable_of_every_fmu_is_in_its_table(fmu_dir):
    for path in project_fmus(fmu_dir):
        description, rows = interface_rows(path)
        names = set()
        for row in rows:
            if row.variable.endswith(CHANNEL_PLACEHOLDER):
                names |= {row.variable.replace(CHANNEL_PLACEHOLDER, c) for c in CHANNELS}
            else:
                names.add(row.variable)
        assert names == {v.name for v in description.modelVariables}, path.name
        assert len(rows) < len(description.modelVariables), f"{path.name}: nothing was folded"


def test_table_rows_carry_the_model_description_values(fmu_dir):
    markdown = interfaces_markdown(project_fmus(fmu_dir))
    plant = read_model_description(str(fmu_dir / "QuadrotorPlant.fmu"))
    mass = next(v for v in plant.modelVariables if v.name == "M")
    assert f"| `M` | parameter | {mass.variability} | Real | {mass.unit} | `{mass.start}` | {mass.description} |" \
        in markdown
    for name in FMU_SLAVES:
        assert f"### {name}.fmu" in markdown
    # in plain text <ch> would render as an (invisible) HTML tag; in code spans it must stay literal
    assert "of channel &lt;ch&gt;" in markdown and "of channel <ch>" not in markdown
    assert f"| `rho_{CHANNEL_PLACEHOLDER}` |" in markdown


def test_an_enumeration_row_names_its_type_items_and_start_item(fmu_dir):
    markdown = interfaces_markdown(project_fmus(fmu_dir))
    assert ("| `controller` | parameter | fixed | Enumeration (Controller: adrc, cc1, cc2) |  | `cc2 (3)` |"
            in markdown)
    assert "| `coupling` | parameter | fixed | Enumeration (Coupling: paper, rigid_body, rotors) |  | `paper (1)` |" in markdown
    assert "Enumeration (FaultCase: none, constant, time_varying) |  | `constant (2)` |" in markdown
    assert "| `scenario_json` | parameter | fixed | String |" in markdown


def test_a_missing_fmu_is_named():
    with pytest.raises(ValueError, match="missing .*QuadrotorPlant.fmu"):
        project_fmus("/nonexistent")


def test_cli_check_detects_a_stale_section_and_the_rewrite_fixes_it(fmu_dir, tmp_path):
    doc = tmp_path / "fmus.md"
    doc.write_text(f"# x\n\n{BEGIN_MARKER}\nstale\n{END_MARKER}\n")
    common = ["--fmu-dir", str(fmu_dir), "--doc", str(doc)]
    assert main([*common, "--check"]) == 1
    assert main(common) == 0
    assert main([*common, "--check"]) == 0
    assert current_section(doc.read_text()) == interfaces_markdown(project_fmus(fmu_dir)).strip("\n")


def test_docs_interface_section_matches_the_built_fmus(fmu_dir):
    text = DOC.read_text(encoding="utf-8")
    expected = interfaces_markdown(project_fmus(fmu_dir)).strip("\n")
    assert current_section(text, str(DOC)) == expected, (
        "docs/fmus.md's FMU interface tables differ from the FMUs; run `python3 tools/interface_tables.py "
        "--doc docs/fmus.md`")
