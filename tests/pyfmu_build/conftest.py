"""Fixtures for the pyfmu_build tests: FMUs built once per session (the C host: tests/conftest.py)."""

from __future__ import annotations

import zipfile
from pathlib import Path

import pytest
from fmi3_support import FMI3_SLAVE_FILES, unzip
from pyfmu_test_support import SLAVE_FILES

from pyfmu_build import build_fmu


@pytest.fixture(scope="session")
def fmus(tmp_path_factory) -> dict[str, Path]:
    """Every test slave built once: model identifier -> .fmu path."""
    out = tmp_path_factory.mktemp("fmus")
    return {name: build_fmu(path, out) for name, path in SLAVE_FILES.items()}


@pytest.fixture(scope="session")
def unzipped(fmus, tmp_path_factory) -> dict[str, Path]:
    """Every test FMU extracted: model identifier -> directory."""
    root = tmp_path_factory.mktemp("unzipped")
    result = {}
    for name, fmu in fmus.items():
        with zipfile.ZipFile(fmu) as archive:
            archive.extractall(root / name)
        result[name] = root / name
    return result


@pytest.fixture(scope="session")
def fmus3(tmp_path_factory) -> dict[str, Path]:
    """The FMI 3.0 test slaves (fmi3_support.FMI3_SLAVE_FILES) built once: model identifier -> .fmu path."""
    out = tmp_path_factory.mktemp("fmus3")
    return {name: build_fmu(path, out, fmi_version=3) for name, path in FMI3_SLAVE_FILES.items()}


@pytest.fixture(scope="session")
def unzipped3(fmus3, tmp_path_factory) -> dict[str, Path]:
    """Every FMI 3.0 test FMU extracted: model identifier -> directory."""
    root = tmp_path_factory.mktemp("unzipped3")
    return {name: unzip(fmu, root / name) for name, fmu in fmus3.items()}
