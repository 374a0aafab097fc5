"""Write the FMUs' interface tables (:mod:`quav_ftc.fmus.tables`, one per FMU, read from the built
archives' modelDescription.xml) into the documentation, so it cannot drift from what a host sees.

docs/fmus.md (:data:`DOC`) holds the tables between the markers :data:`BEGIN_MARKER` and
:data:`END_MARKER`::

    python3 tools/interface_tables.py --doc docs/fmus.md          # rewrite that section
    python3 tools/interface_tables.py --doc docs/fmus.md --check  # exit 1 when it is stale
    python3 tools/interface_tables.py                              # print the tables

Without ``--fmu-dir`` the FMUs are built into a temporary folder first (a few seconds).
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

from quav_ftc.fmus.build import build_fmus
from quav_ftc.fmus.tables import CHANNEL_PLACEHOLDER, interface_table

BEGIN_MARKER = "<!-- fmu-interfaces:begin -->"
END_MARKER = "<!-- fmu-interfaces:end -->"
#: The document that holds the tables (tests/test_interface_tables.py checks it against the FMUs).
DOC = Path(__file__).resolve().parent.parent / "docs" / "fmus.md"
REGENERATE_COMMAND = "python3 tools/interface_tables.py --doc docs/fmus.md"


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
    """The project's FMUs in ``fmu_dir`` in :data:`quav_ftc.fmus.build.FMU_SLAVES` order; a missing one is an error."""
    from quav_ftc.fmus.build import FMU_SLAVES

    paths = [Path(fmu_dir) / f"{name}.fmu" for name in FMU_SLAVES]
    missing = [str(p) for p in paths if not p.is_file()]
    if missing:
        raise ValueError(f"--fmu-dir {fmu_dir}: missing {', '.join(missing)} (build them with `quav-ftc build`)")
    return paths


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="python3 tools/interface_tables.py",
                                     description=__doc__.splitlines()[0])
    parser.add_argument("--fmu-dir", type=Path, help="folder with the three built FMUs (default: build them now)")
    parser.add_argument("--doc", type=Path, help="rewrite the section between the markers of this file "
                                                 "(the project's: docs/fmus.md)")
    parser.add_argument("--check", action="store_true",
                        help="with --doc: change nothing, exit 1 when the section differs from the FMUs'")
    parser.add_argument("--no-fold", action="store_true", help="one row per variable (no <ch> rows)")
    return parser


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    if args.check and args.doc is None:
        print("interface_tables: error: --check needs --doc", file=sys.stderr)
        return 2
    try:
        with tempfile.TemporaryDirectory(prefix="quav-interfaces-") as tmp:
            if args.fmu_dir is None:
                build_fmus(tmp)
            section = interfaces_markdown(project_fmus(args.fmu_dir or tmp), fold=not args.no_fold)
        if args.doc is None:
            print(section, end="")
            return 0
        text = args.doc.read_text(encoding="utf-8")
        updated = replace_section(text, section, str(args.doc))
    except (ValueError, OSError) as exc:
        print(f"interface_tables: error: {exc}", file=sys.stderr)
        return 2
    if args.check:
        if updated != text:
            print(f"{args.doc}: the FMU interface section is stale; run `{REGENERATE_COMMAND}`", file=sys.stderr)
            return 1
        print(f"{args.doc}: the FMU interface section matches the FMUs")
        return 0
    if updated != text:
        args.doc.write_text(updated, encoding="utf-8")
    print(f"{args.doc}: FMU interface section {'rewritten' if updated != text else 'already current'}")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())


__all__ = ["BEGIN_MARKER", "DOC", "END_MARKER", "current_section", "interfaces_markdown", "project_fmus", "replace_section"]
