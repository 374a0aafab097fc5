"""A relocatable CPython runtime inside the FMU: what ``pyfmu-build --standalone`` adds.

A standalone FMU runs on a machine without Python: it carries the build interpreter's libpython,
the part of the standard library its slave imports (compiled, in one zip), the extension modules
that part needs with the shared libraries they link against (other than the C library), and the
third-party packages the slave imports (numpy with its bundled libraries, if the slave needs
numpy). Everything is named relative to the unpacked FMU's resources directory (``$RESOURCES``
in ``pyfmu_record.txt``); the C wrapper expands it at instantiation, so no path, environment
variable or installed Python of the build machine is used.

The import closure is measured, not guessed: :func:`probe_imports` starts the slave in a fresh
isolated interpreter exactly as the wrapper does (the bootstrap, then instantiate, set up, step,
save, serialize and restore a state, reset, terminate) and records every module that got imported;
a few modules the runtime needs only on its error paths are added by name. Bundled project
packages are trimmed to the modules of that closure.

Written by hand because no packaging tool produces this: python-build-standalone ships
prebuilt interpreters (downloaded, not this build's), and PyInstaller, Nuitka or zipapp freeze
whole programs that own their process, whereas an FMU's library is loaded into someone else's.
"""

from __future__ import annotations

import hashlib
import importlib.metadata
import importlib.util
import json
import os
import shutil
import subprocess
import sys
import sysconfig
import tempfile
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

#: Where the runtime lives inside resources/.
RUNTIME_DIR = "runtime"
#: The record's placeholder for the unpacked FMU's resources directory.
RESOURCES = "$RESOURCES"
#: Libraries every Linux system has (glibc and the loader): never bundled.
SYSTEM_LIBRARIES = ("linux-vdso", "ld-linux", "libc.so", "libm.so", "libpthread.so", "libdl.so", "librt.so",
                    "libutil.so", "libresolv.so")
#: Modules the runtime imports only on error paths or while starting: in the closure whatever the probe saw.
ALWAYS_INCLUDED = ("encodings", "traceback", "linecache", "tokenize", "runpy", "pkgutil", "warnings", "site",
                   "zipimport", "importlib.machinery", "importlib.util", "codecs", "io", "abc", "stat")
#: Parts of a third-party package no slave runs: its tests and type stubs.
_PACKAGE_NOISE = ("tests", "__pycache__")
_PROBE_TIMEOUT_S = 300

_PROBE = r"""
import json, runpy, sys
resources = sys.argv[1]
sys.path[1:1] = json.loads(sys.argv[2])
start = runpy.run_path(resources + "/python/pyfmu_build/_bootstrap.py", run_name="_pyfmu_bootstrap")["start"]
instance = start(resources, "pyfmu_probe")
instance.setup(0.0)
for k in range(3):
    instance.step(k * 1e-3, 1e-3)
if instance.can_get_and_set_state:
    messages, state = instance.get_state()
    if state is not None:
        instance.set_state(state)
        messages, data = instance.serialize((state, (4, 0, 0, 0.003, 0.003)))
        if data is not None:
            instance.deserialize(data)
            instance.deserialize(data[:-1])  # the refusal path too
instance.terminate()
instance.reset()
try:
    raise RuntimeError("probe")
except RuntimeError:
    import traceback
    traceback.format_exc()
json.dump({name: getattr(module, "__file__", None) for name, module in list(sys.modules.items())}, sys.stdout)
"""


class StandaloneError(ValueError):
    """The runtime cannot be assembled from this interpreter; the message says why."""


@dataclass
class Runtime:
    """What a standalone FMU carries besides its Python code.

    Attributes
    ----------
    files : dict
        Archive name under ``resources/`` -> bytes or the path of the file to store.
    record : list of str
        ``key=value`` lines for ``pyfmu_record.txt`` (paths start with ``$RESOURCES``).
    licenses : dict
        Archive name under ``documentation/licenses/`` -> licence text bytes.
    modules : list of str
        The import closure (for the build report).
    bundled_files : set of str
        The files under ``resources/python`` the slave imported (archive names, to trim bundled
        packages to).
    """

    files: dict = field(default_factory=dict)
    record: list = field(default_factory=list)
    licenses: dict = field(default_factory=dict)
    modules: list = field(default_factory=list)
    bundled_files: set = field(default_factory=set)


