"""The architecture as rules that fail: layer contracts (import-linter, pyproject.toml) and imports
at the top of every module, so that a module's dependencies are what its header says."""

from __future__ import annotations

import ast
import shutil
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def test_the_layer_contracts_hold():
    command = shutil.which("lint-imports") or str(Path(sys.executable).parent / "lint-imports")
    result = subprocess.run([command, "--config", str(REPO / "pyproject.toml"), "--no-cache"], cwd=REPO,
                            capture_output=True, text=True)
    assert result.returncode == 0, result.stdout[-4000:] + result.stderr[-2000:]


def _marked(line: str) -> bool:
    return "# optional" in line or "# lazy" in line


def _local_imports(path: Path) -> list[str]:
    """``file:line statement`` of every import inside a function not marked ``# optional`` or ``# lazy``."""
    source = path.read_text()
    lines = source.splitlines()
    found = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            for inner in ast.walk(node):
                if isinstance(inner, (ast.Import, ast.ImportFrom)) and not _marked(lines[inner.lineno - 1]):
                    found.append(f"{path.relative_to(REPO)}:{inner.lineno} {lines[inner.lineno - 1].strip()}")
    return found


def test_imports_are_at_the_top_of_every_module():
    # Only an optional dependency (a test extra, "# optional") or a module an FMU does not bundle
    # ("# lazy") may be imported where it is used.
    modules = [p for package in ("quav_ftc", "pyfmu_build", "fmu_src") for p in (REPO / package).rglob("*.py")]
    offenders = [entry for path in sorted(modules) for entry in _local_imports(path)]
    assert not offenders, "function-local imports:\n" + "\n".join(offenders)
