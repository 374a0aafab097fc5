"""Markdown interface tables of the FMUs, generated from their modelDescription.xml.

One table per FMU (variable, causality, variability, type, unit, start, description), read with
:func:`fmpy.read_model_description` from the built archives, so the documentation cannot drift
from what a host sees. The six per-channel copies of a variable (``rho_X`` ... ``rho_psi``,
``eso_M1_X`` ... ``eso_M1_psi``) are folded into one row ``rho_<ch>`` whenever they agree in
everything but the channel name; where their units or start values differ per channel the row
lists them per channel.

The README holds the tables between the markers :data:`BEGIN_MARKER` and :data:`END_MARKER`::

    python -m quav_ftc.interface_tables --readme README.md          # rewrite that section
    python -m quav_ftc.interface_tables --readme README.md --check  # exit 1 when it is stale
    python -m quav_ftc.interface_tables                              # print the tables

Without ``--fmu-dir`` the FMUs are built into a temporary folder first (a few seconds).
"""

from __future__ import annotations

import argparse
import re
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

from .core.params import CHANNELS

BEGIN_MARKER = "<!-- fmu-interfaces:begin -->"
END_MARKER = "<!-- fmu-interfaces:end -->"
#: Table order of the causalities; any other causality follows in the order met.
CAUSALITY_ORDER = ("input", "output", "parameter", "calculatedParameter", "local", "independent")
COLUMNS = ("variable", "causality", "variability", "type", "unit", "start", "description")
CHANNEL_PLACEHOLDER = "<ch>"
REGENERATE_COMMAND = "python -m quav_ftc.interface_tables --readme README.md"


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


def _variable_row(variable) -> Row:
    return Row(variable.name, variable.causality or "", variable.variability or "", variable.type or "",
               variable.unit or "", "" if variable.start is None else str(variable.start),
               variable.description or "")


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
    from fmpy import read_model_description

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
    lines += [f"{summary}. FMI {description.fmiVersion} co-simulation, model identifier "
              f"`{description.coSimulation.modelIdentifier}`." if description.coSimulation else f"{summary}.", ""]
    lines.append("| " + " | ".join(COLUMNS) + " |")
    lines.append("|" + "---|" * len(COLUMNS))
    for row in rows:
        start = f"`{_code_cell(row.start)}`" if row.start else ""
        lines.append(f"| `{row.variable}` | {row.causality} | {row.variability} | {row.type} | {_cell(row.unit)} | "
                     f"{start} | {_cell(row.description)} |")
    return "\n".join(lines) + "\n"


def interfaces_markdown(fmus, fold: bool = True, heading_level: int = 3) -> str:
    """Every FMU's table, in the order given, behind a line saying how to regenerate them."""
    parts = [f"Generated from the FMUs' modelDescription.xml by `{REGENERATE_COMMAND}`; "
             f"`{CHANNEL_PLACEHOLDER}` stands for each channel X, Y, Z, theta, phi, psi "
             f"(one variable per channel).", ""]
    parts += [interface_table(fmu, fold, heading_level) for fmu in fmus]
    return "\n".join(parts)


def replace_section(text: str, section: str, source: str = "<text>") -> str:
    """``text`` with everything between the two markers replaced by ``section``.

    Raises
    ------
    ValueError
        When a marker is missing, repeated, or the end marker comes first.
    """
    for marker in (BEGIN_MARKER, END_MARKER):
        count = text.count(marker)
        if count != 1:
            raise ValueError(f"{source}: expected the marker {marker} exactly once, found it {count} times")
    begin, end = text.index(BEGIN_MARKER), text.index(END_MARKER)
    if end < begin:
        raise ValueError(f"{source}: {END_MARKER} comes before {BEGIN_MARKER}")
    return text[: begin + len(BEGIN_MARKER)] + "\n" + section.rstrip("\n") + "\n" + text[end:]


def current_section(text: str, source: str = "<text>") -> str:
    """What stands between the markers now (no surrounding blank lines); errors as :func:`replace_section`."""
    replace_section(text, "", source)  # validates the markers
    begin = text.index(BEGIN_MARKER) + len(BEGIN_MARKER)
    return text[begin: text.index(END_MARKER)].strip("\n")


def project_fmus(fmu_dir) -> list[Path]:
    """The project's FMUs in ``fmu_dir`` in :data:`quav_ftc.fmus.FMU_SLAVES` order; a missing one is an error."""
    from .fmus import FMU_SLAVES

    paths = [Path(fmu_dir) / f"{name}.fmu" for name in FMU_SLAVES]
    missing = [str(p) for p in paths if not p.is_file()]
    if missing:
        raise ValueError(f"--fmu-dir {fmu_dir}: missing {', '.join(missing)} (build them with `quav-ftc build`)")
    return paths


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="python -m quav_ftc.interface_tables",
                                     description=__doc__.splitlines()[0])
    parser.add_argument("--fmu-dir", type=Path, help="folder with the three built FMUs (default: build them now)")
    parser.add_argument("--readme", type=Path, help="rewrite the section between the markers of this file")
    parser.add_argument("--check", action="store_true",
                        help="with --readme: change nothing, exit 1 when the section differs from the FMUs'")
    parser.add_argument("--no-fold", action="store_true", help="one row per variable (no <ch> rows)")
    return parser


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    if args.check and args.readme is None:
        print("interface_tables: error: --check needs --readme", file=sys.stderr)
        return 2
    try:
        with tempfile.TemporaryDirectory(prefix="quav-interfaces-") as tmp:
            if args.fmu_dir is None:
                from .fmus import build_fmus

                build_fmus(tmp)
            section = interfaces_markdown(project_fmus(args.fmu_dir or tmp), fold=not args.no_fold)
        if args.readme is None:
            print(section, end="")
            return 0
        text = args.readme.read_text(encoding="utf-8")
        updated = replace_section(text, section, str(args.readme))
    except (ValueError, OSError) as exc:
        print(f"interface_tables: error: {exc}", file=sys.stderr)
        return 2
    if args.check:
        if updated != text:
            print(f"{args.readme}: the FMU interface section is stale; run `{REGENERATE_COMMAND}`", file=sys.stderr)
            return 1
        print(f"{args.readme}: the FMU interface section matches the FMUs")
        return 0
    if updated != text:
        args.readme.write_text(updated, encoding="utf-8")
    print(f"{args.readme}: FMU interface section {'rewritten' if updated != text else 'already current'}")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())


__all__ = ["BEGIN_MARKER", "END_MARKER", "Row", "current_section", "fold_channels", "interface_rows",
           "interface_table", "interfaces_markdown", "project_fmus", "replace_section"]
