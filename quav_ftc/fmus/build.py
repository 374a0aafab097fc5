"""Building the three quadrotor FMUs (QuadrotorPlant, FaultTolerantController, Scenario) with pyfmu_build.

The slaves are the repository's ``fmu_src/``, installed with the package as ``quav_ftc.fmu_src``,
so an installed wheel builds the FMUs from any working directory. Each FMU bundles the
``quav_ftc`` package it adapts (resources/python/quav_ftc), so the FMUs run wherever the recorded
interpreter with numpy and scipy is installed.
"""

from __future__ import annotations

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


def build_fmus(out_dir, names=None) -> dict:
    """Build the project's FMUs into ``out_dir``.

    Parameters
    ----------
    out_dir : path-like
        Directory for the .fmu files (created if missing).
    names : iterable of str, optional
        A subset of :data:`FMU_SLAVES` (default: all three).

    Returns
    -------
    dict of str to pathlib.Path
        FMU name -> the written ``<name>.fmu``.
    """
    chosen = tuple(FMU_SLAVES) if names is None else tuple(names)
    return {name: build_fmu(slave_path(name), out_dir) for name in chosen}


__all__ = ["CONTROLLER_FMU", "FMU_SLAVES", "PLANT_FMU", "SCENARIO_FMU", "SLAVE_PACKAGE", "build_fmus", "slave_path"]
