"""Machines that are not this one: clean Debian root file systems (debootstrap minbase) entered with chroot.

A bookworm root has no Python at all: the honest place to run a standalone FMU. A trixie root
with Debian's python3 gives a CPython of another minor version than the build's. Each root is
made once per test session (about 40 s), or once into ``$QUAV_TEST_ROOTFS_CACHE`` when that is
set (a developer's shortcut; CI makes them fresh). Where debootstrap or chroot cannot run, the
tests skip and say why.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import zipfile
from pathlib import Path

import pytest

DEBOOTSTRAP_TIMEOUT_S = 900


def _cannot_chroot() -> str | None:
    if shutil.which("debootstrap") is None:
        return "debootstrap is not installed (tools/setup.sh installs it: apt-get install debootstrap)"
    if shutil.which("chroot") is None:
        return "chroot is not available"
    if os.geteuid() != 0:
        return "debootstrap and chroot need root"
    return None


def make_root(base: Path, suite: str, packages: tuple = ()) -> Path:
    """A ``debootstrap --variant=minbase`` root of Debian ``suite`` with ``packages`` added (skip if impossible)."""
    reason = _cannot_chroot()
    if reason:
        pytest.skip(reason)
    cache = os.environ.get("QUAV_TEST_ROOTFS_CACHE")
    root = (Path(cache) if cache else base) / f"{suite}{'-' + '-'.join(packages) if packages else ''}"
    if (root / ".complete").is_file():
        return root
    shutil.rmtree(root, ignore_errors=True)
    command = ["debootstrap", "--variant=minbase"]
    if packages:
        command.append("--include=" + ",".join(packages))
    result = subprocess.run([*command, suite, str(root)], capture_output=True, text=True,
                            timeout=DEBOOTSTRAP_TIMEOUT_S)
    if result.returncode != 0:
        shutil.rmtree(root, ignore_errors=True)
        pytest.skip(f"debootstrap {suite} failed here (no Debian mirror?): {result.stderr.strip()[-300:]}")
    (root / ".complete").write_text("made by tests/rootfs_support.py\n")
    return root


def install_fmu(root: Path, fmu: Path, name: str | None = None) -> str:
    """Unzip ``fmu`` inside ``root``; returns its folder as the chroot sees it."""
    inside = f"/fmus/{name or fmu.stem}"
    target = root / inside.lstrip("/")
    shutil.rmtree(target, ignore_errors=True)
    with zipfile.ZipFile(fmu) as archive:
        archive.extractall(target)
    return inside


def install_file(root: Path, path: Path) -> str:
    """Copy ``path`` into ``root``'s /usr/local/bin; returns the path as the chroot sees it."""
    target = root / "usr" / "local" / "bin" / path.name
    shutil.copy2(path, target)
    return f"/usr/local/bin/{path.name}"


def run_in(root: Path, *argv: str, timeout: float = 600) -> subprocess.CompletedProcess:
    """Run ``argv`` inside ``root`` with a clean environment."""
    return subprocess.run([shutil.which("chroot"), str(root), *argv], capture_output=True, text=True, timeout=timeout,
                          env={"PATH": "/usr/local/bin:/usr/bin:/bin", "HOME": "/root", "LANG": "C.UTF-8"})


def has_python(root: Path) -> bool:
    return any((root / "usr" / "bin").glob("python*"))
