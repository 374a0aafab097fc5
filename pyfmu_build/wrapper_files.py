"""The C wrapper's files (pyfmu_build/c) per FMI version, and the FMI headers each build uses.

One set of version-independent files (the instance, values, FMU states, the Python C-API, the record)
is compiled into every binary; the entry points of the chosen FMI version are added in front of them:
``fmi2_functions.c`` and ``fmi2_model_exchange.c`` for FMI 2.0, ``fmi3_functions.c``, ``fmi3_model_exchange.c``
and ``fmi3_other_interfaces.c`` for FMI 3.0 (the Model Exchange files serve a slave with continuous states).
Every header is shipped in every FMU's ``sources/`` (pyfmu_internal.h includes the type headers of both
versions), so that the compile command in ``sources/BUILD.txt`` rebuilds the binary there.
"""

from __future__ import annotations

from pathlib import Path

PACKAGE_DIR = Path(__file__).resolve().parent
WRAPPER_DIR = PACKAGE_DIR / "c"
#: The version-independent C files, compiled after the entry points.
SHARED_SOURCES = tuple(WRAPPER_DIR / name for name in ("values.c", "fmu_state.c", "instance.c", "continuous.c",
                                                       "python_api.c", "record.c"))
#: The FMI 2.0 wrapper's files: compiled in this order, which BUILD.txt repeats.
WRAPPER_SOURCES = (WRAPPER_DIR / "fmi2_functions.c", WRAPPER_DIR / "fmi2_model_exchange.c", *SHARED_SOURCES)
#: The FMI 3.0 wrapper's files, likewise.
FMI3_WRAPPER_SOURCES = (WRAPPER_DIR / "fmi3_functions.c", WRAPPER_DIR / "fmi3_model_exchange.c",
                        WRAPPER_DIR / "fmi3_other_interfaces.c", *SHARED_SOURCES)
WRAPPER_HEADERS = tuple(WRAPPER_DIR / name for name in (
    "pyfmu_internal.h", "fmu_state.h", "instance.h", "python_api.h", "record.h", "values.h", "fmi3_functions.h",
    "continuous.h", "fmi2_entry.h"))
FMI2_HEADERS = ("fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h")
FMI3_HEADERS = ("fmi3Functions.h", "fmi3FunctionTypes.h", "fmi3PlatformTypes.h")
#: The FMI versions pyfmu_build writes, as ``build_fmu(..., fmi_version=)`` takes them.
FMI_VERSIONS = (2, 3)


def wrapper_sources(fmi_version: int) -> tuple:
    """The C files of the wrapper for FMI ``fmi_version`` (2 or 3), in compile order."""
    return FMI3_WRAPPER_SOURCES if fmi_version == 3 else WRAPPER_SOURCES


def all_wrapper_files() -> tuple:
    """Every C file and header of the wrapper (each once), for the GUID and the binary cache key."""
    return tuple(dict.fromkeys((*WRAPPER_SOURCES, *FMI3_WRAPPER_SOURCES, *WRAPPER_HEADERS)))