def probe_imports(resources_dir: Path) -> dict:
    """``{module name: file or None}`` after running the slave staged in ``resources_dir`` (module docstring).

    Raises
    ------
    StandaloneError
        The slave does not start in a fresh interpreter (its error output is quoted).
    """
    # -S: the site-packages folders go on the path without their .pth files (an editable install's
    # finder, a setuptools hack): what the runtime needs is what the slave imports, nothing a site adds.
    command = [sys.executable, "-I", "-S", "-X", "frozen_modules=off", "-c", _PROBE, str(resources_dir),
               json.dumps([str(d) for d in _site_dirs()])]
    try:
        result = subprocess.run(command, capture_output=True, text=True, timeout=_PROBE_TIMEOUT_S)
    except subprocess.TimeoutExpired:
        raise StandaloneError(f"running the slave to find its imports took over {_PROBE_TIMEOUT_S} s") from None
    if result.returncode != 0:
        tail = "\n".join(result.stderr.strip().splitlines()[-8:])
        raise StandaloneError(f"running the slave to find its imports failed:\n{tail}")
    return json.loads(result.stdout)


def _stdlib_dir() -> Path:
    return Path(sysconfig.get_paths()["stdlib"]).resolve()


def _dynload_dir() -> Path:
    return _stdlib_dir() / "lib-dynload"


def _site_dirs() -> list[Path]:
    """The folders third-party packages are imported from here (site-packages, then other path entries)."""
    stdlib = _stdlib_dir()
    found = []
    for entry in (sysconfig.get_paths()["purelib"], sysconfig.get_paths()["platlib"], *sys.path):
        path = Path(entry).resolve() if entry else None
        if path is None or not path.is_dir() or path in found:
            continue
        if "site-packages" in path.parts or not path.is_relative_to(stdlib):
            found.append(path)
    return found


def _is_system_library(path: str) -> bool:
    name = os.path.basename(path)
    return any(name.startswith(prefix) for prefix in SYSTEM_LIBRARIES)


def linked_libraries(shared_object: Path) -> list[Path]:
    """The shared libraries ``shared_object`` needs that are not the C library's (from ``ldd``)."""
    result = subprocess.run(["ldd", str(shared_object)], capture_output=True, text=True)
    if result.returncode != 0:
        return []
    found = []
    for line in result.stdout.splitlines():
        parts = line.split("=>")
        if len(parts) != 2:
            continue
        target = parts[1].strip().split(" (")[0].strip()
        if target == "not found":
            raise StandaloneError(f"{shared_object} needs {parts[0].strip()}, which this machine does not have")
        if target and not _is_system_library(target):
            found.append(Path(target).resolve())
    return found


def _stripped(path: Path, scratch: Path) -> Path:
    """A copy of a shared object without its symbol tables for debugging (``strip``; the file itself if absent)."""
    strip = shutil.which("strip")
    if strip is None:
        return path
    digest = hashlib.sha256(str(path).encode()).hexdigest()[:10]
    out = scratch / f"{digest}_{path.name}"
    shutil.copyfile(path, out)
    if subprocess.run([strip, "--strip-unneeded", str(out)], capture_output=True).returncode != 0:
        return path
    return out


def _pyc(source_path: Path, display_name: str) -> bytes:
    """An unchecked hash-based .pyc of a source file: used as it is, never rewritten, no mtime involved."""
    source = source_path.read_bytes()
    code = compile(source, display_name, "exec", dont_inherit=True, optimize=0)
    return bytes(importlib._bootstrap_external._code_to_hash_pyc(code, importlib.util.source_hash(source), checked=False))


