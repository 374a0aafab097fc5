"""Building the three quadrotor FMUs (QuadrotorPlant, FaultTolerantController, Scenario) with pyfmu_build.

The slaves live in ``fmu_src/`` at the top of the repository; each FMU bundles the ``quav_ftc``
package it adapts (resources/python/quav_ftc), so the FMUs run wherever the recorded interpreter
with numpy and scipy is installed.
"""

from __future__ import annotations

from pathlib import Path

#: FMU name (its modelIdentifier and file stem) -> slave file name in fmu_src/.
FMU_SLAVES = {
    "QuadrotorPlant": "quadrotor_plant.py",
    "FaultTolerantController": "fault_tolerant_controller.py",
    "Scenario": "scenario.py",
}
SLAVE_DIR = Path(__file__).resolve().parent.parent / "fmu_src"


def slave_path(name: str) -> Path:
    """The slave file of FMU ``name`` (a key of :data:`FMU_SLAVES`)."""
    if name not in FMU_SLAVES:
        raise ValueError(f"unknown FMU {name!r}; the project's FMUs are {tuple(FMU_SLAVES)}")
    path = SLAVE_DIR / FMU_SLAVES[name]
    if not path.is_file():
        raise ValueError(f"{path}: slave file of {name} not found (is this a source checkout of quav-ftc?)")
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
    from pyfmu_build import build_fmu

    chosen = tuple(FMU_SLAVES) if names is None else tuple(names)
    return {name: build_fmu(slave_path(name), out_dir) for name in chosen}


__all__ = ["FMU_SLAVES", "build_fmus", "slave_path"]
