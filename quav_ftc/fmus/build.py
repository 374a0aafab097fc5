"""Building the three quadrotor FMUs (QuadrotorPlant, FaultTolerantController, Scenario) with pyfmu_build.

The slaves are the repository's ``fmu_src/``, installed with the package as ``quav_ftc.fmu_src``,
so an installed wheel builds the FMUs from any working directory. Each FMU bundles the part of
the ``quav_ftc`` package its slave imports (resources/python/quav_ftc).

Two kinds (docs/fmus.md): *standalone* FMUs carry their Python runtime (libpython, the standard
library and numpy as far as the slave needs them) and run on any x86-64 Linux machine, with or
without Python (``needsExecutionTool="false"``); *linked* FMUs start the interpreter that built
them and run only where it is installed (``needsExecutionTool="true"``), but build in a second and
are a few MB instead of about 20: the development and test default.
"""

from __future__ import annotations

from importlib.metadata import PackageNotFoundError, distribution
from importlib.resources import files
from pathlib import Path

from pyfmu_build import build_fmu

#: The three FMUs' names (each FMU's modelIdentifier and file stem).
PLANT_FMU, CONTROLLER_FMU, SCENARIO_FMU = "QuadrotorPlant", "FaultTolerantController", "Scenario"
#: FMU name -> slave file name in fmu_src/: the project's FMUs.
FMU_SLAVES = {
    PLANT_FMU: "quadrotor_plant.py",
    CONTROLLER_FMU: "fault_tolerant_controller.py",
    SCENARIO_FMU: "scenario.py",
}
#: The installed slaves (the repository's fmu_src/).
SLAVE_PACKAGE = "quav_ftc.fmu_src"


def slave_path(name: str) -> Path:
    """The slave file of FMU ``name`` (a key of :data:`FMU_SLAVES`)."""
    if name not in FMU_SLAVES:
        raise ValueError(f"unknown FMU {name!r}; the project's FMUs are {tuple(FMU_SLAVES)}")
    path = Path(str(files(SLAVE_PACKAGE) / FMU_SLAVES[name]))
    if not path.is_file():
        raise ValueError(f"{path}: slave file of {name} not found (the installed quav-ftc is incomplete)")
    return path


def project_license() -> list[Path]:
    """The licence file of the installed quav-ftc (stored in every FMU's documentation/licenses/)."""
    try:
        found = [Path(entry.locate()).resolve() for entry in distribution("quav-ftc").files or ()
                 if Path(str(entry)).name == "LICENSE"]
    except PackageNotFoundError:
        found = []
    return [path for path in found if path.is_file()][:1]


def build_fmus(out_dir, names=None, *, standalone: bool = False) -> dict:
    """Build the project's FMUs into ``out_dir``.

    Parameters
    ----------
    out_dir : path-like
        Directory for the .fmu files (created if missing).
    names : iterable of str, optional
        A subset of :data:`FMU_SLAVES` (default: all three).
    standalone : bool
        Standalone FMUs (module docstring); default linked.

    Returns
    -------
    dict of str to pathlib.Path
        FMU name -> the written ``<name>.fmu``.
    """
    chosen = tuple(FMU_SLAVES) if names is None else tuple(names)
    licenses = project_license()
    return {name: build_fmu(slave_path(name), out_dir, standalone=standalone, license_files=licenses)
            for name in chosen}


__all__ = ["CONTROLLER_FMU", "FMU_SLAVES", "PLANT_FMU", "SCENARIO_FMU", "SLAVE_PACKAGE", "build_fmus", "project_license",
           "slave_path"]
