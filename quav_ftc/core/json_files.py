"""Reading the project's JSON files (scenarios, campaigns, run files): the one reader, with limits.

Every error is one ``ValueError`` naming the file: unreadable, not UTF-8 (with the byte offset),
nested deeper than :data:`MAX_DEPTH` (checked before parsing: Python's parser would otherwise end
in a RecursionError, or use the stack up to it), or not JSON (with line and column). Files are
read whole; one larger than :data:`MAX_BYTES` is refused before it is read.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

#: Deepest nesting of arrays and objects a file may have (the schemas need fewer than 10).
MAX_DEPTH = 64
#: Largest file read [bytes] (a generous scenario or campaign is a few kB).
MAX_BYTES = 64 * 1024 * 1024


def nesting_depth(text: str) -> int:
    """The deepest nesting of ``[`` and ``{`` in a JSON text (brackets inside strings do not count)."""
    depth = deepest = 0
    in_string = escaped = False
    for char in text:
        if in_string:
            if escaped:
                escaped = False
            elif char == "\\":
                escaped = True
            elif char == '"':
                in_string = False
        elif char == '"':
            in_string = True
        elif char in "[{":
            depth += 1
            deepest = max(deepest, depth)
        elif char in "]}":
            depth -= 1
    return deepest


def read_json(path, what: str) -> Any:
    """The parsed content of the JSON file ``path`` (``what`` it is, for the messages).

    Raises
    ------
    ValueError
        The file cannot be read, is too large, is not UTF-8, is nested too deeply or is not JSON.
    """
    path = Path(path)
    try:
        size = path.stat().st_size
        if size > MAX_BYTES:
            raise ValueError(f"{path}: {what} of {size} bytes; at most {MAX_BYTES} are read")
        data = path.read_bytes()
    except OSError as exc:
        raise ValueError(f"{path}: cannot read {what} ({exc.strerror or exc})") from None
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ValueError(f"{path}: {what} is not UTF-8 text (byte {exc.start}: {data[exc.start:exc.start + 1]!r})"
                         ) from None
    depth = nesting_depth(text)
    if depth > MAX_DEPTH:
        raise ValueError(f"{path}: {what} nests arrays/objects {depth} deep; at most {MAX_DEPTH} are read")
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        raise ValueError(f"{path}: {what} is not valid JSON (line {exc.lineno}, column {exc.colno}: {exc.msg})"
                         ) from None


__all__ = ["MAX_BYTES", "MAX_DEPTH", "nesting_depth", "read_json"]
