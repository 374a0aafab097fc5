"""Test-wide set-up: the repository's developer tools (tools/) are importable by the tests that
check the committed generated files (the interface tables in docs/fmus.md, reference traces, ssp/)
against them; clean Debian roots for the tests of standalone FMUs (rootfs_support.py)."""

import sys
import zipfile
from pathlib import Path

import pytest
from host_support import compile_c_host
from rootfs_support import make_root

from pyfmu_build.builder import fmi2_header_dir
from quav_ftc.fmus.build import build_fmus
from quav_ftc.system.archive import build_ssp

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tools"))


@pytest.fixture(scope="session")
def bookworm_root(tmp_path_factory) -> Path:
    """A clean Debian 12 root file system without Python (tests/rootfs_support.py)."""
    return make_root(tmp_path_factory.mktemp("rootfs"), "bookworm")


@pytest.fixture(scope="session")
def trixie_python_root(tmp_path_factory) -> Path:
    """A clean Debian 13 root with Debian's python3 (another CPython minor version than the build's)."""
    return make_root(tmp_path_factory.mktemp("rootfs"), "trixie", ("python3",))


@pytest.fixture(scope="session")
def c_host(tmp_path_factory) -> Path:
    """tests/pyfmu_build/c_host.c compiled (no warnings allowed)."""
    try:
        return compile_c_host(tmp_path_factory.mktemp("c_host"), fmi2_header_dir())
    except RuntimeError as exc:
        pytest.fail(f"compiling the C host failed: {exc}")


def _unzip_all(fmus: dict, root: Path) -> dict:
    for name, fmu in fmus.items():
        with zipfile.ZipFile(fmu) as archive:
            archive.extractall(root / name)
    return {name: root / name for name in fmus}


@pytest.fixture(scope="session")
def quadrotor_fmus(tmp_path_factory) -> dict[str, Path]:
    """FMU name -> built .fmu (QuadrotorPlant, FaultTolerantController, Scenario), linked: fast to build."""
    return build_fmus(tmp_path_factory.mktemp("quadrotor_fmus"))


@pytest.fixture(scope="session")
def unzipped_fmus(quadrotor_fmus, tmp_path_factory) -> dict[str, Path]:
    """FMU name -> directory with the extracted archive."""
    return _unzip_all(quadrotor_fmus, tmp_path_factory.mktemp("quadrotor_fmus_unzipped"))


@pytest.fixture(scope="session")
def quadrotor_ssp(quadrotor_fmus, tmp_path_factory) -> Path:
    """The .ssp of the linked FMUs."""
    return build_ssp(tmp_path_factory.mktemp("quadrotor_ssp"), quadrotor_fmus)


@pytest.fixture(scope="session")
def fmi3_fmus(tmp_path_factory) -> dict[str, Path]:
    """The three FMUs as FMI 3.0 co-simulation FMUs (the controller with its input clock), linked."""
    return build_fmus(tmp_path_factory.mktemp("fmi3_fmus"), fmi_version=3)


@pytest.fixture(scope="session")
def fmi3_ssp(fmi3_fmus, tmp_path_factory) -> Path:
    """The .ssp of the linked FMI 3.0 FMUs."""
    return build_ssp(tmp_path_factory.mktemp("fmi3_ssp"), fmi3_fmus)


@pytest.fixture(scope="session")
def standalone_fmus(tmp_path_factory) -> dict[str, Path]:
    """The three FMUs as users get them from quav-ftc build: standalone."""
    return build_fmus(tmp_path_factory.mktemp("standalone_fmus"), standalone=True)


@pytest.fixture(scope="session")
def standalone_unzipped(standalone_fmus, tmp_path_factory) -> dict[str, Path]:
    return _unzip_all(standalone_fmus, tmp_path_factory.mktemp("standalone_fmus_unzipped"))


@pytest.fixture(scope="session")
def standalone_ssp(standalone_fmus, tmp_path_factory) -> Path:
    """The .ssp of the standalone FMUs."""
    return build_ssp(tmp_path_factory.mktemp("standalone_ssp"), standalone_fmus)