def _distribution_of(top_level: str):
    for distribution in importlib.metadata.distributions():
        names = (distribution.read_text("top_level.txt") or "").split()
        if top_level in names:
            return distribution
        if any(str(f).split("/")[0] == top_level for f in (distribution.files or ())[:200]):
            return distribution
    return None


def _license_texts(distribution, label: str) -> dict:
    texts = {}
    for entry in distribution.files or ():
        name = str(entry)
        base = os.path.basename(name).upper()
        if ".dist-info/" in name and ("LICENSE" in base or "COPYING" in base or "NOTICE" in base):
            texts[f"{label}/{name.split('.dist-info/', 1)[1]}"] = Path(entry.locate()).read_bytes()
    return texts


def _package_files(package_dir: Path) -> list[Path]:
    return sorted(path for path in package_dir.rglob("*")
                  if path.is_file() and not set(path.relative_to(package_dir).parts) & set(_PACKAGE_NOISE)
                  and path.suffix not in (".pyc", ".pyi") and path.name != "py.typed")


def assemble(modules: dict, bundled_dir: Path, scratch: Path) -> Runtime:
    """The runtime for the import closure ``modules`` (:func:`probe_imports`).

    Parameters
    ----------
    modules : dict
        ``{module name: file or None}``.
    bundled_dir : Path
        The staged ``resources/python`` (modules there are the FMU's own, not the runtime's).
    scratch : Path
        A folder for stripped copies of the shared objects.

    Raises
    ------
    StandaloneError
        No shared libpython, or a needed library missing on this machine.
    """
    if not sysconfig.get_config_var("Py_ENABLE_SHARED"):
        raise StandaloneError("this Python has no shared libpython (it was built without --enable-shared); "
                              "a standalone FMU needs one to load in a host")
    version = f"{sys.version_info.major}.{sys.version_info.minor}"
    libpython = Path(sysconfig.get_config_var("LIBDIR")) / sysconfig.get_config_var("INSTSONAME")
    if not libpython.is_file():
        raise StandaloneError(f"the shared libpython {libpython} of this Python is missing")
    stdlib, dynload, bundled_dir = _stdlib_dir(), _dynload_dir(), bundled_dir.resolve()
    site_dirs = [d for d in _site_dirs() if not d.is_relative_to(stdlib) or "site-packages" in d.parts]
    runtime = Runtime()
    prefix = f"{RUNTIME_DIR}/lib"
    zip_name, dynload_name = f"python{sys.version_info.major}{sys.version_info.minor}.zip", f"python{version}/lib-dynload"
    stdlib_modules: dict[str, Path] = {}
    extensions: list[Path] = []
    packages: dict[str, Path] = {}
    chosen = dict(modules)
    for name in ALWAYS_INCLUDED:
        spec = importlib.util.find_spec(name)
        if spec is not None and spec.origin not in (None, "built-in", "frozen"):
            chosen.setdefault(name, spec.origin)
    for name, file in sorted(chosen.items()):
        if not file:
            continue
        path = Path(file).resolve()
        if path.is_relative_to(bundled_dir):
            runtime.bundled_files.add(path.relative_to(bundled_dir).as_posix())
        elif path.is_relative_to(dynload):
            extensions.append(path)
        elif path.is_relative_to(stdlib) and "site-packages" not in path.relative_to(stdlib).parts:
            stdlib_modules[name] = path
        else:
            site = next((d for d in site_dirs if path.is_relative_to(d)), None)
            if site is None:
                raise StandaloneError(f"module {name} ({path}) is neither in the standard library nor in a "
                                      "site-packages folder; bundle it with the slave instead")
            top = path.relative_to(site).parts[0]
            packages[top.removesuffix(".py")] = site / top
    runtime.modules = sorted(chosen)
    # every module of an imported stdlib package's path, so that encodings and the like find their parts
    encodings_dir = stdlib / "encodings"
    for path in encodings_dir.glob("*.py"):
        stdlib_modules.setdefault(f"encodings.{path.stem}", path)
    # stored, not deflated: zipimport then needs no zlib to start (the FMU archive compresses it anyway)
    with zipfile.ZipFile(scratch / zip_name, "w", zipfile.ZIP_STORED) as archive:
        for path in sorted(set(stdlib_modules.values())):
            relative = path.relative_to(stdlib)
            info = zipfile.ZipInfo(relative.with_suffix(".pyc").as_posix(), date_time=(1980, 1, 1, 0, 0, 0))
            archive.writestr(info, _pyc(path, relative.as_posix()))
    runtime.files[f"{prefix}/{zip_name}"] = scratch / zip_name
    shared = [libpython]
    for path in sorted(set(extensions)):
        runtime.files[f"{prefix}/{dynload_name}/{path.name}"] = _stripped(path, scratch)
        shared.append(path)
    site_name = f"{RUNTIME_DIR}/site-packages"
    imported_dirs = {Path(file).resolve().parent for file in chosen.values() if file}
    for top, source in sorted(packages.items()):
        distribution = _distribution_of(top)
        # the subpackages the slave imported, whole (a package may import its parts lazily), and the
        # package's own libraries; a subpackage never imported (tests, f2py, typing) stays out
        sources = [p for p in _package_files(source) if p.parent in imported_dirs] if source.is_dir() else [source]
        libs = source.parent / f"{top}.libs"
        if libs.is_dir():
            sources += _package_files(libs)
        for path in sources:
            relative = path.relative_to(source.parent).as_posix()
            if path.suffix == ".py":
                # sourceless: the .pyc where the .py was (imports need neither the source nor a compile)
                runtime.files[f"{site_name}/{Path(relative).with_suffix('.pyc').as_posix()}"] = _pyc(path, relative)
                continue
            # not stripped: auditwheel-patched libraries break when strip rewrites them
            runtime.files[f"{site_name}/{relative}"] = path
            if ".so" in path.name and not path.is_relative_to(libs):
                shared.append(path)
        if distribution is not None:
            runtime.licenses.update(_license_texts(distribution, f"{distribution.metadata['Name']}"))
    # the shared libraries those need (other than the C library and a package's own .libs folder)
    preload: list[Path] = []
    pending = [lib for so in shared for lib in linked_libraries(so)]
    while pending:
        lib = pending.pop(0)
        if lib in preload or any(lib.is_relative_to(source.parent / f"{top}.libs") for top, source in packages.items()):
            continue
        needs = [dep for dep in linked_libraries(lib) if dep not in preload]
        if needs:
            pending = needs + [lib] + pending
            continue
        preload.append(lib)
    for lib in preload:
        runtime.files[f"{prefix}/preload/{lib.name}"] = _stripped(lib, scratch)
    runtime.files[f"{prefix}/{libpython.name}"] = _stripped(libpython, scratch)
    license_file = stdlib / "LICENSE.txt"
    if license_file.is_file():
        runtime.licenses["CPython/LICENSE.txt"] = license_file.read_bytes()
    where = f"{RESOURCES}/{prefix}"
    runtime.record = [
        "standalone=1",
        f"libpython={where}/{libpython.name}",
        f"home={RESOURCES}/{RUNTIME_DIR}",
        *[f"preload={where}/preload/{lib.name}" for lib in preload],
        f"path={where}/{zip_name}",
        f"path={where}/{dynload_name}",
        f"path={RESOURCES}/{site_name}",
    ]
    return runtime


def build_runtime(staged_resources: Path) -> Runtime:
    """Probe the slave staged in ``staged_resources`` and assemble its runtime (files kept in a temp folder)."""
    modules = probe_imports(staged_resources)
    scratch = Path(tempfile.mkdtemp(prefix="pyfmu_runtime_"))
    return assemble(modules, staged_resources / "python", scratch)


__all__ = ["RESOURCES", "RUNTIME_DIR", "Runtime", "StandaloneError", "assemble", "build_runtime",
           "linked_libraries", "probe_imports"]
