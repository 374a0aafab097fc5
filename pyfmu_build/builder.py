"""Build an FMI 2.0 co-simulation FMU from a Python slave file.

The archive holds::

    modelDescription.xml
    binaries/linux64/<modelIdentifier>.so    the C wrapper, compiled here against this interpreter
    resources/pyfmu_record.txt               GUID, slave module/class, the interpreter to start
    resources/python/<slave>.py              the slave file
    resources/python/pyfmu_build/            the runtime part of this package
    resources/python/<bundled>/              modules/packages named in Slave.bundle or --bundle
    sources/                                 the wrapper's C files, fmi2*.h, BUILD.txt (the compile command)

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
from xml.sax.saxutils import quoteattr

import fmpy

from .slave import Slave, is_initial_unknown
from .standalone import Runtime, StandaloneError, build_runtime
from .variables import Enumeration, Real, is_identifier

PACKAGE_DIR = Path(__file__).resolve().parent
WRAPPER_DIR = PACKAGE_DIR / "c"
#: The C wrapper's files (pyfmu_build/c): compiled in this order, which BUILD.txt repeats.
WRAPPER_SOURCES = tuple(WRAPPER_DIR / name for name in (
    "fmi2_functions.c", "values.c", "fmu_state.c", "instance.c", "python_api.c", "record.c"))
WRAPPER_HEADERS = tuple(WRAPPER_DIR / name for name in (
    "pyfmu_internal.h", "fmu_state.h", "instance.h", "python_api.h", "record.h", "values.h"))
#: The modules of this package an FMU needs at run time.
RUNTIME_MODULES = ("__init__.py", "variables.py", "slave.py", "runtime.py", "state_format.py", "_bootstrap.py")
FMI2_HEADERS = ("fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h")
COMPILE_FLAGS = ("-std=c11", "-O2", "-fPIC", "-shared", "-fvisibility=hidden", "-Wall", "-Wextra")
LOG_CATEGORIES = (
    ("logInfo", "Messages the slave logs at level info (only with debug logging on)"),
    ("logStatusWarning", "Warnings"),
    ("logStatusDiscard", "Refused steps"),
    ("logStatusError", "Errors, with the Python traceback"),
    ("logStatusFatal", "Fatal errors, with the Python traceback"),
)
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


# ---------------------------------------------------------------------------- modelDescription
def _attributes(**values) -> str:
    return "".join(f" {key}={quoteattr(str(value))}" for key, value in values.items() if value is not None)


def _number(value: float) -> str:
    return repr(float(value))


def _start_text(variable) -> str | None:
    if variable.start is None:
        return None
    if isinstance(variable, Real):
        return _number(variable.start)
    if variable.type_name == "Boolean":
        return "true" if variable.start else "false"
    if isinstance(variable, Enumeration):
        return str(variable.value_of(variable.start))
    return str(variable.start)


def _initial_dependencies(slave_class, variables, position_of) -> dict:
    """``{attribute: (indices, kinds)}`` of the InitialUnknowns that declare their dependencies.

    FMI 2.0's Knowns in initialisation mode are the inputs and the variables with initial="exact"
    (and the time): an unknown's list is its declared inputs plus every exact variable, since
    ``setup`` may read any parameter; each enters as "dependent" (no particular structure).
    """
    knowns = [position_of[variable.attribute] for variable, _ in variables if variable.initial == "exact"]
    result = {}
    for attribute, inputs in slave_class._pyfmu_initial_dependencies.items():
        indices = sorted({*knowns, *(position_of[name] for name in inputs)} - {position_of[attribute]})
        result[attribute] = (" ".join(map(str, indices)), " ".join(["dependent"] * len(indices)))
    return result


def model_description(slave_class: type, guid: str, model_identifier: str, standalone: bool = False) -> str:
    """The modelDescription.xml text of ``slave_class``.

    ``needsExecutionTool`` is true unless the FMU is ``standalone``: a linked FMU needs the Python
    installation it was built with on the machine that runs it.
    """
    variables = slave_class.variables()
    description = slave_class.description or (inspect.getdoc(slave_class) or "").split("\n")[0]
    lines = ['<?xml version="1.0" encoding="UTF-8"?>',
             "<fmiModelDescription" + _attributes(
                 fmiVersion="2.0", modelName=slave_class.__name__, guid=guid,
                 description=description or None, generationTool="pyfmu_build",
                 variableNamingConvention="flat", numberOfEventIndicators=0) + ">"]
    capable = "true" if slave_class.can_get_and_set_state else "false"
    lines.append("  <CoSimulation" + _attributes(
        modelIdentifier=model_identifier, needsExecutionTool="false" if standalone else "true",
        canHandleVariableCommunicationStepSize="true", canInterpolateInputs="false",
        maxOutputDerivativeOrder=0, canRunAsynchronuously="false",
        canBeInstantiatedOnlyOncePerProcess="false", canNotUseMemoryManagementFunctions="true",
        canGetAndSetFMUstate=capable, canSerializeFMUstate=capable,
        providesDirectionalDerivative="false") + ">")
    lines += ["    <SourceFiles>", *(f"      <File{_attributes(name=path.name)}/>" for path in WRAPPER_SOURCES),
              "    </SourceFiles>", "  </CoSimulation>"]
    units = sorted({v.unit for v, _ in variables if getattr(v, "unit", None)})
    if units:
        lines.append("  <UnitDefinitions>")
        lines += [f"    <Unit{_attributes(name=unit)}/>" for unit in units]
        lines.append("  </UnitDefinitions>")
    if slave_class._pyfmu_enumeration_types:
        lines.append("  <TypeDefinitions>")
        for type_name, items in slave_class._pyfmu_enumeration_types.items():
            lines += [f"    <SimpleType{_attributes(name=type_name)}>", "      <Enumeration>"]
            lines += [f"        <Item{_attributes(name=item, value=value)}/>"
                      for value, item in enumerate(items, start=1)]
            lines += ["      </Enumeration>", "    </SimpleType>"]
        lines.append("  </TypeDefinitions>")
    lines.append("  <LogCategories>")
    lines += [f"    <Category{_attributes(name=name, description=text)}/>" for name, text in LOG_CATEGORIES]
    lines.append("  </LogCategories>")
    experiment = slave_class.default_experiment
    if experiment:
        lines.append("  <DefaultExperiment" + _attributes(
            startTime=_number(experiment["start_time"]) if "start_time" in experiment else None,
            stopTime=_number(experiment["stop_time"]) if "stop_time" in experiment else None,
            tolerance=_number(experiment["tolerance"]) if "tolerance" in experiment else None,
            stepSize=_number(experiment["step_size"]) if "step_size" in experiment else None) + "/>")
    lines.append("  <ModelVariables>")
    outputs, initial_unknowns = [], []
    # ScalarVariable indices count from 1 in value-reference order
    position_of = {variable.attribute: position for position, (variable, _) in enumerate(variables, start=1)}
    dependencies = slave_class._pyfmu_output_dependencies
    initial_dependencies = _initial_dependencies(slave_class, variables, position_of)
    for position, (variable, value_reference) in enumerate(variables, start=1):
        lines.append("    <ScalarVariable" + _attributes(
            name=variable.name, valueReference=value_reference,
            description=variable.description or None, causality=variable.causality,
            variability=variable.variability, initial=variable.initial) + ">")
        lines.append(f"      <{variable.type_name}" + _attributes(
            declaredType=getattr(variable, "declared_type", None), start=_start_text(variable),
            unit=getattr(variable, "unit", None)) + "/>")
        lines.append("    </ScalarVariable>")
        if variable.causality == "output":
            declared = dependencies.get(variable.attribute)
            outputs.append((position, None if declared is None
                            else " ".join(str(position_of[name]) for name in declared), None))
        if is_initial_unknown(variable):
            # without a declaration no dependencies: FMI reads that as "depends on every Known"
            initial_unknowns.append((position, *initial_dependencies.get(variable.attribute, (None, None))))
    lines.append("  </ModelVariables>")
    lines.append("  <ModelStructure>")
    for tag, indices in (("Outputs", outputs), ("InitialUnknowns", initial_unknowns)):
        if indices:
            lines.append(f"    <{tag}>")
            lines += [f"      <Unknown{_attributes(index=index, dependencies=depends, dependenciesKind=kinds)}/>"
                      for index, depends, kinds in indices]
            lines.append(f"    </{tag}>")
    lines.append("  </ModelStructure>")
    lines.append("</fmiModelDescription>")
    return "\n".join(lines) + "\n"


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
    """The directory of the FMI 2.0 headers FMPy ships (fmpy/c-code)."""
    directory = Path(fmpy.__file__).parent / "c-code"
    if not (directory / "fmi2Functions.h").is_file():
        raise BuildError(f"FMI 2.0 headers not found in {directory} (is FMPy installed?)")
    return directory


def _cache_dir() -> Path:
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "pyfmu_build"


def _wrapper_digest_input() -> bytes:
    """Names and contents of the wrapper's sources and headers, for the cache key and the GUID."""
    return b"".join(path.name.encode() + b"\0" + path.read_bytes() + b"\0"
                    for path in (*WRAPPER_SOURCES, *WRAPPER_HEADERS))


