"""The one JSON reader: every refusal is one ValueError naming the file, before any deep parse."""

from __future__ import annotations

import pytest

from quav_ftc.core.json_files import MAX_DEPTH, nesting_depth, read_json


def test_nesting_depth_counts_brackets_outside_strings():
    assert nesting_depth('{"a": [1, {"b": "[[[{{{"}]}') == 3
    assert nesting_depth('"\\"[" ') == 0


@pytest.mark.parametrize("content, message", [
    (b"[" * 100_000 + b"]" * 100_000, f"nests arrays/objects 100000 deep; at most {MAX_DEPTH}"),
    (b'{"name": "\xe9"}', r"is not UTF-8 text \(byte 10"),
    (b'{"name": }', r"is not valid JSON \(line 1, column 10"),
])
def test_a_bad_file_is_one_line_naming_it(tmp_path, content, message):
    path = tmp_path / "bad.json"
    path.write_bytes(content)
    with pytest.raises(ValueError, match=message) as info:
        read_json(path, "scenario file")
    assert str(info.value).startswith(f"{path}: scenario file ") and "\n" not in str(info.value)


def test_a_missing_file_names_it(tmp_path):
    with pytest.raises(ValueError, match=r"missing.json: cannot read campaign file \(No such file"):
        read_json(tmp_path / "missing.json", "campaign file")
