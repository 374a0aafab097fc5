"""Fixtures of the co-simulation tests: the quadrotor FMUs and .ssp built once per session, toy systems."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from toy_system import TOY_SLAVES  # noqa: E402


@pytest.fixture(scope="session")
def quadrotor_fmus(tmp_path_factory) -> dict:
    from quav_ftc.fmus.build import build_fmus

    return build_fmus(tmp_path_factory.mktemp("quadrotor_fmus"))


@pytest.fixture(scope="session")
def quadrotor_ssp(quadrotor_fmus, tmp_path_factory) -> Path:
    from quav_ftc.system.archive import build_ssp

    return build_ssp(tmp_path_factory.mktemp("quadrotor_ssp"), quadrotor_fmus)


@pytest.fixture(scope="session")
def toy_fmus(tmp_path_factory) -> dict:
    from pyfmu_build import build_fmu

    out = tmp_path_factory.mktemp("toy_fmus")
    return {name: build_fmu(HERE / "slaves" / f"{stem}.py", out) for name, stem in TOY_SLAVES.items()}
