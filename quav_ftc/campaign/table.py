"""The results table on disk: one CSV row per run, appended as runs finish.

Columns: ``run_id``, ``sample``, ``seed``, every parameter of :data:`~.spec.PARAMETERS`,
``status`` (``ok``, ``diverged`` or ``failed``), ``reason`` (why, when not ok), ``success``
(1/0 per the campaign's criterion), ``wall_time_s``, the metrics ``<metric>_<channel>``
for :data:`METRICS` x CHANNELS (empty when the run produced none) and the fault benchmark's
:data:`~.fault_metrics.FAULT_COLUMNS` (quav_ftc.campaign.fault_metrics).

Each row is written and flushed on its own, so an interrupted campaign keeps every finished run;
a row cut short by a kill (no final newline) is dropped when the table is reopened, and that run
is done again on ``--resume``.
"""

from __future__ import annotations

import csv
import math
import os
from pathlib import Path
from typing import Iterable

from quav_ftc.campaign.fault_metrics import FAULT_COLUMNS
from quav_ftc.campaign.spec import PARAMETER_BY_NAME, PARAMETERS
from quav_ftc.core.vocabulary import CHANNELS

#: Per-channel metrics recorded for each run (names of quav_ftc.core.metrics).
METRICS = ("recovery_time_s", "recovery_time_relative_s", "rmse", "max_abs_error", "rmse_post_fault",
           "chattering_index")
STATUSES = ("ok", "diverged", "failed")
LEAD_COLUMNS = ("run_id", "sample", "seed")
RESULT_COLUMNS = ("status", "reason", "success", "wall_time_s")


def metric_column(metric: str, channel: str) -> str:
    return f"{metric}_{channel}"


COLUMNS: tuple[str, ...] = (LEAD_COLUMNS + tuple(p.name for p in PARAMETERS) + RESULT_COLUMNS
                            + tuple(metric_column(m, c) for m in METRICS for c in CHANNELS) + FAULT_COLUMNS)


def _format(value) -> str:
    if value is None:
        return ""
    if isinstance(value, str):
        # One physical line per row keeps the kill-safe tail repair exact (a reason can be a
        # multi-line exception message).
        return " ".join(value.splitlines())
    if isinstance(value, float):
        # repr keeps every digit, so a row read back replays the exact run.
        return repr(value) if math.isfinite(value) else ("inf" if value > 0 else
                                                         "-inf" if value < 0 else "nan")
    return str(value)


class ResultsTable:
    """Append-only CSV table of campaign runs.

    Parameters
    ----------
    path : str or Path
        The CSV file. Created with its header if absent; an existing file must have exactly
        :data:`COLUMNS` as header.
    """

    def __init__(self, path: str | Path):
        self.path = Path(path)
        self._repair_tail()
        if not self.path.exists() or self.path.stat().st_size == 0:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            with self.path.open("w", newline="") as f:
                csv.writer(f).writerow(COLUMNS)
        else:
            with self.path.open(newline="") as f:
                header = next(csv.reader(f), [])
            if tuple(header) != COLUMNS:
                raise ValueError(f"{self.path}: not a campaign results table of this version "
                                 f"(header differs from the expected {len(COLUMNS)} columns)")
        self._file = self.path.open("a", newline="")
        self._writer = csv.DictWriter(self._file, fieldnames=COLUMNS)

    def _repair_tail(self) -> None:
        """Drop a last line that a kill cut in the middle of writing."""
        if not self.path.exists() or self.path.stat().st_size == 0:
            return
        with self.path.open("rb+") as f:
            f.seek(-1, os.SEEK_END)
            if f.read(1) == b"\n":
                return
            f.seek(0)
            data = f.read()
            f.truncate(data.rfind(b"\n") + 1)

    def append(self, record: dict) -> None:
        """Write one run's record (keys from :data:`COLUMNS`) and flush it to disk."""
        unknown = set(record) - set(COLUMNS)
        if unknown:
            raise ValueError(f"unknown result columns: {sorted(unknown)}")
        self._writer.writerow({k: _format(v) for k, v in record.items()})
        self._file.flush()
        os.fsync(self._file.fileno())

    def close(self) -> None:
        self._file.close()

    def __enter__(self) -> "ResultsTable":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def _parse(column: str, text: str):
    if column in LEAD_COLUMNS or column == "success":
        return int(text) if text else None
    if column in ("status", "reason"):
        return text
    if column in PARAMETER_BY_NAME:
        return text if PARAMETER_BY_NAME[column].is_text else float(text)
    return float(text) if text else math.nan


def read_table(path: str | Path) -> list[dict]:
    """Every complete row of a results table, values typed (numbers as float, ids as int).

    Raises
    ------
    ValueError
        The file is missing, has the wrong header, or a row cannot be read; the message names
        the file and line.
    """
    path = Path(path)
    if not path.exists():
        raise ValueError(f"{path}: no results table here")
    rows = []
    with path.open(newline="") as f:
        text = f.read()
    if not text.endswith("\n"):
        text = text[: text.rfind("\n") + 1]
    reader = csv.DictReader(text.splitlines())
    if tuple(reader.fieldnames or ()) != COLUMNS:
        raise ValueError(f"{path}: not a campaign results table of this version")
    for line, raw in enumerate(reader, start=2):
        try:
            rows.append({c: _parse(c, raw[c]) for c in COLUMNS})
        except (TypeError, ValueError) as exc:
            raise ValueError(f"{path}: line {line}: unreadable row ({exc})") from exc
    return rows


def recorded_ids(rows: Iterable[dict]) -> set[int]:
    return {row["run_id"] for row in rows}
