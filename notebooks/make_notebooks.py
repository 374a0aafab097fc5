"""Generate the notebooks (``notebooks/*.ipynb``) from their reviewable sources (``notebooks/src/*.py``).

The sources use the jupytext "percent" format: a line ``# %%`` starts a code cell,
``# %% [markdown]`` a markdown cell whose lines are comments (``# `` stripped), and
``# %% tags=["parameters"]`` a code cell with tags (the test suite overrides the ``parameters``
cell, as papermill does). The notebooks are written without outputs and with stable cell ids, so
regenerating unchanged sources gives the same bytes.

    python3 notebooks/make_notebooks.py            # rewrite every notebook
    python3 notebooks/make_notebooks.py --check    # exit 1 when a notebook differs from its source
"""

from __future__ import annotations

import argparse
import json
import re
import sys
from pathlib import Path

import nbformat

HERE = Path(__file__).resolve().parent
SOURCE_DIR = HERE / "src"
CELL_MARKER = re.compile(r"^# %%(?P<rest>.*)$")
KERNELSPEC = {"display_name": "Python 3", "language": "python", "name": "python3"}


def _cell_header(rest: str, where: str) -> tuple[str, list]:
    """``(cell type, tags)`` of a ``# %%`` line's remainder, e.g. `` [markdown]`` or `` tags=["parameters"]``."""
    rest = rest.strip()
    kind = "code"
    if rest.startswith("[markdown]"):
        kind, rest = "markdown", rest[len("[markdown]"):].strip()
    tags = []
    if rest:
        key, sep, value = rest.partition("=")
        if key.strip() != "tags" or not sep:
            raise ValueError(f"{where}: unknown cell option {rest!r} (only tags=[...] is supported)")
        try:
            tags = json.loads(value)
        except json.JSONDecodeError as exc:
            raise ValueError(f"{where}: tags must be a JSON list of strings ({exc})") from None
        if not (isinstance(tags, list) and all(isinstance(t, str) for t in tags)):
            raise ValueError(f"{where}: tags must be a JSON list of strings, got {value.strip()}")
    return kind, tags


def _markdown_text(lines: list, where: str) -> str:
    text = []
    for number, line in lines:
        if line == "#":
            text.append("")
        elif line.startswith("# "):
            text.append(line[2:])
        else:
            raise ValueError(f"{where}:{number}: a markdown cell's lines must be comments ('# ...'), got {line!r}")
    return "\n".join(text)


def notebook_from_source(path) -> nbformat.NotebookNode:
    """Parse one percent-format source into a notebook without outputs."""
    path = Path(path)
    cells, current = [], None
    for number, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
        match = CELL_MARKER.match(line)
        if match:
            current = (*_cell_header(match["rest"], f"{path}:{number}"), [])
            cells.append(current)
        elif current is None:
            if line.strip():
                raise ValueError(f"{path}:{number}: text before the first '# %%' cell marker")
        else:
            current[2].append((number, line))
    if not cells:
        raise ValueError(f"{path}: no '# %%' cells")
    notebook = nbformat.v4.new_notebook(metadata={"kernelspec": KERNELSPEC, "language_info": {"name": "python"}})
    for index, (kind, tags, lines) in enumerate(cells):
        while lines and not lines[-1][1].strip():
            lines.pop()
        if kind == "markdown":
            cell = nbformat.v4.new_markdown_cell(_markdown_text(lines, str(path)))
        else:
            cell = nbformat.v4.new_code_cell("\n".join(line for _, line in lines))
        cell["id"] = f"{path.stem[:2]}-{index:02d}"
        if tags:
            cell["metadata"]["tags"] = tags
        notebook.cells.append(cell)
    nbformat.validate(notebook)
    return notebook


def notebook_text(notebook: nbformat.NotebookNode) -> str:
    return nbformat.writes(notebook) + "\n"


def sources(source_dir=SOURCE_DIR) -> list[Path]:
    return sorted(Path(source_dir).glob("[0-9][0-9]_*.py"))


def target_of(source: Path, out_dir=HERE) -> Path:
    return Path(out_dir) / f"{source.stem}.ipynb"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python3 notebooks/make_notebooks.py", description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="write nothing; exit 1 when a notebook is stale")
    args = parser.parse_args(argv)
    stale = []
    for source in sources():
        target, text = target_of(source), notebook_text(notebook_from_source(source))
        if target.is_file() and target.read_text(encoding="utf-8") == text:
            continue
        stale.append(target)
        if not args.check:
            target.write_text(text, encoding="utf-8")
            print(f"wrote {target}")
    if args.check and stale:
        print("stale (run python3 notebooks/make_notebooks.py): " + ", ".join(str(p) for p in stale), file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