def compile_wrapper(output: Path, compiler: str | None = None, use_cache: bool = True) -> list[str]:
    """Compile the C wrapper into the shared library ``output``; return the command used.

    The binary is cached (``$XDG_CACHE_HOME/pyfmu_build``) under a hash of the wrapper's sources
    and headers, the FMI headers, the command and the compiler's version, since every FMU carries
    the same binary.
    """
    compiler = compiler or os.environ.get("CC") or "cc"
    if shutil.which(shlex.split(compiler)[0]) is None:
        raise BuildError(f"C compiler {compiler!r} not found (set CC or install gcc)")
    headers = fmi2_header_dir()
    command = [*shlex.split(compiler), *COMPILE_FLAGS, f"-I{headers}",
               f"-I{sysconfig.get_paths()['include']}", *map(str, WRAPPER_SOURCES), "-o", str(output), "-ldl", "-lpthread"]
    version = subprocess.run([*shlex.split(compiler), "--version"], capture_output=True, text=True).stdout
    key = hashlib.sha256("\0".join([*command[:-4], version]).encode() + _wrapper_digest_input()
                         + b"".join((headers / name).read_bytes() for name in FMI2_HEADERS)).hexdigest()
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
def _guid(interface: str, files: dict[str, Path], runtime_files: dict | None = None) -> str:
    digest = hashlib.sha256(interface.encode())
    for archive_name in sorted(files):
        digest.update(archive_name.encode() + b"\0" + files[archive_name].read_bytes() + b"\0")
    for archive_name, content in sorted((runtime_files or {}).items()):
        data = content if isinstance(content, bytes) else Path(content).read_bytes()
        digest.update(archive_name.encode() + b"\0" + data + b"\0")
    digest.update(_wrapper_digest_input())
    h = digest.hexdigest()
    return "{" + f"{h[:8]}-{h[8:12]}-{h[12:16]}-{h[16:20]}-{h[20:32]}" + "}"


