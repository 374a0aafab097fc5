"""Standalone FMUs (pyfmu-build --standalone): they run where no Python is installed, and in Pythons
that are not the build's, or fail at instantiation with one clear message; never a crash."""

from __future__ import annotations

import subprocess
import sys
import venv
import zipfile
from pathlib import Path

import pytest
from fmpy import read_model_description
from fmpy.validation import validate_fmu
from host_support import fmpy_outputs, host_command, host_outputs, value_references
from pyfmu_test_support import HERE, SLAVE_FILES
from rootfs_support import has_python, install_file, install_fmu, run_in

from pyfmu_build import build_fmu

#: (FMU, inputs, outputs): Oscillators needs numpy, Lag only the standard library.
DRIVEN = {"Oscillators": (["u0", "u1", "u2"], ["x0", "x1", "x2", "energy"]), "Lag": (["u"], ["y"])}
STEPS = 1000


@pytest.fixture(scope="module")
def standalone(tmp_path_factory) -> dict[str, Path]:
    out = tmp_path_factory.mktemp("standalone")
    return {name: build_fmu(SLAVE_FILES[name], out, standalone=True) for name in DRIVEN}


@pytest.fixture(scope="module")
def standalone_unzipped(standalone, tmp_path_factory) -> dict[str, Path]:
    root = tmp_path_factory.mktemp("standalone_unzipped")
    for name, fmu in standalone.items():
        with zipfile.ZipFile(fmu) as archive:
            archive.extractall(root / name)
    return {name: root / name for name in standalone}


def test_a_standalone_fmu_names_no_path_of_the_build_machine(standalone, tmp_path):
    build_paths = {sys.prefix, sys.base_prefix, str(Path.home()), str(HERE)}
    for fmu in standalone.values():
        with zipfile.ZipFile(fmu) as archive:
            record = archive.read("resources/pyfmu_record.txt").decode()
            for line in record.splitlines():
                if line.startswith(("libpython=", "home=", "path=", "preload=")):
                    assert line.split("=", 1)[1].startswith("$RESOURCES/"), line
            # what the FMU reads when it runs (sources/BUILD.txt documents the build command, paths and all)
            texts = [archive.read(n) for n in archive.namelist()
                     if n.startswith("resources/") and n.endswith((".txt", ".py")) or n == "modelDescription.xml"]
        assert not any(p.encode() in text for p in build_paths for text in texts), fmu.name


def test_needs_execution_tool_is_true_only_for_linked_fmus(standalone, fmus):
    assert read_model_description(str(standalone["Lag"])).coSimulation.needsExecutionTool is False
    assert read_model_description(str(fmus["Lag"])).coSimulation.needsExecutionTool is True
    for fmu in standalone.values():
        assert validate_fmu(str(fmu)) == []


def test_only_the_import_closure_is_bundled(standalone):
    with zipfile.ZipFile(standalone["Lag"]) as archive:
        names = archive.namelist()
    assert not any("site-packages/numpy" in n for n in names), "Lag does not import numpy"
    with zipfile.ZipFile(standalone["Oscillators"]) as archive:
        names = archive.namelist()
    assert any(n.startswith("resources/runtime/site-packages/numpy/_core/") for n in names)
    assert not any("/numpy/tests/" in n or "/numpy/f2py/" in n for n in names)
    licenses = {n for n in names if n.startswith("documentation/licenses/")}
    assert "documentation/licenses/CPython/LICENSE.txt" in licenses
    assert any(n.startswith("documentation/licenses/numpy/") for n in licenses)


@pytest.mark.parametrize("name", sorted(DRIVEN))
def test_in_a_root_without_python_outputs_equal_fmpy_in_process_bit_for_bit(name, standalone, standalone_unzipped,
                                                                            c_host, bookworm_root):
    assert not has_python(bookworm_root)
    inputs, outputs = DRIVEN[name]
    unzipped = standalone_unzipped[name]
    inside = install_fmu(bookworm_root, standalone[name], name)
    command = host_command(c_host, unzipped, STEPS, inputs, outputs)
    command[0], command[1] = install_file(bookworm_root, c_host), inside
    result = run_in(bookworm_root, *command)
    assert result.returncode == 0, result.stderr[-3000:]
    assert host_outputs(result.stdout)[""] == fmpy_outputs(unzipped, STEPS, inputs, outputs)


