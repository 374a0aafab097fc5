"""Build an FMI 2.0 or FMI 3.0 co-simulation FMU from a Python slave file.

The archive holds::

    modelDescription.xml
    binaries/linux64/<modelIdentifier>.so    the C wrapper, compiled here against this interpreter
                                             (binaries/x86_64-linux/ in FMI 3.0)
    resources/pyfmu_record.txt               GUID, slave module/class, the interpreter to start
    resources/python/<slave>.py              the slave file
    resources/python/pyfmu_build/            the runtime part of this package
    resources/python/<bundled>/              modules/packages named in Slave.bundle or --bundle
    sources/                                 the wrapper's C files, fmi2*.h and fmi3*.h, BUILD.txt (the compile command)

The GUID is a hash of the interface (the modelDescription without the GUID), of every bundled
source file and of the wrapper's C files, so rebuilding unchanged input gives the same GUID (and
the same archive bytes).
"""

from __future__ import annotations

import hashlib
import importlib.util
import inspect
import os
import platform
import shlex
import shutil
import subprocess
import sys
import sysconfig
import tempfile
import zipfile
from pathlib import Path

import fmpy

from .clocks import CLOCK_MODES
from .model_description import LOG_CATEGORIES, model_description, model_description3
from .slave import Slave
from .standalone import Runtime, StandaloneError, build_runtime
from .variables import is_identifier
from .wrapper_files import (
    FMI2_HEADERS,
    FMI3_HEADERS,
    FMI_VERSIONS,
    PACKAGE_DIR,
    WRAPPER_DIR,
    WRAPPER_HEADERS,
    WRAPPER_SOURCES,
    wrapper_sources,
)

#: The modules of this package an FMU needs at run time.
RUNTIME_MODULES = ("__init__.py", "variables.py", "clocks.py", "slave.py", "runtime.py", "state_format.py",
                   "_bootstrap.py")
#: The binaries/ directory of a linux64 binary, per FMI version.
BINARY_PLATFORMS = {2: "linux64", 3: "x86_64-linux"}
COMPILE_FLAGS = ("-std=c11", "-O2", "-fPIC", "-shared", "-fvisibility=hidden", "-Wall", "-Wextra")
_ZIP_TIME = (1980, 1, 1, 0, 0, 0)


class BuildError(ValueError):
    """The slave or the build environment cannot produce an FMU; the message says why."""


# ---------------------------------------------------------------------------- loading the slave
def load_slave_class(slave_path: Path, class_name: str | None = None) -> type:
    """Import ``slave_path`` and return its Slave subclass (the only one, or ``class_name``)."""
    slave_path = Path(slave_path).resolve()
    if not slave_path.is_file() or slave_path.suffix != ".py":
        raise BuildError(f"{slave_path}: not a Python file")
    if not is_identifier(slave_path.stem):
        raise BuildError(f"{slave_path}: the file name must be a Python module name")
    digest = hashlib.sha256(str(slave_path).encode()).hexdigest()[:12]
    module_name = f"_pyfmu_build_slave_{slave_path.stem}_{digest}"
    spec = importlib.util.spec_from_file_location(module_name, slave_path)
    module = importlib.util.module_from_spec(spec)
    # Modules beside the slave (its helpers) are imported fresh and forgotten afterwards, so
    # building two slaves whose helpers share a name in one process gives each its own helper.
    beside = {path.stem if path.suffix == ".py" else path.name for path in slave_path.parent.iterdir()
              if path.suffix == ".py" or (path / "__init__.py").is_file()}

    def is_beside(name):
        return name.partition(".")[0] in beside

    shadowed = {name: sys.modules.pop(name) for name in list(sys.modules) if is_beside(name)}
    sys.path.insert(0, str(slave_path.parent))
    sys.modules[module_name] = module
    try:
        spec.loader.exec_module(module)
    except BuildError:
        raise
    except Exception as exc:
        raise BuildError(f"{slave_path}: importing the slave failed: {type(exc).__name__}: {exc}") from exc
    finally:
        sys.path.remove(str(slave_path.parent))
        for name in [name for name in sys.modules if is_beside(name)]:
            del sys.modules[name]
        sys.modules.update(shadowed)
    classes = [value for value in vars(module).values()
               if inspect.isclass(value) and issubclass(value, Slave) and value.__module__ == module_name]
    if class_name is not None:
        chosen = [cls for cls in classes if cls.__name__ == class_name]
        if not chosen:
            raise BuildError(f"{slave_path}: no Slave subclass named {class_name!r} "
                             f"(found: {[cls.__name__ for cls in classes]})")
        return chosen[0]
    if len(classes) != 1:
        raise BuildError(f"{slave_path}: expected exactly one Slave subclass, found "
                         f"{[cls.__name__ for cls in classes]}; choose one with class_name/--class")
    return classes[0]


