"""Markdown interface tables of FMUs, generated from their modelDescription.xml.

One table per FMU (variable, causality, variability, type, unit, start, description), read with
:func:`fmpy.read_model_description` from the built archive, so documentation cannot drift from
what a host sees. The six per-channel copies of a variable (``rho_X`` ... ``rho_psi``,
``eso_M1_X`` ... ``eso_M1_psi``) are folded into one row ``rho_<ch>`` whenever they agree in
everything but the channel name; where their units or start values differ per channel the row
lists them per channel. An Enumeration's type cell names its declared type and items
(``Enumeration (Controller: adrc, cc1, cc2)``, values 1..N in that order; other values are shown,
``name = value``) and its start cell the item with its value (``cc2 (3)``).
``tools/interface_tables.py`` writes them into the documentation.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

from fmpy import read_model_description

from quav_ftc.core.vocabulary import CHANNELS

#: Table order of the causalities; any other causality follows in the order met.
CAUSALITY_ORDER = ("input", "output", "parameter", "calculatedParameter", "local", "independent")


COLUMNS = ("variable", "causality", "variability", "type", "unit", "start", "description")


CHANNEL_PLACEHOLDER = "<ch>"


@dataclass(frozen=True)
class Row:
    """One row of an interface table (a variable, or the six channel copies of one)."""

    variable: str
    causality: str
    variability: str
    type: str
    unit: str
    start: str
    description: str


def _code_cell(text: str) -> str:
    """Text for a code span in a table cell: line breaks flattened, pipes escaped (GFM tables need it)."""
    return " ".join(str(text).split()).replace("|", "\\|")


def _cell(text: str) -> str:
    """A markdown table cell of plain text: as :func:`_code_cell`, and ``<``/``>`` as entities so that
    a placeholder such as ``<ch>`` is not taken for an HTML tag."""
    return _code_cell(text).replace("<", "&lt;").replace(">", "&gt;")


def _enumeration_cells(variable) -> tuple[str, str]:
    """The type and start cells of an Enumeration (module docstring)."""
    declared = variable.declaredType
    items = [(item.name, str(item.value)) for item in declared.items]
    numbered = [value for _, value in items] == [str(k) for k in range(1, len(items) + 1)]
    listed = ", ".join(name if numbered else f"{name} = {value}" for name, value in items)
    type_cell = f"Enumeration ({declared.name}: {listed})"
    if variable.start is None:
        return type_cell, ""
    named = next((name for name, value in items if value == str(variable.start)), None)
    return type_cell, f"{named} ({variable.start})" if named is not None else str(variable.start)


def _variable_row(variable) -> Row:
    type_cell, start = variable.type or "", "" if variable.start is None else str(variable.start)
    if variable.type == "Enumeration" and getattr(variable, "declaredType", None) is not None:
        type_cell, start = _enumeration_cells(variable)
    return Row(variable.name, variable.causality or "", variable.variability or "", type_cell,
               variable.unit or "", start, variable.description or "")


def _channel_stem(name: str) -> tuple[str, str] | None:
    """``("rho_", "X")`` for ``rho_X``; None for a name without a channel suffix."""
    for channel in CHANNELS:
        suffix = f"_{channel}"
        if name.endswith(suffix) and len(name) > len(suffix):
            return name[: -len(channel)], channel
    return None


def _generic_description(description: str, channel: str) -> str:
    return re.sub(rf"(?<![A-Za-z0-9_]){re.escape(channel)}(?![A-Za-z0-9_])", CHANNEL_PLACEHOLDER, description)


def _per_channel(values: list[str]) -> str:
    """One value when all six agree, else ``X, Y: v1; Z: v2; ...`` grouped by value in first-seen order."""
    if len(set(values)) == 1:
        return values[0]
    groups: dict = {}
    for channel, value in zip(CHANNELS, values):
        groups.setdefault(value, []).append(channel)
    return "; ".join(f"{', '.join(channels)}: {value if value else '-'}" for value, channels in groups.items())


def fold_channels(rows: list[Row]) -> list[Row]:
    """Replace each complete set of six channel copies by one ``<stem><ch>`` row (module docstring).

    A set folds when all six channels are present and their causality, variability, type and
    description (with the channel name replaced by ``<ch>``) agree; the folded row takes the
    place of the first copy. Anything else stays as it is.
    """
    by_stem: dict = {}
    for row in rows:
        stem = _channel_stem(row.variable)
        if stem is not None:
            by_stem.setdefault(stem[0], {})[stem[1]] = row
    folded: dict = {}
    for stem, copies in by_stem.items():
        if set(copies) != set(CHANNELS):
            continue
        ordered = [copies[channel] for channel in CHANNELS]
        keys = {(r.causality, r.variability, r.type, _generic_description(r.description, c))
                for r, c in zip(ordered, CHANNELS)}
        if len(keys) != 1:
            continue
        causality, variability, type_, description = keys.pop()
        folded[stem] = Row(f"{stem}{CHANNEL_PLACEHOLDER}", causality, variability, type_,
                           _per_channel([r.unit for r in ordered]), _per_channel([r.start for r in ordered]),
                           description)
    result, emitted = [], set()
    for row in rows:
        stem = _channel_stem(row.variable)
        if stem is None or stem[0] not in folded:
            result.append(row)
        elif stem[0] not in emitted:
            emitted.add(stem[0])
            result.append(folded[stem[0]])
    return result


def _causality_rank(causality: str) -> int:
    return CAUSALITY_ORDER.index(causality) if causality in CAUSALITY_ORDER else len(CAUSALITY_ORDER)


def interface_rows(fmu, fold: bool = True) -> tuple[object, list[Row]]:
    """``(model description, rows)`` of one FMU: inputs, outputs, parameters, others, each in file order."""
    path = Path(fmu)
    if not path.exists():
        raise ValueError(f"{path}: FMU not found")
    try:
        description = read_model_description(str(path))
    except Exception as exc:  # fmpy raises bare Exceptions for broken archives and XML
        raise ValueError(f"{path}: cannot read its modelDescription.xml ({exc})") from None
    rows = [_variable_row(v) for v in description.modelVariables]
    rows.sort(key=lambda r: _causality_rank(r.causality))  # stable: file order within a causality
    return description, fold_channels(rows) if fold else rows


def interface_table(fmu, fold: bool = True, heading_level: int = 3) -> str:
    """The markdown section of one FMU: a heading, its description, the counts and the table."""
    description, rows = interface_rows(fmu, fold)
    counts: dict = {}
    for variable in description.modelVariables:
        counts[variable.causality] = counts.get(variable.causality, 0) + 1
    summary = ", ".join(f"{n} {c}{'s' if n != 1 else ''}"
                        for c, n in sorted(counts.items(), key=lambda item: _causality_rank(item[0])))
    lines = [f"{'#' * heading_level} {description.modelName}.fmu", ""]
    if description.description:
        lines += [_cell(description.description), ""]
    interfaces = "Model Exchange and co-simulation" if description.modelExchange else "co-simulation"
    lines += [f"{summary}. FMI {description.fmiVersion} {interfaces}, model identifier "
              f"`{description.coSimulation.modelIdentifier}`." if description.coSimulation else f"{summary}.", ""]
    lines.append("| " + " | ".join(COLUMNS) + " |")
    lines.append("|" + "---|" * len(COLUMNS))
    for row in rows:
        start = f"`{_code_cell(row.start)}`" if row.start else ""
        lines.append(f"| `{row.variable}` | {row.causality} | {row.variability} | {row.type} | {_cell(row.unit)} | "
                     f"{start} | {_cell(row.description)} |")
    return "\n".join(lines) + "\n"


__all__ = ["CHANNEL_PLACEHOLDER", "Row", "fold_channels", "interface_rows", "interface_table"]