def test_several_standalone_fmus_run_in_one_host_process_without_python(standalone, standalone_unzipped, c_host,
                                                                       bookworm_root):
    host = install_file(bookworm_root, c_host)
    groups = []
    for name, (inputs, outputs) in DRIVEN.items():
        unzipped = standalone_unzipped[name]
        description = read_model_description(str(unzipped))
        groups.append([install_fmu(bookworm_root, standalone[name], name), name, description.guid,
                       value_references(unzipped, inputs), value_references(unzipped, outputs)])
    first, rest = groups[0], groups[1:]
    command = [host, first[0], first[1], first[2], str(STEPS), "0.001", first[3], first[4], "1",
               *[part for group in rest for part in group]]
    result = run_in(bookworm_root, *command)
    assert result.returncode == 0, result.stderr[-3000:]
    got = {}
    for line in result.stdout.splitlines():
        if line.startswith("output "):
            _, identifier, vr, value = line.split()
            got.setdefault(identifier, []).append(float(value))
    for name, (inputs, outputs) in DRIVEN.items():
        assert got[name] == fmpy_outputs(standalone_unzipped[name], STEPS, inputs, outputs), name


@pytest.fixture(scope="module")
def python_without_numpy(tmp_path_factory) -> Path:
    env_dir = tmp_path_factory.mktemp("python_without_numpy")
    venv.create(env_dir, with_pip=False)
    python = env_dir / "bin" / "python"
    assert subprocess.run([str(python), "-c", "import numpy"], capture_output=True).returncode != 0
    return python


def _ctypes_host(python, unzipped: Path, inputs, outputs) -> subprocess.CompletedProcess:
    description = read_model_description(str(unzipped))
    return subprocess.run([str(python), str(HERE / "ctypes_host.py"), str(unzipped),
                           description.coSimulation.modelIdentifier, description.guid, str(STEPS), "0.001",
                           value_references(unzipped, inputs), value_references(unzipped, outputs)],
                          capture_output=True, text=True, timeout=600, env={"PATH": "/usr/bin:/bin"})


@pytest.mark.parametrize("name", sorted(DRIVEN))
def test_a_python_of_the_build_version_without_numpy_runs_them_in_process(name, standalone_unzipped,
                                                                         python_without_numpy):
    inputs, outputs = DRIVEN[name]
    result = _ctypes_host(python_without_numpy, standalone_unzipped[name], inputs, outputs)
    assert result.returncode == 0, result.stderr[-3000:]
    assert host_outputs(result.stdout)[""] == fmpy_outputs(standalone_unzipped[name], STEPS, inputs, outputs)


def test_a_python_of_another_minor_version_runs_a_stdlib_slave_and_refuses_a_numpy_one_cleanly(
        standalone, standalone_unzipped, trixie_python_root):
    version = run_in(trixie_python_root, "python3", "-c", "import sys; print(sys.version_info[:2])").stdout.strip()
    assert version and version != str(sys.version_info[:2]), "the trixie root must have another CPython"
    host = install_file(trixie_python_root, HERE / "ctypes_host.py")
    for name, (inputs, outputs) in DRIVEN.items():
        unzipped = standalone_unzipped[name]
        description = read_model_description(str(unzipped))
        inside = install_fmu(trixie_python_root, standalone[name], name)
        result = run_in(trixie_python_root, "python3", host, inside, name, description.guid, str(STEPS), "0.001",
                        value_references(unzipped, inputs), value_references(unzipped, outputs))
        if name == "Lag":
            assert result.returncode == 0, result.stderr[-3000:]
            assert host_outputs(result.stdout)[""] == fmpy_outputs(unzipped, STEPS, inputs, outputs)
        else:
            assert result.returncode == 1, result.stdout + result.stderr
            assert "fmi2Instantiate failed" in result.stderr
            assert "the slave needs the module 'numpy'" in result.stderr, result.stderr[-2000:]
            assert "Traceback" not in result.stderr and "_bootstrap.py" not in result.stderr  # one line
            assert f"built for Python {sys.version_info.major}.{sys.version_info.minor}" in result.stderr