# ---------------------------------------------------------------------------- bundling
def _python_files(root: Path) -> list[Path]:
    return sorted(path for path in root.rglob("*")
                  if path.is_file() and "__pycache__" not in path.parts and path.suffix not in (".pyc", ".pyo"))


def _bundle_sources(slave_path: Path, names) -> dict[str, Path]:
    """Map archive path under resources/python -> source file, for the slave and its bundle."""
    files = {slave_path.name: slave_path}
    for file_name in RUNTIME_MODULES:
        files[f"pyfmu_build/{file_name}"] = PACKAGE_DIR / file_name
    for name in names:
        if not is_identifier(name):
            raise BuildError(f"bundle entry {name!r} is not a top-level module name")
        if name in ("pyfmu_build", slave_path.stem):
            raise BuildError(f"bundle entry {name!r} is bundled already (the runtime or the slave itself)")
        beside = slave_path.parent / name
        if (beside / "__init__.py").is_file():
            package_dir = beside
        elif beside.with_suffix(".py").is_file():
            files[f"{name}.py"] = beside.with_suffix(".py")
            continue
        else:
            spec = importlib.util.find_spec(name)
            if spec is None:
                raise BuildError(f"bundle entry {name!r}: no module {name}.py or package {name}/ beside "
                                 f"{slave_path} and none importable here")
            if spec.submodule_search_locations:
                package_dir = Path(list(spec.submodule_search_locations)[0])
            elif spec.origin and spec.origin.endswith(".py"):
                files[f"{name}.py"] = Path(spec.origin)
                continue
            else:
                raise BuildError(f"bundle entry {name!r} is not pure Python ({spec.origin}); "
                                 "extension modules are used from the interpreter, not bundled")
        for path in _python_files(package_dir):
            files[f"{name}/{path.relative_to(package_dir).as_posix()}"] = path
    return files


def _interpreter_record() -> list[str]:
    libdir = sysconfig.get_config_var("LIBDIR") or ""
    soname = sysconfig.get_config_var("INSTSONAME") or ""
    libpython = os.path.join(libdir, soname) if sysconfig.get_config_var("Py_ENABLE_SHARED") else ""
    if libpython and not os.path.isfile(libpython):
        libpython = ""
    prefixes = {os.path.realpath(p) for p in (sys.prefix, sys.base_prefix, sys.exec_prefix)}
    paths = [p for p in sys.path if p and any(os.path.realpath(p).startswith(prefix) for prefix in prefixes)
             and os.path.exists(p)]
    lines = [f"python_version={sys.version_info.major}.{sys.version_info.minor}",
             f"libpython={libpython}", f"home={sys.base_prefix}", f"executable={sys.executable}"]
    lines += [f"path={p}" for p in paths]
    return lines


def standalone_runtime(slave_path: Path, files: dict[str, Path], identity: list[str]) -> Runtime:
    """Stage the FMU's Python code in a temporary resources/ and assemble the runtime its slave needs."""
    with tempfile.TemporaryDirectory(prefix="pyfmu_stage_") as stage:
        resources = Path(stage) / "resources"
        for archive_name, source in files.items():
            target = resources / "python" / archive_name
            target.parent.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(source, target)
        (resources / "pyfmu_record.txt").write_text("\n".join(["guid={probe}", *identity]) + "\n")
        return build_runtime(resources)


def _closure_only(files: dict[str, Path], runtime: Runtime, keep) -> dict[str, Path]:
    """The bundle without the Python modules the slave never imports (data files stay)."""
    imported = runtime.bundled_files
    return {name: path for name, path in files.items()
            if name in keep or not name.endswith(".py") or name in imported}


# ---------------------------------------------------------------------------- compiling
def fmi2_header_dir() -> Path:
    """The directory of the FMI 2.0 and 3.0 headers FMPy ships (fmpy/c-code); the wrapper includes both."""
    directory = Path(fmpy.__file__).parent / "c-code"
    missing = [name for name in (*FMI2_HEADERS, *FMI3_HEADERS) if not (directory / name).is_file()]
    if missing:
        raise BuildError(f"FMI headers {missing} not found in {directory} (is FMPy installed?)")
    return directory


