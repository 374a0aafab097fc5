"""Fixtures of the FMU tests: the three quadrotor FMUs built once per session (compiling C)."""

from __future__ import annotations

import zipfile
from pathlib import Path

import pytest

from quav_ftc.fmus.build import build_fmus


@pytest.fixture(scope="session")
def quadrotor_fmus(tmp_path_factory) -> dict[str, Path]:
    """FMU name -> built .fmu (QuadrotorPlant, FaultTolerantController, Scenario)."""
    return build_fmus(tmp_path_factory.mktemp("quadrotor_fmus"))


@pytest.fixture(scope="session")
def unzipped_fmus(quadrotor_fmus, tmp_path_factory) -> dict[str, Path]:
    """FMU name -> directory with the extracted archive."""
    root = tmp_path_factory.mktemp("quadrotor_fmus_unzipped")
    out = {}
    for name, fmu in quadrotor_fmus.items():
        with zipfile.ZipFile(fmu) as archive:
            archive.extractall(root / name)
        out[name] = root / name
    return out
