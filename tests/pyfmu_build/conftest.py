"""Fixtures for the pyfmu_build tests: FMUs built once per session, the C host compiled once."""

from __future__ import annotations

import shutil
import subprocess
import zipfile
from pathlib import Path

import pytest
from pyfmu_test_support import HERE, SLAVE_FILES

from pyfmu_build import build_fmu
from pyfmu_build.builder import fmi2_header_dir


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
def c_host(tmp_path_factory) -> Path:
    """tests/pyfmu_build/c_host.c compiled (no warnings allowed)."""
    compiler = shutil.which("cc") or shutil.which("gcc")
    if compiler is None:
        pytest.skip("no C compiler")
    binary = tmp_path_factory.mktemp("c_host") / "c_host"
    result = subprocess.run([compiler, "-std=c11", "-O2", "-Wall", "-Wextra", f"-I{fmi2_header_dir()}",
                             str(HERE / "c_host.c"), "-o", str(binary), "-ldl"], capture_output=True, text=True)
    assert result.returncode == 0 and not result.stderr, result.stderr
    return binary