def _cache_dir() -> Path:
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "pyfmu_build"


def _wrapper_digest_input(fmi_version: int = 2) -> bytes:
    """Names and contents of the wrapper's sources (for ``fmi_version``) and headers, for the cache key and the
    GUID."""
    return b"".join(path.name.encode() + b"\0" + path.read_bytes() + b"\0"
                    for path in (*wrapper_sources(fmi_version), *WRAPPER_HEADERS))


def compile_wrapper(output: Path, compiler: str | None = None, use_cache: bool = True,
                    fmi_version: int = 2) -> list[str]:
    """Compile the C wrapper for FMI ``fmi_version`` (2 or 3) into the shared library ``output``; return the
    command used.

    The binary is cached (``$XDG_CACHE_HOME/pyfmu_build``) under a hash of the wrapper's sources
    and headers, the FMI headers, the command and the compiler's version, since every FMU of a version
    carries the same binary.
    """
    compiler = compiler or os.environ.get("CC") or "cc"
    if shutil.which(shlex.split(compiler)[0]) is None:
        raise BuildError(f"C compiler {compiler!r} not found (set CC or install gcc)")
    headers = fmi2_header_dir()
    command = [*shlex.split(compiler), *COMPILE_FLAGS, f"-I{headers}",
               f"-I{sysconfig.get_paths()['include']}", *map(str, wrapper_sources(fmi_version)), "-o", str(output),
               "-ldl", "-lpthread"]
    version = subprocess.run([*shlex.split(compiler), "--version"], capture_output=True, text=True).stdout
    key = hashlib.sha256("\0".join([*command[:-4], version]).encode() + _wrapper_digest_input(fmi_version)
                         + b"".join((headers / name).read_bytes() for name in (*FMI2_HEADERS, *FMI3_HEADERS))
                         ).hexdigest()
    cached = _cache_dir() / f"{key}.so"
    if use_cache and cached.is_file():
        shutil.copyfile(cached, output)
        return command
    result = subprocess.run(command, capture_output=True, text=True)
    if result.returncode != 0:
        raise BuildError(f"compiling the wrapper in {WRAPPER_DIR} failed:\n{' '.join(command)}\n{result.stderr}")
    if result.stderr.strip():
        raise BuildError(f"compiling the wrapper in {WRAPPER_DIR} gave warnings (treated as errors):\n{result.stderr}")
    try:
        cached.parent.mkdir(parents=True, exist_ok=True)
        partial = cached.with_suffix(f".{os.getpid()}.partial")
        shutil.copyfile(output, partial)
        os.replace(partial, cached)
    except OSError:
        pass  # a read-only cache only costs a recompilation next time
    return command


# ---------------------------------------------------------------------------- the FMU
def clock_mode(fmi_version: int, clocks: str | None) -> str:
    """How the build expresses the slave's clock (:data:`~pyfmu_build.clocks.CLOCK_MODES`): ``clocks``, or by
    default the version's own way (FMI 3.0 an input clock, FMI 2.0 steps); BuildError for another value."""
    if clocks is not None and clocks not in CLOCK_MODES:
        raise BuildError(f"clocks must be one of {CLOCK_MODES} (or None: the FMI version's default), not {clocks!r}")
    if clocks == "clock" and fmi_version == 2:
        raise BuildError("clocks='clock' (--clocks clock) needs fmi_version=3 (--fmi-version 3): FMI 2.0 has no "
                         "clocks (its build expresses a clock as steps, clocks='step')")
    return clocks or ("clock" if fmi_version == 3 else "step")


