"""First Python code an FMU runs: import its bundled code under a package name private to the FMU.

The C wrapper executes this file (``runpy.run_path``) from ``resources/python/pyfmu_build`` and
calls :func:`start`. Everything under ``resources/python`` (the slave module, the bundled
``pyfmu_build`` runtime, bundled project packages) becomes a submodule of ``_pyfmu_<guid>``, so two
FMUs whose slaves or helper modules share a name never share ``sys.modules`` entries. Absolute
imports of bundled top-level names inside bundled modules (``import helper``,
``from quav_ftc.core import params``) are redirected to the private package by giving those
modules an ``__import__`` of their own; everything else (numpy, the standard library) is imported
as usual. ``importlib.import_module`` calls with absolute bundled names are not redirected.

This file must use the standard library only.
"""

from __future__ import annotations

import builtins
import importlib
import importlib.machinery
import importlib.util
import os
import sys
import types

RECORD_NAME = "pyfmu_record.txt"


def read_record(resources_dir: str) -> dict:
    """Parse ``resources/pyfmu_record.txt`` (``key=value`` lines; ``path`` may repeat)."""
    record = {"path": []}
    record_path = os.path.join(resources_dir, RECORD_NAME)
    with open(record_path, encoding="utf-8") as handle:
        for number, line in enumerate(handle, 1):
            line = line.rstrip("\n")
            if not line or line.startswith("#"):
                continue
            key, sep, value = line.partition("=")
            if not sep:
                raise ValueError(f"{record_path}:{number}: expected key=value, got {line!r}")
            if key == "path":
                record["path"].append(value)
            else:
                record[key] = value
    for key in ("guid", "slave_module", "slave_class"):
        if key not in record:
            raise ValueError(f"{record_path}: missing key '{key}'")
    return record


def package_name(guid: str) -> str:
    """The private package name of the FMU with this GUID."""
    return "_pyfmu_" + "".join(ch for ch in guid if ch.isalnum())


def _private_import(prefix: str, bundled: frozenset):
    system_import = builtins.__import__

    def private_import(name, globals=None, locals=None, fromlist=(), level=0):
        if level == 0:
            top = name.partition(".")[0]
            if top in bundled:
                module = system_import(f"{prefix}.{name}", globals, locals, fromlist, 0)
                # without a fromlist, `import a.b` binds the top-level package a
                return module if fromlist else sys.modules[f"{prefix}.{top}"]
        return system_import(name, globals, locals, fromlist, level)

    return private_import


class _PrivateLoader(importlib.machinery.SourceFileLoader):
    """Source loader that gives each module the FMU's redirecting ``__import__``."""

    def __init__(self, fullname, path, module_builtins):
        super().__init__(fullname, path)
        self._module_builtins = module_builtins

    def exec_module(self, module):
        module.__dict__["__builtins__"] = self._module_builtins
        super().exec_module(module)


class _PrivateFinder:
    """Meta-path finder for ``<prefix>.*`` names; delegates the search to the parent's __path__."""

    def __init__(self, prefix: str, module_builtins: dict):
        self.prefix = prefix
        self.module_builtins = module_builtins

    def find_spec(self, fullname, path=None, target=None):
        if not fullname.startswith(self.prefix + "."):
            return None
        spec = importlib.machinery.PathFinder.find_spec(fullname, path)
        if spec is None or type(spec.loader) is not importlib.machinery.SourceFileLoader:
            return spec
        loader = _PrivateLoader(fullname, spec.origin, self.module_builtins)
        return importlib.util.spec_from_file_location(
            fullname, spec.origin, loader=loader,
            submodule_search_locations=spec.submodule_search_locations)


def _install_package(prefix: str, python_dir: str) -> types.ModuleType:
    bundled = frozenset(
        entry[:-3] if entry.endswith(".py") else entry
        for entry in os.listdir(python_dir)
        if entry.endswith(".py") or os.path.isfile(os.path.join(python_dir, entry, "__init__.py")))
    module_builtins = dict(vars(builtins))
    module_builtins["__import__"] = _private_import(prefix, bundled)
    root = types.ModuleType(prefix, f"Private package of the FMU bundled in {python_dir}")
    root.__path__ = [python_dir]
    root.__package__ = prefix
    sys.modules[prefix] = root
    sys.meta_path.insert(0, _PrivateFinder(prefix, module_builtins))
    return root


def _use_bundled_runtime(record: dict, resources_dir: str) -> None:
    """In a host's interpreter of the build's minor version, make a standalone FMU's own modules importable.

    Its standard-library zip, extension modules and packages go at the end of ``sys.path``, so
    whatever the host has already wins and the FMU's fill the gaps (a host without numpy, or the
    interpreter another standalone FMU started with a smaller closure). In an interpreter of another
    version they are left out, as their compiled parts would not load there.
    """
    if sys.version_info[:2] != tuple(int(part) for part in record.get("python_version", "0.0").split(".")):
        return
    for path in record["path"]:
        path = path.replace("$RESOURCES", resources_dir, 1)
        if path not in sys.path:
            sys.path.append(path)


def _import_slave(prefix: str, record: dict):
    try:
        return importlib.import_module(f"{prefix}.{record['slave_module']}")
    except ModuleNotFoundError as exc:
        if not exc.name or exc.name.startswith(prefix):
            raise
        built = record.get("python_version", "?")
        running = f"{sys.version_info.major}.{sys.version_info.minor}"
        where = (f"its own copy is built for Python {built} and this process runs Python {running}"
                 if record.get("standalone") == "1" and built != running else "it is not bundled")
        error = ImportError(f"the slave needs the module {exc.name!r}, which this Python {running} cannot import "
                            f"({where}); install it in this Python or run the FMU in a host without Python")
        error.pyfmu_brief = True  # the C side logs this one line, not a traceback through this file
        raise error from None


def start(resources_dir: str, instance_name: str):
    """Load the FMU's slave class (once per process) and return a new runtime ``Instance``."""
    record = read_record(resources_dir)
    prefix = package_name(record["guid"])
    if prefix not in sys.modules:
        if record.get("standalone") == "1":
            _use_bundled_runtime(record, resources_dir)
        _install_package(prefix, os.path.join(resources_dir, "python"))
    runtime = importlib.import_module(f"{prefix}.pyfmu_build.runtime")
    module = _import_slave(prefix, record)
    try:
        slave_class = getattr(module, record["slave_class"])
    except AttributeError:
        raise ValueError(f"{module.__file__} defines no class {record['slave_class']!r}") from None
    # "clocks=step": the build left the slave's clock out (pyfmu_build.clocks); absent in older FMUs
    return runtime.Instance(slave_class, resources_dir, instance_name, record["guid"], record.get("clocks", "clock"))