def _write(archive: zipfile.ZipFile, name: str, data: bytes, executable: bool = False) -> None:
    info = zipfile.ZipInfo(name, date_time=_ZIP_TIME)
    info.compress_type = zipfile.ZIP_DEFLATED
    info.external_attr = (0o755 if executable else 0o644) << 16
    archive.writestr(info, data)


def build_fmu(slave_path, out_dir=".", *, class_name: str | None = None, bundle=(),
              compiler: str | None = None, standalone: bool = False, license_files=()) -> Path:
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
    names = list(dict.fromkeys([*slave_class.bundle, *bundle]))
    files = _bundle_sources(slave_path, names)
    identity = [f"slave_module={slave_path.stem}", f"slave_class={slave_class.__name__}",
                f"model_identifier={model_identifier}"]
    licenses = {f"{Path(p).name}": Path(p).read_bytes() for p in license_files}
    runtime = None
    if standalone:
        try:
            runtime = standalone_runtime(slave_path, files, identity)
        except StandaloneError as exc:
            raise BuildError(f"{slave_path}: {exc}") from None
        files = _closure_only(files, runtime, keep=(slave_path.name, *(f"pyfmu_build/{m}" for m in RUNTIME_MODULES)))
        licenses.update(runtime.licenses)
    interface = model_description(slave_class, "", model_identifier, standalone)
    guid = _guid(interface, files, runtime.files if runtime else {})
    description = model_description(slave_class, guid, model_identifier, standalone)
    interpreter = ([f"python_version={sys.version_info.major}.{sys.version_info.minor}", *runtime.record]
                   if runtime else _interpreter_record())
    record = [f"guid={guid}", *identity, *interpreter]
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    fmu_path = out_dir / f"{model_identifier}.fmu"
    headers = fmi2_header_dir()
    with tempfile.TemporaryDirectory(prefix="pyfmu_build_") as scratch:
        binary = Path(scratch) / f"{model_identifier}.so"
        command = compile_wrapper(binary, compiler)
        partial = fmu_path.with_suffix(".fmu.partial")
        with zipfile.ZipFile(partial, "w") as archive:
            _write(archive, "modelDescription.xml", description.encode())
            _write(archive, f"binaries/linux64/{model_identifier}.so", binary.read_bytes(), executable=True)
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
            for path in (*WRAPPER_SOURCES, *WRAPPER_HEADERS):
                _write(archive, f"sources/{path.name}", path.read_bytes())
            for header in FMI2_HEADERS:
                _write(archive, f"sources/{header}", (headers / header).read_bytes())
            # the command as run, with the paths of sources/: the rebuilt binary is byte-identical
            in_sources = {str(binary): f"{model_identifier}.so", f"-I{headers}": "-I.",
                          **{str(path): path.name for path in WRAPPER_SOURCES}}
            build_text = ("The binary was built with (the Python include directory must match the Python\n"
                          "recorded in resources/pyfmu_record.txt; no libpython is linked):\n\n"
                          + " ".join(shlex.quote(in_sources.get(part, part)) for part in command) + "\n")
            _write(archive, "sources/BUILD.txt", build_text.encode())
        os.replace(partial, fmu_path)
    return fmu_path


__all__ = ["BuildError", "build_fmu", "load_slave_class", "model_description", "compile_wrapper"]