def check_expressible(slave_path: Path, slave_class: type, fmi_version: int, clocks: str | None = None) -> None:
    """BuildError, naming the declaration and the reason, for what FMI ``fmi_version`` cannot express, its clock
    expressed as ``clocks`` (:func:`clock_mode`)."""
    if fmi_version not in FMI_VERSIONS:
        raise BuildError(f"{slave_path}: fmi_version must be one of {FMI_VERSIONS}, not {fmi_version!r}")
    try:
        mode = clock_mode(fmi_version, clocks)
    except BuildError as exc:
        raise BuildError(f"{slave_path}: {exc}") from None
    if mode == "clock" and slave_class._pyfmu_states and slave_class._pyfmu_clocks:
        clock = slave_class._pyfmu_clocks[0]
        raise BuildError(f"{slave_path}: {slave_class.__name__} declares continuous states (state_derivatives) and the "
                         f"clock {clock.attribute!r}: its FMI 3.0 Model Exchange would have to tick the clock in Event "
                         "Mode between the host's integration steps, which pyfmu_build does not implement; declare the "
                         "states in a slave without the clock, or build with clocks='step' or fmi_version=2")
    if fmi_version == 3:
        taken = [variable.attribute for variable, _ in slave_class.variables() if variable.name == "time"]
        if taken:
            raise BuildError(f"{slave_path}: {slave_class.__name__}.{taken[0]} is named 'time', the name of FMI 3.0's "
                             "independent variable in the modelDescription; give it another FMI name (name=...)")
    for clock in slave_class._pyfmu_clocks:
        if mode == "step" and clock.fmi2 is None:
            what = f"{slave_path}: {slave_class.__name__}.{clock.attribute} (Clock '{clock.name}')"
            if fmi_version == 2:
                raise BuildError(
                    f"{what} cannot be expressed in FMI 2.0, which has no clocks; build with fmi_version=3 "
                    "(--fmi-version 3), or declare the clock with fmi2='step' to let every fmi2DoStep be a sample")
            # the declaration's fmi2="step" is the slave's statement that a step of the host's length is a sample
            raise BuildError(f"{what} cannot be left out (clocks='step'): it is not declared with fmi2='step', the "
                             "slave's statement that every doStep may be a sample; build with the clock (clocks="
                             "'clock', the default), or declare it with fmi2='step'")


def _guid(interface: str, files: dict[str, Path], runtime_files: dict | None = None, fmi_version: int = 2) -> str:
    digest = hashlib.sha256(interface.encode())
    for archive_name in sorted(files):
        digest.update(archive_name.encode() + b"\0" + files[archive_name].read_bytes() + b"\0")
    for archive_name, content in sorted((runtime_files or {}).items()):
        data = content if isinstance(content, bytes) else Path(content).read_bytes()
        digest.update(archive_name.encode() + b"\0" + data + b"\0")
    digest.update(_wrapper_digest_input(fmi_version))
    h = digest.hexdigest()
    return "{" + f"{h[:8]}-{h[8:12]}-{h[12:16]}-{h[16:20]}-{h[20:32]}" + "}"


def _write(archive: zipfile.ZipFile, name: str, data: bytes, executable: bool = False) -> None:
    info = zipfile.ZipInfo(name, date_time=_ZIP_TIME)
    info.compress_type = zipfile.ZIP_DEFLATED
    info.external_attr = (0o755 if executable else 0o644) << 16
    archive.writestr(info, data)


