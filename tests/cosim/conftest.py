"""Fixtures of the co-simulation tests: toy systems (the quadrotor FMUs and .ssp: tests/conftest.py)."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from toy_system import TOY_SLAVES  # noqa: E402


@pytest.fixture(scope="session")
def toy_fmus(tmp_path_factory) -> dict:
    from pyfmu_build import build_fmu

    out = tmp_path_factory.mktemp("toy_fmus")
    return {name: build_fmu(HERE / "slaves" / f"{stem}.py", out) for name, stem in TOY_SLAVES.items()}
