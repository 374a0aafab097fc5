"""The package as users get it: a wheel installed into a fresh virtual environment, run from a
folder outside the checkout, builds the FMUs and the archive, co-simulates and reproduces."""

from __future__ import annotations

import os
import subprocess
import sys
import venv
import zipfile
from pathlib import Path

import pytest
import tomllib

REPO = Path(__file__).resolve().parents[1]


def test_every_package_of_the_checkout_is_listed_in_pyproject():
    listed = set(tomllib.loads((REPO / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"])
    found = {".".join(p.parent.relative_to(REPO).parts) for p in (REPO / "quav_ftc").rglob("__init__.py")}
    found |= {".".join(p.parent.relative_to(REPO).parts) for p in (REPO / "pyfmu_build").rglob("__init__.py")}
    assert found | {"quav_ftc.fmu_src", "quav_ftc.ssp"} == listed


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("wheel")
    subprocess.run([sys.executable, "-m", "pip", "wheel", "--quiet", "--no-deps",
                    "-w", str(out), str(REPO)], check=True, capture_output=True, text=True, cwd=out)
    (built,) = out.glob("quav_ftc-*.whl")
    return built


def test_the_wheel_carries_the_slaves_and_the_system_description(wheel):
    names = set(zipfile.ZipFile(wheel).namelist())
    slaves = {f"quav_ftc/fmu_src/{n}" for n in ("quadrotor_plant.py", "fault_tolerant_controller.py", "scenario.py")}
    system = {"quav_ftc/ssp/SystemStructure.ssd", "quav_ftc/ssp/parameters/default.Controller.ssv"}
    wrapper = {name for name in names if name.startswith("pyfmu_build/c/") and name.endswith(".c")}
    assert slaves | system <= names and wrapper
    assert not any(name.startswith(("tests/", "tools/", "fmu_src/", "ssp/")) for name in names)


@pytest.fixture(scope="module")
def installed(wheel, tmp_path_factory) -> Path:
    """A fresh venv (no system site-packages) with the wheel and its dependencies; returns its bin/."""
    env_dir = tmp_path_factory.mktemp("venv")
    venv.create(env_dir, with_pip=True, clear=True)
    bin_dir = env_dir / "bin"
    result = subprocess.run([str(bin_dir / "python"), "-m", "pip", "install", "--quiet", "--disable-pip-version-check",
                             str(wheel)], capture_output=True, text=True)
    assert result.returncode == 0, result.stderr[-3000:]
    return bin_dir


def _quav(bin_dir: Path, cwd: Path, *argv: str) -> subprocess.CompletedProcess:
    env = {"PATH": f"{bin_dir}:/usr/bin:/bin", "HOME": str(cwd), "MPLBACKEND": "Agg"}
    return subprocess.run([str(bin_dir / "quav-ftc"), *argv], cwd=cwd, env=env, capture_output=True, text=True,
                          timeout=900)


def test_an_installed_wheel_builds_simulates_and_reproduces_from_anywhere(installed, tmp_path):
    work = tmp_path / "elsewhere"
    work.mkdir()
    imported = subprocess.run([str(installed / "python"), "-c", "import quav_ftc; print(quav_ftc.__file__)"],
                              cwd=work, capture_output=True, text=True, env={"PATH": "/usr/bin:/bin"})
    assert str(installed.parent) in imported.stdout, "the wheel's quav_ftc is not the one imported"

    built = _quav(installed, work, "build", "--out", "build")
    assert built.returncode == 0, built.stderr
    assert sorted(p.name for p in (work / "build" / "fmus").glob("*.fmu")) == [
        "FaultTolerantController.fmu", "QuadrotorPlant.fmu", "Scenario.fmu"]

    simulated = _quav(installed, work, "simulate", "build/quav_ftc.ssp", "--stop-time", "1", "--out", "sim",
                      "--no-progress")
    assert simulated.returncode == 0, simulated.stderr
    assert simulated.stdout.startswith("ok: 1000 steps")
    assert (work / "sim" / "metrics.json").is_file() and any((work / "sim" / "figures").glob("*.png"))

    reproduced = _quav(installed, work, "reproduce", "--quick", "--out", "paper", "--no-progress")
    assert reproduced.returncode == 0, reproduced.stderr
    assert {"metrics.json", "claims.md", "runs.json"} <= {p.name for p in (work / "paper").iterdir()}
    assert any((work / "paper" / "figures").glob("*.png"))
    assert os.listdir(work) and not (work / "quav_ftc").exists()
