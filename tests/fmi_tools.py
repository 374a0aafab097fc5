"""The independent FMI tools the tests run our FMUs in (OMSimulator, fmusim, the FMU Compliance Checker).

They are found in ``../shared/tools/fmi/bin`` beside the project root, else on PATH; a test that
needs one skips and says so where neither has it. They run with a clean environment, as a user's
non-Python host would.
"""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import pytest

SHARED_BIN = Path(__file__).resolve().parents[1].parent / "shared" / "tools" / "fmi" / "bin"


def tool(name: str) -> Path:
    """The tool's path, or skip the test with the reason."""
    candidate = SHARED_BIN / name
    if candidate.is_file():
        return candidate
    found = shutil.which(name)
    if found:
        return Path(found)
    pytest.skip(f"{name} is neither in {SHARED_BIN} nor on PATH")


def run_tool(name: str, *argv: str, cwd=None, timeout: float = 600) -> subprocess.CompletedProcess:
    """Run ``name`` with ``argv`` under ``env -i PATH=/usr/bin:/bin``."""
    return subprocess.run([str(tool(name)), *argv], capture_output=True, text=True, cwd=cwd, timeout=timeout,
                          env={"PATH": "/usr/bin:/bin"})