@pytest.fixture(scope="module")
def other_interpreter(tmp_path_factory) -> Path:
    """A venv of another CPython installation than this one (Debian's /usr/bin/python3), with FMPy for the headers."""
    system = Path("/usr/bin/python3")
    if not system.is_file() or system.resolve() == Path(sys.executable).resolve():
        pytest.skip("no second CPython installation at /usr/bin/python3")
    probe = subprocess.run([str(system), "-c", "import sys, sysconfig; "
                            "print(sys.version_info >= (3, 10) and bool(sysconfig.get_config_var('Py_ENABLE_SHARED')))"],
                           capture_output=True, text=True)
    if probe.returncode != 0 or not probe.stdout.startswith("True"):
        pytest.skip(f"{system} cannot build FMUs here: {probe.stderr.strip()[-200:]}")
    env_dir = tmp_path_factory.mktemp("other_interpreter")
    made = subprocess.run([str(system), "-m", "venv", str(env_dir)], capture_output=True, text=True)
    if made.returncode != 0:
        pytest.skip(f"{system} has no venv module: {made.stderr.strip()[-200:]}")
    python = env_dir / "bin" / "python"
    installed = subprocess.run([str(python), "-m", "pip", "install", "-q", "--disable-pip-version-check", "fmpy"],
                               capture_output=True, text=True, timeout=600)
    if installed.returncode != 0:
        pytest.skip(f"pip cannot install FMPy into a venv of {system}: {installed.stderr.strip()[-200:]}")
    return python


def _libpython(fmu: Path) -> bytes:
    with zipfile.ZipFile(fmu) as archive:
        record = archive.read("resources/pyfmu_record.txt").decode()
        member = next(line.split("=", 1)[1] for line in record.splitlines() if line.startswith("libpython="))
        return archive.read(member.replace("$RESOURCES", "resources", 1))


def test_standalone_fmus_built_by_different_interpreters_share_one_host_process(other_interpreter, standalone,
                                                                               c_host, bookworm_root, tmp_path):
    # Lag built by the other interpreter (its own libpython and closure), Oscillators by this one
    built = subprocess.run([str(other_interpreter), "-m", "pyfmu_build.cli", str(SLAVE_FILES["Lag"]), "--out",
                            str(tmp_path), "--standalone"], capture_output=True, text=True, timeout=600,
                           cwd=tmp_path, env={"PATH": "/usr/bin:/bin", "PYTHONPATH": str(HERE.parents[1])})
    assert built.returncode == 0, built.stderr[-2000:]
    other = {"Lag": tmp_path / "Lag.fmu", "Oscillators": standalone["Oscillators"]}
    assert _libpython(other["Lag"]) != _libpython(other["Oscillators"]), "two different interpreters"
    host = install_file(bookworm_root, c_host)
    unzipped = {}
    for name, fmu in other.items():
        unzipped[name] = tmp_path / f"{name}_unzipped"
        with zipfile.ZipFile(fmu) as archive:
            archive.extractall(unzipped[name])
    expected = {name: fmpy_outputs(unzipped[name], 200, *DRIVEN[name]) for name in other}
    for order in (("Lag", "Oscillators"), ("Oscillators", "Lag")):
        groups = [[install_fmu(bookworm_root, other[name], f"{name}_other"), name,
                   read_model_description(str(unzipped[name])).guid, value_references(unzipped[name], DRIVEN[name][0]),
                   value_references(unzipped[name], DRIVEN[name][1])] for name in order]
        first, second = groups
        result = run_in(bookworm_root, host, first[0], first[1], first[2], "200", "0.001", first[3], first[4], "1",
                        *second)
        assert result.returncode == 0, (order, result.stderr[-3000:])
        got = {}
        for line in result.stdout.splitlines():
            if line.startswith("output "):
                _, identifier, _, value = line.split()
                got.setdefault(identifier, []).append(float(value))
        assert got == expected, order