def build_fmu(slave_path, out_dir=".", *, class_name: str | None = None, bundle=(),
              compiler: str | None = None, standalone: bool = False, license_files=(), fmi_version: int = 2,
              clocks: str | None = None) -> Path:
    """Build ``<out_dir>/<modelIdentifier>.fmu`` from the slave in ``slave_path``.

    Parameters
    ----------
    slave_path : path-like
        Python file defining one :class:`~pyfmu_build.Slave` subclass.
    out_dir : path-like
        Directory for the .fmu (created if missing).
    class_name : str, optional
        Which Slave subclass to build when the file defines several.
    bundle : iterable of str
        Top-level modules/packages to bundle in addition to the class's ``bundle``.
    compiler : str, optional
        C compiler command (default: $CC, else ``cc``).
    standalone : bool
        Carry a relocatable Python runtime in the FMU, so that it runs on a machine without
        Python (:mod:`pyfmu_build.standalone`); default: linked to this interpreter.
    license_files : iterable of path-like
        Licence texts of the slave's own code, stored in ``documentation/licenses/`` (beside
        those of what a standalone FMU bundles).
    fmi_version : int
        2 (FMI 2.0 co-simulation, the default) or 3 (FMI 3.0 co-simulation, with event mode and the slave's
        clock). A declaration the version cannot express is a BuildError naming it (:func:`check_expressible`).
    clocks : {None, "clock", "step"}
        How the slave's clock is expressed (:mod:`pyfmu_build.clocks`): "clock", FMI 3.0's input clock ticked in
        event mode; "step", left out, every doStep a sample (FMI 2.0's only way; in FMI 3.0 for hosts without event
        mode, such as ecos). None (default): "clock" for FMI 3.0, "step" for FMI 2.0.

    Returns
    -------
    pathlib.Path
        The written .fmu file.
    """
    if platform.system() != "Linux" or platform.machine() not in ("x86_64", "AMD64"):
        raise BuildError(f"pyfmu_build builds linux64 binaries only (this is {platform.system()} {platform.machine()})")
    slave_path = Path(slave_path).resolve()
    slave_class = load_slave_class(slave_path, class_name)
    model_identifier = slave_class.model_identifier or slave_class.__name__
    if not is_identifier(model_identifier):
        raise BuildError(f"{slave_path}: model identifier {model_identifier!r} is not a C identifier")
    if not slave_class.variables():
        raise BuildError(f"{slave_path}: {slave_class.__name__} declares no variables")
    check_expressible(slave_path, slave_class, fmi_version, clocks)
    mode = clock_mode(fmi_version, clocks)
    names = list(dict.fromkeys([*slave_class.bundle, *bundle]))
    files = _bundle_sources(slave_path, names)
    identity = [f"slave_module={slave_path.stem}", f"slave_class={slave_class.__name__}",
                f"model_identifier={model_identifier}"]
    if fmi_version == 3 and mode == "step":
        identity.append("clocks=step")  # the runtime then reports no clock (pyfmu_build.clocks)
    licenses = {f"{Path(p).name}": Path(p).read_bytes() for p in license_files}
    runtime = None
    if standalone:
        try:
            runtime = standalone_runtime(slave_path, files, identity)
        except StandaloneError as exc:
            raise BuildError(f"{slave_path}: {exc}") from None
        files = _closure_only(files, runtime, keep=(slave_path.name, *(f"pyfmu_build/{m}" for m in RUNTIME_MODULES)))
        licenses.update(runtime.licenses)
    def describe(token):
        if fmi_version == 3:
            return model_description3(slave_class, token, model_identifier, standalone, clock_mode=mode)
        return model_description(slave_class, token, model_identifier, standalone)

    interface = describe("")
    guid = _guid(interface, files, runtime.files if runtime else {}, fmi_version)
    description = describe(guid)
    interpreter = ([f"python_version={sys.version_info.major}.{sys.version_info.minor}", *runtime.record]
                   if runtime else _interpreter_record())
    record = [f"guid={guid}", *identity, *interpreter]
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    fmu_path = out_dir / f"{model_identifier}.fmu"
    headers = fmi2_header_dir()
    with tempfile.TemporaryDirectory(prefix="pyfmu_build_") as scratch:
        binary = Path(scratch) / f"{model_identifier}.so"
        command = compile_wrapper(binary, compiler, fmi_version=fmi_version)
        sources = wrapper_sources(fmi_version)
        partial = fmu_path.with_suffix(".fmu.partial")
        with zipfile.ZipFile(partial, "w") as archive:
            _write(archive, "modelDescription.xml", description.encode())
            _write(archive, f"binaries/{BINARY_PLATFORMS[fmi_version]}/{model_identifier}.so", binary.read_bytes(),
                   executable=True)
            _write(archive, "resources/pyfmu_record.txt",
                   ("# written by pyfmu_build: the interpreter this FMU starts in a host without Python\n"
                    + "\n".join(record) + "\n").encode())
            for archive_name in sorted(files):
                _write(archive, f"resources/python/{archive_name}", files[archive_name].read_bytes())
            for archive_name, content in sorted((runtime.files if runtime else {}).items()):
                data = content if isinstance(content, bytes) else Path(content).read_bytes()
                _write(archive, f"resources/{archive_name}", data, executable=".so" in archive_name)
            for archive_name, text in sorted(licenses.items()):
                _write(archive, f"documentation/licenses/{archive_name}", text)
            for path in (*sources, *WRAPPER_HEADERS):
                _write(archive, f"sources/{path.name}", path.read_bytes())
            for header in (*FMI2_HEADERS, *FMI3_HEADERS):
                _write(archive, f"sources/{header}", (headers / header).read_bytes())
            # the command as run, with the paths of sources/: the rebuilt binary is byte-identical
            in_sources = {str(binary): f"{model_identifier}.so", f"-I{headers}": "-I.",
                          **{str(path): path.name for path in sources}}
            build_text = ("The binary was built with (the Python include directory must match the Python\n"
                          "recorded in resources/pyfmu_record.txt; no libpython is linked):\n\n"
                          + " ".join(shlex.quote(in_sources.get(part, part)) for part in command) + "\n")
            _write(archive, "sources/BUILD.txt", build_text.encode())
        os.replace(partial, fmu_path)
    return fmu_path


__all__ = ["BuildError", "build_fmu", "check_expressible", "clock_mode", "load_slave_class", "model_description",
           "model_description3", "compile_wrapper", "LOG_CATEGORIES", "WRAPPER_DIR", "WRAPPER_SOURCES"]
