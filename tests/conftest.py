"""Test-wide set-up: the repository's developer tools (tools/) are importable by the tests that
check the committed generated files (the interface tables in docs/fmus.md, reference traces, ssp/) against them."""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tools"))
