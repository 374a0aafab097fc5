"""Building the three quadrotor FMUs (QuadrotorPlant, FaultTolerantController, Scenario) with pyfmu_build.

The slaves are the repository's ``fmu_src/``, installed with the package as ``quav_ftc.fmu_src``,
so an installed wheel builds the FMUs from any working directory. Each FMU bundles the part of
the ``quav_ftc`` package its slave imports (resources/python/quav_ftc).

Two kinds (docs/fmus.md): *standalone* FMUs carry their Python runtime (libpython, the standard
library and numpy as far as the slave needs them) and run on any x86-64 Linux machine, with or
without Python (``needsExecutionTool="false"``); *linked* FMUs start the interpreter that built
them and run only where it is installed (``needsExecutionTool="true"``), but build in a second and
are a few MB instead of about 20: the development and test default.

Two FMI versions (``fmi_version``): FMI 2.0 co-simulation (the default), or FMI 3.0 co-simulation from
the same slaves, in which the FaultTolerantController has a periodic input clock at its sample time
(event mode; its outputs change only at the clock's ticks) and the other two step as in FMI 2.0
(docs/fmus.md, "FMI 3.0"). ``clocks="step"`` builds the FMI 3.0 controller without its clock, every
``fmi3DoStep`` a sample as in FMI 2.0, for FMI 3.0 hosts without event mode (ecos; docs/cosim.md).
"""

from __future__ import annotations

from importlib.metadata import PackageNotFoundError, distribution
from importlib.resources import files
from pathlib import Path

from pyfmu_build import build_fmu
from pyfmu_build.builder import clock_mode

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


#: The FMI versions :func:`build_fmus` writes (pyfmu_build's ``fmi_version``).
FMI_VERSIONS = (2, 3)


def build_fmus(out_dir, names=None, *, standalone: bool = False, fmi_version: int = 2,
               clocks: str | None = None) -> dict:
    """Build the project's FMUs into ``out_dir``.

    Parameters
    ----------
    out_dir : path-like
        Directory for the .fmu files (created if missing).
    names : iterable of str, optional
        A subset of :data:`FMU_SLAVES` (default: all three).
    standalone : bool
        Standalone FMUs (module docstring); default linked.
    fmi_version : {2, 3}
        FMI 2.0 or FMI 3.0 co-simulation FMUs (module docstring).
    clocks : {None, "clock", "step"}
        How the controller's sample clock is expressed (pyfmu_build's ``build_fmu(clocks=...)``): None, the
        version's default (FMI 3.0 an input clock, FMI 2.0 steps), or "step": no clock, every doStep a sample.

    Returns
    -------
    dict of str to pathlib.Path
        FMU name -> the written ``<name>.fmu``.
    """
    if fmi_version not in FMI_VERSIONS:
        raise ValueError(f"fmi_version must be one of {FMI_VERSIONS}, got {fmi_version!r}")
    clock_mode(fmi_version, clocks)  # a bad choice is refused before any FMU is built
    chosen = tuple(FMU_SLAVES) if names is None else tuple(names)
    licenses = project_license()
    return {name: build_fmu(slave_path(name), out_dir, standalone=standalone, license_files=licenses,
                            fmi_version=fmi_version, clocks=clocks)
            for name in chosen}


__all__ = ["CONTROLLER_FMU", "FMI_VERSIONS", "FMU_SLAVES", "PLANT_FMU", "SCENARIO_FMU", "SLAVE_PACKAGE", "build_fmus",
           "project_license", "slave_path"]
